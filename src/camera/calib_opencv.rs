//! OpenCV stereo calibration YAML as written by `cv::FileStorage` after `cv::stereoCalibrate`:
//! `K1 D1 K2 D2 R T` as `!!opencv-matrix` (`rows cols dt data`; `M1`/`M2` accepted for `K1`/`K2`,
//! the names OpenCV's `stereo_calib` sample uses) and the image size as
//! `image_width`/`image_height` or `imageSize: [w, h]`.
//!
//! `stereoCalibrate`'s `R, T` map camera 1 to camera 2, `X₂ = R·X₁ + T`: the rig's
//! right-from-left directly. `T` is in the calibration target's units; the rig needs metres, so
//! a baseline above [`super::calib_formats::MAX_BASELINE_M`] is rejected as probably millimetres.
//!
//! Distortion vectors of 4, 5, 8, 12 or 14 coefficients are read as `k1 k2 p1 p2 [k3 k4 k5 k6
//! s1..s4 τx τy]`. Decision: any non-zero coefficient past `p2` is an error naming it, not a
//! warning, because our lens model (thesis eq. 4.33-4.34) has only `k1 k2 p1 p2`, and dropping
//! `k3` silently moves wide-angle edge pixels by whole pixels; recalibrate with
//! `CALIB_FIX_K3` (and without `CALIB_RATIONAL_MODEL`) instead.

use super::calib_formats::{validate_camera, validate_extrinsics, CalibError};
use super::calib_yaml::{self, Yaml, YamlMap};
use super::{CameraIntrinsics, Distortion, StereoRig};
use nalgebra::{Matrix3, Vector3};

const FORMAT: &str = "OpenCV YAML";

/// Names of the distortion coefficients past `p2`, in OpenCV's order.
const EXTRA_COEFFICIENTS: [&str; 10] = ["k3", "k4", "k5", "k6", "s1", "s2", "s3", "s4", "tx", "ty"];

/// A `!!opencv-matrix`.
struct CvMatrix {
    rows: usize,
    cols: usize,
    data: Vec<f64>,
}

fn matrix(root: &YamlMap, names: &[&str]) -> Result<(String, CvMatrix), CalibError> {
    let Some((name, node)) = names
        .iter()
        .find_map(|n| root.get(n).map(|v| (n.to_string(), v)))
    else {
        return Err(CalibError::field(FORMAT, names.join(" or "), "missing"));
    };
    let Yaml::Map(map) = node else {
        return Err(CalibError::field(
            FORMAT,
            name,
            "expected an !!opencv-matrix with rows, cols, dt, data",
        ));
    };
    if let Some(tag) = map.tag.as_deref().filter(|t| *t != "opencv-matrix") {
        return Err(CalibError::field(
            FORMAT,
            name,
            format!("tag !!{tag} is not !!opencv-matrix"),
        ));
    }
    let field = |key: &str| format!("{name}.{key}");
    let get = |key: &str| {
        map.get(key)
            .ok_or_else(|| CalibError::field(FORMAT, field(key), "missing"))
    };
    let rows = get("rows")?.as_positive_u32(FORMAT, &field("rows"))? as usize;
    let cols = get("cols")?.as_positive_u32(FORMAT, &field("cols"))? as usize;
    let dt = get("dt")?.as_str(FORMAT, &field("dt"))?;
    if !matches!(dt, "u" | "c" | "w" | "s" | "i" | "f" | "d") {
        return Err(CalibError::field(
            FORMAT,
            field("dt"),
            format!("`{dt}` is not an OpenCV element type"),
        ));
    }
    let data = get("data")?.as_f64_seq(FORMAT, &field("data"), Some(rows * cols))?;
    Ok((name, CvMatrix { rows, cols, data }))
}

fn expect_shape(name: &str, m: &CvMatrix, shapes: &[(usize, usize)]) -> Result<(), CalibError> {
    if shapes.contains(&(m.rows, m.cols)) {
        return Ok(());
    }
    let allowed: Vec<String> = shapes.iter().map(|(r, c)| format!("{r}x{c}")).collect();
    Err(CalibError::field(
        FORMAT,
        name,
        format!(
            "is {}x{}, expected {}",
            m.rows,
            m.cols,
            allowed.join(" or ")
        ),
    ))
}

fn image_size(root: &YamlMap) -> Result<(u32, u32), CalibError> {
    let split = match (root.get("image_width"), root.get("image_height")) {
        (Some(w), Some(h)) => Some((
            w.as_positive_u32(FORMAT, "image_width")?,
            h.as_positive_u32(FORMAT, "image_height")?,
        )),
        (Some(_), None) => {
            return Err(CalibError::field(
                FORMAT,
                "image_height",
                "missing (image_width is given)",
            ))
        }
        (None, Some(_)) => {
            return Err(CalibError::field(
                FORMAT,
                "image_width",
                "missing (image_height is given)",
            ))
        }
        (None, None) => None,
    };
    let combined = match root.get("imageSize") {
        Some(Yaml::Seq(items)) if items.len() == 2 => Some((
            items[0].as_positive_u32(FORMAT, "imageSize[0]")?,
            items[1].as_positive_u32(FORMAT, "imageSize[1]")?,
        )),
        Some(_) => {
            return Err(CalibError::field(
                FORMAT,
                "imageSize",
                "expected [width, height]",
            ))
        }
        None => None,
    };
    match (split, combined) {
        (Some(a), Some(b)) if a != b => Err(CalibError::field(
            FORMAT,
            "imageSize",
            format!(
                "{}x{} disagrees with image_width/image_height {}x{}",
                b.0, b.1, a.0, a.1
            ),
        )),
        (Some(size), _) | (None, Some(size)) => Ok(size),
        (None, None) => Err(CalibError::field(
            FORMAT,
            "image_width/image_height or imageSize",
            "missing: the image size is needed",
        )),
    }
}

fn camera(
    root: &YamlMap,
    k_names: &[&str],
    d_name: &str,
    size: (u32, u32),
) -> Result<CameraIntrinsics, CalibError> {
    let (k_name, k) = matrix(root, k_names)?;
    expect_shape(&k_name, &k, &[(3, 3)])?;
    let kd = &k.data;
    for (i, what, want) in [
        (1, "skew", 0.0),
        (3, "", 0.0),
        (6, "", 0.0),
        (7, "", 0.0),
        (8, "", 1.0),
    ] {
        if kd[i] != want {
            let what = if what.is_empty() { "entry" } else { what };
            return Err(CalibError::field(
                FORMAT,
                format!("{k_name}.data[{i}]"),
                format!("{what} is {} but a camera matrix needs {want}", kd[i]),
            ));
        }
    }
    let (_, d) = matrix(root, &[d_name])?;
    let n = d.data.len();
    if d.rows.min(d.cols) != 1 || ![4, 5, 8, 12, 14].contains(&n) {
        return Err(CalibError::field(
            FORMAT,
            d_name,
            format!(
                "is {}x{}: expected a 1xN or Nx1 vector with N = 4, 5, 8, 12 or 14",
                d.rows, d.cols
            ),
        ));
    }
    if let Some((i, x)) = d.data.iter().enumerate().skip(4).find(|(_, x)| **x != 0.0) {
        return Err(CalibError::field(
            FORMAT,
            format!("{d_name}.data[{i}]"),
            format!(
                "{} = {x} is not supported: the lens model has only k1 k2 p1 p2 (calibrate with CALIB_FIX_K3)",
                EXTRA_COEFFICIENTS[i - 4]
            ),
        ));
    }
    let cam = CameraIntrinsics {
        width: size.0,
        height: size.1,
        fx: kd[0],
        fy: kd[4],
        cx: kd[2],
        cy: kd[5],
        distortion: Distortion {
            k1: d.data[0],
            k2: d.data[1],
            p1: d.data[2],
            p2: d.data[3],
        },
    };
    validate_camera(FORMAT, &format!("{k_name}/{d_name}."), &cam)?;
    Ok(cam)
}

/// Parses an OpenCV stereo calibration YAML (`cv::FileStorage`, `%YAML:1.0`).
pub fn opencv_rig_from_yaml(text: &str) -> Result<StereoRig, CalibError> {
    let root = calib_yaml::parse(FORMAT, text)?;
    let size = image_size(&root)?;
    let left = camera(&root, &["K1", "M1"], "D1", size)?;
    let right = camera(&root, &["K2", "M2"], "D2", size)?;
    let (_, r) = matrix(&root, &["R"])?;
    expect_shape("R", &r, &[(3, 3)])?;
    let (_, t) = matrix(&root, &["T"])?;
    expect_shape("T", &t, &[(3, 1), (1, 3)])?;
    let r = Matrix3::from_row_slice(&r.data);
    let t = Vector3::from_column_slice(&t.data);
    validate_extrinsics(FORMAT, "R", "T", &r, &t)?;
    Ok(StereoRig {
        left,
        right,
        right_from_left_r: r,
        right_from_left_t: t,
    })
}

#[cfg(test)]
mod tests;
