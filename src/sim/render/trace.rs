//! One sample: nearest hit (ground plane, moving boxes, static grid) and its shading
//! `L = albedo · texture/255 · illumination + emissive` (sky radiance on a miss).

use super::grid::{inverse_direction, PackedBox};
use super::mip::fast_log2;
use super::rays::CameraRays;
use super::Renderer;
use crate::sim::scene::{BoxPrim, Material, Scene};

/// What a sample ray hit.
#[derive(Debug, Clone, Copy)]
pub(crate) enum HitKind {
    Sky,
    Ground,
    /// Index into the grid's listed boxes ([`super::grid::BoxGrid::item`]).
    Static(u32),
    /// Index into the frame's moving boxes.
    Dynamic(u32),
}

/// The surface a sample landed on: samples of a pixel on the same surface are shaded once.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum SurfaceKey {
    Sky,
    /// Ground patch index, `u32::MAX` for the default ground.
    Ground(u32),
    Box {
        dynamic: bool,
        id: u32,
        face: u8,
    },
}

/// The moving boxes of one frame in the render frame, with bounding spheres for tile culling.
#[derive(Debug, Clone)]
pub(crate) struct FrameDynamic {
    pub(crate) boxes: Vec<PackedBox>,
    spheres: Vec<([f32; 3], f32)>,
}

/// Per-tile lists of the moving boxes whose bounding sphere meets the tile's ray cone.
#[derive(Debug, Clone)]
pub(crate) struct TileLists {
    offsets: Vec<u32>,
    items: Vec<u32>,
}

impl TileLists {
    #[inline]
    pub(crate) fn get(&self, tile: usize) -> &[u32] {
        &self.items[self.offsets[tile] as usize..self.offsets[tile + 1] as usize]
    }
}

impl FrameDynamic {
    pub(crate) fn new(dynamic: &[BoxPrim], origin_xy: [f64; 2]) -> Self {
        let mut boxes = Vec::with_capacity(dynamic.len());
        let mut spheres = Vec::with_capacity(dynamic.len());
        for (i, b) in dynamic.iter().enumerate() {
            let min = [
                (b.min[0] - origin_xy[0]) as f32,
                (b.min[1] - origin_xy[1]) as f32,
                b.min[2] as f32,
            ];
            let max = [
                (b.max[0] - origin_xy[0]) as f32,
                (b.max[1] - origin_xy[1]) as f32,
                b.max[2] as f32,
            ];
            boxes.push(PackedBox {
                min,
                max,
                id: i as u32,
            });
            let c = [
                0.5 * (min[0] + max[0]),
                0.5 * (min[1] + max[1]),
                0.5 * (min[2] + max[2]),
            ];
            let r = 0.5
                * ((max[0] - min[0]).powi(2)
                    + (max[1] - min[1]).powi(2)
                    + (max[2] - min[2]).powi(2))
                .sqrt();
            spheres.push((c, r));
        }
        Self { boxes, spheres }
    }

    /// Candidate lists per tile of `rays` for a camera at render-frame `o` with
    /// `camera_from_world` rotation `r_cw` (row-major): a sphere at angle `α` from a tile axis,
    /// radius `ρ` at distance `D`, is kept when `α ≤ half + asin(ρ/D)`.
    pub(crate) fn tile_lists(
        &self,
        rays: &CameraRays,
        r_cw: &[[f32; 3]; 3],
        o: &[f32; 3],
    ) -> TileLists {
        let mut offsets = Vec::with_capacity(rays.tiles.len() + 1);
        let mut items = Vec::new();
        let local: Vec<([f32; 3], f32, f32)> = self
            .spheres
            .iter()
            .map(|(c, r)| {
                let v = [c[0] - o[0], c[1] - o[1], c[2] - o[2]];
                let p =
                    [0, 1, 2].map(|i| r_cw[i][0] * v[0] + r_cw[i][1] * v[1] + r_cw[i][2] * v[2]);
                let dist = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
                (p, dist, *r)
            })
            .collect();
        offsets.push(0);
        for tile in &rays.tiles {
            for (i, (p, dist, r)) in local.iter().enumerate() {
                let keep = if *dist <= r * 1.001 + 1e-3 {
                    true
                } else {
                    let beta = (r / dist).min(1.0).asin();
                    let cos_a =
                        (tile.axis[0] * p[0] + tile.axis[1] * p[1] + tile.axis[2] * p[2]) / dist;
                    tile.half + beta >= std::f32::consts::PI
                        || cos_a >= (tile.half + beta).cos() - 1e-4
                };
                if keep {
                    items.push(i as u32);
                }
            }
            offsets.push(items.len() as u32);
        }
        TileLists { offsets, items }
    }
}

impl Renderer {
    /// Nearest hit of `o + t·d` (render frame, `inv = 1/d`) on the ground plane `z = 0` or a
    /// moving box in `candidates`.
    #[inline]
    pub(crate) fn near_hit(
        &self,
        o: &[f32; 3],
        d: &[f32; 3],
        inv: &[f32; 3],
        dyn_boxes: &[PackedBox],
        candidates: &[u32],
    ) -> (f32, HitKind) {
        let (mut t, mut kind) = if d[2] < 0.0 && o[2] > 0.0 {
            (-o[2] * inv[2], HitKind::Ground)
        } else {
            (f32::INFINITY, HitKind::Sky)
        };
        for &i in candidates {
            let b = &dyn_boxes[i as usize];
            if let Some(tb) = b.hit(o, inv, t) {
                t = tb;
                kind = HitKind::Dynamic(i);
            }
        }
        (t, kind)
    }

    /// Nearest hit of `o + t·d`: [`Renderer::near_hit`], then the static grid up to it.
    #[inline]
    pub(crate) fn nearest(
        &self,
        o: &[f32; 3],
        d: &[f32; 3],
        dyn_boxes: &[PackedBox],
        candidates: &[u32],
    ) -> (f32, HitKind, [f32; 3]) {
        let inv = inverse_direction(d);
        let (mut t, mut kind) = self.near_hit(o, d, &inv, dyn_boxes, candidates);
        if let Some((tb, b)) = self.grid.cast(o, d, &inv, 0.0, t) {
            t = tb;
            kind = HitKind::Static(b);
        }
        (t, kind, inv)
    }

    /// What a hit is, for shading and for grouping the samples of a pixel: the face of a box
    /// (found from the slab entry axis) or the ground patch under the hit point.
    #[inline]
    pub(crate) fn surface_of(
        &self,
        o: &[f32; 3],
        d: &[f32; 3],
        inv: &[f32; 3],
        hit: (f32, HitKind),
        dyn_boxes: &[PackedBox],
    ) -> SurfaceKey {
        match hit.1 {
            HitKind::Sky => SurfaceKey::Sky,
            HitKind::Ground => {
                let (x, y) = (o[0] + hit.0 * d[0], o[1] + hit.0 * d[1]);
                SurfaceKey::Ground(self.ground.lookup(x, y).unwrap_or(u32::MAX))
            }
            HitKind::Static(i) => {
                let b = self.grid.item(i);
                SurfaceKey::Box {
                    dynamic: false,
                    id: b.id,
                    face: b.entry_face(o, inv) as u8,
                }
            }
            HitKind::Dynamic(i) => match dyn_boxes.get(i as usize) {
                Some(b) => SurfaceKey::Box {
                    dynamic: true,
                    id: b.id,
                    face: b.entry_face(o, inv) as u8,
                },
                None => SurfaceKey::Sky,
            },
        }
    }

    /// Radiance of `surface` at world point `p` reached at distance `t` along `d`: `footprint`
    /// is the angular size (radians) the shading stands for, which with the slant sets the
    /// texture level of detail.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub(crate) fn shade(
        &self,
        scene: &Scene,
        dynamic: &[BoxPrim],
        surface: SurfaceKey,
        p: &[f64; 3],
        t: f32,
        d: &[f32; 3],
        footprint: f32,
    ) -> f32 {
        match surface {
            SurfaceKey::Sky => scene.sky_radiance,
            SurfaceKey::Ground(patch) => {
                let (mat, illum) = match scene.ground.get(patch as usize) {
                    Some(g) => (&g.material, g.illumination),
                    None => (&scene.default_ground, scene.default_ground_illumination),
                };
                let fp = t * footprint / (-d[2]).max(0.05).sqrt();
                self.surface(mat, illum, p[0], -p[1], fp)
            }
            SurfaceKey::Box {
                dynamic: moving,
                id,
                face,
            } => {
                let prim = if moving {
                    dynamic.get(id as usize)
                } else {
                    scene.boxes.get(id as usize)
                };
                let Some(prim) = prim else { return 0.0 };
                let face = usize::from(face);
                // (u, v): columns along the face as seen from outside, rows downwards.
                let (u, v) = match face {
                    0 => (-p[1], -p[2]),
                    1 => (p[1], -p[2]),
                    2 => (p[0], -p[2]),
                    3 => (-p[0], -p[2]),
                    4 => (p[0], p[1]),
                    _ => (p[0], -p[1]),
                };
                let cos = d[face / 2].abs().max(0.05);
                let fp = t * footprint / cos.sqrt();
                self.surface(&prim.faces[face], prim.illumination[face], u, v, fp)
            }
        }
    }

    /// `albedo · texture(u, v)/255 · illumination + emissive`, trilinear with the level of
    /// detail from the footprint `fp_m` (metres): the geometric mean of the footprint along and
    /// across the slant (`t·θ/√cos`), trading grazing-angle blur against aliasing.
    #[inline]
    fn surface(&self, mat: &Material, illumination: f32, u_m: f64, v_m: f64, fp_m: f32) -> f32 {
        let tex = match self.textures.get(mat.texture as usize) {
            Some(t) => {
                let s = (u_m + mat.offset_m[0]) * t.inv_mpt;
                let r = (v_m + mat.offset_m[1]) * t.inv_mpt;
                t.sample(s, r, fast_log2(fp_m * t.inv_mpt as f32))
            }
            None => 128.0,
        };
        mat.albedo * tex * (1.0 / 255.0) * illumination + mat.emissive
    }
}
