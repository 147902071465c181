//! Stereo consistency: corners matched along the distorted epipolar curve, triangulated,
//! against the ray-cast depth.

use super::support::{exact, pose, thesis_rig, triangulate};
use nalgebra::{Vector2, Vector3};
use navgate::camera::StereoRig;
use navgate::sim::render::{RenderOptions, Renderer};
use navgate::sim::scene::Scene;
use navgate::vision::corners::shi_tomasi;
use navgate::vision::GrayImage;

/// Shi-Tomasi corners of the left image matched along the (curved, distorted) epipolar line
/// by 7x7 SSD, triangulated and compared with the ray-cast depth of that pixel.
pub fn stereo_consistency(scene: &Scene, label: &str) {
    let rig = thesis_rig();
    let world_from_left = pose(
        Vector3::new(-1.0, 2.0, 1.4),
        std::f64::consts::FRAC_PI_2 + 0.05,
    );
    let opts = RenderOptions {
        noise_sigma: 1.0,
        ..exact(4)
    };
    let renderer = Renderer::new(scene, &rig, opts);
    let (left, right) = renderer.render(scene, &world_from_left, &[], 1.0, 7);
    let depth = renderer.depth_map(&world_from_left, &[]);
    let corners = shi_tomasi(&left, 3, 2000.0, 6, 300);
    let (f, b) = (rig.left.fx, rig.baseline_m());
    let (mut matched, mut good) = (0, 0);
    for c in corners
        .iter()
        .filter(|c| c.x >= 10 && c.y >= 10 && c.x < 310 && c.y < 230)
    {
        let pl = Vector2::new(f64::from(c.x), f64::from(c.y));
        let Some(pr) = match_along_epipolar(&rig, &left, &right, pl) else {
            continue;
        };
        let Some(p) = triangulate(&rig, pl, pr) else {
            continue;
        };
        let truth = f64::from(depth[(c.y * 320 + c.x) as usize]);
        if !truth.is_finite() {
            continue;
        }
        matched += 1;
        let tolerance = truth * truth / (f * b);
        if (p.z - truth).abs() <= tolerance {
            good += 1;
        }
    }
    println!(
        "{label}: {good} of {matched} matches within z²/(f·b) of the ray-cast depth ({} corners)",
        corners.len()
    );
    assert!(matched >= 60, "{label}: only {matched} matches");
    assert!(
        good * 10 >= matched * 9,
        "{label}: only {good} of {matched} matches have the right depth"
    );
}

/// The best 7x7 SSD match of `pl` along its epipolar curve for depths 1.5-80 m, refined by a
/// parabola through the neighbouring inverse depths; `None` when ambiguous (a second minimum
/// more than 2 px away within 1.2× the best).
fn match_along_epipolar(
    rig: &StereoRig,
    left: &GrayImage,
    right: &GrayImage,
    pl: Vector2<f64>,
) -> Option<Vector2<f64>> {
    let n = rig.left.undistort_pixel(pl, 1e-6)?;
    let at_inverse_depth = |w: f64| {
        rig.right
            .project(&rig.right_from_left(&(Vector3::new(n.x, n.y, 1.0) / w)))
    };
    let patch_ssd = |pr: Vector2<f64>| -> Option<f64> {
        let mut ssd = 0.0;
        for dy in -3..=3 {
            for dx in -3..=3 {
                let a = f64::from(left.get((pl.x as i64 + dx) as u32, (pl.y as i64 + dy) as u32)?);
                let b = right.sample_bilinear(pr.x + dx as f64, pr.y + dy as f64)?;
                ssd += (a - b) * (a - b);
            }
        }
        Some(ssd)
    };
    let step = 0.25 / (rig.right.fx * rig.baseline_m());
    let samples: Vec<(f64, Vector2<f64>, f64)> = (0..)
        .map(|k| 1.0 / 80.0 + f64::from(k) * step)
        .take_while(|&w| w <= 1.0 / 1.5)
        .filter_map(|w| {
            let pr = at_inverse_depth(w)?;
            Some((w, pr, patch_ssd(pr)?))
        })
        .collect();
    let (i, best) = samples
        .iter()
        .enumerate()
        .min_by(|a, b| a.1 .2.total_cmp(&b.1 .2))?;
    let rival = samples
        .iter()
        .filter(|s| (s.1 - best.1).norm() > 2.0)
        .map(|s| s.2)
        .fold(f64::MAX, f64::min);
    if rival < 1.2 * best.2 || i == 0 || i + 1 >= samples.len() {
        return None;
    }
    let (a, c) = (samples[i - 1].2, samples[i + 1].2);
    let denom = a - 2.0 * best.2 + c;
    let shift = if denom > 0.0 {
        (0.5 * (a - c) / denom).clamp(-0.5, 0.5)
    } else {
        0.0
    };
    at_inverse_depth(best.0 + shift * step)
}
