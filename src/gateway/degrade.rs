//! Which sources carry the output, sans I/O: the daemon's degradation, honestly flagged.
//!
//! | camera | GPS | mode | NMEA kind |
//! |---|---|---|---|
//! | alive | alive | `fused` | `fused` (GGA 1 / RMC A) |
//! | alive | lost | `vision` | `estimated` (GGA 6 / RMC E) |
//! | lost | alive | `gps` (pass-through) | `gps` |
//! | lost | lost, ≤ `predict_max_ms` since the last source | `predicting` (filter only) | `estimated` |
//! | lost | lost, longer | `none` | `none` (GGA 0 / RMC V) |
//!
//! A source is alive while its last sample is at most its timeout old (a camera frame, a
//! usable fix); GPS is lost at once when the receiver's epoch says it has no fix. Every change of mode is returned as a [`Transition`] with its reason, for the
//! log and the panel's snapshot.

use crate::nmea::FixKind;
use crate::time::Timestamp;

/// Timeouts, milliseconds.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct DegradeConfig {
    /// No frame for this long: the camera is lost (a 30 Hz camera sends one every 33 ms).
    pub camera_timeout_ms: i64,
    /// No usable fix for this long: GPS is lost (a 1 Hz receiver sends one every 1000 ms; the
    /// daemon's default, `gps.lost_after_ms`, is 1500).
    pub gps_timeout_ms: i64,
    /// With both lost, the filter's prediction is still reported (`estimated`) this long after
    /// the last source went; then `none`.
    pub predict_max_ms: i64,
}

impl Default for DegradeConfig {
    fn default() -> Self {
        Self {
            camera_timeout_ms: 500,
            gps_timeout_ms: 2500,
            predict_max_ms: 5000,
        }
    }
}

/// What carries the output.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    Fused,
    Vision,
    Gps,
    Predicting,
    None,
}

impl Mode {
    /// The NMEA fix kind the output reports in this mode.
    pub fn fix_kind(self) -> FixKind {
        match self {
            Mode::Fused => FixKind::Fused,
            Mode::Vision | Mode::Predicting => FixKind::Estimated,
            Mode::Gps => FixKind::Gps,
            Mode::None => FixKind::None,
        }
    }
}

/// A change of mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Transition {
    pub t_ns: i64,
    pub from: Mode,
    pub to: Mode,
    pub reason: &'static str,
}

/// The sources' liveness and the current mode.
#[derive(Debug, Clone)]
pub struct Degradation {
    cfg: DegradeConfig,
    mode: Mode,
    last_frame: Option<Timestamp>,
    last_fix: Option<Timestamp>,
    /// The receiver's latest epoch said it has no fix: GPS is lost at once, not after
    /// `gps_timeout_ms` (a tunnel entrance must not be reported as fused for 2.5 s).
    receiver_no_fix: bool,
}

impl Degradation {
    /// Starts in `none`: nothing has been heard yet.
    pub fn new(cfg: DegradeConfig) -> Self {
        Self {
            cfg,
            mode: Mode::None,
            last_frame: None,
            last_fix: None,
            receiver_no_fix: false,
        }
    }

    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// A camera frame arrived at `t`.
    pub fn on_frame(&mut self, t: Timestamp) {
        self.last_frame = Some(self.last_frame.map_or(t, |l| l.max(t)));
    }

    /// A usable GPS fix arrived at `t`.
    pub fn on_fix(&mut self, t: Timestamp) {
        self.last_fix = Some(self.last_fix.map_or(t, |l| l.max(t)));
        self.receiver_no_fix = false;
    }

    /// A receiver epoch without a usable fix arrived (GPS lost from now on).
    pub fn on_no_fix(&mut self) {
        self.receiver_no_fix = true;
    }

    /// The mode at `now` (see the module table); the transition if it changed.
    pub fn update(&mut self, now: Timestamp) -> Option<Transition> {
        let age_ms = |t: Option<Timestamp>| t.map(|t| now.since_ns(t) / 1_000_000);
        let alive =
            |t: Option<Timestamp>, timeout_ms: i64| age_ms(t).is_some_and(|a| a <= timeout_ms);
        let camera = alive(self.last_frame, self.cfg.camera_timeout_ms);
        let gps = alive(self.last_fix, self.cfg.gps_timeout_ms) && !self.receiver_no_fix;
        let (mode, reason) = match (camera, gps) {
            (true, true) => (Mode::Fused, "camera and GPS alive"),
            (true, false) if self.last_fix.is_none() => (
                Mode::Vision,
                "no GPS fix yet: vision alone (on the globe once fixes align it)",
            ),
            (true, false) => (Mode::Vision, "GPS lost: vision carries the estimate"),
            (false, true) if self.last_frame.is_none() => {
                (Mode::Gps, "no camera frame yet: GPS passes through")
            }
            (false, true) => (Mode::Gps, "camera lost: GPS passes through"),
            (false, false) => {
                // Since the later of the two sources went quiet (each past its own timeout).
                let gone = [
                    self.last_frame
                        .map(|t| t.0 + self.cfg.camera_timeout_ms * 1_000_000),
                    self.last_fix
                        .map(|t| t.0 + self.cfg.gps_timeout_ms * 1_000_000),
                ]
                .into_iter()
                .flatten()
                .max();
                match gone {
                    Some(g) if (now.0 - g) / 1_000_000 <= self.cfg.predict_max_ms => {
                        (Mode::Predicting, "camera and GPS lost: the filter predicts")
                    }
                    Some(_) => (Mode::None, "camera and GPS lost past the prediction limit"),
                    None => (Mode::None, "no source heard yet"),
                }
            }
        };
        if mode == self.mode {
            return None;
        }
        let t = Transition {
            t_ns: now.0,
            from: self.mode,
            to: mode,
            reason,
        };
        self.mode = mode;
        Some(t)
    }
}

#[cfg(test)]
mod tests;
