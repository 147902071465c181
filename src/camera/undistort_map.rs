//! Undistorted normalised coordinates of every pixel of a camera, computed once.

use super::CameraIntrinsics;
use nalgebra::Vector2;

/// `x_n` of every integer pixel (eq. 4.72-4.73 solved to 1e-6 px), NaN where it does not
/// converge.
#[derive(Debug, Clone)]
pub struct UndistortMap {
    width: u32,
    height: u32,
    xn: Vec<Vector2<f64>>,
}

impl UndistortMap {
    pub fn new(cam: &CameraIntrinsics) -> Self {
        let nan = Vector2::new(f64::NAN, f64::NAN);
        let xn = (0..cam.height)
            .flat_map(|y| (0..cam.width).map(move |x| (x, y)))
            .map(|(x, y)| {
                cam.undistort_pixel(Vector2::new(f64::from(x), f64::from(y)), 1e-6)
                    .unwrap_or(nan)
            })
            .collect();
        Self {
            width: cam.width,
            height: cam.height,
            xn,
        }
    }

    /// `x_n` of pixel `(x, y)`; `None` outside the image or where undistortion failed.
    pub fn at(&self, x: i32, y: i32) -> Option<Vector2<f64>> {
        let (x, y) = (u32::try_from(x).ok()?, u32::try_from(y).ok()?);
        if x >= self.width || y >= self.height {
            return None;
        }
        let v = self.xn[(y * self.width + x) as usize];
        v.x.is_finite().then_some(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::testutil::thesis_camera;

    #[test]
    fn the_map_agrees_with_direct_undistortion_and_refuses_outside() {
        let cam = thesis_camera(320, 240);
        let map = UndistortMap::new(&cam);
        for (x, y) in [(0, 0), (160, 120), (319, 239), (17, 201)] {
            let direct = cam
                .undistort_pixel(Vector2::new(f64::from(x), f64::from(y)), 1e-6)
                .expect("undistorts");
            assert!((map.at(x, y).expect("inside") - direct).norm() < 1e-12);
        }
        assert_eq!(map.at(-1, 0), None);
        assert_eq!(map.at(320, 5), None);
    }
}
