//! EuRoC MAV / Kalibr `sensor.yaml`, one file per camera: `T_BS` (4x4 body-from-sensor,
//! `rows cols data`), `resolution: [w, h]`, `camera_model: pinhole`,
//! `intrinsics: [fu, fv, cu, cv]`, `distortion_model: radial-tangential` (Kalibr: `radtan`),
//! `distortion_coefficients: [k1, k2, p1, p2]`.
//!
//! Right-from-left: `X_B = T_BS0·X_0 = T_BS1·X_1`, so `T_10 = T_BS1⁻¹·T_BS0`, i.e.
//! `R = R₁ᵀ·R₀`, `T = R₁ᵀ·(t₀ − t₁)`. Other distortion models (`equidistant`, …) are errors: the
//! lens model here is Brown-Conrady only.

use super::calib_formats::{validate_camera, validate_extrinsics, validate_rotation, CalibError};
use super::calib_yaml::{self, Yaml};
use super::{CameraIntrinsics, Distortion, StereoRig};
use nalgebra::{Matrix3, Matrix4, Vector3};

const CAM0: &str = "EuRoC sensor.yaml (cam0)";
const CAM1: &str = "EuRoC sensor.yaml (cam1)";

fn sensor(
    format: &'static str,
    text: &str,
) -> Result<(CameraIntrinsics, Matrix4<f64>), CalibError> {
    let root = calib_yaml::parse(format, text)?;
    let get = |key: &str| calib_yaml::require(format, &root, key);
    if let Some(model) = root.get("camera_model") {
        let model = model.as_str(format, "camera_model")?;
        if model != "pinhole" {
            return Err(CalibError::field(
                format,
                "camera_model",
                format!("`{model}` is not supported (pinhole only)"),
            ));
        }
    }
    let model = get("distortion_model")?.as_str(format, "distortion_model")?;
    if !matches!(model, "radial-tangential" | "radtan") {
        return Err(CalibError::field(
            format,
            "distortion_model",
            format!("`{model}` is not supported: only radial-tangential (k1 k2 p1 p2)"),
        ));
    }
    let size = get("resolution")?.as_f64_seq(format, "resolution", Some(2))?;
    let mut pixels = [0u32; 2];
    for (i, (slot, x)) in pixels.iter_mut().zip(&size).enumerate() {
        if !(x.fract() == 0.0 && *x >= 1.0 && *x <= f64::from(u32::MAX)) {
            return Err(CalibError::field(
                format,
                format!("resolution[{i}]"),
                format!("{x} is not a positive pixel count"),
            ));
        }
        *slot = *x as u32;
    }
    let k = get("intrinsics")?.as_f64_seq(format, "intrinsics", Some(4))?;
    let d =
        get("distortion_coefficients")?.as_f64_seq(format, "distortion_coefficients", Some(4))?;
    let cam = CameraIntrinsics {
        width: pixels[0],
        height: pixels[1],
        fx: k[0],
        fy: k[1],
        cx: k[2],
        cy: k[3],
        distortion: Distortion {
            k1: d[0],
            k2: d[1],
            p1: d[2],
            p2: d[3],
        },
    };
    validate_camera(format, "intrinsics/distortion_coefficients.", &cam)?;
    let Yaml::Map(t_bs) = get("T_BS")? else {
        return Err(CalibError::field(
            format,
            "T_BS",
            "expected a mapping with rows, cols, data",
        ));
    };
    for key in ["rows", "cols"] {
        let field = format!("T_BS.{key}");
        let n = t_bs
            .get(key)
            .ok_or_else(|| CalibError::field(format, &field, "missing"))?
            .as_positive_u32(format, &field)?;
        if n != 4 {
            return Err(CalibError::field(
                format,
                field,
                format!("is {n}, expected 4"),
            ));
        }
    }
    let data = t_bs
        .get("data")
        .ok_or_else(|| CalibError::field(format, "T_BS.data", "missing"))?
        .as_f64_seq(format, "T_BS.data", Some(16))?;
    let body_from_sensor = Matrix4::from_row_slice(&data);
    if body_from_sensor.row(3) != Matrix4::<f64>::identity().row(3) {
        return Err(CalibError::field(
            format,
            "T_BS.data[12..16]",
            "last row must be 0 0 0 1",
        ));
    }
    let r: Matrix3<f64> = body_from_sensor.fixed_view::<3, 3>(0, 0).into_owned();
    validate_rotation(format, "T_BS", &r)?;
    Ok((cam, body_from_sensor))
}

/// Parses the `sensor.yaml` of `cam0` (left) and `cam1` (right) into a rig.
pub fn euroc_rig_from_sensor_yaml(cam0: &str, cam1: &str) -> Result<StereoRig, CalibError> {
    let (left, body_from_0) = sensor(CAM0, cam0)?;
    let (right, body_from_1) = sensor(CAM1, cam1)?;
    let rotation = |m: &Matrix4<f64>| -> Matrix3<f64> { m.fixed_view::<3, 3>(0, 0).into_owned() };
    let translation =
        |m: &Matrix4<f64>| -> Vector3<f64> { m.fixed_view::<3, 1>(0, 3).into_owned() };
    let (r0, t0) = (rotation(&body_from_0), translation(&body_from_0));
    let (r1, t1) = (rotation(&body_from_1), translation(&body_from_1));
    let r = r1.transpose() * r0;
    let t = r1.transpose() * (t0 - t1);
    validate_extrinsics(CAM1, "T_BS", "T_BS", &r, &t)?;
    Ok(StereoRig {
        left,
        right,
        right_from_left_r: r,
        right_from_left_t: t,
    })
}

#[cfg(test)]
mod tests;
