//! Live stereo capture from V4L2 (`camera.source = "v4l2"`): two `/dev/videoN` (left, right)
//! or one side-by-side device, memory-mapped streaming, GREY or YUYV frames converted to grey,
//! the two cameras paired by their driver timestamps within `camera.max_skew_ms`
//! ([`crate::camera::stereo_capture`]); the rig calibration comes from `camera.rig`.
//!
//! The ioctls are made directly (no bindgen) on the `#[repr(C)]` copies of
//! `<linux/videodev2.h>` in `v4l2/sys.rs`.

use super::dataset::DatasetError;
use super::{FrameSource, StereoFrame};
use crate::camera::stereo_capture::{split_side_by_side, yuyv_to_gray, StereoPairer};
use crate::camera::StereoRig;
use crate::time::Timestamp;
use crate::vision::GrayImage;
use nix::poll::{poll, PollFd, PollFlags, PollTimeout};
use std::os::fd::{AsFd, AsRawFd, OwnedFd};
use std::path::{Path, PathBuf};
use std::ptr::NonNull;

/// Buffers per device (one being filled, one being read, two queued).
const BUFFERS: u32 = 4;
/// A device silent this long is reported (the camera thread sees an error, the daemon a lost
/// camera).
const FRAME_TIMEOUT_MS: u16 = 1000;

mod sys;
use sys::*;
pub use sys::{PIX_FMT_GREY, PIX_FMT_YUYV};

#[derive(Debug, thiserror::Error)]
pub enum V4l2Error {
    #[error("{path}: cannot open")]
    Open {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: not a V4L2 device ({errno})")]
    NotV4l2 { path: PathBuf, errno: nix::Error },
    #[error("{path}: {card} is not a streaming video capture device")]
    NotCapture { path: PathBuf, card: String },
    #[error("{path}: {what}: {errno}")]
    Ioctl {
        path: PathBuf,
        what: &'static str,
        errno: nix::Error,
    },
    #[error("{path}: the driver gives {got}, the rig needs {want} (GREY or YUYV)")]
    Format {
        path: PathBuf,
        got: String,
        want: String,
    },
    #[error("{path}: no frame for {FRAME_TIMEOUT_MS} ms")]
    Timeout { path: PathBuf },
}

/// One mapped driver buffer.
struct Mapped {
    ptr: NonNull<std::ffi::c_void>,
    len: usize,
}

/// One streaming capture device.
pub struct V4l2Device {
    path: PathBuf,
    fd: OwnedFd,
    buffers: Vec<Mapped>,
    width: u32,
    height: u32,
    pixelformat: u32,
    bytes_per_line: usize,
    /// `Timestamp::now() − CLOCK_MONOTONIC`, ns: driver timestamps onto our clock.
    clock_offset_ns: i64,
}

// SAFETY: the mapped buffers belong to this device alone and are only touched through `&mut
// self`; moving the device to the camera thread moves them with it.
unsafe impl Send for V4l2Device {}

fn fourcc(v: u32) -> String {
    String::from_utf8_lossy(&v.to_le_bytes()).into_owned()
}

fn monotonic_ns() -> i64 {
    nix::time::clock_gettime(nix::time::ClockId::CLOCK_MONOTONIC)
        .map(|t| t.tv_sec() * 1_000_000_000 + t.tv_nsec())
        .unwrap_or(0)
}

impl V4l2Device {
    /// Opens `path` for `width × height` grey frames (GREY, else YUYV converted).
    pub fn open(path: &Path, width: u32, height: u32) -> Result<Self, V4l2Error> {
        use std::os::unix::fs::OpenOptionsExt;
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .custom_flags(nix::libc::O_NONBLOCK)
            .open(path)
            .map_err(|source| V4l2Error::Open {
                path: path.to_path_buf(),
                source,
            })?;
        let fd = OwnedFd::from(file);
        let raw = fd.as_raw_fd();
        let path_buf = path.to_path_buf();
        let ioctl_err = |what: &'static str| {
            let path = path_buf.clone();
            move |errno| V4l2Error::Ioctl { path, what, errno }
        };
        // SAFETY (all ioctls below): `raw` is an open descriptor we own and each argument is a
        // properly sized, initialised `#[repr(C)]` value the kernel reads or writes in place.
        let mut cap: Capability = unsafe { std::mem::zeroed() };
        unsafe { vidioc_querycap(raw, &mut cap) }.map_err(|errno| V4l2Error::NotV4l2 {
            path: path.to_path_buf(),
            errno,
        })?;
        let caps = if cap.capabilities & CAP_DEVICE_CAPS != 0 {
            cap.device_caps
        } else {
            cap.capabilities
        };
        if caps & CAP_VIDEO_CAPTURE == 0 || caps & CAP_STREAMING == 0 {
            let end = cap
                .card
                .iter()
                .position(|&b| b == 0)
                .unwrap_or(cap.card.len());
            return Err(V4l2Error::NotCapture {
                path: path.to_path_buf(),
                card: String::from_utf8_lossy(&cap.card[..end]).into_owned(),
            });
        }
        let mut pix = None;
        for want in [PIX_FMT_GREY, PIX_FMT_YUYV] {
            let mut f = Format {
                type_: BUF_TYPE_VIDEO_CAPTURE,
                fmt: FormatUnion { raw: [0; 25] },
            };
            f.fmt.pix = PixFormat {
                width,
                height,
                pixelformat: want,
                field: FIELD_NONE,
                ..unsafe { std::mem::zeroed() }
            };
            unsafe { vidioc_s_fmt(raw, &mut f) }.map_err(ioctl_err("VIDIOC_S_FMT"))?;
            // SAFETY: the driver filled the `pix` member for a capture buffer type.
            let got = unsafe { f.fmt.pix };
            if got.pixelformat == want && got.width == width && got.height == height {
                pix = Some(got);
                break;
            }
            pix.get_or_insert(got);
        }
        let pix = pix.filter(|p| {
            [PIX_FMT_GREY, PIX_FMT_YUYV].contains(&p.pixelformat)
                && p.width == width
                && p.height == height
        });
        let Some(pix) = pix else {
            return Err(V4l2Error::Format {
                path: path.to_path_buf(),
                got: "another size or pixel format".into(),
                want: format!("{width}x{height}"),
            });
        };
        let mut req = RequestBuffers {
            count: BUFFERS,
            type_: BUF_TYPE_VIDEO_CAPTURE,
            memory: MEMORY_MMAP,
            capabilities: 0,
            flags: 0,
            reserved: [0; 3],
        };
        unsafe { vidioc_reqbufs(raw, &mut req) }.map_err(ioctl_err("VIDIOC_REQBUFS"))?;
        let mut dev = Self {
            path: path.to_path_buf(),
            fd,
            buffers: Vec::new(),
            width,
            height,
            pixelformat: pix.pixelformat,
            bytes_per_line: pix.bytesperline as usize,
            clock_offset_ns: Timestamp::now().0 - monotonic_ns(),
        };
        for index in 0..req.count {
            let mut b = dev.empty_buffer(index);
            unsafe { vidioc_querybuf(raw, &mut b) }.map_err(ioctl_err("VIDIOC_QUERYBUF"))?;
            let len = std::num::NonZeroUsize::new(b.length as usize).ok_or(V4l2Error::Ioctl {
                path: path.to_path_buf(),
                what: "VIDIOC_QUERYBUF (empty buffer)",
                errno: nix::Error::EINVAL,
            })?;
            // SAFETY: maps the driver's buffer `index` at the offset it gave, shared and
            // read-only for us; unmapped in `Drop`.
            let ptr = unsafe {
                nix::sys::mman::mmap(
                    None,
                    len,
                    nix::sys::mman::ProtFlags::PROT_READ,
                    nix::sys::mman::MapFlags::MAP_SHARED,
                    dev.fd.as_fd(),
                    (b.m & 0xffff_ffff) as nix::libc::off_t,
                )
            }
            .map_err(ioctl_err("mmap"))?;
            dev.buffers.push(Mapped {
                ptr,
                len: len.get(),
            });
            unsafe { vidioc_qbuf(raw, &mut b) }.map_err(ioctl_err("VIDIOC_QBUF"))?;
        }
        let t = BUF_TYPE_VIDEO_CAPTURE as i32;
        unsafe { vidioc_streamon(raw, &t) }.map_err(ioctl_err("VIDIOC_STREAMON"))?;
        Ok(dev)
    }

    fn empty_buffer(&self, index: u32) -> Buffer {
        // SAFETY: `Buffer` is plain integers; all-zero is a valid value.
        let mut b: Buffer = unsafe { std::mem::zeroed() };
        b.index = index;
        b.type_ = BUF_TYPE_VIDEO_CAPTURE;
        b.memory = MEMORY_MMAP;
        b
    }

    /// The next frame (waits up to `FRAME_TIMEOUT_MS`, 1 s): grey image and capture time.
    pub fn capture(&mut self) -> Result<(Timestamp, GrayImage), V4l2Error> {
        let mut fds = [PollFd::new(self.fd.as_fd(), PollFlags::POLLIN)];
        match poll(&mut fds, PollTimeout::from(FRAME_TIMEOUT_MS)) {
            Ok(0) => {
                return Err(V4l2Error::Timeout {
                    path: self.path.clone(),
                })
            }
            Ok(_) => {}
            Err(errno) => {
                return Err(V4l2Error::Ioctl {
                    path: self.path.clone(),
                    what: "poll",
                    errno,
                })
            }
        }
        let raw = self.fd.as_raw_fd();
        let mut b = self.empty_buffer(0);
        // SAFETY: as in `open`.
        unsafe { vidioc_dqbuf(raw, &mut b) }.map_err(|errno| V4l2Error::Ioctl {
            path: self.path.clone(),
            what: "VIDIOC_DQBUF",
            errno,
        })?;
        let t = if b.flags & BUF_FLAG_TIMESTAMP_MASK == BUF_FLAG_TIMESTAMP_MONOTONIC {
            Timestamp(
                b.timestamp.sec * 1_000_000_000 + b.timestamp.usec * 1000 + self.clock_offset_ns,
            )
        } else {
            Timestamp::now()
        };
        let image = self.buffers.get(b.index as usize).and_then(|m| {
            let used = (b.bytesused as usize).min(m.len);
            // SAFETY: the driver has handed buffer `b.index` back to us (dequeued) and will not
            // write it until we queue it again below; `used ≤ len` of the mapping.
            let bytes = unsafe { std::slice::from_raw_parts(m.ptr.as_ptr() as *const u8, used) };
            self.convert(bytes)
        });
        // SAFETY: as in `open`; re-queues the buffer we just read.
        unsafe { vidioc_qbuf(raw, &mut b) }.map_err(|errno| V4l2Error::Ioctl {
            path: self.path.clone(),
            what: "VIDIOC_QBUF",
            errno,
        })?;
        let image = image.ok_or_else(|| V4l2Error::Format {
            path: self.path.clone(),
            got: format!("a short {} frame", fourcc(self.pixelformat)),
            want: format!("{}x{}", self.width, self.height),
        })?;
        Ok((t, image))
    }

    fn convert(&self, bytes: &[u8]) -> Option<GrayImage> {
        let (w, h) = (self.width as usize, self.height as usize);
        match self.pixelformat {
            PIX_FMT_YUYV => yuyv_to_gray(bytes, self.width, self.height, self.bytes_per_line),
            _ => {
                let stride = self.bytes_per_line.max(w);
                if h > 0 && bytes.len() < stride * (h - 1) + w {
                    return None;
                }
                let data = (0..h)
                    .flat_map(|y| &bytes[y * stride..y * stride + w])
                    .copied();
                GrayImage::from_vec(self.width, self.height, data.collect())
            }
        }
    }
}

impl Drop for V4l2Device {
    fn drop(&mut self) {
        let t = BUF_TYPE_VIDEO_CAPTURE as i32;
        // SAFETY: stops the stream on our descriptor, then unmaps what `open` mapped.
        unsafe {
            let _ = vidioc_streamoff(self.fd.as_raw_fd(), &t);
            for m in self.buffers.drain(..) {
                let _ = nix::sys::mman::munmap(m.ptr, m.len);
            }
        }
    }
}

/// The stereo rig's frames from V4L2, as a [`FrameSource`].
pub struct V4l2Stereo {
    left: V4l2Device,
    /// `None`: `left` is a side-by-side device.
    right: Option<V4l2Device>,
    pairer: StereoPairer<GrayImage>,
    rig: StereoRig,
    index: u64,
}

impl V4l2Stereo {
    /// `paths`: `[left, right]`, or one side-by-side device (twice the rig's width).
    pub fn open(paths: &[PathBuf], rig: StereoRig, max_skew_ms: u32) -> Result<Self, V4l2Error> {
        let (w, h) = (rig.left.width, rig.left.height);
        let (left, right) = match paths {
            [sbs] => (V4l2Device::open(sbs, 2 * w, h)?, None),
            [l, r, ..] => (V4l2Device::open(l, w, h)?, Some(V4l2Device::open(r, w, h)?)),
            [] => {
                return Err(V4l2Error::Open {
                    path: PathBuf::new(),
                    source: std::io::Error::other("no device given"),
                })
            }
        };
        Ok(Self {
            left,
            right,
            pairer: StereoPairer::new(i64::from(max_skew_ms) * 1_000_000),
            rig,
            index: 0,
        })
    }

    fn next_pair(&mut self) -> Result<(Timestamp, GrayImage, GrayImage), V4l2Error> {
        let Some(right) = self.right.as_mut() else {
            let (t, sbs) = self.left.capture()?;
            let (l, r) = split_side_by_side(&sbs).ok_or_else(|| V4l2Error::Format {
                path: self.left.path.clone(),
                got: "an odd width".into(),
                want: "a side-by-side frame".into(),
            })?;
            return Ok((t, l, r));
        };
        loop {
            // The two devices are read in turn; each blocks ≤ FRAME_TIMEOUT_MS.
            let (t, l) = self.left.capture()?;
            if let Some(p) = self.pairer.push_left(t, l).pop() {
                return Ok(p);
            }
            let (t, r) = right.capture()?;
            if let Some(p) = self.pairer.push_right(t, r).pop() {
                return Ok(p);
            }
        }
    }
}

impl FrameSource for V4l2Stereo {
    fn next_frame(&mut self) -> Option<Result<StereoFrame, DatasetError>> {
        let frame = self.next_pair().map(|(t, left, right)| {
            self.index += 1;
            StereoFrame {
                index: self.index - 1,
                t,
                left,
                right,
            }
        });
        Some(frame.map_err(|e| DatasetError::Inconsistent {
            path: self.left.path.clone(),
            detail: e.to_string(),
        }))
    }

    fn rig(&self) -> &StereoRig {
        &self.rig
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_device_and_a_non_v4l2_file_are_named() {
        let e = V4l2Device::open(Path::new("/dev/video-navgate-none"), 320, 240)
            .err()
            .expect("no such device");
        assert!(e.to_string().contains("/dev/video-navgate-none"), "{e}");
        let e = V4l2Device::open(Path::new("/dev/null"), 320, 240)
            .err()
            .expect("/dev/null is no camera");
        assert!(matches!(e, V4l2Error::NotV4l2 { .. }), "{e}");
        assert!(e.to_string().contains("not a V4L2 device"), "{e}");
    }
}
