//! Sensor byte sources: the GPS receiver's serial port (or a pty, FIFO or log file) with reconnect.
//!
//! Also the serial-port helpers (allowed baud rates, raw 8N1 termios) shared with [`crate::outputs`].

pub mod camera;
pub mod dataset;
pub mod gps_serial;
pub mod sim_camera;
pub mod sim_writer;
pub mod v4l2;

pub use gps_serial::{spawn_gps_reader, Chunk, GpsInputSpec, SourceEvent, SourceKind};

use nix::sys::termios::{self, BaudRate, ControlFlags, SetArg};
use std::os::fd::AsFd;
use std::path::PathBuf;

/// Baud rates accepted for GPS receivers and the navigator port.
pub const ALLOWED_BAUDS: [u32; 6] = [4800, 9600, 19200, 38400, 57600, 115200];

/// Errors of the sensor sources.
#[derive(Debug, thiserror::Error)]
pub enum SensorError {
    /// The configured baud rate is not one of [`ALLOWED_BAUDS`].
    #[error(
        "unsupported GPS baud rate {baud}: allowed are 4800, 9600, 19200, 38400, 57600, 115200"
    )]
    BadBaud { baud: u32 },
    /// The reader thread could not be started.
    #[error("cannot spawn the GPS reader thread for {path}: {source}")]
    Spawn {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// The termios speed for `baud`, or `None` if it is not in [`ALLOWED_BAUDS`].
pub fn baud_rate(baud: u32) -> Option<BaudRate> {
    Some(match baud {
        4800 => BaudRate::B4800,
        9600 => BaudRate::B9600,
        19200 => BaudRate::B19200,
        38400 => BaudRate::B38400,
        57600 => BaudRate::B57600,
        115200 => BaudRate::B115200,
        _ => return None,
    })
}

/// Puts the tty `fd` in raw 8N1 mode at `speed`, ignoring modem lines (CLOCAL) with the receiver on.
pub(crate) fn make_raw_tty(fd: impl AsFd, speed: BaudRate) -> nix::Result<()> {
    let fd = fd.as_fd();
    let mut t = termios::tcgetattr(fd)?;
    termios::cfmakeraw(&mut t);
    termios::cfsetspeed(&mut t, speed)?;
    t.control_flags |= ControlFlags::CLOCAL | ControlFlags::CREAD;
    t.control_flags &= !(ControlFlags::CSTOPB | ControlFlags::PARENB | ControlFlags::CRTSCTS);
    termios::tcsetattr(fd, SetArg::TCSANOW, &t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_allowed_baud_maps_and_others_do_not() {
        for b in ALLOWED_BAUDS {
            assert!(baud_rate(b).is_some(), "{b}");
        }
        for b in [0, 300, 1200, 2400, 14400, 230400, 460800] {
            assert!(baud_rate(b).is_none(), "{b}");
        }
    }

    #[test]
    fn bad_baud_message_names_value_and_allowed_set() {
        let msg = SensorError::BadBaud { baud: 1234 }.to_string();
        assert!(msg.contains("1234"), "{msg}");
        for b in ALLOWED_BAUDS {
            assert!(msg.contains(&b.to_string()), "{msg}");
        }
    }
}
