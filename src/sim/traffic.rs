//! Moving vehicles (a bus, an overtaking car): boxes driving their own waypoints at constant
//! speed, handed to the renderer as `dynamic` boxes each frame. Boxes are axis-aligned, so in
//! a turn a vehicle snaps to the nearer street axis.

use super::city::{outdoor, street::vehicle_box, City};
use super::grid::Axis;
use super::lighting::Sun;
use super::path::Path;
use super::scenario::{Scenario, VehicleKind};
use super::scene::BoxPrim;
use super::texture::TextureLibrary;

/// Length, width, height of each kind, metres.
pub fn vehicle_size_m(kind: VehicleKind) -> [f64; 3] {
    match kind {
        VehicleKind::Bus => [12.0, 2.55, 3.2],
        VehicleKind::Car => [4.5, 1.8, 1.5],
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Mover {
    pub kind: VehicleKind,
    pub path: Path,
    pub speed_mps: f64,
    pub start_t_s: f64,
    pub variant: usize,
}

impl Mover {
    /// Centre and heading at `t`, `None` before its start or after its last waypoint.
    pub fn at(&self, t_s: f64) -> Option<([f64; 2], f64)> {
        let s = (t_s - self.start_t_s) * self.speed_mps;
        if !(0.0..=self.path.length_m).contains(&s) {
            return None;
        }
        let p = self.path.at(s);
        Some((p.xy, p.heading_rad))
    }
}

#[derive(Debug, Clone, PartialEq, Default)]
pub struct Traffic {
    pub movers: Vec<Mover>,
}

impl Traffic {
    pub fn new(sc: &Scenario, city: &City) -> Self {
        let movers = sc
            .vehicle
            .iter()
            .enumerate()
            .map(|(k, v)| Mover {
                kind: v.kind,
                path: Path::new(
                    &city.grid,
                    &v.waypoints,
                    false,
                    |w| v.lane_offset_m.unwrap_or(w / 4.0),
                    |_| 8.0,
                ),
                speed_mps: v.speed_kmh / 3.6,
                start_t_s: v.start_t_s,
                variant: k,
            })
            .collect();
        Self { movers }
    }

    /// The boxes of every vehicle present at `t_s`, lit like the place they are in.
    pub fn boxes_at(&self, t_s: f64, city: &City, lib: &TextureLibrary, sun: &Sun) -> Vec<BoxPrim> {
        self.movers
            .iter()
            .filter_map(|m| {
                let (xy, heading) = m.at(t_s)?;
                let [l, w, h] = vehicle_size_m(m.kind);
                let axis = if heading.cos().abs() >= heading.sin().abs() {
                    Axis::Ew
                } else {
                    Axis::Ns
                };
                let (hx, hy) = match axis {
                    Axis::Ew => (l / 2.0, w / 2.0),
                    Axis::Ns => (w / 2.0, l / 2.0),
                };
                let light = city
                    .tunnel_at(xy)
                    .map_or(outdoor(sun), |t| [t.params.light as f32; 6]);
                let (min, max) = ([xy[0] - hx, xy[1] - hy, 0.0], [xy[0] + hx, xy[1] + hy, h]);
                Some(vehicle_box(
                    min,
                    max,
                    axis,
                    lib,
                    m.variant,
                    m.kind == VehicleKind::Bus,
                    light,
                ))
            })
            .collect()
    }
}
