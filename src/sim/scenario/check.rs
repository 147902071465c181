//! Scenario validation: every failure names the key, the value and what is allowed.

use super::{Node, Scenario, Span};
use crate::geo::Wgs84;

/// One failed check.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Check {
    pub key: String,
    pub value: String,
    pub allowed: String,
}

pub(super) fn fail<T>(
    key: impl Into<String>,
    value: impl std::fmt::Debug,
    allowed: impl Into<String>,
) -> Result<T, Check> {
    Err(Check {
        key: key.into(),
        value: format!("{value:?}"),
        allowed: allowed.into(),
    })
}

fn within(key: &str, v: f64, lo: f64, hi: f64) -> Result<(), Check> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        fail(key, v, format!("{lo} to {hi}"))
    }
}

/// `k` indexes one of `n` route waypoints.
fn waypoint_index(key: &str, k: usize, n: usize) -> Result<(), Check> {
    if k < n {
        Ok(())
    } else {
        fail(
            key,
            k,
            format!("an index into route.waypoints, 0 to {}", n - 1),
        )
    }
}

fn range_within(key: &str, r: [f64; 2], lo: f64, hi: f64) -> Result<(), Check> {
    let ok = r.iter().all(|v| v.is_finite() && *v >= lo && *v <= hi) && r[0] <= r[1];
    if ok {
        Ok(())
    } else {
        fail(
            key,
            r,
            format!("[min, max] with {lo} <= min <= max <= {hi}"),
        )
    }
}

/// Grid size: `columns` block columns (so `columns + 1` north-south streets), `rows` block rows.
struct GridSize {
    columns: u32,
    rows: u32,
}

impl GridSize {
    fn node(&self, key: &str, n: Node) -> Result<(), Check> {
        if n[0] <= self.columns && n[1] <= self.rows {
            Ok(())
        } else {
            fail(
                key,
                n,
                format!(
                    "[i, j] with 0 <= i <= {} and 0 <= j <= {}",
                    self.columns, self.rows
                ),
            )
        }
    }

    /// Two distinct intersections on one street.
    fn leg(&self, key: &str, a: Node, b: Node) -> Result<(), Check> {
        self.node(key, a)?;
        self.node(key, b)?;
        if a != b && (a[0] == b[0] || a[1] == b[1]) {
            Ok(())
        } else {
            fail(
                key,
                [a, b],
                "two different intersections on one street (same i or same j)",
            )
        }
    }

    fn spans(&self, key: &str, spans: &[Span]) -> Result<(), Check> {
        if spans.is_empty() {
            return fail(key, spans, "at least one span [[i0, j0], [i1, j1]]");
        }
        for (k, s) in spans.iter().enumerate() {
            self.leg(&format!("{key}[{k}]"), s[0], s[1])?;
        }
        Ok(())
    }

    /// A driven path: legs on streets, no U-turn (reversal) at any waypoint.
    fn path(&self, key: &str, nodes: &[Node], closed: bool) -> Result<(), Check> {
        let n = nodes.len();
        let legs = if closed { n } else { n.saturating_sub(1) };
        for k in 0..legs {
            self.leg(&format!("{key}[{k}]"), nodes[k], nodes[(k + 1) % n])?;
        }
        let dir = |a: Node, b: Node| {
            (i64::from(b[0]) - i64::from(a[0])).signum() * 2
                + (i64::from(b[1]) - i64::from(a[1])).signum()
        };
        let corners = if closed { 0..n } else { 1..n.saturating_sub(1) };
        for k in corners {
            let prev = nodes[(k + n - 1) % n];
            let next = nodes[(k + 1) % n];
            if dir(prev, nodes[k]) == -dir(nodes[k], next) {
                return fail(
                    format!("{key}[{k}]"),
                    nodes[k],
                    "a waypoint the path does not reverse at (no U-turns)",
                );
            }
        }
        Ok(())
    }
}

impl Scenario {
    pub(super) fn validate(&self) -> Result<(), Check> {
        let m = &self.scenario;
        if m.name.trim().is_empty() {
            return fail("scenario.name", &m.name, "a non-empty name");
        }
        if let Some(d) = m.duration_s {
            within("scenario.duration_s", d, 0.1, 86_400.0)?;
        }
        let o = &self.origin;
        if let Err(e) = Wgs84::new(o.lat_deg, o.lon_deg, o.h_m).validate() {
            return fail(
                "origin",
                (o.lat_deg, o.lon_deg, o.h_m),
                format!("a valid position ({e})"),
            );
        }
        within("origin.lat_deg", o.lat_deg, -85.0, 85.0)?;
        within("origin.geoid_sep_m", o.geoid_sep_m, -120.0, 120.0)?;
        self.check_camera()?;
        if self.lighting.is_empty() {
            return fail("lighting", "[]", "at least one [[lighting]] table");
        }
        for (k, l) in self.lighting.iter().enumerate() {
            within(
                &format!("lighting[{k}].time_of_day_h"),
                l.time_of_day_h,
                0.0,
                24.0,
            )?;
            within(&format!("lighting[{k}].sun"), l.sun, 0.0, 2.0)?;
            within(&format!("lighting[{k}].sky"), l.sky, 0.0, 2.0)?;
        }
        let grid = self.check_city()?;
        self.check_route(&grid)?;
        for (k, t) in self.tunnel.iter().enumerate() {
            let key = format!("tunnel[{k}]");
            grid.spans(&format!("{key}.spans"), &t.spans)?;
            within(&format!("{key}.height_m"), t.height_m, 3.0, 10.0)?;
            within(
                &format!("{key}.lamp_spacing_m"),
                t.lamp_spacing_m,
                3.0,
                50.0,
            )?;
            within(&format!("{key}.light"), t.light, 0.0, 1.0)?;
            within(&format!("{key}.lamp_emissive"), t.lamp_emissive, 0.0, 5.0)?;
        }
        super::corners::check_corners(self)?;
        for (k, z) in self.outage.iter().enumerate() {
            grid.spans(&format!("outage[{k}].spans"), &z.spans)?;
        }
        for (k, c) in self.change.iter().enumerate() {
            grid.spans(&format!("change[{k}].spans"), &c.spans)?;
        }
        self.check_gps()?;
        for (k, v) in self.vehicle.iter().enumerate() {
            let key = format!("vehicle[{k}]");
            if v.waypoints.len() < 2 {
                return fail(
                    format!("{key}.waypoints"),
                    &v.waypoints,
                    "at least 2 intersections",
                );
            }
            grid.path(&format!("{key}.waypoints"), &v.waypoints, false)?;
            within(&format!("{key}.speed_kmh"), v.speed_kmh, 1.0, 130.0)?;
            within(&format!("{key}.start_t_s"), v.start_t_s, -3600.0, 86_400.0)?;
            if let Some(l) = v.lane_offset_m {
                within(&format!("{key}.lane_offset_m"), l, -10.0, 10.0)?;
            }
        }
        Ok(())
    }

    fn check_camera(&self) -> Result<(), Check> {
        let c = &self.camera;
        if c.rig.trim().is_empty() {
            return fail(
                "camera.rig",
                &c.rig,
                "a rig name (config/rigs/NAME.toml) or a path",
            );
        }
        if !matches!((c.width, c.height), (320, 240) | (640, 480)) {
            return fail(
                "camera.width/camera.height",
                (c.width, c.height),
                "320x240 or 640x480",
            );
        }
        within("camera.fps", c.fps, 1.0, 60.0)?;
        within("camera.height_m", c.height_m, 0.5, 4.0)?;
        within("camera.dashboard_fraction", c.dashboard_fraction, 0.0, 0.5)
    }

    fn check_city(&self) -> Result<GridSize, Check> {
        let c = &self.city;
        if c.block_widths_m.is_empty() || c.block_widths_m.len() > 40 {
            return fail(
                "city.block_widths_m",
                &c.block_widths_m,
                "1 to 40 block sizes",
            );
        }
        if c.block_depths_m.is_empty() || c.block_depths_m.len() > 40 {
            return fail(
                "city.block_depths_m",
                &c.block_depths_m,
                "1 to 40 block sizes",
            );
        }
        for (key, v) in [
            ("city.block_widths_m", &c.block_widths_m),
            ("city.block_depths_m", &c.block_depths_m),
        ] {
            for (k, b) in v.iter().enumerate() {
                within(&format!("{key}[{k}]"), *b, 20.0, 1000.0)?;
            }
        }
        let pairs = [
            (
                "city.ns_street_widths_m",
                &c.ns_street_widths_m,
                c.block_widths_m.len() + 1,
            ),
            (
                "city.ew_street_widths_m",
                &c.ew_street_widths_m,
                c.block_depths_m.len() + 1,
            ),
        ];
        for (key, v, n) in pairs {
            if v.len() != n {
                return fail(key, v, format!("{n} widths (one per street: blocks + 1)"));
            }
            for (k, w) in v.iter().enumerate() {
                within(&format!("{key}[{k}]"), *w, 8.0, 30.0)?;
            }
        }
        within("city.sidewalk_m", c.sidewalk_m, 0.0, 6.0)?;
        let b = &c.buildings;
        range_within("city.buildings.height_m", b.height_m, 6.0, 40.0)?;
        range_within("city.buildings.frontage_m", b.frontage_m, 4.0, 200.0)?;
        range_within("city.buildings.depth_m", b.depth_m, 4.0, 100.0)?;
        range_within("city.buildings.setback_m", b.setback_m, 0.0, 20.0)?;
        within("city.buildings.density", b.density, 0.0, 1.0)?;
        let f = &c.furniture;
        within("city.furniture.trees_per_100m", f.trees_per_100m, 0.0, 50.0)?;
        within("city.furniture.lamps_per_100m", f.lamps_per_100m, 0.0, 50.0)?;
        within(
            "city.furniture.parked_cars_per_100m",
            f.parked_cars_per_100m,
            0.0,
            20.0,
        )?;
        let grid = GridSize {
            columns: c.block_widths_m.len() as u32,
            rows: c.block_depths_m.len() as u32,
        };
        for (k, cy) in c.canyon.iter().enumerate() {
            grid.spans(&format!("city.canyon[{k}].spans"), &cy.spans)?;
            range_within(
                &format!("city.canyon[{k}].height_m"),
                cy.height_m,
                6.0,
                40.0,
            )?;
        }
        Ok(grid)
    }

    fn check_route(&self, grid: &GridSize) -> Result<(), Check> {
        let r = &self.route;
        if r.waypoints.len() < 3 {
            return fail(
                "route.waypoints",
                &r.waypoints,
                "at least 3 intersections (a closed loop)",
            );
        }
        grid.path("route.waypoints", &r.waypoints, true)?;
        if !(1..=50).contains(&r.laps) {
            return fail("route.laps", r.laps, "1 to 50");
        }
        within("route.speed_limit_kmh", r.speed_limit_kmh, 5.0, 130.0)?;
        within("route.turn_radius_m", r.turn_radius_m, 3.0, 300.0)?;
        if let Some(l) = r.lane_offset_m {
            within("route.lane_offset_m", l, 0.0, 5.0)?;
        }
        within("route.max_accel_mps2", r.max_accel_mps2, 0.1, 4.0)?;
        within("route.max_decel_mps2", r.max_decel_mps2, 0.1, 8.0)?;
        within("route.max_lateral_mps2", r.max_lateral_mps2, 0.5, 6.0)?;
        for (k, l) in r.speed_limit.iter().enumerate() {
            grid.spans(&format!("route.speed_limit[{k}].spans"), &l.spans)?;
            within(&format!("route.speed_limit[{k}].kmh"), l.kmh, 5.0, 130.0)?;
        }
        for (k, c) in r.curve.iter().enumerate() {
            let key = format!("route.curve[{k}]");
            waypoint_index(&format!("{key}.waypoint"), c.waypoint, r.waypoints.len())?;
            if r.curve[..k].iter().any(|o| o.waypoint == c.waypoint) {
                return fail(
                    format!("{key}.waypoint"),
                    c.waypoint,
                    "a waypoint no earlier [[route.curve]] names",
                );
            }
            within(&format!("{key}.radius_m"), c.radius_m, 3.0, 300.0)?;
        }
        for (k, s) in r.stop.iter().enumerate() {
            waypoint_index(
                &format!("route.stop[{k}].waypoint"),
                s.waypoint,
                r.waypoints.len(),
            )?;
            within(
                &format!("route.stop[{k}].duration_s"),
                s.duration_s,
                1.0,
                300.0,
            )?;
            for lap in s.laps.iter().flatten() {
                if !(1..=r.laps).contains(lap) {
                    return fail(
                        format!("route.stop[{k}].laps"),
                        lap,
                        format!("laps 1 to {}", r.laps),
                    );
                }
            }
        }
        Ok(())
    }

    fn check_gps(&self) -> Result<(), Check> {
        let g = &self.gps;
        within("gps.bias_sigma_m", g.bias_sigma_m, 0.0, 50.0)?;
        within("gps.bias_tau_s", g.bias_tau_s, 1.0, 10_000.0)?;
        within("gps.white_sigma_m", g.white_sigma_m, 0.0, 50.0)?;
        within("gps.vertical_factor", g.vertical_factor, 0.5, 5.0)?;
        if !(5..=32).contains(&g.satellites) {
            return fail("gps.satellites", g.satellites, "5 to 32");
        }
        within("gps.multipath_per_min", g.multipath_per_min, 0.0, 60.0)?;
        range_within("gps.multipath_jump_m", g.multipath_jump_m, 0.0, 200.0)?;
        range_within(
            "gps.multipath_duration_s",
            g.multipath_duration_s,
            1.0,
            60.0,
        )?;
        range_within("gps.reacquisition_s", g.reacquisition_s, 0.0, 120.0)?;
        if g.degraded_fixes > 120 {
            return fail("gps.degraded_fixes", g.degraded_fixes, "0 to 120");
        }
        within("gps.degraded_factor", g.degraded_factor, 1.0, 20.0)?;
        within("gps.speed_sigma_mps", g.speed_sigma_mps, 0.0, 5.0)
    }
}
