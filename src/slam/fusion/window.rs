//! A sliding window of the vision track against the fused fixes (beyond the thesis): the
//! heading and the scale of the vision odometry, fitted over the last `window_s` seconds
//! instead of taken from the vector between the last two fused positions (thesis §5.7).
//!
//! Why: across one 1 s baseline of ~14 m two fixes with σ ≈ 0.6 m give the heading to
//! ~3.5° (σψ² = (σ₁² + σ₂²)/d²), which is 18 m of cross-track error after a 300 m tunnel. Over a
//! window of a few hundred metres the same fixes give it to a fraction of a degree, and
//! because GNSS errors are correlated over tens of seconds (a bias with τ ≈ 90 s on the
//! calibrated receiver) the common part of their error moves the fit's translation, not its
//! rotation or its scale. The vision odometry's scale is ~2 % short on rendered drives (and
//! under 1 % on KITTI), which no heading corrects: the fit measures it too.
//!
//! The fit: chain the node odometries `c_k = c_{k−1} ∘ o_k` from the window's first node, then
//! the 2D similarity `z_k ≈ t + s·R(φ)·c_k` over the nodes with a fused fix `z_k` (world frame)
//! in closed form (Umeyama): with centred `a_k = c_k − c̄`, `b_k = z_k − z̄`,
//! `φ = atan2(Σ a×b, Σ a·b)`, `s = √((Σ a·b)² + (Σ a×b)²) / Σ|a|²`. The newest node's heading is
//! `φ + c_n.θ` with `σφ² = σ²/(s²·Σ|a|²)` (σ² the fixes' mean per-axis variance) plus the vision
//! yaw drift over half the window's path.
//!
//! Frames: `world` is the graph's (`x`, `z`, `θ`); the chain frame is the window's first node.

use crate::slam::graph::{pose2::rotation, wrap_angle, Pose2};
use nalgebra::Vector2;
use std::collections::VecDeque;

#[derive(Debug, Clone, Copy, PartialEq)]
struct Entry {
    t_s: f64,
    /// The node in the chain frame.
    chain: Pose2,
    /// Its fused fix in the world frame and the fix's mean per-axis variance, m².
    fix_world_m: Option<(Vector2<f64>, f64)>,
}

/// The fitted similarity from the chain frame to the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowFit {
    /// World heading of the newest node, radians, and its variance, rad².
    pub heading_rad: f64,
    pub heading_var_rad2: f64,
    /// Metres of world per metre of vision odometry.
    pub scale: f64,
    /// Vision path length covered by the fixes in the window, metres.
    pub path_m: f64,
    /// Fixes in the fit.
    pub fixes: usize,
}

/// The window (see the module doc).
#[derive(Debug, Clone, Default)]
pub struct TrackWindow {
    entries: VecDeque<Entry>,
    /// Path length of the chain at each entry, metres.
    path_m: VecDeque<f64>,
}

impl TrackWindow {
    pub fn new() -> Self {
        Self::default()
    }

    /// Forgets the chain: the odometry since the last node does not join it (a lost track, a
    /// reset of the position).
    pub fn break_chain(&mut self) {
        self.entries.clear();
        self.path_m.clear();
    }

    /// Appends a node reached by `previous_from_new` (vision odometry, unscaled) at `t_s`,
    /// with its fused fix if any, and drops the nodes older than `window_s`.
    pub fn push(
        &mut self,
        t_s: f64,
        previous_from_new: &Pose2,
        fix_world_m: Option<(Vector2<f64>, f64)>,
        window_s: f64,
    ) {
        let (chain, path) = match (self.entries.back(), self.path_m.back()) {
            (Some(last), Some(p)) => (
                last.chain.compose(previous_from_new),
                p + previous_from_new.translation().norm(),
            ),
            _ => (Pose2::IDENTITY, 0.0),
        };
        self.entries.push_back(Entry {
            t_s,
            chain,
            fix_world_m,
        });
        self.path_m.push_back(path);
        while self.entries.front().is_some_and(|e| t_s - e.t_s > window_s) {
            self.entries.pop_front();
            self.path_m.pop_front();
        }
    }

    /// The similarity fit (module doc) once the fixes span `min_path_m` of vision path;
    /// `yaw_sigma_rad_per_m` is the vision's heading drift.
    pub fn fit(&self, min_path_m: f64, yaw_sigma_rad_per_m: f64) -> Option<WindowFit> {
        let with_fix: Vec<(Vector2<f64>, Vector2<f64>, f64, f64)> = self
            .entries
            .iter()
            .zip(&self.path_m)
            .filter_map(|(e, p)| {
                e.fix_world_m
                    .map(|(z, v)| (e.chain.translation(), z, v, *p))
            })
            .collect();
        let n = with_fix.len();
        if n < 3 {
            return None;
        }
        let path_m = with_fix[n - 1].3 - with_fix[0].3;
        if path_m < min_path_m {
            return None;
        }
        let c_mean = with_fix.iter().map(|f| f.0).sum::<Vector2<f64>>() / n as f64;
        let z_mean = with_fix.iter().map(|f| f.1).sum::<Vector2<f64>>() / n as f64;
        let (mut dot, mut cross, mut aa, mut var) = (0.0, 0.0, 0.0, 0.0);
        for (c, z, v, _) in &with_fix {
            let (a, b) = (c - c_mean, z - z_mean);
            dot += a.dot(&b);
            cross += a.x * b.y - a.y * b.x;
            aa += a.norm_squared();
            var += v;
        }
        if aa <= 0.0 {
            return None;
        }
        let phi = cross.atan2(dot);
        let scale = dot.hypot(cross) / aa;
        let var = var / n as f64;
        let newest = self.entries.back()?;
        let drift = yaw_sigma_rad_per_m * path_m * 0.5;
        Some(WindowFit {
            heading_rad: wrap_angle(phi + newest.chain.theta),
            heading_var_rad2: var / (scale * scale * aa) + drift * drift,
            scale,
            path_m,
            fixes: n,
        })
    }

    /// The newest node's position by the fit, world frame (for checks).
    pub fn fitted_newest(&self, fit: &WindowFit) -> Option<Vector2<f64>> {
        let newest = self.entries.back()?;
        let pairs: Vec<_> = self
            .entries
            .iter()
            .filter_map(|e| e.fix_world_m.map(|(z, _)| (e.chain.translation(), z)))
            .collect();
        let n = pairs.len() as f64;
        let c_mean = pairs.iter().map(|p| p.0).sum::<Vector2<f64>>() / n;
        let z_mean = pairs.iter().map(|p| p.1).sum::<Vector2<f64>>() / n;
        let phi = fit.heading_rad - newest.chain.theta;
        Some(z_mean + rotation(phi) * (newest.chain.translation() - c_mean) * fit.scale)
    }
}

#[cfg(test)]
mod tests;
