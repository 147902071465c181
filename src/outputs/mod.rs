//! Output sinks: the navigator's NMEA port, written without ever blocking the pipeline.
//!
//! Also how a navigator port path is opened: tty/pty raw at the baud, FIFO, or capture file.

pub mod nmea_port;
pub mod track_nmea;

pub use nmea_port::{Cycle, NmeaOutput, OutputCounters, OutputTarget};

use crate::serial::make_raw_tty;
use nix::fcntl::{fcntl, FcntlArg, OFlag};
use nix::sys::termios::BaudRate;
use std::fs::{self, File, OpenOptions};
use std::io::{self, IsTerminal, Write};
use std::os::fd::{AsFd, AsRawFd, BorrowedFd};
use std::os::unix::fs::{FileTypeExt, OpenOptionsExt};
use std::path::{Path, PathBuf};

/// Errors of the output sinks.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The configured baud rate is not one of [`crate::serial::ALLOWED_BAUDS`].
    #[error(
        "unsupported navigator baud rate {baud}: allowed are 4800, 9600, 19200, 38400, 57600, 115200"
    )]
    BadBaud { baud: u32 },
    /// The output path cannot be opened, for a reason that waiting will not fix (e.g. permissions).
    #[error("cannot open navigator output {path}: {source}")]
    Open {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A descriptor handed in as [`OutputTarget::Fd`] cannot be made non-blocking.
    #[error("cannot make the navigator output descriptor non-blocking: {0}")]
    Fd(#[source] std::io::Error),
    /// The writer thread could not be started.
    #[error("cannot spawn the NMEA writer thread: {0}")]
    Spawn(#[source] std::io::Error),
}

/// An open output.
pub(crate) enum Conn {
    /// Non-blocking tty, FIFO or descriptor; or a capture file (always writable).
    File(File),
    Stdout(io::Stdout),
}

impl Conn {
    pub(crate) fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        match self {
            Conn::File(f) => f.write(buf),
            Conn::Stdout(s) => {
                let mut lock = s.lock();
                let n = lock.write(buf)?;
                lock.flush()?;
                Ok(n)
            }
        }
    }

    pub(crate) fn fd(&self) -> BorrowedFd<'_> {
        match self {
            Conn::File(f) => f.as_fd(),
            Conn::Stdout(s) => s.as_fd(),
        }
    }
}

/// Opens a tty (raw, `speed`), a FIFO or a capture file, all writes non-blocking except the file.
pub(crate) fn open_path(path: &Path, speed: BaudRate) -> io::Result<File> {
    let meta = match fs::metadata(path) {
        Ok(m) => Some(m),
        Err(e) if e.kind() == io::ErrorKind::NotFound && path.starts_with("/dev") => return Err(e),
        Err(e) if e.kind() == io::ErrorKind::NotFound => None,
        Err(e) => return Err(e),
    };
    let ft = meta.map(|m| m.file_type());
    if ft.is_some_and(|t| t.is_char_device()) {
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .custom_flags((OFlag::O_NOCTTY | OFlag::O_NONBLOCK).bits())
            .open(path)?;
        if file.is_terminal() {
            make_raw_tty(&file, speed)?;
        }
        Ok(file)
    } else if ft.is_some_and(|t| t.is_fifo()) {
        let file = OpenOptions::new()
            .write(true)
            .custom_flags(OFlag::O_NONBLOCK.bits())
            .open(path)?;
        Ok(file)
    } else if ft.is_none() || ft.is_some_and(|t| t.is_file()) {
        OpenOptions::new().append(true).create(true).open(path)
    } else {
        Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "not a tty, FIFO or regular file",
        ))
    }
}

/// Errors that can clear by themselves: a device not yet present, a FIFO without a reader.
pub(crate) fn retryable(e: &io::Error) -> bool {
    use nix::libc;
    matches!(
        e.raw_os_error(),
        Some(
            libc::ENOENT
                | libc::ENXIO
                | libc::ENODEV
                | libc::EIO
                | libc::EBUSY
                | libc::EAGAIN
                | libc::EINTR
        )
    )
}

pub(crate) fn set_nonblocking(file: &File) -> io::Result<()> {
    let flags = OFlag::from_bits_truncate(fcntl(file.as_raw_fd(), FcntlArg::F_GETFL)?);
    fcntl(
        file.as_raw_fd(),
        FcntlArg::F_SETFL(flags | OFlag::O_NONBLOCK),
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::serial::ALLOWED_BAUDS;

    #[test]
    fn bad_baud_message_names_value_and_allowed_set() {
        let msg = OutputError::BadBaud { baud: 7 }.to_string();
        assert!(msg.contains(" 7:"), "{msg}");
        for b in ALLOWED_BAUDS {
            assert!(msg.contains(&b.to_string()), "{msg}");
        }
    }
}
