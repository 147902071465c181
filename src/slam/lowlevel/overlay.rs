//! The debug overlay of a frame: the left image in grey with every landmark's patch outlined in
//! the thesis's colours (red measured, blue failed, yellow not visible, §4.8), for the panel.

use super::estimate::{LandmarkStatus, LocalEstimate};
use crate::vision::GrayImage;

/// An 8-bit RGB image, row-major, `data[3·(y·width + x) + c]`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RgbImage {
    pub width: u32,
    pub height: u32,
    pub data: Vec<u8>,
}

impl RgbImage {
    /// `img` as grey RGB.
    pub fn from_gray(img: &GrayImage) -> Self {
        Self {
            width: img.width,
            height: img.height,
            data: img.data.iter().flat_map(|&v| [v, v, v]).collect(),
        }
    }

    /// Pixel `(x, y)`; `None` outside.
    pub fn get(&self, x: u32, y: u32) -> Option<[u8; 3]> {
        (x < self.width && y < self.height).then(|| {
            let i = 3 * (y as usize * self.width as usize + x as usize);
            [self.data[i], self.data[i + 1], self.data[i + 2]]
        })
    }

    fn set(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && x < i64::from(self.width) && y < i64::from(self.height) {
            let i = 3 * (y as usize * self.width as usize + x as usize);
            self.data[i..i + 3].copy_from_slice(&c);
        }
    }
}

pub const MEASURED_RGB: [u8; 3] = [230, 30, 30];
pub const FAILED_RGB: [u8; 3] = [40, 90, 240];
pub const NOT_VISIBLE_RGB: [u8; 3] = [240, 220, 30];

/// The colour of a landmark's status.
pub fn status_rgb(s: LandmarkStatus) -> [u8; 3] {
    match s {
        LandmarkStatus::Measured => MEASURED_RGB,
        LandmarkStatus::Failed => FAILED_RGB,
        LandmarkStatus::NotVisible => NOT_VISIBLE_RGB,
    }
}

/// `left` with a `patch_size` square (one pixel outside the patch) at each landmark: at its
/// match when measured, else at its predicted left pixel; landmarks outside the image are
/// skipped. Rows below `height − dashboard_rows` are dimmed (the mask).
pub fn overlay(
    left: &GrayImage,
    estimate: &LocalEstimate,
    patch_size: u32,
    dashboard_rows: u32,
) -> RgbImage {
    let mut out = RgbImage::from_gray(left);
    let first_masked = left.height.saturating_sub(dashboard_rows);
    for y in first_masked..left.height {
        for x in 0..left.width {
            let i = 3 * (y as usize * left.width as usize + x as usize);
            for v in &mut out.data[i..i + 3] {
                *v /= 2;
            }
        }
    }
    let half = i64::from(patch_size / 2) + 1;
    for l in &estimate.landmarks {
        let Some(px) = l.matched_left.or(l.px_left) else {
            continue;
        };
        let (cx, cy) = (px.x.round() as i64, px.y.round() as i64);
        let c = status_rgb(l.status);
        for d in -half..=half {
            out.set(cx + d, cy - half, c);
            out.set(cx + d, cy + half, c);
            out.set(cx - half, cy + d, c);
            out.set(cx + half, cy + d, c);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::slam::lowlevel::estimate::LandmarkView;
    use crate::slam::lowlevel::state::LandmarkId;
    use nalgebra::{Isometry3, Vector2, Vector3};

    fn estimate(landmarks: Vec<LandmarkView>) -> LocalEstimate {
        LocalEstimate::at_pose(0.0, Isometry3::identity(), None, landmarks)
    }

    fn view(id: u32, status: LandmarkStatus, px: (f64, f64)) -> LandmarkView {
        LandmarkView {
            id: LandmarkId(id),
            p_submap_m: Vector3::zeros(),
            status,
            px_left: Some(Vector2::new(px.0, px.1)),
            matched_left: (status == LandmarkStatus::Measured).then(|| Vector2::new(px.0, px.1)),
        }
    }

    #[test]
    fn squares_take_the_status_colours_and_the_dashboard_is_dimmed() {
        let img = GrayImage::new(100, 80, 200);
        let e = estimate(vec![
            view(0, LandmarkStatus::Measured, (20.0, 20.0)),
            view(1, LandmarkStatus::Failed, (50.0, 20.0)),
            view(2, LandmarkStatus::NotVisible, (80.0, 20.0)),
            view(3, LandmarkStatus::Failed, (500.0, 20.0)),
        ]);
        let o = overlay(&img, &e, 11, 10);
        // Half-size 5, plus one: the outline is 6 px from the centre.
        assert_eq!(o.get(14, 20), Some(MEASURED_RGB));
        assert_eq!(o.get(56, 14), Some(FAILED_RGB));
        assert_eq!(o.get(86, 26), Some(NOT_VISIBLE_RGB));
        assert_eq!(
            o.get(20, 20),
            Some([200; 3]),
            "the patch itself is left as it is"
        );
        assert_eq!(o.get(5, 75), Some([100; 3]), "dashboard rows dimmed");
        assert_eq!(o.get(5, 60), Some([200; 3]));
    }
}
