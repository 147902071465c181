//! Ground-truth trajectories in our ground-plane convention, and the text of `groundtruth.csv`.
//!
//! Convention (all layouts and the simulator): `east_m`, `north_m`, `up_m` in a right-handed
//! local frame with `up` against gravity; `yaw_rad` is the heading of the camera's forward axis
//! projected on the ground, from east, counter-clockwise. Where the dataset has no geodetic
//! origin (KITTI, EuRoC) the frame is the dataset's own and `lat_deg`/`lon_deg` are NaN.

use crate::geo::Wgs84;
use std::fmt::Write;

/// Header of `groundtruth.csv`.
pub const CSV_HEADER: &str = "t,lat,lon,east,north,up,yaw";

/// One ground-truth sample at dataset time `t_s` (one row of `groundtruth.csv`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct GroundTruthPose {
    pub t_s: f64,
    /// NaN when the dataset has no geodetic origin.
    pub lat_deg: f64,
    /// NaN when the dataset has no geodetic origin.
    pub lon_deg: f64,
    pub east_m: f64,
    pub north_m: f64,
    /// Up, metres (the simulator's: the camera's height above the origin's tangent plane).
    pub up_m: f64,
    /// From east, counter-clockwise, radians.
    pub yaw_rad: f64,
}

impl GroundTruthPose {
    /// `t,lat,lon,east,north,up,yaw` with fixed decimals (9 decimals of a degree ≈ 0.1 mm), as
    /// the simulator writes `groundtruth.csv` ([`GroundTruth::to_csv`] writes the shortest
    /// round-trip form instead).
    pub fn csv_row(&self) -> String {
        format!(
            "{:.6},{:.9},{:.9},{:.4},{:.4},{:.4},{:.6}",
            self.t_s,
            self.lat_deg,
            self.lon_deg,
            self.east_m,
            self.north_m,
            self.up_m,
            self.yaw_rad
        )
    }
}

/// Poses whose times strictly increase, with the horizontal path length up to each.
#[derive(Debug, Clone, PartialEq)]
pub struct GroundTruth {
    poses: Vec<GroundTruthPose>,
    /// `cumulative_m[k] = Σ_{i<k} ‖(e,n)_{i+1} − (e,n)_i‖`.
    cumulative_m: Vec<f64>,
    origin: Option<Wgs84>,
}

/// The pose at `index` is not after the one before it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("ground-truth pose {index} is not later than pose {}", index - 1)]
pub struct NotIncreasing {
    pub index: usize,
}

impl GroundTruth {
    /// Wraps poses; times must strictly increase. `origin` is the geodetic origin of the ENU
    /// frame, `None` when the dataset has none.
    pub fn new(poses: Vec<GroundTruthPose>, origin: Option<Wgs84>) -> Result<Self, NotIncreasing> {
        let later = |k: usize| {
            poses[k].t_s.partial_cmp(&poses[k - 1].t_s) == Some(std::cmp::Ordering::Greater)
        };
        if let Some(k) = (1..poses.len()).find(|&k| !later(k)) {
            return Err(NotIncreasing { index: k });
        }
        let mut cumulative_m = Vec::with_capacity(poses.len());
        let mut d = 0.0;
        for (k, p) in poses.iter().enumerate() {
            if k > 0 {
                let q = &poses[k - 1];
                d += (p.east_m - q.east_m).hypot(p.north_m - q.north_m);
            }
            cumulative_m.push(d);
        }
        Ok(Self {
            poses,
            cumulative_m,
            origin,
        })
    }

    pub fn poses(&self) -> &[GroundTruthPose] {
        &self.poses
    }

    pub fn len(&self) -> usize {
        self.poses.len()
    }

    pub fn is_empty(&self) -> bool {
        self.poses.is_empty()
    }

    /// Geodetic origin of the ENU frame, if the dataset has one.
    pub fn origin(&self) -> Option<Wgs84> {
        self.origin
    }

    /// First and last time, seconds.
    pub fn t_range_s(&self) -> Option<(f64, f64)> {
        Some((self.poses.first()?.t_s, self.poses.last()?.t_s))
    }

    /// Horizontal path length of the whole trajectory, metres.
    pub fn total_distance_m(&self) -> f64 {
        self.cumulative_m.last().copied().unwrap_or(0.0)
    }

    /// `(k, α)` with `t = (1−α)·t_k + α·t_{k+1}`; `None` outside `[t_0, t_N]`.
    fn bracket(&self, t_s: f64) -> Option<(usize, f64)> {
        let (t0, t1) = self.t_range_s()?;
        if !(t_s >= t0 && t_s <= t1) {
            return None;
        }
        let k = self.poses.partition_point(|p| p.t_s <= t_s);
        if k >= self.poses.len() {
            return Some((self.poses.len() - 1, 0.0));
        }
        let k = k - 1;
        let (a, b) = (self.poses[k].t_s, self.poses[k + 1].t_s);
        Some((k, (t_s - a) / (b - a)))
    }

    /// Pose at `t_s`, linear in time between samples (yaw along the shorter arc); `None` outside
    /// the ground truth's time span.
    pub fn pose_at(&self, t_s: f64) -> Option<GroundTruthPose> {
        let (k, a) = self.bracket(t_s)?;
        let p = self.poses[k];
        if a == 0.0 {
            return Some(GroundTruthPose { t_s, ..p });
        }
        let q = self.poses[k + 1];
        let lerp = |x: f64, y: f64| x + a * (y - x);
        let dyaw = (q.yaw_rad - p.yaw_rad + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        Some(GroundTruthPose {
            t_s,
            lat_deg: lerp(p.lat_deg, q.lat_deg),
            lon_deg: lerp(p.lon_deg, q.lon_deg),
            east_m: lerp(p.east_m, q.east_m),
            north_m: lerp(p.north_m, q.north_m),
            up_m: lerp(p.up_m, q.up_m),
            yaw_rad: p.yaw_rad + a * dyaw,
        })
    }

    /// `(east_m, north_m)` at `t_s`, linear in time; `None` outside the time span.
    pub fn position_at(&self, t_s: f64) -> Option<[f64; 2]> {
        self.pose_at(t_s).map(|p| [p.east_m, p.north_m])
    }

    /// Horizontal path length from the first pose to `t_s`, metres; `None` outside the span.
    pub fn distance_at(&self, t_s: f64) -> Option<f64> {
        let (k, a) = self.bracket(t_s)?;
        let d = self.cumulative_m[k];
        if a == 0.0 {
            return Some(d);
        }
        Some(d + a * (self.cumulative_m[k + 1] - d))
    }

    /// Our `groundtruth.csv`: header [`CSV_HEADER`]; numbers in Rust's shortest round-trip form
    /// (read back bit-exact), NaN as an empty field.
    pub fn to_csv(&self) -> String {
        let mut s = format!("{CSV_HEADER}\n");
        let f = |v: f64| {
            if v.is_finite() {
                format!("{v}")
            } else {
                String::new()
            }
        };
        for p in &self.poses {
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{}",
                f(p.t_s),
                f(p.lat_deg),
                f(p.lon_deg),
                f(p.east_m),
                f(p.north_m),
                f(p.up_m),
                f(p.yaw_rad)
            );
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(t_s: f64, east_m: f64, north_m: f64, yaw_rad: f64) -> GroundTruthPose {
        GroundTruthPose {
            t_s,
            lat_deg: f64::NAN,
            lon_deg: f64::NAN,
            east_m,
            north_m,
            up_m: 0.0,
            yaw_rad,
        }
    }

    #[test]
    fn interpolates_linearly_and_measures_path_length() {
        let gt = GroundTruth::new(
            vec![
                pose(0.0, 0.0, 0.0, 3.0),
                pose(1.0, 3.0, 4.0, -3.0),
                pose(3.0, 3.0, 14.0, 0.0),
            ],
            None,
        )
        .expect("increasing");
        assert_eq!(gt.position_at(0.5), Some([1.5, 2.0]));
        assert_eq!(gt.position_at(3.0), Some([3.0, 14.0]));
        assert_eq!(gt.position_at(3.01), None);
        assert_eq!(gt.distance_at(2.0), Some(10.0));
        assert_eq!(gt.total_distance_m(), 15.0);
        // 3 → −3 rad crosses ±π: the midpoint is at π (or −π), not 0.
        let yaw = gt.pose_at(0.5).expect("inside").yaw_rad;
        assert!((yaw.abs() - std::f64::consts::PI).abs() < 1e-9, "{yaw}");
    }

    #[test]
    fn rejects_times_that_do_not_increase() {
        let e = GroundTruth::new(
            vec![pose(0.0, 0.0, 0.0, 0.0), pose(0.0, 1.0, 0.0, 0.0)],
            None,
        );
        assert_eq!(e, Err(NotIncreasing { index: 1 }));
    }
}
