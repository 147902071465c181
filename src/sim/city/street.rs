//! Streets of the city: road surfaces, sidewalks and markings as ground patches; trees, lamp
//! posts and parked cars as boxes.

use super::{left_edge_offset, outdoor, plain, City};
use crate::rng::SplitMix64;
use crate::sim::grid::{Axis, Grid, Rect, SegmentId};
use crate::sim::lighting::Sun;
use crate::sim::scene::{BoxPrim, GroundPatch, Material};
use crate::sim::texture::TextureLibrary;

/// Ground patch layers: markings over roads over sidewalks.
const SIDEWALK_LAYER: u8 = 1;
const ROAD_LAYER: u8 = 2;
const MARKING_LAYER: u8 = 3;
/// Markings: white paint, approximated by the sidewalk texture at a high albedo.
const PAINT_ALBEDO: f32 = 1.7;
/// Dashed centre line: 3 m dashes every 8 m, 0.15 m wide. Zebra: 3 m stripes 0.5 m wide.
const DASH: [f64; 3] = [3.0, 8.0, 0.15];
const ZEBRA: [f64; 3] = [3.0, 0.5, 1.0];
/// Parked cars only along streets at least this wide, metres.
const PARKING_MIN_WIDTH_M: f64 = 14.0;
const CAR_SIZE_M: [f64; 3] = [4.4, 1.8, 1.45];

fn patch(
    min: [f64; 2],
    max: [f64; 2],
    material: Material,
    illumination: f32,
    layer: u8,
) -> GroundPatch {
    GroundPatch {
        min,
        max,
        material,
        illumination,
        layer,
    }
}

/// `(along, cross)` axis indices of a segment.
fn axes(s: SegmentId) -> (usize, usize) {
    match Grid::axis(s) {
        Axis::Ew => (0, 1),
        Axis::Ns => (1, 0),
    }
}

/// A rectangle from along/cross ranges.
fn rect_of(s: SegmentId, along: [f64; 2], cross: [f64; 2]) -> ([f64; 2], [f64; 2]) {
    let (a, _) = axes(s);
    if a == 0 {
        ([along[0], cross[0]], [along[1], cross[1]])
    } else {
        ([cross[0], along[0]], [cross[1], along[1]])
    }
}

/// Road illumination of a segment: tunnel light when covered, else sky and sun on the lit
/// fraction of a canyon of the segment's mean facade height.
fn road_light(city: &City, s: SegmentId, sun: &Sun) -> f32 {
    let r = city.grid.segment_rect(s);
    if let Some(t) = city.tunnel_at([(r.min[0] + r.max[0]) / 2.0, (r.min[1] + r.max[1]) / 2.0]) {
        return t.params.light as f32;
    }
    let dir = match Grid::axis(s) {
        Axis::Ew => [1.0, 0.0],
        Axis::Ns => [0.0, 1.0],
    };
    let lit = sun.street_lit_fraction(
        dir,
        city.grid.width(s) + 2.0 * city.grid.sidewalk_m,
        city.mean_facade_height(s),
    );
    sun.face([0.0, 0.0, 1.0], lit)
}

pub(super) fn add_streets(
    city: &City,
    lib: &TextureLibrary,
    sun: &Sun,
    out: &mut Vec<GroundPatch>,
) {
    let g = &city.grid;
    let sw = g.sidewalk_m;
    let up = sun.face([0.0, 0.0, 1.0], 1.0);
    let side = plain(lib.sidewalk, 1.0);
    let asphalt = plain(lib.asphalt, 1.0);
    let paint = plain(lib.sidewalk, PAINT_ALBEDO);
    if sw > 0.0 {
        for bi in 0..g.columns() {
            for bj in 0..g.rows() {
                let b = g.block_rect([bi, bj]);
                let strips = [
                    ([b.min[0], b.min[1]], [b.max[0], b.min[1] + sw]),
                    ([b.min[0], b.max[1] - sw], [b.max[0], b.max[1]]),
                    ([b.min[0], b.min[1] + sw], [b.min[0] + sw, b.max[1] - sw]),
                    ([b.max[0] - sw, b.min[1] + sw], [b.max[0], b.max[1] - sw]),
                ];
                for (min, max) in strips {
                    out.push(patch(min, max, side, up, SIDEWALK_LAYER));
                }
            }
        }
        // The far sidewalk of the outer streets.
        for s in g.segments() {
            let (a, c) = axes(s);
            let r = g.segment_rect(s);
            let outer = match s {
                SegmentId::Ew { j: 0, .. } | SegmentId::Ns { i: 0, .. } => {
                    Some([r.min[c] - sw, r.min[c]])
                }
                SegmentId::Ew { j, .. } if j == g.rows() => Some([r.max[c], r.max[c] + sw]),
                SegmentId::Ns { i, .. } if i == g.columns() => Some([r.max[c], r.max[c] + sw]),
                _ => None,
            };
            if let Some(cross) = outer {
                let (min, max) = rect_of(s, [r.min[a], r.max[a]], cross);
                out.push(patch(min, max, side, up, SIDEWALK_LAYER));
            }
        }
    }
    for s in g.segments() {
        let r = g.segment_rect(s);
        let light = road_light(city, s, sun);
        out.push(patch(r.min, r.max, asphalt, light, ROAD_LAYER));
        let (a, c) = axes(s);
        let centre = (r.min[c] + r.max[c]) / 2.0;
        let mut x = r.min[a] + ZEBRA[0] + 2.0;
        while x + DASH[0] < r.max[a] - ZEBRA[0] - 2.0 {
            let (min, max) = rect_of(
                s,
                [x, x + DASH[0]],
                [centre - DASH[2] / 2.0, centre + DASH[2] / 2.0],
            );
            out.push(patch(min, max, paint, light, MARKING_LAYER));
            x += DASH[1];
        }
        if city.is_covered(s) {
            continue;
        }
        for along in [
            [r.min[a] + 0.5, r.min[a] + 0.5 + ZEBRA[0]],
            [r.max[a] - 0.5 - ZEBRA[0], r.max[a] - 0.5],
        ] {
            let mut y = r.min[c] + 0.5;
            while y + ZEBRA[1] <= r.max[c] - 0.5 {
                let (min, max) = rect_of(s, along, [y, y + ZEBRA[1]]);
                out.push(patch(min, max, paint, light, MARKING_LAYER));
                y += ZEBRA[2];
            }
        }
    }
    for i in 0..=g.columns() {
        for j in 0..=g.rows() {
            let r: Rect = g.node_rect([i, j]);
            let light = city
                .tunnel_at(g.node_xy([i, j]))
                .map_or(up, |t| t.params.light as f32);
            out.push(patch(r.min, r.max, asphalt, light, ROAD_LAYER));
        }
    }
}

/// Trees and lamp posts on the sidewalks, parked cars along wide streets (none in tunnels).
pub(super) fn add_furniture(city: &City, lib: &TextureLibrary, sun: &Sun, out: &mut Vec<BoxPrim>) {
    let g = &city.grid;
    let f = &city.furniture;
    let mut rng = SplitMix64::new(city.seed, 0xF0);
    let lit = outdoor(sun);
    let lamp_glow = if sun.sun > 0.05 { 0.1 } else { 1.2 };
    let place = |rng: &mut SplitMix64, per_100m: f64, a0: f64, a1: f64| -> Vec<f64> {
        let n = (per_100m * (a1 - a0) / 100.0).floor() as usize;
        let step = (a1 - a0) / n.max(1) as f64;
        (0..n)
            .map(|k| a0 + step * (k as f64 + 0.5 + rng.range(-0.3, 0.3)))
            .collect()
    };
    for s in g.segments() {
        if city.is_covered(s) {
            continue;
        }
        let (a, c) = axes(s);
        let r = g.segment_rect(s);
        let (a0, a1) = (r.min[a] + 4.0, r.max[a] - 4.0);
        if a1 <= a0 {
            continue;
        }
        for (kerb, out_dir) in [(r.min[c], -1.0), (r.max[c], 1.0)] {
            for x in place(&mut rng, f.trees_per_100m, a0, a1) {
                let y = kerb + out_dir * 1.0;
                let crown = rng.range(2.4, 3.6);
                let (min, max) = rect_of(s, [x - 0.15, x + 0.15], [y - 0.15, y + 0.15]);
                push_box(
                    out,
                    [min[0], min[1], 0.0],
                    [max[0], max[1], 2.6],
                    plain(lib.bark, 1.0),
                    None,
                    lit,
                );
                let (min, max) = rect_of(
                    s,
                    [x - crown / 2.0, x + crown / 2.0],
                    [y - crown / 2.0, y + crown / 2.0],
                );
                push_box(
                    out,
                    [min[0], min[1], 2.4],
                    [max[0], max[1], 2.4 + crown],
                    plain(lib.foliage, 1.0),
                    None,
                    lit,
                );
            }
            for x in place(&mut rng, f.lamps_per_100m, a0, a1) {
                let y = kerb + out_dir * 0.4;
                let (min, max) = rect_of(s, [x - 0.08, x + 0.08], [y - 0.08, y + 0.08]);
                push_box(
                    out,
                    [min[0], min[1], 0.0],
                    [max[0], max[1], 6.0],
                    plain(lib.post, 1.0),
                    None,
                    lit,
                );
                let (min, max) = rect_of(
                    s,
                    [x - 0.4, x + 0.4],
                    [y - 0.2 * out_dir - 0.2, y - 0.2 * out_dir + 0.2],
                );
                let head = Material {
                    emissive: lamp_glow,
                    ..plain(lib.tunnel_lamp, 0.6)
                };
                push_box(
                    out,
                    [min[0], min[1], 6.0],
                    [max[0], max[1], 6.2],
                    head,
                    None,
                    lit,
                );
            }
            if g.width(s) < PARKING_MIN_WIDTH_M || f.parked_cars_per_100m <= 0.0 {
                continue;
            }
            for x in place(&mut rng, f.parked_cars_per_100m, a0 + 6.0, a1 - 6.0) {
                if !rng.chance(0.8) {
                    continue;
                }
                let y = kerb - out_dir * (CAR_SIZE_M[1] / 2.0 + 0.2);
                let k = (rng.next_u64() % lib.car_sides.len().max(1) as u64) as usize;
                let (min, max) = rect_of(
                    s,
                    [x - CAR_SIZE_M[0] / 2.0, x + CAR_SIZE_M[0] / 2.0],
                    [y - CAR_SIZE_M[1] / 2.0, y + CAR_SIZE_M[1] / 2.0],
                );
                out.push(vehicle_box(
                    [min[0], min[1], 0.0],
                    [max[0], max[1], CAR_SIZE_M[2]],
                    Grid::axis(s),
                    lib,
                    k,
                    false,
                    lit,
                ));
            }
        }
    }
}

fn push_box(
    out: &mut Vec<BoxPrim>,
    min: [f64; 3],
    max: [f64; 3],
    mat: Material,
    top: Option<Material>,
    illumination: [f32; 6],
) {
    let mut faces = [mat; 6];
    for (face, m) in faces.iter_mut().enumerate().take(4) {
        m.offset_m = [left_edge_offset(face, min, max), 0.0];
    }
    if let Some(t) = top {
        faces[5] = t;
    }
    out.push(BoxPrim {
        min,
        max,
        faces,
        illumination,
    });
}

/// A car or bus box with its long axis along `axis`: car sides on the long faces (a bus gets
/// sign panels, its advertising), car ends on the short ones.
pub fn vehicle_box(
    min: [f64; 3],
    max: [f64; 3],
    axis: Axis,
    lib: &TextureLibrary,
    variant: usize,
    bus: bool,
    illumination: [f32; 6],
) -> BoxPrim {
    let pick = |v: &[u32]| v.get(variant % v.len().max(1)).copied().unwrap_or(lib.post);
    let side = if bus {
        pick(&lib.signs)
    } else {
        pick(&lib.car_sides)
    };
    let end = pick(&lib.car_ends);
    let (side_mat, end_mat) = (plain(side, 1.0), plain(end, 1.0));
    let mut faces = match axis {
        Axis::Ew => [end_mat, end_mat, side_mat, side_mat, end_mat, end_mat],
        Axis::Ns => [side_mat, side_mat, end_mat, end_mat, end_mat, end_mat],
    };
    for (face, m) in faces.iter_mut().enumerate().take(4) {
        m.offset_m = [left_edge_offset(face, min, max), 0.0];
    }
    faces[5].albedo = 0.4;
    BoxPrim {
        min,
        max,
        faces,
        illumination,
    }
}
