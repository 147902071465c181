//! The simulated GPS receiver: 1 Hz fixes with realistic, time-correlated errors, outages in
//! tunnels and outage zones, reacquisition delays, and the NMEA a receiver sends.
//!
//! Error of a fix, per horizontal axis: `b + σ_w·HDOP·f·n + m` where `b` is a first-order
//! Gauss-Markov bias `b_{k+1} = φ b_k + σ_b √(1 − φ²) n`, `φ = e^{−Δt/τ}`, `n` unit normals,
//! `f` the degraded-fix factor after a reacquisition (`F` falling linearly to 1 over `N` fixes),
//! and `m` a multipath jump (10-30 m for a few seconds) arriving at
//! `λ = multipath_per_min/60 · (masked fraction of the sky)`. HDOP comes from the geometry of
//! the satellites in line of sight past the facades ([`super::sky`]).
//!
//! Calibration (defaults): the Pixel 4 chipset fixes of the GSDC 2021 drive
//! 2020-05-14-US-MTV-1 against its NovAtel SPAN truth (1737 fixes, open highway) have a
//! horizontal error of mean 0.96 m, median 0.86 m, 95 % 2.16 m, per-axis σ 0.70 / 0.83 m, and
//! a normalised autocorrelation (mean of both axes) of 0.88 at 1 s that falls below 1/e after
//! 62 s: ~12 % of the variance is white, the rest a bias with τ = 90 s (whose sample
//! autocorrelation over a drive of this length crosses 1/e at ~66 s). `tests/sim_dataset.rs`
//! recomputes both and checks the `open-road` model against the drive. This 2020 phone is far
//! better than the thesis's 2008 receiver (UERE(95 %) = 7.22 m, table 5.1): scenarios such as
//! `canyon` raise the levels.

pub mod nmea_out;
pub mod stats;

use super::city::City;
use super::route::Route;
use super::scenario::{GpsSection, Scenario};
use super::sky::{canyon_mask_deg, dop, Constellation, Dop, SatView};
use crate::rng::SplitMix64;
use chrono::{DateTime, Duration, Utc};

/// Why there is no fix.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum OutageCause {
    Tunnel,
    Zone,
}

/// The receiver's state at an epoch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReceiverState {
    Fix,
    /// Inside a tunnel or an outage zone.
    Outage(OutageCause),
    /// Out again, reacquiring.
    Reacquiring,
}

/// A fix: the true position plus the error, ENU metres, with what the receiver reports.
#[derive(Debug, Clone, PartialEq)]
pub struct SimFix {
    pub east_m: f64,
    pub north_m: f64,
    pub up_m: f64,
    pub error_m: [f64; 3],
    pub dop: Dop,
    pub used_prns: Vec<u32>,
    pub speed_mps: f64,
    /// Course over ground, degrees clockwise from north.
    pub course_deg: f64,
    /// The receiver's own 1σ per axis (east, north, up), metres (it knows nothing of multipath).
    pub sigma_m: [f64; 3],
    pub multipath: bool,
    pub degraded: bool,
}

/// One 1 Hz epoch.
#[derive(Debug, Clone, PartialEq)]
pub struct GpsEpoch {
    pub t_s: f64,
    pub utc: DateTime<Utc>,
    pub true_enu_m: [f64; 3],
    pub state: ReceiverState,
    pub fix: Option<SimFix>,
    /// Satellites tracked (listed in GSV) with their SNR, dB-Hz.
    pub in_view: Vec<(SatView, f64)>,
}

/// One outage: inside the zone from `enter_t_s` to `exit_t_s` (exact crossings), first fix
/// at `first_fix_t_s` (the first epoch at or after `exit + delay`; `None` if the run ended).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct OutageInterval {
    pub cause: OutageCause,
    pub enter_t_s: f64,
    pub exit_t_s: Option<f64>,
    pub delay_s: f64,
    pub first_fix_t_s: Option<f64>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct GpsTrack {
    pub epochs: Vec<GpsEpoch>,
    pub outages: Vec<OutageInterval>,
}

impl GpsTrack {
    pub fn fixes(&self) -> usize {
        self.epochs.iter().filter(|e| e.fix.is_some()).count()
    }

    /// Horizontal errors `(east, north)` of the fixes, metres (fix minus truth).
    pub fn fix_errors_m(&self) -> Vec<[f64; 2]> {
        self.epochs
            .iter()
            .filter_map(|e| e.fix.as_ref().map(|f| [f.error_m[0], f.error_m[1]]))
            .collect()
    }

    /// Epochs without a fix (each stands for one second).
    pub fn outage_seconds(&self) -> f64 {
        self.epochs.iter().filter(|e| e.fix.is_none()).count() as f64
    }
}

/// The error process alone (bias, white noise, multipath), stepped once per second.
#[derive(Debug, Clone)]
pub struct ErrorProcess {
    cfg: GpsSection,
    rng: SplitMix64,
    bias_m: [f64; 3],
    /// Offset and end time of the current multipath jump.
    jump: Option<([f64; 2], f64)>,
}

impl ErrorProcess {
    pub fn new(cfg: GpsSection, seed: u64) -> Self {
        let mut rng = SplitMix64::new(seed, 0x6E55);
        let vf = cfg.vertical_factor;
        let bias_m = [
            rng.normal() * cfg.bias_sigma_m,
            rng.normal() * cfg.bias_sigma_m,
            rng.normal() * cfg.bias_sigma_m * vf,
        ];
        Self {
            cfg,
            rng,
            bias_m,
            jump: None,
        }
    }

    /// Advances the bias by `dt_s` and returns `(error ENU, multipath active)` at time `t_s`
    /// for a fix with DOP `d`, white-noise factor `f` and masked sky fraction `masked`.
    pub fn step(&mut self, t_s: f64, dt_s: f64, d: &Dop, f: f64, masked: f64) -> ([f64; 3], bool) {
        let c = self.cfg;
        let phi = (-dt_s / c.bias_tau_s).exp();
        let q = (1.0 - phi * phi).sqrt();
        for (k, b) in self.bias_m.iter_mut().enumerate() {
            let s = if k == 2 {
                c.bias_sigma_m * c.vertical_factor
            } else {
                c.bias_sigma_m
            };
            *b = phi * *b + q * s * self.rng.normal();
        }
        let w = [
            c.white_sigma_m * d.hdop / std::f64::consts::SQRT_2 * f * self.rng.normal(),
            c.white_sigma_m * d.hdop / std::f64::consts::SQRT_2 * f * self.rng.normal(),
            c.white_sigma_m * d.vdop * f * self.rng.normal(),
        ];
        if self.jump.is_some_and(|(_, end)| t_s >= end) {
            self.jump = None;
        }
        let rate = c.multipath_per_min / 60.0 * masked.clamp(0.0, 1.0);
        let u = self.rng.uniform();
        if self.jump.is_none() && u < 1.0 - (-rate * dt_s).exp() {
            let mag = self.rng.in_range(c.multipath_jump_m);
            let dir = self.rng.range(0.0, std::f64::consts::TAU);
            let end = t_s + self.rng.in_range(c.multipath_duration_s);
            self.jump = Some(([mag * dir.cos(), mag * dir.sin()], end));
        }
        let m = self.jump.map_or([0.0, 0.0], |(o, _)| o);
        let e = [
            self.bias_m[0] + w[0] + m[0],
            self.bias_m[1] + w[1] + m[1],
            self.bias_m[2] + w[2],
        ];
        (e, self.jump.is_some())
    }

    /// The receiver's 1σ per axis for HDOP/VDOP and factor `f`: `√(σ_b² + (σ_w·DOP·f)²/2)`.
    pub fn reported_sigma(&self, d: &Dop, f: f64) -> [f64; 3] {
        let c = self.cfg;
        let h = (c.bias_sigma_m.powi(2) + (c.white_sigma_m * d.hdop * f).powi(2) / 2.0).sqrt();
        let v = ((c.bias_sigma_m * c.vertical_factor).powi(2)
            + (c.white_sigma_m * d.vdop * f).powi(2))
        .sqrt();
        [h, h, v]
    }
}

/// The zone holding `p`, if any: tunnels first.
pub fn outage_at(city: &City, p: [f64; 2]) -> Option<OutageCause> {
    if city.tunnel_at(p).is_some() {
        Some(OutageCause::Tunnel)
    } else if city.outages.iter().any(|z| z.contains(p)) {
        Some(OutageCause::Zone)
    } else {
        None
    }
}

/// The instant in `(t0, t1]` where `inside(t)` flips from its value at `t0`, by bisection (1 ms).
fn crossing(route: &Route, city: &City, t0: f64, t1: f64) -> f64 {
    let inside = |t: f64| {
        let s = route.state(t);
        outage_at(city, [s.east_m, s.north_m]).is_some()
    };
    let start = inside(t0);
    let (mut a, mut b) = (t0, t1);
    while b - a > 1e-3 {
        let m = 0.5 * (a + b);
        if inside(m) == start {
            a = m;
        } else {
            b = m;
        }
    }
    b
}

/// Simulates the receiver for `duration_s` (epochs at whole seconds `0..=duration`).
pub fn simulate(sc: &Scenario, city: &City, route: &Route, duration_s: f64) -> GpsTrack {
    let cfg = sc.gps;
    let day = sc.scenario.drive_seed();
    let sky = Constellation::new(cfg.satellites, day);
    let mut err = ErrorProcess::new(cfg, day);
    let mut rng = SplitMix64::new(day, 0x0E7A);
    let antenna_m = route.camera_height_m;
    let mut epochs = Vec::new();
    let mut outages: Vec<OutageInterval> = Vec::new();
    let mut degraded_left = 0u32;
    let mut course_deg = 0.0;
    let n = duration_s.max(0.0).floor() as usize;
    for k in 0..=n {
        let t = k as f64;
        let st = route.state(t);
        let p = [st.east_m, st.north_m];
        let walls = city.buildings.walls_at(&city.grid, p);
        let sats = sky.at(t, |az| canyon_mask_deg(walls.as_ref(), antenna_m, az));
        let zone = outage_at(city, p);
        // Outage bookkeeping: enter, exit (exact), first fix after the delay.
        let open = outages.last().is_some_and(|o| o.first_fix_t_s.is_none());
        if let Some(cause) = zone {
            if open {
                if let Some(o) = outages.last_mut().filter(|o| o.exit_t_s.is_some()) {
                    o.exit_t_s = None;
                }
            } else {
                let enter = if k == 0 {
                    0.0
                } else {
                    crossing(route, city, t - 1.0, t)
                };
                let delay = rng.in_range(cfg.reacquisition_s);
                outages.push(OutageInterval {
                    cause,
                    enter_t_s: enter,
                    exit_t_s: None,
                    delay_s: delay,
                    first_fix_t_s: None,
                });
            }
        } else if let Some(o) = outages.last_mut().filter(|o| o.first_fix_t_s.is_none()) {
            if o.exit_t_s.is_none() {
                o.exit_t_s = Some(crossing(route, city, t - 1.0, t));
            }
        }
        let state = match (zone, outages.last()) {
            (Some(c), _) => ReceiverState::Outage(c),
            (None, Some(o)) if o.first_fix_t_s.is_none() => {
                if t >= o.exit_t_s.unwrap_or(f64::INFINITY) + o.delay_s {
                    degraded_left = cfg.degraded_fixes;
                    if let Some(o) = outages.last_mut() {
                        o.first_fix_t_s = Some(t);
                    }
                    ReceiverState::Fix
                } else {
                    ReceiverState::Reacquiring
                }
            }
            _ => ReceiverState::Fix,
        };
        // Used: satellites in line of sight; with fewer than 5, the strongest reflected ones
        // too (NLOS: they raise the multipath rate through the masked fraction).
        let mut used: Vec<SatView> = sats.iter().copied().filter(|s| s.los).collect();
        if used.len() < 5 {
            let mut nlos: Vec<SatView> = sats.iter().copied().filter(|s| !s.los).collect();
            nlos.sort_by(|a, b| b.el_deg.total_cmp(&a.el_deg));
            used.extend(nlos.into_iter().take(5 - used.len()));
        }
        let masked = 1.0 - sats.iter().filter(|s| s.los).count() as f64 / sats.len().max(1) as f64;
        let d = dop(&used).unwrap_or(Dop {
            pdop: 99.0,
            hdop: 99.0,
            vdop: 99.0,
        });
        let f = if degraded_left > 0 && cfg.degraded_fixes > 0 {
            1.0 + (cfg.degraded_factor - 1.0) * f64::from(degraded_left)
                / f64::from(cfg.degraded_fixes)
        } else {
            1.0
        };
        let (e, multipath) = err.step(t, 1.0, &d, f, masked);
        let speed = (st.speed_mps + cfg.speed_sigma_mps * rng.normal()).max(0.0);
        if st.speed_mps > 0.3 {
            let noise = (cfg.speed_sigma_mps / st.speed_mps.max(0.5)) * rng.normal();
            course_deg = (90.0 - (st.yaw_rad + noise).to_degrees()).rem_euclid(360.0);
        }
        let truth = [st.east_m, st.north_m, antenna_m];
        let fix = (state == ReceiverState::Fix).then(|| {
            let reported = Dop {
                pdop: d.pdop * f,
                hdop: d.hdop * f,
                vdop: d.vdop * f,
            };
            SimFix {
                east_m: truth[0] + e[0],
                north_m: truth[1] + e[1],
                up_m: truth[2] + e[2],
                error_m: e,
                dop: reported,
                used_prns: used.iter().map(|s| s.prn).collect(),
                speed_mps: speed,
                course_deg,
                sigma_m: err.reported_sigma(&d, f),
                multipath,
                degraded: f > 1.0,
            }
        });
        if fix.is_some() {
            degraded_left = degraded_left.saturating_sub(1);
        }
        let in_view = tracked(&sats, state, &mut rng);
        let utc = sc.scenario.utc_start + Duration::seconds(k as i64);
        epochs.push(GpsEpoch {
            t_s: t,
            utc,
            true_enu_m: truth,
            state,
            fix,
            in_view,
        });
    }
    GpsTrack { epochs, outages }
}

/// What GSV lists: nothing in a tunnel, at most 3 weak satellites in an outage zone, else every
/// satellite above the cut-off with SNR `25 + 20 sin e` dB-Hz in line of sight, `12 + 8 sin e`
/// reflected (±2 dB).
fn tracked(sats: &[SatView], state: ReceiverState, rng: &mut SplitMix64) -> Vec<(SatView, f64)> {
    let snr = |s: &SatView, rng: &mut SplitMix64| {
        let se = s.el_deg.to_radians().sin();
        let base = if s.los {
            25.0 + 20.0 * se
        } else {
            12.0 + 8.0 * se
        };
        (base + 2.0 * rng.normal()).clamp(5.0, 55.0).round()
    };
    match state {
        ReceiverState::Outage(OutageCause::Tunnel) => Vec::new(),
        ReceiverState::Outage(OutageCause::Zone) => {
            let mut v: Vec<SatView> = sats.to_vec();
            v.sort_by(|a, b| b.el_deg.total_cmp(&a.el_deg));
            v.into_iter()
                .take(3)
                .map(|s| (s, (snr(&s, rng) - 10.0).max(5.0)))
                .collect()
        }
        _ => sats.iter().map(|s| (*s, snr(s, rng))).collect(),
    }
}

#[cfg(test)]
mod tests;
