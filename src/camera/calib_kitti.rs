//! KITTI odometry `calib.txt`: rectified 3x4 projection matrices, one per line, `P0: …` (left
//! grey) and `P1: …` (right grey) of 12 numbers each, row-major. Other labelled lines (`P2`, `P3`,
//! `Tr`, …) are ignored. Files with unlabelled lines (as in the shared KITTI clip) take the first
//! two as `P0` and `P1`.
//!
//! The images are rectified: zero distortion, `R = I`, and with `P_i = K_i·[I | t_i]`,
//! `t_i = K_i⁻¹·P_i[:, 3]`, the right-from-left translation is `T = t₁ − t₀`
//! (`= (P1[0,3]/fx, 0, 0)` for the usual `P0[:, 3] = 0`). The file has no image size: it is
//! passed in (e.g. from the first image).

use super::calib_formats::{validate_camera, validate_extrinsics, CalibError};
use super::{CameraIntrinsics, Distortion, StereoRig};
use nalgebra::{Matrix3, Matrix3x4, Vector3};

const FORMAT: &str = "KITTI calib.txt";

fn projection(label: &str, values: &str) -> Result<Matrix3x4<f64>, CalibError> {
    let tokens: Vec<&str> = values.split_whitespace().collect();
    if tokens.len() != 12 {
        return Err(CalibError::field(
            FORMAT,
            label,
            format!("expected 12 numbers, found {}", tokens.len()),
        ));
    }
    let mut p = [0.0; 12];
    for (i, (slot, token)) in p.iter_mut().zip(&tokens).enumerate() {
        *slot = token
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| {
                CalibError::field(
                    FORMAT,
                    format!("{label}[{i}]"),
                    format!("`{token}` is not a finite number"),
                )
            })?;
    }
    let m = Matrix3x4::from_row_slice(&p);
    for (i, j, want) in [
        (0, 1, 0.0),
        (1, 0, 0.0),
        (2, 0, 0.0),
        (2, 1, 0.0),
        (2, 2, 1.0),
    ] {
        if m[(i, j)] != want {
            return Err(CalibError::field(
                FORMAT,
                format!("{label}[{}]", 4 * i + j),
                format!(
                    "is {} but a rectified projection matrix K·[I | t] needs {want}",
                    m[(i, j)]
                ),
            ));
        }
    }
    Ok(m)
}

/// `t = K⁻¹·P[:, 3]` of `P = K·[I | t]`.
fn translation(p: &Matrix3x4<f64>) -> Vector3<f64> {
    let (fx, fy, cx, cy) = (p[(0, 0)], p[(1, 1)], p[(0, 2)], p[(1, 2)]);
    let tz = p[(2, 3)];
    Vector3::new((p[(0, 3)] - cx * tz) / fx, (p[(1, 3)] - cy * tz) / fy, tz)
}

/// Parses KITTI `calib.txt` for the grey pair (`P0`, `P1`) with the given image size.
pub fn kitti_rig_from_calib(text: &str, width: u32, height: u32) -> Result<StereoRig, CalibError> {
    for (field, size) in [("width", width), ("height", height)] {
        if size == 0 {
            return Err(CalibError::field(
                FORMAT,
                field,
                "image size must be positive",
            ));
        }
    }
    let mut p0 = None;
    let mut p1 = None;
    let mut unlabelled = 0usize;
    for line in text.lines().map(str::trim).filter(|l| !l.is_empty()) {
        let (label, values) = match line.split_once(':') {
            Some((label, values)) => (label.trim().to_string(), values),
            None => {
                unlabelled += 1;
                (format!("P{}", unlabelled - 1), line)
            }
        };
        let slot = match label.as_str() {
            "P0" => &mut p0,
            "P1" => &mut p1,
            _ => continue,
        };
        if slot.is_some() {
            return Err(CalibError::field(FORMAT, label, "given twice"));
        }
        *slot = Some(projection(&label, values)?);
    }
    let p0 = p0.ok_or_else(|| CalibError::field(FORMAT, "P0", "missing"))?;
    let p1 = p1.ok_or_else(|| CalibError::field(FORMAT, "P1", "missing"))?;
    let camera = |label: &str, p: &Matrix3x4<f64>| -> Result<CameraIntrinsics, CalibError> {
        let cam = CameraIntrinsics {
            width,
            height,
            fx: p[(0, 0)],
            fy: p[(1, 1)],
            cx: p[(0, 2)],
            cy: p[(1, 2)],
            distortion: Distortion::default(),
        };
        validate_camera(FORMAT, &format!("{label}."), &cam)?;
        Ok(cam)
    };
    let left = camera("P0", &p0)?;
    let right = camera("P1", &p1)?;
    let r = Matrix3::identity();
    let t = translation(&p1) - translation(&p0);
    validate_extrinsics(FORMAT, "P0/P1", "P1[3]", &r, &t)?;
    Ok(StereoRig {
        left,
        right,
        right_from_left_r: r,
        right_from_left_t: t,
    })
}

#[cfg(test)]
mod tests;
