//! Calibration file formats → [`StereoRig`]. Pure parsers from `&str`; every error names the
//! format, the field and what is wrong.
//!
//! - Rig TOML (`config/rigs/*.toml`, this crate's own): [`rig_from_toml`], [`rig_to_toml`].
//! - OpenCV stereo YAML (`cv::FileStorage`): [`opencv_rig_from_yaml`].
//! - KITTI odometry `calib.txt`: [`kitti_rig_from_calib`].
//! - EuRoC / Kalibr `sensor.yaml` pair: [`euroc_rig_from_sensor_yaml`].

use super::{CameraIntrinsics, Distortion, StereoRig};
use nalgebra::{Matrix3, Vector3};
use std::fmt::Write as _;

pub use super::calib_euroc::euroc_rig_from_sensor_yaml;
pub use super::calib_kitti::kitti_rig_from_calib;
pub use super::calib_opencv::opencv_rig_from_yaml;

/// Largest `|RᵀR − I|` entry accepted for a rotation read from a file (files print ~6-16
/// significant digits; anything worse is not a rotation).
pub const ROTATION_TOLERANCE: f64 = 1e-4;
/// Baselines above this (metres) are rejected as probably millimetres or centimetres.
pub const MAX_BASELINE_M: f64 = 5.0;

/// A calibration file that cannot become a rig.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibError {
    /// The text is not valid in the file's syntax.
    #[error("{format}: line {line}: {message}")]
    Syntax {
        format: &'static str,
        line: usize,
        message: String,
    },
    /// A field is missing, has the wrong type, or an unusable value.
    #[error("{format}: `{field}`: {message}")]
    Field {
        format: &'static str,
        field: String,
        message: String,
    },
}

impl CalibError {
    pub(crate) fn field(
        format: &'static str,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        CalibError::Field {
            format,
            field: field.into(),
            message: message.into(),
        }
    }

    /// The offending field, if the error is about one.
    pub fn field_name(&self) -> Option<&str> {
        match self {
            CalibError::Field { field, .. } => Some(field),
            CalibError::Syntax { .. } => None,
        }
    }
}

const TOML: &str = "rig TOML";

/// Checks what every format must satisfy: positive size, finite positive focal lengths, finite
/// principal point and distortion. `prefix` names the camera's section in errors.
pub(crate) fn validate_camera(
    format: &'static str,
    prefix: &str,
    cam: &CameraIntrinsics,
) -> Result<(), CalibError> {
    let err = |key: &str, msg: String| CalibError::field(format, format!("{prefix}{key}"), msg);
    for (key, size) in [("width", cam.width), ("height", cam.height)] {
        if size == 0 {
            return Err(err(key, "must be a positive pixel count".into()));
        }
    }
    for (key, f) in [("fx", cam.fx), ("fy", cam.fy)] {
        if !(f.is_finite() && f > 0.0) {
            return Err(err(
                key,
                format!("focal length {f} must be finite and > 0 px"),
            ));
        }
    }
    let d = &cam.distortion;
    for (key, x) in [
        ("cx", cam.cx),
        ("cy", cam.cy),
        ("k1", d.k1),
        ("k2", d.k2),
        ("p1", d.p1),
        ("p2", d.p2),
    ] {
        if !x.is_finite() {
            return Err(err(key, format!("{x} is not a finite number")));
        }
    }
    Ok(())
}

/// Checks that `r` is a rotation (`RᵀR ≈ I` within [`ROTATION_TOLERANCE`], `det R > 0`) and `t` a
/// plausible baseline in metres (`0 < |t| ≤ MAX_BASELINE_M`).
pub(crate) fn validate_extrinsics(
    format: &'static str,
    r_field: &str,
    t_field: &str,
    r: &Matrix3<f64>,
    t: &Vector3<f64>,
) -> Result<(), CalibError> {
    validate_rotation(format, r_field, r)?;
    let baseline = t.norm();
    if !baseline.is_finite() || baseline == 0.0 {
        return Err(CalibError::field(
            format,
            t_field,
            "baseline must be finite and non-zero",
        ));
    }
    if baseline > MAX_BASELINE_M {
        return Err(CalibError::field(
            format,
            t_field,
            format!("baseline {baseline} exceeds {MAX_BASELINE_M} m: the rig needs metres (millimetres?)"),
        ));
    }
    Ok(())
}

/// `RᵀR ≈ I` within [`ROTATION_TOLERANCE`] and `det R > 0`.
pub(crate) fn validate_rotation(
    format: &'static str,
    r_field: &str,
    r: &Matrix3<f64>,
) -> Result<(), CalibError> {
    if r.iter().any(|x| !x.is_finite()) {
        return Err(CalibError::field(format, r_field, "has non-finite entries"));
    }
    let off = (r.transpose() * r - Matrix3::identity()).abs().max();
    if off > ROTATION_TOLERANCE || r.determinant() <= 0.0 {
        return Err(CalibError::field(
            format,
            r_field,
            format!(
                "is not a rotation (|RᵀR − I| = {off:.2e}, det = {:.6})",
                r.determinant()
            ),
        ));
    }
    Ok(())
}

fn toml_value<'a>(
    table: &'a toml::Table,
    section: &str,
    key: &str,
) -> Result<&'a toml::Value, CalibError> {
    table
        .get(key)
        .ok_or_else(|| CalibError::field(TOML, format!("{section}.{key}"), "missing"))
}

fn toml_f64(value: &toml::Value, field: &str) -> Result<f64, CalibError> {
    match value {
        toml::Value::Float(x) => Ok(*x),
        toml::Value::Integer(i) => Ok(*i as f64),
        other => Err(CalibError::field(
            TOML,
            field,
            format!("expected a number, found {}", other.type_str()),
        )),
    }
}

fn toml_section<'a>(
    root: &'a toml::Table,
    name: &str,
    keys: &[&str],
) -> Result<&'a toml::Table, CalibError> {
    let table = root
        .get(name)
        .ok_or_else(|| CalibError::field(TOML, name, "missing section"))?
        .as_table()
        .ok_or_else(|| CalibError::field(TOML, name, "must be a table ([section])"))?;
    if let Some(unknown) = table.keys().find(|k| !keys.contains(&k.as_str())) {
        return Err(CalibError::field(
            TOML,
            format!("{name}.{unknown}"),
            format!("unknown key; allowed: {}", keys.join(", ")),
        ));
    }
    Ok(table)
}

const CAMERA_KEYS: [&str; 10] = [
    "width", "height", "fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2",
];

fn toml_camera(root: &toml::Table, side: &str) -> Result<CameraIntrinsics, CalibError> {
    let table = toml_section(root, side, &CAMERA_KEYS)?;
    let number = |key: &str| toml_f64(toml_value(table, side, key)?, &format!("{side}.{key}"));
    let size = |key: &str| -> Result<u32, CalibError> {
        let field = format!("{side}.{key}");
        toml_value(table, side, key)?
            .as_integer()
            .and_then(|i| u32::try_from(i).ok())
            .filter(|&i| i > 0)
            .ok_or_else(|| {
                CalibError::field(TOML, field, "expected a positive integer pixel count")
            })
    };
    let cam = CameraIntrinsics {
        width: size("width")?,
        height: size("height")?,
        fx: number("fx")?,
        fy: number("fy")?,
        cx: number("cx")?,
        cy: number("cy")?,
        distortion: Distortion {
            k1: number("k1")?,
            k2: number("k2")?,
            p1: number("p1")?,
            p2: number("p2")?,
        },
    };
    validate_camera(TOML, &format!("{side}."), &cam)?;
    Ok(cam)
}

fn toml_array<const N: usize>(table: &toml::Table, key: &str) -> Result<[f64; N], CalibError> {
    let field = format!("extrinsics.{key}");
    let items = toml_value(table, "extrinsics", key)?
        .as_array()
        .ok_or_else(|| {
            CalibError::field(TOML, &field, format!("expected an array of {N} numbers"))
        })?;
    if items.len() != N {
        return Err(CalibError::field(
            TOML,
            &field,
            format!("expected {N} numbers, found {}", items.len()),
        ));
    }
    let mut out = [0.0; N];
    for (i, (slot, item)) in out.iter_mut().zip(items).enumerate() {
        *slot = toml_f64(item, &format!("{field}[{i}]"))?;
    }
    Ok(out)
}

/// Parses the rig TOML: `[left]` and `[right]` with `width height fx fy cx cy k1 k2 p1 p2`, and
/// `[extrinsics]` with `r` (9 numbers, row-major) and `t` (3 numbers, metres) for
/// `X_right = R·X_left + T`. Unknown keys are errors.
pub fn rig_from_toml(text: &str) -> Result<StereoRig, CalibError> {
    let root: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        let line = e
            .span()
            .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1)
            .unwrap_or(0);
        CalibError::Syntax {
            format: TOML,
            line,
            message: e.message().to_string(),
        }
    })?;
    if let Some(unknown) = root
        .keys()
        .find(|k| !["left", "right", "extrinsics"].contains(&k.as_str()))
    {
        return Err(CalibError::field(
            TOML,
            unknown,
            "unknown section; allowed: left, right, extrinsics",
        ));
    }
    let left = toml_camera(&root, "left")?;
    let right = toml_camera(&root, "right")?;
    let ext = toml_section(&root, "extrinsics", &["r", "t"])?;
    let r = Matrix3::from_row_slice(&toml_array::<9>(ext, "r")?);
    let t = Vector3::from(toml_array::<3>(ext, "t")?);
    validate_extrinsics(TOML, "extrinsics.r", "extrinsics.t", &r, &t)?;
    Ok(StereoRig {
        left,
        right,
        right_from_left_r: r,
        right_from_left_t: t,
    })
}

/// Writes the rig TOML read by [`rig_from_toml`]; numbers use Rust's shortest round-trip form,
/// so `rig_from_toml(&rig_to_toml(&rig)) == rig` exactly.
pub fn rig_to_toml(rig: &StereoRig) -> String {
    let mut out = String::new();
    for (name, cam) in [("left", &rig.left), ("right", &rig.right)] {
        let d = &cam.distortion;
        let _ = writeln!(
            out,
            "[{name}]\nwidth = {}\nheight = {}",
            cam.width, cam.height
        );
        for (key, x) in [
            ("fx", cam.fx),
            ("fy", cam.fy),
            ("cx", cam.cx),
            ("cy", cam.cy),
            ("k1", d.k1),
            ("k2", d.k2),
            ("p1", d.p1),
            ("p2", d.p2),
        ] {
            let _ = writeln!(out, "{key} = {x:?}");
        }
        out.push('\n');
    }
    let r = &rig.right_from_left_r;
    let rows: Vec<String> = (0..3)
        .flat_map(|i| (0..3).map(move |j| format!("{:?}", r[(i, j)])))
        .collect();
    let t = &rig.right_from_left_t;
    let _ = writeln!(
        out,
        "[extrinsics]  # X_right = R·X_left + T\nr = [{}]  # row-major\nt = [{:?}, {:?}, {:?}]  # metres",
        rows.join(", "),
        t.x,
        t.y,
        t.z
    );
    out
}

#[cfg(test)]
mod tests;
