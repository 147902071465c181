//! Stereo renderer: ray casting through per-pixel precomputed, distorted camera rays
//! (Brown-Conrady, eq. 4.33-4.34; undistortion 4.72-4.73) into a scene of textured boxes and
//! ground patches.
//!
//! Frames: world ENU (x east, y north, z up); camera x right, y down, z forward; the right
//! camera is `X_right = R·X_left + T` from the rig. A surface's radiance is
//! `L = albedo · texture/255 · illumination + emissive` (sky radiance on a miss); per pixel
//! `grey = round(255 · clamp(V · mean(L) · e, 0, 1)^(1/2.2) + σ·n)` with `V` the vignetting,
//! `e` the exposure and `n` unit sensor noise from the seed. The bottom `dashboard_rows` rows
//! show a fixed dark-grey dashboard instead of the scene (not exposed, noise only).
//!
//! Anti-aliasing (4 samples): every sample is its own distorted ray and finds its own surface;
//! the samples landing on one surface are shaded once, at their mean hit point, with the
//! texture filtered over the whole pixel, as in multisample anti-aliasing. Edges get four
//! coverage levels; textures are pre-filtered by their mip level of detail instead of
//! supersampled (4× fewer texture reads).
//!
//! Texture coordinates: on a box face `s = (u + offset_m[0]) / mpt`, `t = (v + offset_m[1]) /
//! mpt` with `(u, v)` world metres along the face as seen from outside (−x face: `(−y, −z)`,
//! +x: `(y, −z)`, −y: `(x, −z)`, +y: `(−x, −z)`, bottom: `(x, y)`, top and ground: `(x, −y)`),
//! so rows run downwards and a texture's bottom row sits at `z = 0` when `offset_m[1] = 0`.
//! Textures tile; they are mip-mapped (area-averaged levels) and sampled "brilinearly" (see
//! `mip.rs`) at the level where one texel matches the footprint `t·θ/√cos` (θ the pixel's
//! angular size, `cos` the incidence): distant and grazing facades blur instead of aliasing.
//!
//! Acceleration: a uniform 2D grid over the ground plane whose cells list the static boxes
//! (2D DDA traversal, each cell's highest box top culls rays passing above); the four samples
//! of a pixel walk the grid together (`packet.rs`); moving boxes are culled per 16 × 16-pixel
//! tile against bounding spheres. `render` is single-threaded and allocates per frame, never
//! per pixel; `Renderer` is `Sync`, so frames may be rendered on several threads.

pub mod exposure;
mod frame;
mod grid;
mod ground;
mod mip;
pub mod noise;
mod packet;
mod rays;
mod trace;

pub use exposure::{metered_mean, next_exposure, GAMMA};
pub use rays::{RGSS_OFFSETS, TILE_PX};

use crate::camera::StereoRig;
use crate::sim::scene::{BoxPrim, Scene};
use crate::vision::GrayImage;
use exposure::ResponseLut;
use grid::{BoxGrid, PackedBox};
use ground::{GroundGrid, PackedPatch};
use mip::MipTexture;
use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rays::CameraRays;
use trace::{FrameDynamic, HitKind};

/// Boxes are listed in grid cells this far beyond their footprint so the four samples of a
/// pixel are traversed as one packet up to `t = margin / θ` (≈ 90 m at 320x240).
const PACKET_MARGIN_M: f32 = 0.3;

/// Rendering options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderOptions {
    /// 1: one ray through each pixel centre; 4 (any value ≥ 2): rotated-grid anti-aliasing,
    /// each sample its own distorted ray ([`RGSS_OFFSETS`]).
    pub samples_per_pixel: u32,
    /// Standard deviation of the sensor noise, grey levels.
    pub noise_sigma: f32,
    /// Rows at the bottom showing the car's dashboard.
    pub dashboard_rows: u32,
    /// `cos θ` falloff towards the corners.
    pub vignetting: bool,
    /// Cell size of the box grid, metres; `0` picks `clamp(0.4·√(area / boxes), 1, 8)` (3 m
    /// for a city block grid with ~6000 boxes per 0.34 km², the fastest in `benches/render.rs`).
    pub grid_cell_m: f64,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            samples_per_pixel: 4,
            noise_sigma: 1.5,
            dashboard_rows: 0,
            vignetting: true,
            grid_cell_m: 0.0,
        }
    }
}

/// What a ray hit (indices into the scene's boxes / ground or the `dynamic` slice; faces in
/// [`crate::sim::scene::FACE_NAMES`] order).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Surface {
    StaticBox {
        index: usize,
        face: usize,
    },
    DynamicBox {
        index: usize,
        face: usize,
    },
    /// The ground plane; `patch` is `None` for the default ground.
    Ground {
        patch: Option<usize>,
    },
}

/// A ray's first hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayHit {
    /// Distance along the unit ray, metres.
    pub distance_m: f64,
    pub point_world: Vector3<f64>,
    pub surface: Surface,
}

/// A stereo renderer for one scene and rig.
#[derive(Debug, Clone)]
pub struct Renderer {
    rig: StereoRig,
    opts: RenderOptions,
    cams: [CameraRays; 2],
    /// World x, y of the render frame's origin.
    origin_xy: [f64; 2],
    grid: BoxGrid,
    ground: GroundGrid,
    textures: Vec<MipTexture>,
    dashboards: [Vec<f32>; 2],
    lut: ResponseLut,
    left_from_right: Isometry3<f64>,
}

impl Renderer {
    /// Precomputes both cameras' rays, the box and ground grids and the texture pyramids.
    /// Boxes and patches are fixed here; materials, illumination, sky and default ground are
    /// read from the scene passed to [`Renderer::render`], so lighting may change per frame.
    pub fn new(scene: &Scene, rig: &StereoRig, opts: RenderOptions) -> Renderer {
        let spp = if opts.samples_per_pixel >= 2 { 4 } else { 1 };
        let cams = [
            CameraRays::new(&rig.left, spp, opts.vignetting),
            CameraRays::new(&rig.right, spp, opts.vignetting),
        ];
        let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
        let mut grow = |min: [f64; 2], max: [f64; 2]| {
            for a in 0..2 {
                lo[a] = lo[a].min(min[a]);
                hi[a] = hi[a].max(max[a]);
            }
        };
        scene
            .boxes
            .iter()
            .for_each(|b| grow([b.min[0], b.min[1]], [b.max[0], b.max[1]]));
        scene.ground.iter().for_each(|g| grow(g.min, g.max));
        if lo[0] > hi[0] {
            (lo, hi) = ([0.0; 2], [1.0; 2]);
        }
        let origin_xy = [lo[0].floor() - 1.0, lo[1].floor() - 1.0];
        let extent = [
            (hi[0] - origin_xy[0] + 1.0) as f32,
            (hi[1] - origin_xy[1] + 1.0) as f32,
        ];
        let packed: Vec<PackedBox> = scene
            .boxes
            .iter()
            .enumerate()
            .map(|(i, b)| PackedBox {
                min: [
                    (b.min[0] - origin_xy[0]) as f32,
                    (b.min[1] - origin_xy[1]) as f32,
                    b.min[2] as f32,
                ],
                max: [
                    (b.max[0] - origin_xy[0]) as f32,
                    (b.max[1] - origin_xy[1]) as f32,
                    b.max[2] as f32,
                ],
                id: i as u32,
            })
            .collect();
        let area = f64::from(extent[0]) * f64::from(extent[1]);
        let cell = if opts.grid_cell_m > 0.0 {
            opts.grid_cell_m
        } else {
            (0.4 * (area / packed.len().max(1) as f64).sqrt()).clamp(1.0, 8.0)
        };
        let grid = BoxGrid::new(&packed, extent, cell as f32, PACKET_MARGIN_M);
        let patches: Vec<(PackedPatch, u8)> = scene
            .ground
            .iter()
            .enumerate()
            .map(|(i, g)| {
                let min = [
                    (g.min[0] - origin_xy[0]) as f32,
                    (g.min[1] - origin_xy[1]) as f32,
                ];
                let max = [
                    (g.max[0] - origin_xy[0]) as f32,
                    (g.max[1] - origin_xy[1]) as f32,
                ];
                (
                    PackedPatch {
                        min,
                        max,
                        id: i as u32,
                    },
                    g.layer,
                )
            })
            .collect();
        let ground_cell = (0.5 * (area / patches.len().max(1) as f64).sqrt()).clamp(2.0, 32.0);
        let ground = GroundGrid::new(&patches, extent, ground_cell as f32);
        let textures = scene.textures.iter().map(MipTexture::new).collect();
        let rows = opts.dashboard_rows;
        let dashboards = [
            noise::dashboard_strip(rig.left.width, rows.min(rig.left.height), 0),
            noise::dashboard_strip(rig.right.width, rows.min(rig.right.height), 1),
        ];
        // The rig's R is projected onto the nearest rotation (calibrations are rarely exactly
        // orthonormal).
        let r = Rotation3::from_matrix(&rig.right_from_left_r);
        let right_from_left = Isometry3::from_parts(
            Translation3::from(rig.right_from_left_t),
            UnitQuaternion::from_rotation_matrix(&r),
        );
        Renderer {
            rig: *rig,
            opts,
            cams,
            origin_xy,
            grid,
            ground,
            textures,
            dashboards,
            lut: ResponseLut::new(),
            left_from_right: right_from_left.inverse(),
        }
    }

    /// The options this renderer was built with.
    pub fn options(&self) -> &RenderOptions {
        &self.opts
    }

    /// The rig this renderer was built for.
    pub fn rig(&self) -> &StereoRig {
        &self.rig
    }

    /// Pose of the right camera: `world_from_right = world_from_left · (right_from_left)⁻¹`.
    pub fn world_from_right_camera(
        &self,
        world_from_left_camera: &Isometry3<f64>,
    ) -> Isometry3<f64> {
        world_from_left_camera * self.left_from_right
    }

    /// The stereo pair (left, right) seen from `world_from_left_camera`, with `dynamic` boxes
    /// (moving vehicles) added for this frame. `scene` must hold the boxes, patches and
    /// textures given to [`Renderer::new`] (a shorter scene renders the missing ones black).
    pub fn render(
        &self,
        scene: &Scene,
        world_from_left_camera: &Isometry3<f64>,
        dynamic: &[BoxPrim],
        exposure: f32,
        noise_seed: u64,
    ) -> (GrayImage, GrayImage) {
        let frame_dynamic = FrameDynamic::new(dynamic, self.origin_xy);
        let world_from_right = self.world_from_right_camera(world_from_left_camera);
        let left = self.render_camera(
            scene,
            0,
            world_from_left_camera,
            &frame_dynamic,
            dynamic,
            exposure,
            noise_seed,
        );
        let right = self.render_camera(
            scene,
            1,
            &world_from_right,
            &frame_dynamic,
            dynamic,
            exposure,
            noise_seed,
        );
        (left, right)
    }

    /// First hit of the ray from `origin_world` along `direction_world` (any length), static
    /// boxes, `dynamic` boxes and the ground; `None` when it reaches the sky.
    pub fn cast(
        &self,
        origin_world: &Vector3<f64>,
        direction_world: &Vector3<f64>,
        dynamic: &[BoxPrim],
    ) -> Option<RayHit> {
        let n = direction_world.norm();
        if n.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return None;
        }
        let dw = direction_world / n;
        let o = [
            (origin_world.x - self.origin_xy[0]) as f32,
            (origin_world.y - self.origin_xy[1]) as f32,
            origin_world.z as f32,
        ];
        let d = [dw.x as f32, dw.y as f32, dw.z as f32];
        let frame_dynamic = FrameDynamic::new(dynamic, self.origin_xy);
        let all: Vec<u32> = (0..dynamic.len() as u32).collect();
        let (t, kind, inv) = self.nearest(&o, &d, &frame_dynamic.boxes, &all);
        let distance_m = f64::from(t);
        let point_world = origin_world + dw * distance_m;
        let surface = match kind {
            HitKind::Sky => return None,
            HitKind::Ground => {
                let (x, y) = (o[0] + t * d[0], o[1] + t * d[1]);
                Surface::Ground {
                    patch: self.ground.lookup(x, y).map(|i| i as usize),
                }
            }
            HitKind::Static(i) => {
                let b = self.grid.item(i);
                Surface::StaticBox {
                    index: b.id as usize,
                    face: b.entry_face(&o, &inv),
                }
            }
            HitKind::Dynamic(i) => {
                let b = &frame_dynamic.boxes[i as usize];
                Surface::DynamicBox {
                    index: b.id as usize,
                    face: b.entry_face(&o, &inv),
                }
            }
        };
        Some(RayHit {
            distance_m,
            point_world,
            surface,
        })
    }

    /// Depth `Z` (metres, left camera frame) of the surface seen through each left pixel centre,
    /// row-major; NaN for sky and dashboard rows.
    pub fn depth_map(
        &self,
        world_from_left_camera: &Isometry3<f64>,
        dynamic: &[BoxPrim],
    ) -> Vec<f32> {
        let rays = &self.cams[0];
        let dash = self.opts.dashboard_rows.min(rays.height);
        let origin = world_from_left_camera.translation.vector;
        let mut out = vec![f32::NAN; rays.centres.len()];
        for (i, c) in rays.centres.iter().enumerate() {
            if (i as u32) / rays.width >= rays.height - dash || *c == [0.0; 3] {
                continue;
            }
            let dc = Vector3::new(f64::from(c[0]), f64::from(c[1]), f64::from(c[2]));
            let dw = world_from_left_camera.rotation * dc;
            if let Some(hit) = self.cast(&origin, &dw, dynamic) {
                out[i] = (hit.distance_m * dc.z / dc.norm()) as f32;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{CameraIntrinsics, Distortion};
    use crate::sim::scene::{GroundPatch, Material, Texture};
    use nalgebra::Matrix3;

    fn scene() -> Scene {
        let m = Material {
            texture: 0,
            albedo: 1.0,
            emissive: 0.0,
            offset_m: [0.0, 0.0],
        };
        Scene {
            textures: vec![Texture {
                width: 1,
                height: 1,
                data: vec![200],
                metres_per_texel: 1.0,
            }],
            boxes: vec![BoxPrim {
                min: [10.0, -1.0, 0.0],
                max: [12.0, 1.0, 3.0],
                faces: [m; 6],
                illumination: [1.0; 6],
            }],
            ground: vec![GroundPatch {
                min: [0.0, -5.0],
                max: [5.0, 5.0],
                material: m,
                illumination: 1.0,
                layer: 0,
            }],
            default_ground: m,
            default_ground_illumination: 1.0,
            sky_radiance: 1.0,
        }
    }

    fn rig() -> StereoRig {
        let cam = CameraIntrinsics {
            width: 32,
            height: 24,
            fx: 18.0,
            fy: 18.0,
            cx: 15.5,
            cy: 11.5,
            distortion: Distortion::default(),
        };
        StereoRig {
            left: cam,
            right: cam,
            right_from_left_r: Matrix3::identity(),
            right_from_left_t: Vector3::new(-0.4, 0.0, 0.0),
        }
    }

    #[test]
    fn renderer_is_sync_and_casts_report_distance_face_and_patch() {
        fn sync<T: Sync + Send>() {}
        sync::<Renderer>();
        let r = Renderer::new(&scene(), &rig(), RenderOptions::default());
        let o = Vector3::new(0.0, 0.0, 1.0);
        let hit = r
            .cast(&o, &Vector3::new(1.0, 0.0, 0.0), &[])
            .expect("the box");
        assert!((hit.distance_m - 10.0).abs() < 1e-4, "{hit:?}");
        assert_eq!(hit.surface, Surface::StaticBox { index: 0, face: 0 });
        let down = r
            .cast(&o, &Vector3::new(1.0, 0.0, -1.0), &[])
            .expect("the ground");
        assert!((down.point_world - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-4);
        assert_eq!(down.surface, Surface::Ground { patch: Some(0) });
        let far = r
            .cast(&o, &Vector3::new(-1.0, 0.0, -0.1), &[])
            .expect("default ground");
        assert_eq!(far.surface, Surface::Ground { patch: None });
        assert_eq!(r.cast(&o, &Vector3::new(0.0, 0.0, 1.0), &[]), None);
        let mut moving = scene().boxes[0];
        moving.min = [4.0, -1.0, 0.0];
        moving.max = [5.0, 1.0, 2.0];
        let hit = r
            .cast(&o, &Vector3::new(1.0, 0.0, 0.0), &[moving])
            .expect("the moving box");
        assert_eq!(hit.surface, Surface::DynamicBox { index: 0, face: 0 });
        assert!((hit.distance_m - 4.0).abs() < 1e-4);
    }
}
