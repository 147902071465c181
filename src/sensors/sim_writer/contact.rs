//! The contact sheet: left images of evenly spaced frames in a 4-column grid, then a strip with
//! the left and right images of the middle sample, on a dark background with 4 px gutters.

use crate::vision::GrayImage;

const COLUMNS: usize = 4;
const GUTTER: u32 = 4;
const BACKGROUND: u8 = 32;
/// Thumbnails are at most this wide (larger frames are box-averaged down by an integer factor).
const MAX_THUMB_W: u32 = 320;

/// Box-averages `img` by `f` in both directions.
fn shrink(img: &GrayImage, f: u32) -> GrayImage {
    if f <= 1 {
        return img.clone();
    }
    let (w, h) = (img.width / f, img.height / f);
    let mut out = GrayImage::new(w, h, 0);
    for y in 0..h {
        for x in 0..w {
            let mut sum = 0u32;
            for dy in 0..f {
                for dx in 0..f {
                    sum += u32::from(img.get(x * f + dx, y * f + dy).unwrap_or(0));
                }
            }
            out.set(x, y, (sum / (f * f)) as u8);
        }
    }
    out
}

fn blit(dst: &mut GrayImage, src: &GrayImage, x0: u32, y0: u32) {
    for y in 0..src.height {
        for x in 0..src.width {
            dst.set(x0 + x, y0 + y, src.get(x, y).unwrap_or(0));
        }
    }
}

/// `samples`: `(frame, left, right)` in frame order.
pub(super) fn contact_sheet(samples: &[(usize, GrayImage, GrayImage)]) -> GrayImage {
    let Some((_, first, _)) = samples.first() else {
        return GrayImage::new(1, 1, BACKGROUND);
    };
    let f = first.width.div_ceil(MAX_THUMB_W).max(1);
    let (tw, th) = (first.width / f, first.height / f);
    let rows = samples.len().div_ceil(COLUMNS) as u32;
    let width = COLUMNS as u32 * (tw + GUTTER) + GUTTER;
    let height = (rows + 1) * (th + GUTTER) + 3 * GUTTER;
    let mut sheet = GrayImage::new(width, height, BACKGROUND);
    for (i, (_, left, _)) in samples.iter().enumerate() {
        let (c, r) = ((i % COLUMNS) as u32, (i / COLUMNS) as u32);
        blit(
            &mut sheet,
            &shrink(left, f),
            GUTTER + c * (tw + GUTTER),
            GUTTER + r * (th + GUTTER),
        );
    }
    let (_, left, right) = &samples[samples.len() / 2];
    let y = rows * (th + GUTTER) + 3 * GUTTER;
    blit(&mut sheet, &shrink(left, f), GUTTER, y);
    blit(&mut sheet, &shrink(right, f), 2 * GUTTER + tw, y);
    sheet
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sheet_places_twelve_thumbnails_and_a_stereo_strip() {
        let samples: Vec<_> = (0..12u8)
            .map(|k| {
                (
                    usize::from(k),
                    GrayImage::new(640, 480, 10 * k + 50),
                    GrayImage::new(640, 480, 255),
                )
            })
            .collect();
        let s = contact_sheet(&samples);
        assert_eq!((s.width, s.height), (4 * 324 + 4, 4 * 244 + 12));
        assert_eq!(s.get(4 + 10, 4 + 10), Some(50));
        assert_eq!(s.get(4 + 3 * 324 + 10, 4 + 2 * 244 + 10), Some(160));
        let y = 3 * 244 + 12 + 10;
        assert_eq!(s.get(14, y), Some(110), "left of the middle sample");
        assert_eq!(s.get(8 + 320 + 10, y), Some(255), "its right image");
        assert_eq!(s.get(2, 2), Some(BACKGROUND));
    }
}
