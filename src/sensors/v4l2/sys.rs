//! `#[repr(C)]` copies of the `<linux/videodev2.h>` structures the capture uses, their
//! constants and ioctls; sizes checked at compile time against the header's (104, 208, 20 and
//! 88 bytes on 64-bit Linux), request codes and offsets in the tests.

pub(super) const BUF_TYPE_VIDEO_CAPTURE: u32 = 1;
pub(super) const MEMORY_MMAP: u32 = 1;
pub(super) const FIELD_NONE: u32 = 1;
pub(super) const CAP_VIDEO_CAPTURE: u32 = 0x1;
pub(super) const CAP_STREAMING: u32 = 0x0400_0000;
pub(super) const CAP_DEVICE_CAPS: u32 = 0x8000_0000;
pub(super) const BUF_FLAG_TIMESTAMP_MASK: u32 = 0xe000;
pub(super) const BUF_FLAG_TIMESTAMP_MONOTONIC: u32 = 0x2000;
pub const PIX_FMT_GREY: u32 = u32::from_le_bytes(*b"GREY");
pub const PIX_FMT_YUYV: u32 = u32::from_le_bytes(*b"YUYV");

#[repr(C)]
#[derive(Clone, Copy)]
pub(super) struct Capability {
    pub(super) driver: [u8; 16],
    pub(super) card: [u8; 32],
    pub(super) bus_info: [u8; 32],
    pub(super) version: u32,
    pub(super) capabilities: u32,
    pub(super) device_caps: u32,
    pub(super) reserved: [u32; 3],
}

#[repr(C)]
#[derive(Clone, Copy)]
pub(super) struct PixFormat {
    pub(super) width: u32,
    pub(super) height: u32,
    pub(super) pixelformat: u32,
    pub(super) field: u32,
    pub(super) bytesperline: u32,
    pub(super) sizeimage: u32,
    pub(super) colorspace: u32,
    pub(super) priv_: u32,
    pub(super) flags: u32,
    pub(super) ycbcr_enc: u32,
    pub(super) quantization: u32,
    pub(super) xfer_func: u32,
}

#[repr(C)]
#[derive(Clone, Copy)]
pub(super) union FormatUnion {
    pub(super) pix: PixFormat,
    pub(super) raw: [u64; 25],
}

#[repr(C)]
pub(super) struct Format {
    pub(super) type_: u32,
    pub(super) fmt: FormatUnion,
}

#[repr(C)]
pub(super) struct RequestBuffers {
    pub(super) count: u32,
    pub(super) type_: u32,
    pub(super) memory: u32,
    pub(super) capabilities: u32,
    pub(super) flags: u8,
    pub(super) reserved: [u8; 3],
}

#[repr(C)]
#[derive(Clone, Copy)]
pub(super) struct Timeval {
    pub(super) sec: i64,
    pub(super) usec: i64,
}

#[repr(C)]
#[derive(Clone, Copy)]
pub(super) struct Timecode {
    pub(super) type_: u32,
    pub(super) flags: u32,
    pub(super) frames: u8,
    pub(super) seconds: u8,
    pub(super) minutes: u8,
    pub(super) hours: u8,
    pub(super) userbits: [u8; 4],
}

#[repr(C)]
#[derive(Clone, Copy)]
pub(super) struct Buffer {
    pub(super) index: u32,
    pub(super) type_: u32,
    pub(super) bytesused: u32,
    pub(super) flags: u32,
    pub(super) field: u32,
    pub(super) timestamp: Timeval,
    pub(super) timecode: Timecode,
    pub(super) sequence: u32,
    pub(super) memory: u32,
    /// The union `m`: for MMAP, `offset` in its low 32 bits.
    pub(super) m: u64,
    pub(super) length: u32,
    pub(super) reserved2: u32,
    pub(super) request_fd: u32,
}

const _: () = assert!(std::mem::size_of::<Capability>() == 104);
const _: () = assert!(std::mem::size_of::<Format>() == 208);
const _: () = assert!(std::mem::size_of::<RequestBuffers>() == 20);
const _: () = assert!(std::mem::size_of::<Buffer>() == 88);

nix::ioctl_read!(
    /// See `<linux/videodev2.h>`.
    vidioc_querycap, b'V', 0, Capability);
nix::ioctl_readwrite!(
    /// See `<linux/videodev2.h>`.
    vidioc_s_fmt, b'V', 5, Format);
nix::ioctl_readwrite!(
    /// See `<linux/videodev2.h>`.
    vidioc_reqbufs, b'V', 8, RequestBuffers);
nix::ioctl_readwrite!(
    /// See `<linux/videodev2.h>`.
    vidioc_querybuf, b'V', 9, Buffer);
nix::ioctl_readwrite!(
    /// See `<linux/videodev2.h>`.
    vidioc_qbuf, b'V', 15, Buffer);
nix::ioctl_readwrite!(
    /// See `<linux/videodev2.h>`.
    vidioc_dqbuf, b'V', 17, Buffer);
nix::ioctl_write_ptr!(
    /// See `<linux/videodev2.h>`.
    vidioc_streamon, b'V', 18, i32);
nix::ioctl_write_ptr!(
    /// See `<linux/videodev2.h>`.
    vidioc_streamoff, b'V', 19, i32);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn request_codes_are_the_headers() {
        // <linux/videodev2.h> on x86-64 / aarch64, printed by a C program on this machine.
        use nix::{request_code_read, request_code_readwrite, request_code_write};
        use std::mem::size_of;
        assert_eq!(
            request_code_read!(b'V', 0, size_of::<Capability>()) as u64,
            0x8068_5600
        );
        assert_eq!(
            request_code_readwrite!(b'V', 5, size_of::<Format>()) as u64,
            0xc0d0_5605
        );
        assert_eq!(
            request_code_readwrite!(b'V', 8, size_of::<RequestBuffers>()) as u64,
            0xc014_5608
        );
        assert_eq!(
            request_code_readwrite!(b'V', 9, size_of::<Buffer>()) as u64,
            0xc058_5609
        );
        assert_eq!(
            request_code_readwrite!(b'V', 15, size_of::<Buffer>()) as u64,
            0xc058_560f
        );
        assert_eq!(
            request_code_readwrite!(b'V', 17, size_of::<Buffer>()) as u64,
            0xc058_5611
        );
        assert_eq!(
            request_code_write!(b'V', 18, size_of::<i32>()) as u64,
            0x4004_5612
        );
        assert_eq!((PIX_FMT_GREY, PIX_FMT_YUYV), (0x5945_5247, 0x5659_5559));
        assert_eq!(std::mem::offset_of!(Buffer, timestamp), 24);
        assert_eq!(std::mem::offset_of!(Buffer, m), 64);
        assert_eq!(std::mem::offset_of!(Buffer, length), 72);
        assert_eq!(std::mem::offset_of!(Format, fmt), 8);
    }
}
