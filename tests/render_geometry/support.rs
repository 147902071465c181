//! Scenes, rig and image helpers for the renderer's geometry tests.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector2, Vector3};
use navgate::camera::StereoRig;
use navgate::sim::render::RenderOptions;
use navgate::sim::scene::{BoxPrim, GroundPatch, Material, Scene, Texture, TextureId};
use navgate::sim::texture::{Photos, Rng, TextureLibrary};
use navgate::vision::GrayImage;

/// Noise-free, unvignetted options with `spp` samples per pixel.
pub fn exact(spp: u32) -> RenderOptions {
    RenderOptions {
        samples_per_pixel: spp,
        noise_sigma: 0.0,
        dashboard_rows: 0,
        vignetting: false,
        grid_cell_m: 0.0,
    }
}

/// The thesis rig at 320x240 (f = 180.02 px, thesis distortion, 0.40 m baseline).
pub fn thesis_rig() -> StereoRig {
    StereoRig::thesis(320, 240)
}

/// Camera at `position` looking along yaw `ψ` (from east, counter-clockwise), level.
pub fn pose(position: Vector3<f64>, yaw: f64) -> Isometry3<f64> {
    let forward = Vector3::new(yaw.cos(), yaw.sin(), 0.0);
    let right = Vector3::new(yaw.sin(), -yaw.cos(), 0.0);
    let down = Vector3::new(0.0, 0.0, -1.0);
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[right, down, forward]));
    Isometry3::from_parts(
        Translation3::from(position),
        UnitQuaternion::from_rotation_matrix(&r),
    )
}

pub fn material(texture: TextureId, albedo: f32, emissive: f32) -> Material {
    Material {
        texture,
        albedo,
        emissive,
        offset_m: [0.0, 0.0],
    }
}

pub fn uniform_box(min: [f64; 3], max: [f64; 3], m: Material, illumination: f32) -> BoxPrim {
    BoxPrim {
        min,
        max,
        faces: [m; 6],
        illumination: [illumination; 6],
    }
}

/// A flat white 1x1 texture.
pub fn white() -> Texture {
    Texture {
        width: 1,
        height: 1,
        data: vec![255],
        metres_per_texel: 1.0,
    }
}

/// Black everywhere except what is added: no sky, black ground.
pub fn black_scene(boxes: Vec<BoxPrim>) -> Scene {
    Scene {
        textures: vec![white()],
        boxes,
        ground: Vec::new(),
        default_ground: material(0, 0.0, 0.0),
        default_ground_illumination: 0.0,
        sky_radiance: 0.0,
    }
}

/// A street canyon running north from y = 0 to 120 m: facades 7 m either side of x = 0,
/// parked cars, posts, an asphalt road and sidewalks, under a bright sky.
pub fn street(photos: &Photos, seed: u64) -> Scene {
    let lib = TextureLibrary::build(photos, 4, 3, seed);
    let mut rng = Rng::new(seed);
    let lit = |m: Material| BoxPrim {
        min: [0.0; 3],
        max: [0.0; 3],
        faces: [m; 6],
        illumination: [0.7, 0.8, 0.75, 0.6, 0.3, 1.0],
    };
    let mut boxes = Vec::new();
    for side in [-1.0f64, 1.0] {
        let mut y = 0.0;
        while y < 120.0 {
            let w = f64::from(rng.range(10.0, 25.0));
            let h = f64::from(rng.range(8.0, 30.0));
            let (x0, x1) = if side < 0.0 {
                (-20.0, -7.0)
            } else {
                (7.0, 20.0)
            };
            let tex = lib.facades[rng.below(lib.facades.len() as u32) as usize];
            let mut m = material(tex, 1.0, 0.0);
            m.offset_m = [f64::from(rng.range(0.0, 10.0)), 0.0];
            boxes.push(BoxPrim {
                min: [x0, y, 0.0],
                max: [x1, y + w, h],
                ..lit(m)
            });
            y += w;
        }
        let mut y = 6.0;
        while y < 110.0 {
            let x = side * 4.5;
            let k = rng.below(lib.car_sides.len() as u32) as usize;
            let mut m = material(lib.car_sides[k], 1.0, 0.0);
            m.offset_m = [-y, 0.25];
            boxes.push(BoxPrim {
                min: [x - 0.9, y, 0.25],
                max: [x + 0.9, y + 4.4, 1.4],
                ..lit(m)
            });
            y += f64::from(rng.range(7.0, 16.0));
        }
        let mut y = 10.0;
        while y < 115.0 {
            let x = side * 6.0;
            boxes.push(BoxPrim {
                min: [x - 0.08, y, 0.0],
                max: [x + 0.08, y + 0.16, 4.5],
                ..lit(material(lib.post, 1.0, 0.0))
            });
            boxes.push(BoxPrim {
                min: [x - 0.6, y, 2.2],
                max: [x + 0.6, y + 0.08, 3.0],
                ..lit(material(lib.signs[0], 1.0, 0.0))
            });
            y += 20.0;
        }
    }
    let patch = |min: [f64; 2], max: [f64; 2], texture, layer| GroundPatch {
        min,
        max,
        material: material(texture, 1.0, 0.0),
        illumination: 1.0,
        layer,
    };
    let ground = vec![
        patch([-3.5, -10.0], [3.5, 130.0], lib.asphalt, 1),
        patch([-7.0, -10.0], [-3.5, 130.0], lib.sidewalk, 0),
        patch([3.5, -10.0], [7.0, 130.0], lib.sidewalk, 0),
    ];
    Scene {
        textures: lib.textures,
        boxes,
        ground,
        default_ground: material(lib.gravel, 0.8, 0.0),
        default_ground_illumination: 1.0,
        sky_radiance: 1.1,
    }
}

/// Linear radiance·exposure of a grey level: `(g/255)^2.2`.
pub fn linear(g: u8) -> f64 {
    (f64::from(g) / 255.0).powf(2.2)
}

/// Intensity-weighted centroid of the linearised image in a `(2r+1)²` window at `c`.
pub fn centroid(img: &GrayImage, c: Vector2<f64>, r: i64) -> Option<Vector2<f64>> {
    let (mut s, mut sx, mut sy) = (0.0, 0.0, 0.0);
    let (cx, cy) = (c.x.round() as i64, c.y.round() as i64);
    for y in cy - r..=cy + r {
        for x in cx - r..=cx + r {
            let v = linear(img.get(u32::try_from(x).ok()?, u32::try_from(y).ok()?)?);
            (s, sx, sy) = (s + v, sx + v * x as f64, sy + v * y as f64);
        }
    }
    (s > 0.0).then(|| Vector2::new(sx / s, sy / s))
}

/// The left-frame point where the rays through `pl` (left) and `pr` (right) pass closest:
/// `λ·d_L ≈ c_R + μ·d_R` in least squares, with `d` the undistorted rays and `c_R = −Rᵀ·T`.
pub fn triangulate(rig: &StereoRig, pl: Vector2<f64>, pr: Vector2<f64>) -> Option<Vector3<f64>> {
    let nl = rig.left.undistort_pixel(pl, 1e-4)?;
    let nr = rig.right.undistort_pixel(pr, 1e-4)?;
    let rt = rig.right_from_left_r.transpose();
    let dl = Vector3::new(nl.x, nl.y, 1.0);
    let dr = rt * Vector3::new(nr.x, nr.y, 1.0);
    let cr = -(rt * rig.right_from_left_t);
    // Normal equations of min |λ·dl − μ·dr − cr|².
    let (a, b, c) = (dl.dot(&dl), dl.dot(&dr), dr.dot(&dr));
    let (d, e) = (dl.dot(&cr), dr.dot(&cr));
    let det = a * c - b * b;
    if det.abs() < 1e-12 {
        return None;
    }
    let lambda = (c * d - b * e) / det;
    let mu = (b * d - a * e) / det;
    Some(0.5 * (dl * lambda + cr + dr * mu))
}
