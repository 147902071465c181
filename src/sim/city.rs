//! The city builder: scenario → [`Scene`]. Facades per block, tunnels (walls, ceiling,
//! ceiling lamps, dim light inside), and (in `city/street.rs`) roads, sidewalks, markings,
//! trees, lamp posts and parked cars. Geometry depends only on the scenario (its seed), so the
//! scenes of different lightings share boxes and patches and one renderer serves them all.
//!
//! Illumination per face: [`Sun::face`] from its outward normal outdoors; the tunnel's `light`
//! on every surface inside a tunnel, whose lamps are emissive.

pub mod street;

use super::buildings::Buildings;
use super::grid::{Axis, Grid, Rect, SegmentId, Zone};
use super::lighting::Sun;
use super::scenario::{FurnitureSection, Scenario, TunnelSection};
use super::scene::{BoxPrim, Material, Scene};
use super::texture::TextureLibrary;

/// Outward normals of [`BoxPrim`] faces (−x, +x, −y, +y, −z, +z).
pub const FACE_NORMALS: [[f64; 3]; 6] = [
    [-1.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [0.0, -1.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, -1.0],
    [0.0, 0.0, 1.0],
];

/// Thickness of tunnel walls and ceiling, metres.
const WALL_M: f64 = 0.4;
const CEILING_M: f64 = 0.8;

/// A tunnel: its zone and parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Tunnel {
    pub zone: Zone,
    pub params: TunnelSection,
}

/// The static world of a scenario: grid, buildings, tunnels and GPS outage zones.
#[derive(Debug, Clone, PartialEq)]
pub struct City {
    pub grid: Grid,
    pub buildings: Buildings,
    pub tunnels: Vec<Tunnel>,
    pub outages: Vec<Zone>,
    pub furniture: FurnitureSection,
    pub seed: u64,
}

impl City {
    pub fn new(sc: &Scenario) -> Self {
        let grid = Grid::new(&sc.city);
        let buildings = Buildings::generate(&grid, &sc.city, sc.scenario.seed, &sc.change);
        let tunnels = sc
            .tunnel
            .iter()
            .map(|t| Tunnel {
                zone: Zone::new(&grid, &t.spans),
                params: t.clone(),
            })
            .collect();
        let outages = sc
            .outage
            .iter()
            .map(|o| Zone::new(&grid, &o.spans))
            .collect();
        Self {
            grid,
            buildings,
            tunnels,
            outages,
            furniture: sc.city.furniture,
            seed: sc.scenario.seed,
        }
    }

    /// The tunnel covering `p`, if any.
    pub fn tunnel_at(&self, p: [f64; 2]) -> Option<&Tunnel> {
        self.tunnels.iter().find(|t| t.zone.contains(p))
    }

    pub fn is_covered(&self, s: SegmentId) -> bool {
        self.tunnels.iter().any(|t| t.zone.segments.contains(&s))
    }

    /// Mean facade height along a segment (both sides, gaps count as 0), metres.
    pub fn mean_facade_height(&self, s: SegmentId) -> f64 {
        let r = self.grid.segment_rect(s);
        let len = match Grid::axis(s) {
            Axis::Ew => r.max[0] - r.min[0],
            Axis::Ns => r.max[1] - r.min[1],
        };
        let sum: f64 = [super::buildings::Side::Lo, super::buildings::Side::Hi]
            .iter()
            .filter_map(|side| self.buildings.facades.get(&(s, *side)))
            .flatten()
            .map(|f| (f.along[1] - f.along[0]) * f.height_m)
            .sum();
        sum / (2.0 * len.max(1.0))
    }

    /// The scene under `sun`, textured from `lib`.
    pub fn scene(&self, lib: &TextureLibrary, sun: &Sun) -> Scene {
        let mut boxes = Vec::new();
        self.add_buildings(lib, sun, &mut boxes);
        for t in &self.tunnels {
            self.add_tunnel(t, lib, sun, &mut boxes);
        }
        let mut ground = Vec::new();
        street::add_streets(self, lib, sun, &mut ground);
        street::add_furniture(self, lib, sun, &mut boxes);
        let grass = plain(lib.grass, 0.9);
        Scene {
            textures: lib.textures.clone(),
            boxes,
            ground,
            default_ground: grass,
            default_ground_illumination: sun.face([0.0, 0.0, 1.0], 1.0),
            sky_radiance: sun.sky_radiance(),
        }
    }

    fn add_buildings(&self, lib: &TextureLibrary, sun: &Sun, boxes: &mut Vec<BoxPrim>) {
        let n = lib.facades.len().max(1);
        for b in &self.buildings.list {
            let (min, max) = ([b.min[0], b.min[1], 0.0], [b.max[0], b.max[1], b.height_m]);
            let tex = lib
                .facades
                .get(b.variant as usize % n)
                .copied()
                .unwrap_or(lib.sidewalk);
            let albedo = 0.85 + 0.3 * f32::from((b.variant >> 8) as u8) / 255.0;
            let mut faces = [plain(tex, albedo); 6];
            for (f, face) in faces.iter_mut().enumerate().take(4) {
                face.offset_m = [left_edge_offset(f, min, max), 0.0];
            }
            faces[4] = plain(lib.gravel, 0.5);
            faces[5] = plain(lib.gravel, 0.7);
            boxes.push(BoxPrim {
                min,
                max,
                faces,
                illumination: outdoor(sun),
            });
        }
    }

    fn add_tunnel(&self, t: &Tunnel, lib: &TextureLibrary, sun: &Sun, boxes: &mut Vec<BoxPrim>) {
        let p = &t.params;
        let (h, light) = (p.height_m, p.light as f32);
        let g = &self.grid;
        let wall = plain(lib.tunnel_wall, 1.0);
        let ceiling = plain(lib.tunnel_ceiling, 1.0);
        let outside = outdoor(sun);
        // A box whose faces towards the tunnel's inside (given by `inner`) are lit by the lamps.
        let mut push = |min: [f64; 3], max: [f64; 3], mat: Material, inner: &[usize]| {
            let mut illumination = outside;
            for f in inner {
                illumination[*f] = light;
            }
            let mut faces = [mat; 6];
            for (f, face) in faces.iter_mut().enumerate().take(4) {
                face.offset_m = [left_edge_offset(f, min, max), 0.0];
            }
            boxes.push(BoxPrim {
                min,
                max,
                faces,
                illumination,
            });
        };
        let mut covered: Vec<Rect> = t.zone.segments.iter().map(|s| g.segment_rect(*s)).collect();
        for s in &t.zone.segments {
            let r = g.segment_rect(*s);
            match Grid::axis(*s) {
                Axis::Ew => {
                    push(
                        [r.min[0], r.min[1] - WALL_M, 0.0],
                        [r.max[0], r.min[1], h],
                        wall,
                        &[3],
                    );
                    push(
                        [r.min[0], r.max[1], 0.0],
                        [r.max[0], r.max[1] + WALL_M, h],
                        wall,
                        &[2],
                    );
                }
                Axis::Ns => {
                    push(
                        [r.min[0] - WALL_M, r.min[1], 0.0],
                        [r.min[0], r.max[1], h],
                        wall,
                        &[1],
                    );
                    push(
                        [r.max[0], r.min[1], 0.0],
                        [r.max[0] + WALL_M, r.max[1], h],
                        wall,
                        &[0],
                    );
                }
            }
        }
        for n in &t.zone.nodes {
            let r = g.node_rect(*n);
            covered.push(r);
            let [i, j] = *n;
            let open = |s: Option<SegmentId>| s.is_some_and(|s| t.zone.segments.contains(&s));
            let west = (i > 0).then(|| SegmentId::Ew { i: i - 1, j });
            let east = (i < g.columns()).then_some(SegmentId::Ew { i, j });
            let south = (j > 0).then(|| SegmentId::Ns { i, j: j - 1 });
            let north = (j < g.rows()).then_some(SegmentId::Ns { i, j });
            if !open(west) {
                push(
                    [r.min[0] - WALL_M, r.min[1], 0.0],
                    [r.min[0], r.max[1], h],
                    wall,
                    &[1],
                );
            }
            if !open(east) {
                push(
                    [r.max[0], r.min[1], 0.0],
                    [r.max[0] + WALL_M, r.max[1], h],
                    wall,
                    &[0],
                );
            }
            if !open(south) {
                push(
                    [r.min[0], r.min[1] - WALL_M, 0.0],
                    [r.max[0], r.min[1], h],
                    wall,
                    &[3],
                );
            }
            if !open(north) {
                push(
                    [r.min[0], r.max[1], 0.0],
                    [r.max[0], r.max[1] + WALL_M, h],
                    wall,
                    &[2],
                );
            }
        }
        for r in &covered {
            push(
                [r.min[0] - WALL_M, r.min[1] - WALL_M, h],
                [r.max[0] + WALL_M, r.max[1] + WALL_M, h + CEILING_M],
                ceiling,
                &[4],
            );
        }
        // Lamps under the ceiling along each covered segment's centre line.
        let lamp = Material {
            emissive: p.lamp_emissive as f32,
            ..plain(lib.tunnel_lamp, 1.0)
        };
        for s in &t.zone.segments {
            let r = g.segment_rect(*s);
            let (axis, c) = (
                Grid::axis(*s),
                [(r.min[0] + r.max[0]) / 2.0, (r.min[1] + r.max[1]) / 2.0],
            );
            let (a0, a1) = match axis {
                Axis::Ew => (r.min[0], r.max[0]),
                Axis::Ns => (r.min[1], r.max[1]),
            };
            let count = ((a1 - a0) / p.lamp_spacing_m).floor().max(1.0) as usize;
            let step = (a1 - a0) / count as f64;
            for k in 0..count {
                let a = a0 + (k as f64 + 0.5) * step;
                let (min, max) = match axis {
                    Axis::Ew => (
                        [a - 0.64, c[1] - 0.24, h - 0.12],
                        [a + 0.64, c[1] + 0.24, h],
                    ),
                    Axis::Ns => (
                        [c[0] - 0.24, a - 0.64, h - 0.12],
                        [c[0] + 0.24, a + 0.64, h],
                    ),
                };
                boxes.push(BoxPrim {
                    min,
                    max,
                    faces: [lamp; 6],
                    illumination: [light; 6],
                });
            }
        }
    }
}

/// A material with no emission and no offset.
pub fn plain(texture: u32, albedo: f32) -> Material {
    Material {
        texture,
        albedo,
        emissive: 0.0,
        offset_m: [0.0, 0.0],
    }
}

/// Sun and sky on each face of an outdoor box.
pub fn outdoor(sun: &Sun) -> [f32; 6] {
    FACE_NORMALS.map(|n| sun.face(n, 1.0))
}

/// Texture offset that puts column 0 at the face's left edge seen from outside (the renderer's
/// `u` is `−y, y, x, −x` on faces −x, +x, −y, +y).
pub fn left_edge_offset(face: usize, min: [f64; 3], max: [f64; 3]) -> f64 {
    match face {
        0 => max[1],
        1 => -min[1],
        2 => -min[0],
        3 => max[0],
        _ => 0.0,
    }
}

#[cfg(test)]
mod tests;
