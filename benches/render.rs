//! Renderer throughput on a synthetic city: a 6 × 6 grid of 80 m blocks with facades of
//! 6-40 m, parked cars (body + cabin), lamp posts, trees, dashed lane markings, sidewalks and a
//! 300 m tunnel with walls, ceiling and lamps (5804 boxes, 932 ground patches).
//!
//! Reports the median over 60 frames (a drive through the streets and the tunnel) of the
//! best-of-three milliseconds per stereo frame (left + right, one core, wall clock and thread
//! CPU time), at 320x240 with 4 and 1 samples per pixel and at 640x480 with 4. Target: ≥ 30
//! stereo frames/s at 320x240 with anti-aliasing.
//!
//! Run: `cargo bench --bench render`. `RENDER_ONLY=320x240x4` runs one configuration,
//! `RENDER_CELL_SWEEP=1` also times grid cells of 1-6 m, `RENDER_DUMP=DIR` writes every tenth
//! frame as PGM.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use navgate::camera::StereoRig;
use navgate::sim::render::{metered_mean, next_exposure, RenderOptions, Renderer};
use navgate::sim::scene::{BoxPrim, GroundPatch, Material, Scene, TextureId};
use navgate::sim::texture::{Photos, Rng, TextureLibrary};
use std::time::Instant;

thread_local! { static CELL: std::cell::Cell<f64> = const { std::cell::Cell::new(0.0) }; }
const BLOCKS: usize = 6;
const BLOCK_M: f64 = 80.0;
const STREET_M: f64 = 14.0;
const PITCH_M: f64 = BLOCK_M + STREET_M;
const TUNNEL: (f64, f64) = (100.0, 400.0);

fn mat(texture: TextureId, albedo: f32, emissive: f32, offset_m: [f64; 2]) -> Material {
    Material {
        texture,
        albedo,
        emissive,
        offset_m,
    }
}

/// Sun from the south-east: tops 1.0, south/east faces 0.8/0.7, north/west 0.45/0.5, bottoms 0.2.
const OUTDOOR: [f32; 6] = [0.5, 0.7, 0.8, 0.45, 0.2, 1.0];

fn boxed(min: [f64; 3], max: [f64; 3], faces: Material, illumination: [f32; 6]) -> BoxPrim {
    BoxPrim {
        min,
        max,
        faces: [faces; 6],
        illumination,
    }
}

fn street_x(i: usize) -> f64 {
    i as f64 * PITCH_M - STREET_M / 2.0
}

fn city(lib: &TextureLibrary, rng: &mut Rng) -> Scene {
    let mut boxes = Vec::new();
    let mut ground = Vec::new();
    for bx in 0..BLOCKS {
        for by in 0..BLOCKS {
            let (x0, y0) = (bx as f64 * PITCH_M, by as f64 * PITCH_M);
            // Buildings around the block perimeter, 12-30 m wide, 14 m deep.
            for side in 0..4 {
                let mut s = 0.0;
                while s < BLOCK_M - 12.0 {
                    let w = f64::from(rng.range(12.0, 30.0)).min(BLOCK_M - s);
                    let h = f64::from(rng.range(6.0, 40.0));
                    let (min, max) = match side {
                        0 => ([x0 + s, y0, 0.0], [x0 + s + w, y0 + 14.0, h]),
                        1 => (
                            [x0 + s, y0 + BLOCK_M - 14.0, 0.0],
                            [x0 + s + w, y0 + BLOCK_M, h],
                        ),
                        2 => ([x0, y0 + s, 0.0], [x0 + 14.0, y0 + s + w, h]),
                        _ => (
                            [x0 + BLOCK_M - 14.0, y0 + s, 0.0],
                            [x0 + BLOCK_M, y0 + s + w, h],
                        ),
                    };
                    let tex = lib.facades[rng.below(lib.facades.len() as u32) as usize];
                    let off = [f64::from(rng.range(0.0, 20.0)), 0.0];
                    boxes.push(boxed(min, max, mat(tex, 1.0, 0.0, off), OUTDOOR));
                    s += w;
                }
            }
            ground.push(patch(
                [x0, y0],
                [x0 + BLOCK_M, y0 + BLOCK_M],
                lib.sidewalk,
                1,
            ));
        }
    }
    // Streets: asphalt, 3 m sidewalks, dashed centre lines, parked cars, posts and trees.
    for i in 0..=BLOCKS {
        let c = street_x(i);
        let len = BLOCKS as f64 * PITCH_M;
        for (along_x, a) in [(true, c), (false, c)] {
            let rect = |u0: f64, u1: f64, v0: f64, v1: f64| {
                if along_x {
                    ([u0, v0], [u1, v1])
                } else {
                    ([v0, u0], [v1, u1])
                }
            };
            let (mn, mx) = rect(-STREET_M, len, a - STREET_M / 2.0, a + STREET_M / 2.0);
            ground.push(patch(mn, mx, lib.asphalt, 2));
            let mut u = 0.0;
            while u < len {
                let (mn, mx) = rect(u, u + 3.0, a - 0.07, a + 0.07);
                ground.push(patch_albedo(mn, mx, lib.sidewalk, 3, 1.6));
                u += 9.0;
            }
            for side in [-1.0, 1.0] {
                let lane = a + side * (STREET_M / 2.0 - 1.1);
                let mut u = f64::from(rng.range(0.0, 5.0));
                while u < len - 5.0 {
                    if rng.chance(0.7) && !(in_tunnel(along_x, a, u)) {
                        let k = rng.below(lib.car_sides.len() as u32) as usize;
                        let (mn, mx) = rect(u, u + 4.4, lane - 0.9, lane + 0.9);
                        boxes.push(boxed(
                            [mn[0], mn[1], 0.25],
                            [mx[0], mx[1], 1.0],
                            mat(lib.car_sides[k], 1.0, 0.0, [-u, 0.25]),
                            OUTDOOR,
                        ));
                        let (mn, mx) = rect(u + 1.0, u + 3.4, lane - 0.8, lane + 0.8);
                        boxes.push(boxed(
                            [mn[0], mn[1], 1.0],
                            [mx[0], mx[1], 1.5],
                            mat(lib.car_ends[k], 0.8, 0.0, [0.0, 0.0]),
                            OUTDOOR,
                        ));
                    }
                    u += f64::from(rng.range(5.5, 7.5));
                }
                let curb = a + side * (STREET_M / 2.0 + 0.6);
                let mut u = 10.0;
                while u < len {
                    let (mn, mx) = rect(u, u + 0.15, curb - 0.075, curb + 0.075);
                    boxes.push(boxed(
                        [mn[0], mn[1], 0.0],
                        [mx[0], mx[1], 5.0],
                        mat(lib.post, 1.0, 0.0, [0.0, 0.0]),
                        OUTDOOR,
                    ));
                    let (mn, mx) = rect(u + 1.5, u + 1.9, curb - 0.6, curb + 0.6);
                    boxes.push(boxed(
                        [mn[0], mn[1], 0.0],
                        [mx[0], mx[1], 3.0],
                        mat(lib.bark, 1.0, 0.0, [0.0, 0.0]),
                        OUTDOOR,
                    ));
                    let (mn, mx) = rect(u, u + 3.4, curb - 1.7, curb + 1.7);
                    boxes.push(boxed(
                        [mn[0], mn[1], 3.0],
                        [mx[0], mx[1], 6.0],
                        mat(lib.foliage, 1.0, 0.0, [0.0, 0.0]),
                        OUTDOOR,
                    ));
                    u += 25.0;
                }
            }
        }
    }
    tunnel(lib, &mut boxes);
    Scene {
        textures: lib.textures.clone(),
        boxes,
        ground,
        default_ground: mat(lib.gravel, 0.8, 0.0, [0.0, 0.0]),
        default_ground_illumination: 1.0,
        sky_radiance: 1.2,
    }
}

fn in_tunnel(along_x: bool, a: f64, u: f64) -> bool {
    !along_x && (a - street_x(3)).abs() < 1.0 && u > TUNNEL.0 - 10.0 && u < TUNNEL.1 + 10.0
}

/// A covered stretch of the north-south street at x = street_x(3): 10 m wall and ceiling
/// segments, dim inside, a lamp every 10 m.
fn tunnel(lib: &TextureLibrary, boxes: &mut Vec<BoxPrim>) {
    let a = street_x(3);
    let inside = [0.08f32; 6];
    let mut y = TUNNEL.0;
    while y < TUNNEL.1 {
        for side in [-1.0, 1.0] {
            let x = a + side * (STREET_M / 2.0 + 0.25);
            boxes.push(boxed(
                [x - 0.25, y, 0.0],
                [x + 0.25, y + 10.0, 5.5],
                mat(lib.tunnel_wall, 1.0, 0.0, [0.0, 0.0]),
                inside,
            ));
        }
        boxes.push(boxed(
            [a - STREET_M / 2.0 - 0.5, y, 5.5],
            [a + STREET_M / 2.0 + 0.5, y + 10.0, 6.5],
            mat(lib.tunnel_ceiling, 1.0, 0.0, [0.0, 0.0]),
            inside,
        ));
        boxes.push(boxed(
            [a - 0.6, y + 4.0, 5.3],
            [a + 0.6, y + 4.5, 5.5],
            mat(lib.tunnel_lamp, 0.2, 1.5, [0.0, 0.0]),
            inside,
        ));
        y += 10.0;
    }
}

fn patch(min: [f64; 2], max: [f64; 2], texture: TextureId, layer: u8) -> GroundPatch {
    patch_albedo(min, max, texture, layer, 1.0)
}

fn patch_albedo(
    min: [f64; 2],
    max: [f64; 2],
    texture: TextureId,
    layer: u8,
    albedo: f32,
) -> GroundPatch {
    GroundPatch {
        min,
        max,
        material: mat(texture, albedo, 0.0, [0.0, 0.0]),
        illumination: 1.0,
        layer,
    }
}

/// The thesis rig at `scale` × 320x240.
fn rig(scale: f64) -> StereoRig {
    StereoRig::thesis((320.0 * scale) as u32, (240.0 * scale) as u32)
}

/// Camera 1.4 m up at `(east, north)` looking along yaw `ψ` (from east, counter-clockwise).
fn pose(east: f64, north: f64, yaw: f64) -> Isometry3<f64> {
    let forward = Vector3::new(yaw.cos(), yaw.sin(), 0.0);
    let right = Vector3::new(yaw.sin(), -yaw.cos(), 0.0);
    let down = Vector3::new(0.0, 0.0, -1.0);
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[right, down, forward]));
    Isometry3::from_parts(
        Translation3::new(east, north, 1.4),
        UnitQuaternion::from_rotation_matrix(&r),
    )
}

/// 60 poses: east along a street, then north through the tunnel.
fn drive() -> Vec<Isometry3<f64>> {
    let lane = street_x(2) + 1.8;
    let mut poses: Vec<_> = (0..30)
        .map(|k| pose(40.0 + 8.0 * k as f64, lane, 0.0))
        .collect();
    let a = street_x(3) + 1.8;
    poses.extend((0..30).map(|k| pose(a, 60.0 + 12.0 * k as f64, std::f64::consts::FRAC_PI_2)));
    poses
}

/// Median over the frames of [`drive`] of the best-of-three wall-clock and thread-CPU
/// milliseconds per stereo frame, and the renderer's set-up seconds.
fn median_ms(scene: &Scene, scale: f64, spp: u32, dump: Option<&str>) -> (f64, f64, f64) {
    let opts = RenderOptions {
        samples_per_pixel: spp,
        noise_sigma: 1.5,
        dashboard_rows: 0,
        vignetting: true,
        grid_cell_m: CELL.with(|c| c.get()),
    };
    let t0 = Instant::now();
    let renderer = Renderer::new(scene, &rig(scale), opts);
    let setup_s = t0.elapsed().as_secs_f64();
    let mut times = Vec::new();
    let mut cpu = Vec::new();
    let mut exposure = 1.0f32;
    for (k, p) in drive().iter().enumerate() {
        // Best of three renders of each frame: the machine is shared, bursts of other work
        // only ever add time.
        let (mut wall_ms, mut cpu_ms) = (f64::MAX, f64::MAX);
        let mut pair = None;
        for _ in 0..3 {
            let (t, c) = (Instant::now(), thread_cpu_s());
            pair = Some(renderer.render(scene, p, &[], exposure, k as u64));
            wall_ms = wall_ms.min(t.elapsed().as_secs_f64() * 1e3);
            cpu_ms = cpu_ms.min((thread_cpu_s() - c) * 1e3);
        }
        let Some((left, right)) = pair else { continue };
        times.push(wall_ms);
        cpu.push(cpu_ms);
        exposure = next_exposure(exposure, metered_mean(&left, 0), 110.0, 0.5);
        if let Some(dir) = dump.filter(|_| k % 10 == 0) {
            for (side, img) in [("left", &left), ("right", &right)] {
                let mut f = format!("P5 {} {} 255\n", img.width, img.height).into_bytes();
                f.extend_from_slice(&img.data);
                let path = format!(
                    "{dir}/{}x{}_spp{spp}_{k:02}_{side}.pgm",
                    img.width, img.height
                );
                std::fs::write(&path, f).unwrap_or_else(|e| eprintln!("{path}: {e}"));
            }
        }
    }
    times.sort_by(f64::total_cmp);
    cpu.sort_by(f64::total_cmp);
    (times[times.len() / 2], cpu[cpu.len() / 2], setup_s)
}

/// CPU time of this thread, seconds (immune to other processes sharing the cores).
fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec for the duration of the call.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return f64::NAN;
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

fn main() {
    let mut rng = Rng::new(2024);
    let t0 = Instant::now();
    let lib = TextureLibrary::build(&Photos::procedural(1), 8, 4, 1);
    println!(
        "texture library (8 facades, 4 cars, procedural photos): {:.2} s",
        t0.elapsed().as_secs_f64()
    );
    let scene = city(&lib, &mut rng);
    println!(
        "synthetic city: {} boxes, {} ground patches, {} textures",
        scene.boxes.len(),
        scene.ground.len(),
        scene.textures.len()
    );
    let dump = std::env::var("RENDER_DUMP").ok();
    if let Some(d) = &dump {
        std::fs::create_dir_all(d).unwrap_or_else(|e| eprintln!("{d}: {e}"));
    }
    if std::env::var("RENDER_CELL_SWEEP").is_ok() {
        for cell in [1.0, 2.0, 3.0, 4.0, 6.0] {
            CELL.with(|c| c.set(cell));
            let (ms, cpu, _) = median_ms(&scene, 1.0, 4, None);
            println!("grid cell {cell} m, 320x240 spp 4: median {ms:.1} ms wall, {cpu:.1} ms CPU");
        }
        CELL.with(|c| c.set(0.0));
    }
    let only = std::env::var("RENDER_ONLY").ok();
    for (scale, spp) in [(1.0, 4), (1.0, 1), (2.0, 4)] {
        let name = format!("{}x{}x{spp}", 320.0 * scale, 240.0 * scale);
        if only.as_ref().is_some_and(|o| *o != name) {
            continue;
        }
        let (ms, cpu, setup) = median_ms(&scene, scale, spp, dump.as_deref());
        println!(
            "render {}x{} spp {spp}: median {ms:.2} ms wall, {cpu:.2} ms thread CPU per stereo frame ({:.1} frames/s per core; set-up {setup:.2} s)",
            320.0 * scale,
            240.0 * scale,
            1e3 / cpu
        );
    }
}
