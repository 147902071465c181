//! The renderer against the rig model: rendered markers land where `StereoRig::project_stereo`
//! says (distortion included, across the field of view), stereo matches triangulate to the
//! ray-cast depth, exposure adapts, noise is seeded, the dashboard is static and
//! anti-aliased edges move linearly.

#[path = "render_geometry/stereo.rs"]
mod stereo;
#[path = "render_geometry/support.rs"]
mod support;

use nalgebra::{Vector2, Vector3};
use navgate::sim::render::{metered_mean, next_exposure, RenderOptions, Renderer};
use navgate::sim::scene::Texture;
use navgate::sim::texture::{
    Photos, BRICK_PHOTO_METRES_PER_TEXEL, GRASS_PHOTO_METRES_PER_TEXEL,
    GRAVEL_PHOTO_METRES_PER_TEXEL,
};
use navgate::vision::GrayImage;
use std::path::Path;
use stereo::stereo_consistency;
use support::*;

#[test]
fn markers_land_on_their_projections_across_the_field_of_view() {
    let rig = thesis_rig();
    // Camera 12 m up (every marker above the ground plane) looking north: camera z = world y,
    // so planes y = const are
    // fronto-parallel and a square's image centroid is its centre's projection (up to
    // second-order distortion terms, ~0.01 px here).
    let world_from_left = pose(Vector3::new(0.0, 0.0, 12.0), std::f64::consts::FRAC_PI_2);
    let targets = [
        (159.5, 119.5, 4.0),
        (25.0, 20.0, 3.0),
        (295.0, 20.0, 5.0),
        (25.0, 220.0, 6.0),
        (295.0, 220.0, 3.5),
        (160.0, 25.0, 8.0),
        (40.0, 120.0, 4.5),
        (280.0, 120.0, 7.0),
        (160.0, 215.0, 5.0),
        (100.0, 70.0, 10.0),
        (220.0, 170.0, 2.5),
    ];
    let mut boxes = Vec::new();
    let mut centres = Vec::new();
    for &(u, v, z) in &targets {
        let n = rig
            .left
            .undistort_pixel(Vector2::new(u, v), 1e-9)
            .expect("undistort");
        let p_left = Vector3::new(n.x * z, n.y * z, z);
        let w = world_from_left * nalgebra::Point3::from(p_left);
        let s = 0.03 * z;
        // A 1 cm thick plate, only its camera-facing (−y) face bright: lit side faces seen
        // obliquely would widen the marker towards the image centre.
        let mut plate = uniform_box(
            [w.x - s / 2.0, w.y, w.z - s / 2.0],
            [w.x + s / 2.0, w.y + 0.01, w.z + s / 2.0],
            material(0, 0.0, 0.0),
            0.0,
        );
        plate.faces[2] = material(0, 0.0, 1.0);
        boxes.push(plate);
        centres.push(p_left);
    }
    let scene = black_scene(boxes);
    let renderer = Renderer::new(&scene, &rig, exact(4));
    let (left, right) = renderer.render(&scene, &world_from_left, &[], 0.9, 1);
    let mut worst: f64 = 0.0;
    let mut measured = 0;
    for p in &centres {
        let (pl, pr) = rig.project_stereo(p).expect("in front of both cameras");
        for (img, px, cam) in [(&left, pl, &rig.left), (&right, pr, &rig.right)] {
            if !cam.contains(px, 8.0) {
                continue;
            }
            let c = centroid(img, px, 7).expect("marker visible");
            let err = (c - px).norm();
            println!(
                "marker at ({:.2}, {:.2}): centroid ({:.2}, {:.2}), error {err:.3} px",
                px.x, px.y, c.x, c.y
            );
            worst = worst.max(err);
            measured += 1;
        }
    }
    assert!(
        measured >= 18,
        "only {measured} marker images inside both frames"
    );
    assert!(worst <= 0.3, "worst marker error {worst:.3} px");
}

#[test]
fn stereo_matches_triangulate_to_the_ray_cast_depth() {
    stereo_consistency(&street(&Photos::procedural(3), 3), "procedural textures");
}

fn load_png(path: &Path, metres_per_texel: f64) -> Option<Texture> {
    let file = std::fs::File::open(path).ok()?;
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .ok()?;
    let mut buf = vec![0; reader.output_buffer_size()?];
    let info = reader.next_frame(&mut buf).ok()?;
    (info.color_type == png::ColorType::Grayscale && info.bit_depth == png::BitDepth::Eight).then(
        || Texture {
            width: info.width,
            height: info.height,
            data: buf[..info.buffer_size()].to_vec(),
            metres_per_texel,
        },
    )
}

#[test]
fn real_photo_textures_render_consistent_stereo() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/textures");
    let names = [
        ("brick.png", BRICK_PHOTO_METRES_PER_TEXEL),
        ("grass.png", GRASS_PHOTO_METRES_PER_TEXEL),
        ("gravel.png", GRAVEL_PHOTO_METRES_PER_TEXEL),
    ];
    let mut photos = Vec::new();
    for (name, mpt) in names {
        let path = dir.join(name);
        if !path.exists() {
            println!("SKIPPED: {} not present", path.display());
            return;
        }
        photos.push(load_png(&path, mpt).expect("8-bit grey PNG"));
    }
    let photos = Photos::or_procedural(Some(&photos[0]), Some(&photos[1]), Some(&photos[2]), 3);
    assert_eq!(photos.real, [true; 3]);
    stereo_consistency(&street(&photos, 3), "real photo textures");
}

#[test]
fn auto_exposure_brightens_a_dark_scene_over_frames() {
    let rig = thesis_rig();
    let mut scene = street(&Photos::procedural(4), 4);
    // A dim tunnel: every surface lit at 3 % and no sky.
    scene
        .boxes
        .iter_mut()
        .for_each(|b| b.illumination = [0.03; 6]);
    scene.ground.iter_mut().for_each(|g| g.illumination = 0.03);
    scene.default_ground_illumination = 0.03;
    scene.sky_radiance = 0.0;
    let renderer = Renderer::new(
        &scene,
        &rig,
        RenderOptions {
            dashboard_rows: 20,
            ..RenderOptions::default()
        },
    );
    let at = pose(Vector3::new(0.0, 5.0, 1.4), std::f64::consts::FRAC_PI_2);
    let mut exposure = 1.0f32;
    let mut means = Vec::new();
    for k in 0..60 {
        let (left, _) = renderer.render(&scene, &at, &[], exposure, k);
        let mean = metered_mean(&left, 20);
        means.push(mean);
        exposure = next_exposure(exposure, mean, 110.0, 0.5);
    }
    println!(
        "metered means: {:.0?}",
        means.iter().step_by(5).collect::<Vec<_>>()
    );
    assert!(means[0] < 40.0, "first frame already bright: {}", means[0]);
    assert!(
        means.windows(2).all(|w| w[1] >= w[0] - 1.0),
        "brightening is not monotonic"
    );
    assert!(
        means[5] < 100.0,
        "adapted within 5 frames: too fast for a camera"
    );
    assert!((means[59] - 110.0).abs() < 12.0, "settled at {}", means[59]);
    // Out of the tunnel into daylight (same geometry; lighting is read per frame): blown out
    // at first, back near the target within a few frames.
    let daylight = street(&Photos::procedural(4), 4);
    let mut exit = Vec::new();
    for k in 0..30 {
        let (left, _) = renderer.render(&daylight, &at, &[], exposure, 100 + k);
        let mean = metered_mean(&left, 20);
        exit.push(mean);
        exposure = next_exposure(exposure, mean, 110.0, 0.5);
    }
    println!("exit means: {:.0?}", &exit[..12]);
    assert!(
        exit[0] > 200.0 && exit[1] > 150.0,
        "no blow-out at the exit: {:.0?}",
        &exit[..3]
    );
    assert!(
        exit[12..].iter().all(|m| (m - 110.0).abs() < 15.0),
        "did not recover: {:.0?}",
        &exit[12..]
    );
}

#[test]
fn sensor_noise_is_deterministic_for_a_seed() {
    let rig = thesis_rig();
    let scene = street(&Photos::procedural(5), 5);
    let at = pose(Vector3::new(0.5, 3.0, 1.4), std::f64::consts::FRAC_PI_2);
    let noisy = Renderer::new(
        &scene,
        &rig,
        RenderOptions {
            noise_sigma: 3.0,
            ..exact(1)
        },
    );
    let clean = Renderer::new(&scene, &rig, exact(1));
    let a = noisy.render(&scene, &at, &[], 1.0, 42);
    assert_eq!(a, noisy.render(&scene, &at, &[], 1.0, 42));
    assert_ne!(a.0, noisy.render(&scene, &at, &[], 1.0, 43).0);
    assert_eq!(
        clean.render(&scene, &at, &[], 1.0, 1),
        clean.render(&scene, &at, &[], 1.0, 2)
    );
    assert_ne!(a.0, a.1, "left and right noise must differ");
    // The noise has the requested standard deviation (pixels away from clipping).
    let (c, _) = clean.render(&scene, &at, &[], 1.0, 1);
    let d: Vec<f64> =
        a.0.data
            .iter()
            .zip(&c.data)
            .filter(|(_, &g)| (10..245).contains(&g))
            .map(|(&n, &g)| f64::from(n) - f64::from(g))
            .collect();
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    let sd = (d.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / d.len() as f64).sqrt();
    assert!(
        mean.abs() < 0.1 && (sd - 3.0).abs() < 0.15,
        "noise mean {mean:.3} sd {sd:.3}"
    );
}

#[test]
fn dashboard_rows_are_constant_across_poses_and_exposures() {
    let rig = thesis_rig();
    let scene = street(&Photos::procedural(6), 6);
    let renderer = Renderer::new(
        &scene,
        &rig,
        RenderOptions {
            dashboard_rows: 40,
            noise_sigma: 0.0,
            ..RenderOptions::default()
        },
    );
    let a = renderer.render(&scene, &pose(Vector3::new(0.0, 2.0, 1.4), 1.5), &[], 1.0, 1);
    let b = renderer.render(
        &scene,
        &pose(Vector3::new(1.0, 30.0, 1.4), 1.7),
        &[],
        3.0,
        2,
    );
    for (x, y) in [(&a.0, &b.0), (&a.1, &b.1)] {
        let split = 320 * 200;
        assert_eq!(x.data[split..], y.data[split..], "dashboard changed");
        assert_ne!(x.data[..split], y.data[..split], "scene did not change");
        let dash = &x.data[split..];
        let mean = dash.iter().map(|&v| f64::from(v)).sum::<f64>() / dash.len() as f64;
        let (lo, hi) = (dash.iter().min().copied(), dash.iter().max().copied());
        assert!(
            (20.0..70.0).contains(&mean) && hi > lo,
            "dashboard mean {mean}, range {lo:?}-{hi:?}"
        );
    }
}

#[test]
fn moving_boxes_render_exactly_like_static_ones() {
    let rig = thesis_rig();
    let street_scene = street(&Photos::procedural(8), 8);
    let lib_car = street_scene.boxes[0].faces[0];
    let vehicle = |min: [f64; 3], max: [f64; 3]| navgate::sim::scene::BoxPrim {
        min,
        max,
        faces: [lib_car; 6],
        illumination: [0.7, 0.8, 0.75, 0.6, 0.3, 1.0],
    };
    let moving = vec![
        vehicle([-1.5, 14.0, 0.3], [1.0, 26.0, 3.2]), // a bus ahead
        vehicle([1.2, 1.0, 0.25], [3.0, 5.5, 1.5]),   // a car overtaking on the right
        vehicle([-1.0, -9.0, 0.25], [1.0, -4.0, 1.5]), // behind the camera
        vehicle([-0.6, 2.1, 0.9], [0.6, 2.4, 1.9]),   // right in front of the lens
    ];
    let mut with_static = street_scene.clone();
    with_static.boxes.extend(moving.iter().copied());
    let at = pose(Vector3::new(0.0, 0.0, 1.4), std::f64::consts::FRAC_PI_2);
    for spp in [1, 4] {
        let opts = RenderOptions {
            noise_sigma: 1.5,
            ..exact(spp)
        };
        let as_static =
            Renderer::new(&with_static, &rig, opts).render(&with_static, &at, &[], 1.0, 3);
        let as_moving =
            Renderer::new(&street_scene, &rig, opts).render(&street_scene, &at, &moving, 1.0, 3);
        let differing = as_static
            .0
            .data
            .iter()
            .zip(&as_moving.0.data)
            .filter(|(a, b)| a != b)
            .count()
            + as_static
                .1
                .data
                .iter()
                .zip(&as_moving.1.data)
                .filter(|(a, b)| a != b)
                .count();
        assert_eq!(differing, 0, "spp {spp}: {differing} pixels differ");
        let empty =
            Renderer::new(&street_scene, &rig, opts).render(&street_scene, &at, &[], 1.0, 3);
        let covered = empty
            .0
            .data
            .iter()
            .zip(&as_moving.0.data)
            .filter(|(a, b)| a != b)
            .count();
        assert!(
            covered > 5000,
            "spp {spp}: the moving boxes cover only {covered} pixels"
        );
    }
}

/// Edge position in row `v` from the linearised coverage of the bright side:
/// `u = u_first − 1/2 + Σ (1 − c_u)` over a window right of the dark-to-bright edge.
fn edge_position(img: &GrayImage, v: u32, u0: u32, u1: u32, dark: f64, bright: f64) -> f64 {
    let dark_mass: f64 = (u0..u1)
        .map(|u| {
            1.0 - ((linear(img.get(u, v).unwrap_or(0)) - dark) / (bright - dark)).clamp(0.0, 1.0)
        })
        .sum();
    f64::from(u0) - 0.5 + dark_mass
}

#[test]
fn anti_aliased_edges_have_intermediate_levels_and_move_linearly() {
    let rig = thesis_rig();
    // A wall 5 m ahead (y = 5), dark left of x = e and bright right of it.
    let (dark_l, bright_l) = (0.05f32, 0.8f32);
    let wall = |e: f64| {
        black_scene(vec![
            uniform_box(
                [-10.0, 5.0, 0.0],
                [e, 5.2, 4.0],
                material(0, 0.0, dark_l),
                0.0,
            ),
            uniform_box(
                [e, 5.0, 0.0],
                [10.0, 5.2, 4.0],
                material(0, 0.0, bright_l),
                0.0,
            ),
        ])
    };
    let at = pose(Vector3::new(0.0, 0.0, 1.5), std::f64::consts::FRAC_PI_2);
    let (dark, bright) = (f64::from(dark_l), f64::from(bright_l));
    let mut intermediate_4 = 0;
    let mut intermediate_1 = 0;
    let mut worst: f64 = 0.0;
    for k in 0..=20 {
        let e = 0.002 * f64::from(k); // 0.072 px per step at 5 m
        let scene = wall(e);
        let expected = rig
            .left
            .project(&(at.inverse() * nalgebra::Point3::new(e, 5.0, 1.5)).coords)
            .expect("ahead");
        for (spp, count) in [(4, &mut intermediate_4), (1, &mut intermediate_1)] {
            let renderer = Renderer::new(&scene, &rig, exact(spp));
            let (left, _) = renderer.render(&scene, &at, &[], 1.0, 0);
            let v = expected.y.round() as u32;
            *count += (150..170)
                .filter(|&u| {
                    let c = (linear(left.get(u, v).unwrap_or(0)) - dark) / (bright - dark);
                    c > 0.1 && c < 0.9
                })
                .count();
            if spp == 4 {
                let u = edge_position(&left, v, 150, 170, dark, bright);
                worst = worst.max((u - expected.x).abs());
            }
        }
    }
    assert!(
        intermediate_4 >= 15,
        "only {intermediate_4} partially covered pixels with 4 samples"
    );
    assert_eq!(
        intermediate_1, 0,
        "one sample per pixel cannot give partial coverage"
    );
    println!(
        "edge: {intermediate_4} partial pixels (4 samples), worst position error {worst:.3} px"
    );
    // Four rotated-grid samples resolve the edge to a quarter pixel.
    assert!(worst <= 0.15, "edge position off by {worst:.3} px");
}
