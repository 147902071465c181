//! The camera capture thread: frames from a [`FrameSource`] at their times, into a bounded
//! queue that drops the oldest frame under backlog (a late frame is worth less than the next
//! one; GPS fixes travel on another channel and are never dropped).
//!
//! Time: frame `k` of dataset time `t_k` is due at `start + t_k / speed` and stamped with that
//! monotonic time (a recorded dataset is played at its own pace; a live-rendered scenario
//! picks the frame of the moment, see [`super::sim_camera`]). A gap in the dataset's times is
//! a camera stall.

use super::{FrameSource, StereoFrame};
use crate::time::Timestamp;
use crate::vision::GrayImage;
use crossbeam_channel::{Receiver, Sender, TrySendError};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Nice steps below the real-time path (see [`crate::time::lower_thread_priority`]).
pub const CAMERA_NICE: i32 = 5;

/// One captured stereo pair.
#[derive(Debug, Clone)]
pub struct CameraFrame {
    /// Monotonic capture time.
    pub t: Timestamp,
    pub index: u64,
    pub left: GrayImage,
    pub right: GrayImage,
}

/// Counters of the capture thread.
#[derive(Debug, Default)]
pub struct CameraCounters {
    pub frames: AtomicU64,
    /// Dropped from the queue because the SLAM lagged.
    pub dropped: AtomicU64,
    /// Frames the source could not read (counted and skipped).
    pub bad: AtomicU64,
    /// The source has no more frames.
    pub ended: AtomicBool,
}

/// The pacing of a capture: dataset time 0 (or the first frame's time, with
/// `from_first_frame`) is `start`, played `speed` times faster than real.
#[derive(Debug, Clone, Copy)]
pub struct Pacing {
    pub start: Instant,
    pub start_t: Timestamp,
    pub speed: f64,
    /// A recorded dataset may start late in its drive: its first frame is due at once.
    pub from_first_frame: bool,
    /// A live camera: frames carry their own capture times and are never held back.
    pub live: bool,
}

impl Pacing {
    /// Dataset time 0 now.
    pub fn now(speed: f64) -> Self {
        Self {
            start: Instant::now(),
            start_t: Timestamp::now(),
            speed,
            from_first_frame: false,
            live: false,
        }
    }

    /// A live camera's frames, stamped by its driver on our clock.
    pub fn live() -> Self {
        Self {
            live: true,
            ..Self::now(1.0)
        }
    }

    /// The first frame now, whatever its dataset time.
    pub fn first_frame_now(speed: f64) -> Self {
        Self {
            from_first_frame: true,
            ..Self::now(speed)
        }
    }

    /// When dataset time `t_s` is due.
    pub fn due(&self, t_s: f64) -> (Instant, Timestamp) {
        let wall_s = (t_s / self.speed).max(0.0);
        (
            self.start + Duration::from_secs_f64(wall_s),
            self.start_t.add_ns((wall_s * 1e9) as i64),
        )
    }

    /// Dataset seconds at `t`.
    pub fn dataset_s(&self, t: Timestamp) -> f64 {
        t.since_ns(self.start_t) as f64 * 1e-9 * self.speed
    }
}

/// Pushes `item` into `tx`, dropping the oldest queued item (through `rx`, the queue's own
/// receiver) while the queue is full; returns how many were dropped, `None` once the consumer
/// is gone.
pub fn push_drop_oldest<T>(tx: &Sender<T>, rx: &Receiver<T>, mut item: T) -> Option<u64> {
    let mut dropped = 0;
    loop {
        match tx.try_send(item) {
            Ok(()) => return Some(dropped),
            Err(TrySendError::Full(back)) => {
                item = back;
                if rx.try_recv().is_ok() {
                    dropped += 1;
                }
            }
            Err(TrySendError::Disconnected(_)) => return None,
        }
    }
}

/// Starts the `navgate-camera` thread: reads `source` until it ends or `stop` is set.
pub fn spawn_camera(
    mut source: Box<dyn FrameSource>,
    pacing: Pacing,
    queue: usize,
    stop: Arc<AtomicBool>,
    counters: Arc<CameraCounters>,
) -> std::io::Result<(std::thread::JoinHandle<()>, Receiver<CameraFrame>)> {
    let (tx, rx) = crossbeam_channel::bounded(queue.max(1));
    let own_rx = rx.clone();
    let handle = std::thread::Builder::new()
        .name("navgate-camera".into())
        .spawn(move || {
            crate::time::lower_thread_priority(CAMERA_NICE);
            let mut origin_s: Option<f64> = None;
            while !stop.load(Ordering::Relaxed) {
                let Some(next) = source.next_frame() else {
                    break;
                };
                let StereoFrame {
                    index,
                    t,
                    left,
                    right,
                } = match next {
                    Ok(f) => f,
                    Err(e) => {
                        counters.bad.fetch_add(1, Ordering::Relaxed);
                        tracing::warn!("camera frame skipped: {e}");
                        continue;
                    }
                };
                let t_s = t.as_secs_f64();
                let origin = match pacing.from_first_frame {
                    true => *origin_s.get_or_insert(t_s),
                    false => 0.0,
                };
                let (due, stamp) = match pacing.live {
                    true => (Instant::now(), t),
                    false => pacing.due(t_s - origin),
                };
                while !stop.load(Ordering::Relaxed) {
                    let now = Instant::now();
                    if now >= due {
                        break;
                    }
                    std::thread::sleep((due - now).min(Duration::from_millis(50)));
                }
                let frame = CameraFrame {
                    t: stamp,
                    index,
                    left,
                    right,
                };
                counters.frames.fetch_add(1, Ordering::Relaxed);
                match push_drop_oldest(&tx, &own_rx, frame) {
                    Some(d) => {
                        counters.dropped.fetch_add(d, Ordering::Relaxed);
                    }
                    None => break,
                }
            }
            counters.ended.store(true, Ordering::Relaxed);
        })?;
    Ok((handle, rx))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_queue_drops_its_oldest() {
        let (tx, rx) = crossbeam_channel::bounded(2);
        assert_eq!(push_drop_oldest(&tx, &rx, 1), Some(0));
        assert_eq!(push_drop_oldest(&tx, &rx, 2), Some(0));
        assert_eq!(push_drop_oldest(&tx, &rx, 3), Some(1));
        assert_eq!(rx.try_iter().collect::<Vec<_>>(), vec![2, 3]);
    }

    #[test]
    fn pacing_maps_dataset_time_both_ways() {
        let p = Pacing::now(2.0);
        let (_, t) = p.due(10.0);
        assert_eq!(t.since_ns(p.start_t), 5_000_000_000);
        assert!((p.dataset_s(t) - 10.0).abs() < 1e-9);
    }
}
