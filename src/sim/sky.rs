//! The receiver's sky: a slowly moving constellation, the street-canyon mask from the facades
//! beside the antenna, and dilution of precision from the geometry of the satellites used.

use super::buildings::StreetWalls;
use super::grid::Axis;
use crate::rng::SplitMix64;
use nalgebra::{Matrix4, RowVector4};

/// Lowest elevation a satellite is tracked at, degrees.
pub const ELEVATION_CUTOFF_DEG: f64 = 5.0;

#[derive(Debug, Clone, Copy, PartialEq)]
struct Orbit {
    prn: u32,
    az0_deg: f64,
    el0_deg: f64,
    az_rate_deg_s: f64,
    el_rate_deg_s: f64,
}

/// Satellites above the cut-off in open sky, moving ~0.25°/min (a GPS satellite crosses the
/// sky in ~6 h).
#[derive(Debug, Clone, PartialEq)]
pub struct Constellation {
    orbits: Vec<Orbit>,
}

/// A satellite at one instant, as seen from the antenna.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SatView {
    pub prn: u32,
    pub az_deg: f64,
    pub el_deg: f64,
    /// Line of sight clear of the facades.
    pub los: bool,
}

/// Dilution of precision.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dop {
    pub pdop: f64,
    pub hdop: f64,
    pub vdop: f64,
}

impl Constellation {
    /// `count` satellites, elevation `asin(u)` with `u` uniform in `[sin 8°, sin 85°]`, azimuths
    /// spread around the sky with jitter.
    pub fn new(count: u32, seed: u64) -> Self {
        let mut rng = SplitMix64::new(seed, 0x5A7);
        let mut prns: Vec<u32> = (1..=32).collect();
        for i in (1..prns.len()).rev() {
            prns.swap(i, (rng.next_u64() % (i as u64 + 1)) as usize);
        }
        let orbits = (0..count as usize)
            .map(|k| Orbit {
                prn: prns[k % 32],
                az0_deg: (360.0 * k as f64 / f64::from(count) + rng.range(-15.0, 15.0))
                    .rem_euclid(360.0),
                el0_deg: rng
                    .range(8f64.to_radians().sin(), 85f64.to_radians().sin())
                    .asin()
                    .to_degrees(),
                az_rate_deg_s: rng.range(-0.25, 0.25) / 60.0,
                el_rate_deg_s: rng.range(-0.2, 0.2) / 60.0,
            })
            .collect();
        Self { orbits }
    }

    /// Positions at `t_s`, LOS decided by `mask_deg(az)`; satellites below the cut-off dropped.
    pub fn at(&self, t_s: f64, mask_deg: impl Fn(f64) -> f64) -> Vec<SatView> {
        self.orbits
            .iter()
            .filter_map(|o| {
                let el = (o.el0_deg + o.el_rate_deg_s * t_s).min(89.0);
                let az = (o.az0_deg + o.az_rate_deg_s * t_s).rem_euclid(360.0);
                (el >= ELEVATION_CUTOFF_DEG).then(|| SatView {
                    prn: o.prn,
                    az_deg: az,
                    el_deg: el,
                    los: el > mask_deg(az),
                })
            })
            .collect()
    }
}

/// Elevation below which facades hide azimuth `az_deg`: a wall at horizontal distance `d`
/// across the street, height `H` above the antenna, hides `tan e < H·|c| / d` where `c` is the
/// direction's component towards the wall (facades assumed long along the street).
pub fn canyon_mask_deg(walls: Option<&StreetWalls>, antenna_m: f64, az_deg: f64) -> f64 {
    let Some(w) = walls else { return 0.0 };
    let (e, n) = (az_deg.to_radians().sin(), az_deg.to_radians().cos());
    let c = match w.axis {
        Axis::Ew => n,
        Axis::Ns => e,
    };
    let wall = if c < 0.0 { w.lo } else { w.hi };
    match wall {
        Some((d, h)) if h > antenna_m && c.abs() > 1e-9 => {
            ((h - antenna_m) * c.abs() / d.max(0.5)).atan().to_degrees()
        }
        _ => 0.0,
    }
}

/// `Q = (GᵀG)⁻¹` with rows `G_k = (−cos e sin a, −cos e cos a, −sin e, 1)` (ENU line of sight
/// and clock): `HDOP = √(Q_ee + Q_nn)`, `VDOP = √Q_uu`, `PDOP = √(Q_ee + Q_nn + Q_uu)`.
/// `None` with fewer than 4 satellites or a singular geometry.
pub fn dop(sats: &[SatView]) -> Option<Dop> {
    if sats.len() < 4 {
        return None;
    }
    let mut gtg = Matrix4::zeros();
    for s in sats {
        let (a, e) = (s.az_deg.to_radians(), s.el_deg.to_radians());
        let g = RowVector4::new(-e.cos() * a.sin(), -e.cos() * a.cos(), -e.sin(), 1.0);
        gtg += g.transpose() * g;
    }
    let q = gtg.try_inverse()?;
    let (qe, qn, qu) = (q[(0, 0)], q[(1, 1)], q[(2, 2)]);
    (qe > 0.0 && qn > 0.0 && qu > 0.0).then(|| Dop {
        pdop: (qe + qn + qu).sqrt(),
        hdop: (qe + qn).sqrt(),
        vdop: qu.sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn open_sky_dop_is_good_and_a_canyon_raises_hdop() {
        let c = Constellation::new(10, 3);
        let open = c.at(0.0, |_| 0.0);
        assert_eq!(open.len(), 10);
        let d = dop(&open).expect("10 satellites");
        assert!((0.6..1.5).contains(&d.hdop), "open-sky HDOP {}", d.hdop);
        assert!(d.pdop >= d.hdop && d.pdop >= d.vdop);
        let walls = StreetWalls {
            axis: Axis::Ew,
            lo: Some((7.0, 30.0)),
            hi: Some((7.0, 30.0)),
        };
        // Across the street (north/south) the mask is steep; along it there is none.
        assert!(canyon_mask_deg(Some(&walls), 1.4, 0.0) > 70.0);
        assert!(canyon_mask_deg(Some(&walls), 1.4, 90.0) < 1e-6);
        let seen: Vec<_> = c
            .at(0.0, |az| canyon_mask_deg(Some(&walls), 1.4, az))
            .into_iter()
            .filter(|s| s.los)
            .collect();
        assert!(seen.len() < open.len());
        if let Some(dc) = dop(&seen) {
            assert!(
                dc.hdop > d.hdop,
                "canyon HDOP {} vs open {}",
                dc.hdop,
                d.hdop
            );
        }
    }

    #[test]
    fn four_satellites_in_a_line_give_no_solution() {
        let line: Vec<SatView> = (0..4)
            .map(|k| SatView {
                prn: k,
                az_deg: 90.0,
                el_deg: 10.0 + 20.0 * f64::from(k),
                los: true,
            })
            .collect();
        assert!(dop(&line).is_none_or(|d| d.hdop > 100.0));
        assert!(dop(&line[..3]).is_none());
    }
}
