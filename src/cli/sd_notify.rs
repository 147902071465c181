//! The systemd service protocol at the daemon's edge (`Type=notify`, `WatchdogSec=`): datagrams
//! `READY=1`, `WATCHDOG=1`, `STATUS=…`, `STOPPING=1` to `$NOTIFY_SOCKET` (a path, or `@name` in
//! the abstract namespace), as sd_notify(3) describes. Without `$NOTIFY_SOCKET` (not under
//! systemd) every call does nothing.
//!
//! The watchdog is pinged by the health thread only while the pipeline's core loop is alive
//! (its heartbeat is younger than the watchdog period): a stalled core stops the pings and
//! systemd restarts the service.

use std::os::unix::net::UnixDatagram;
use std::sync::atomic::{AtomicBool, AtomicI64, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// A connection to the service manager, if there is one.
pub struct Notifier {
    socket: Option<(UnixDatagram, String)>,
    /// `$WATCHDOG_USEC` when it is for this process (`$WATCHDOG_PID` unset or ours).
    pub watchdog: Option<Duration>,
}

impl Notifier {
    pub fn from_env() -> Self {
        let socket = std::env::var("NOTIFY_SOCKET")
            .ok()
            .filter(|s| !s.is_empty())
            .and_then(|path| UnixDatagram::unbound().ok().map(|s| (s, path)));
        let ours = std::env::var("WATCHDOG_PID")
            .ok()
            .and_then(|p| p.parse::<u32>().ok())
            .is_none_or(|p| p == std::process::id());
        let watchdog = std::env::var("WATCHDOG_USEC")
            .ok()
            .and_then(|u| u.parse::<u64>().ok())
            .filter(|&u| u > 0 && ours)
            .map(Duration::from_micros);
        Self { socket, watchdog }
    }

    /// Sends `state` (newline-separated `KEY=VALUE`); errors are logged, never fatal.
    pub fn notify(&self, state: &str) {
        let Some((socket, path)) = &self.socket else {
            return;
        };
        let sent = match path.strip_prefix('@') {
            Some(name) => abstract_send(socket, name, state.as_bytes()),
            None => socket.send_to(state.as_bytes(), path).map(|_| ()),
        };
        if let Err(e) = sent {
            tracing::warn!(%path, error = %e, "sd_notify failed");
        }
    }
}

#[cfg(target_os = "linux")]
fn abstract_send(socket: &UnixDatagram, name: &str, bytes: &[u8]) -> std::io::Result<()> {
    use std::os::linux::net::SocketAddrExt;
    let addr = std::os::unix::net::SocketAddr::from_abstract_name(name.as_bytes())?;
    socket.send_to_addr(bytes, &addr).map(|_| ())
}

#[cfg(not(target_os = "linux"))]
fn abstract_send(_: &UnixDatagram, _: &str, _: &[u8]) -> std::io::Result<()> {
    Err(std::io::Error::other("abstract sockets are Linux only"))
}

/// Runs the health loop until `stop`: `READY=1` once the core's heartbeat (monotonic ns of its
/// last loop, 0 before the first) is set, then `WATCHDOG=1` every half period while the
/// heartbeat is younger than the period.
pub fn spawn_health(
    notifier: Notifier,
    heartbeat: Arc<AtomicI64>,
    stop: Arc<AtomicBool>,
) -> std::io::Result<std::thread::JoinHandle<Notifier>> {
    std::thread::Builder::new()
        .name("navgate-health".into())
        .spawn(move || {
            let period = notifier.watchdog;
            let step = period.map_or(Duration::from_millis(200), |p| {
                (p / 2).min(Duration::from_secs(1))
            });
            let mut ready = false;
            while !stop.load(Ordering::Relaxed) {
                let beat = heartbeat.load(Ordering::Relaxed);
                if beat > 0 {
                    if !ready {
                        notifier.notify("READY=1\nSTATUS=running");
                        ready = true;
                    }
                    let age_ns = crate::time::Timestamp::now().0 - beat;
                    if period.is_some_and(|p| age_ns < p.as_nanos() as i64) {
                        notifier.notify("WATCHDOG=1");
                    }
                }
                std::thread::sleep(step);
            }
            notifier
        })
}
