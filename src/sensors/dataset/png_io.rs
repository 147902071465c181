//! PNG ↔ [`GrayImage`]: 8-bit grey in and out, with fixed rules for other pixel formats.
//!
//! Conversion on read (anything else is rejected naming the file):
//! - grey 1/2/4-bit and palette images are expanded to 8 bits first;
//! - 16-bit samples: `v8 = round(v16 · 255 / 65535)`;
//! - RGB(A): luma `Y = round(0.299 R + 0.587 G + 0.114 B)` (ITU-R BT.601, as OpenCV's
//!   `IMREAD_GRAYSCALE`), computed in integers as `(299 R + 587 G + 114 B + 500) / 1000`;
//! - alpha is dropped (not composited).

use super::DatasetError;
use crate::vision::image::GrayImage;
use png::{BitDepth, ColorType, Transformations};
use std::fs::File;
use std::io::{BufReader, BufWriter};
use std::path::Path;

fn png_err(path: &Path, e: impl std::fmt::Display) -> DatasetError {
    DatasetError::Png {
        path: path.to_path_buf(),
        detail: e.to_string(),
    }
}

fn open(path: &Path) -> Result<png::Decoder<BufReader<File>>, DatasetError> {
    let file = File::open(path).map_err(|cause| {
        if cause.kind() == std::io::ErrorKind::NotFound {
            DatasetError::Missing {
                path: path.to_path_buf(),
                what: "image",
            }
        } else {
            DatasetError::Io {
                path: path.to_path_buf(),
                cause,
            }
        }
    })?;
    Ok(png::Decoder::new(BufReader::new(file)))
}

/// Width and height from the PNG header, without decoding the pixels.
pub fn png_size(path: &Path) -> Result<(u32, u32), DatasetError> {
    let mut dec = open(path)?;
    let info = dec.read_header_info().map_err(|e| png_err(path, e))?;
    Ok((info.width, info.height))
}

/// Reads a PNG as 8-bit grey, converting other formats by the rules in the module docs.
pub fn read_gray_png(path: &Path) -> Result<GrayImage, DatasetError> {
    let mut dec = open(path)?;
    dec.set_transformations(Transformations::EXPAND);
    let mut reader = dec.read_info().map_err(|e| png_err(path, e))?;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| png_err(path, "image too large for memory"))?;
    let mut buf = vec![0u8; size];
    let info = reader.next_frame(&mut buf).map_err(|e| png_err(path, e))?;
    buf.truncate(info.buffer_size());
    let (w, h) = (info.width, info.height);
    let channels = match info.color_type {
        ColorType::Grayscale => 1,
        ColorType::GrayscaleAlpha => 2,
        ColorType::Rgb => 3,
        ColorType::Rgba => 4,
        ColorType::Indexed => {
            return Err(png_err(path, "palette image was not expanded"));
        }
    };
    let bytes_per_sample = match info.bit_depth {
        BitDepth::Eight => 1,
        BitDepth::Sixteen => 2,
        d => {
            return Err(png_err(
                path,
                format!("unsupported bit depth {d:?} after expansion"),
            ))
        }
    };
    let row_bytes = w as usize * channels * bytes_per_sample;
    if info.line_size != row_bytes || buf.len() != row_bytes * h as usize {
        return Err(png_err(
            path,
            "decoded buffer does not match width × height",
        ));
    }
    let sample = |px: &[u8], c: usize| -> u32 {
        if bytes_per_sample == 1 {
            u32::from(px[c])
        } else {
            let v16 = u32::from(u16::from_be_bytes([px[2 * c], px[2 * c + 1]]));
            (v16 * 255 + 32_767) / 65_535
        }
    };
    let pixel_bytes = channels * bytes_per_sample;
    let data = buf
        .chunks_exact(pixel_bytes)
        .map(|px| {
            let v = if channels >= 3 {
                (299 * sample(px, 0) + 587 * sample(px, 1) + 114 * sample(px, 2) + 500) / 1000
            } else {
                sample(px, 0)
            };
            v.min(255) as u8
        })
        .collect();
    GrayImage::from_vec(w, h, data).ok_or_else(|| png_err(path, "pixel count does not match size"))
}

/// Writes an 8-bit grey PNG.
pub fn write_gray_png(path: &Path, img: &GrayImage) -> Result<(), DatasetError> {
    let io_err = |cause| DatasetError::Io {
        path: path.to_path_buf(),
        cause,
    };
    let file = File::create(path).map_err(io_err)?;
    let mut enc = png::Encoder::new(BufWriter::new(file), img.width, img.height);
    enc.set_color(ColorType::Grayscale);
    enc.set_depth(BitDepth::Eight);
    let mut writer = enc.write_header().map_err(|e| png_err(path, e))?;
    writer
        .write_image_data(&img.data)
        .map_err(|e| png_err(path, e))?;
    writer.finish().map_err(|e| png_err(path, e))
}

/// Writes 8-bit RGB `data` (`width·height·3` bytes) as a PNG.
pub fn write_rgb_png(
    path: &Path,
    width: u32,
    height: u32,
    data: &[u8],
) -> Result<(), DatasetError> {
    let io_err = |cause| DatasetError::Io {
        path: path.to_path_buf(),
        cause,
    };
    let file = File::create(path).map_err(io_err)?;
    let mut enc = png::Encoder::new(BufWriter::new(file), width, height);
    enc.set_color(ColorType::Rgb);
    enc.set_depth(BitDepth::Eight);
    let mut writer = enc.write_header().map_err(|e| png_err(path, e))?;
    writer
        .write_image_data(data)
        .map_err(|e| png_err(path, e))?;
    writer.finish().map_err(|e| png_err(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("navgate-png-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        dir.join(name)
    }

    fn write_raw(path: &Path, w: u32, h: u32, ct: ColorType, depth: BitDepth, data: &[u8]) {
        let file = File::create(path).expect("create");
        let mut enc = png::Encoder::new(BufWriter::new(file), w, h);
        enc.set_color(ct);
        enc.set_depth(depth);
        let mut wr = enc.write_header().expect("header");
        wr.write_image_data(data).expect("data");
        wr.finish().expect("finish");
    }

    #[test]
    fn grey_round_trips_and_size_reads_from_header() {
        let p = tmp("grey.png");
        let img = GrayImage::from_vec(3, 2, vec![0, 1, 2, 100, 200, 255]).expect("3x2");
        write_gray_png(&p, &img).expect("write");
        assert_eq!(png_size(&p).expect("size"), (3, 2));
        assert_eq!(read_gray_png(&p).expect("read"), img);
    }

    #[test]
    fn rgb_becomes_bt601_luma_and_16_bit_is_rescaled() {
        let p = tmp("rgb.png");
        write_raw(
            &p,
            2,
            1,
            ColorType::Rgb,
            BitDepth::Eight,
            &[255, 0, 0, 10, 200, 30],
        );
        let img = read_gray_png(&p).expect("rgb");
        // 0.299·255 = 76.2 → 76; 0.299·10 + 0.587·200 + 0.114·30 = 123.79 → 124.
        assert_eq!(img.data, vec![76, 124]);
        let p = tmp("g16.png");
        write_raw(
            &p,
            3,
            1,
            ColorType::Grayscale,
            BitDepth::Sixteen,
            &[0, 0, 0x80, 0x00, 0xff, 0xff],
        );
        // 32768·255/65535 = 127.5 → 128.
        assert_eq!(read_gray_png(&p).expect("g16").data, vec![0, 128, 255]);
    }

    #[test]
    fn missing_and_corrupt_files_name_the_path() {
        let p = tmp("absent.png");
        let e = read_gray_png(&p).expect_err("absent");
        assert!(
            matches!(e, DatasetError::Missing { .. }) && e.to_string().contains("absent.png"),
            "{e}"
        );
        let p = tmp("corrupt.png");
        std::fs::write(&p, b"not a png").expect("write");
        let e = read_gray_png(&p).expect_err("corrupt");
        assert!(
            e.to_string().contains("corrupt.png") && e.to_string().contains("PNG"),
            "{e}"
        );
    }
}
