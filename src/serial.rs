//! Serial-port helpers of the edge, shared by the GPS input ([`crate::sensors::gps_serial`]) and
//! the navigator port ([`crate::outputs`]): the allowed baud rates and raw 8N1 termios.

use nix::sys::termios::{self, BaudRate, ControlFlags, SetArg};
use std::os::fd::AsFd;

/// Baud rates accepted for GPS receivers and the navigator port.
pub const ALLOWED_BAUDS: [u32; 6] = [4800, 9600, 19200, 38400, 57600, 115200];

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
}
