//! Sensor sources: the GPS receiver's serial port (or a pty, FIFO or log file) with reconnect,
//! and the stereo frames behind [`FrameSource`] (recorded datasets, the live simulator camera,
//! V4L2) with the camera capture thread; also the simulator's dataset writer.
//!
//! The serial-port helpers (allowed baud rates, raw 8N1 termios) are [`crate::serial`]'s, shared
//! with [`crate::outputs`].

pub mod camera;
pub mod dataset;
pub mod frame_source;
pub mod gps_serial;
pub mod sim_camera;
pub mod sim_writer;
pub mod v4l2;

pub use frame_source::{FrameSource, StereoFrame};
pub use gps_serial::{spawn_gps_reader, Chunk, GpsInputSpec, SourceEvent, SourceKind};

use std::path::PathBuf;

/// Errors of the sensor sources.
#[derive(Debug, thiserror::Error)]
pub enum SensorError {
    /// The configured baud rate is not one of [`crate::serial::ALLOWED_BAUDS`].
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::serial::ALLOWED_BAUDS;

    #[test]
    fn bad_baud_message_names_value_and_allowed_set() {
        let msg = SensorError::BadBaud { baud: 1234 }.to_string();
        assert!(msg.contains("1234"), "{msg}");
        for b in ALLOWED_BAUDS {
            assert!(msg.contains(&b.to_string()), "{msg}");
        }
    }
}
