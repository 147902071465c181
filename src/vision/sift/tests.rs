use super::testscene::{similarity, Scene};
use super::*;
use std::f64::consts::{FRAC_PI_2, TAU};
use std::path::PathBuf;

/// Wrapped angle difference in `(−π, π]`.
fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(TAU);
    if d > std::f64::consts::PI {
        d - TAU
    } else {
        d
    }
}

fn blob_image(w: u32, centre: Vector2<f64>, sigma: f64) -> GrayImage {
    let mut img = GrayImage::new(w, w, 0);
    for y in 0..w {
        for x in 0..w {
            let d2 = (Vector2::new(f64::from(x), f64::from(y)) - centre).norm_squared();
            let v = 60.0 + 150.0 * (-0.5 * d2 / (sigma * sigma)).exp();
            img.set(x, y, v.round() as u8);
        }
    }
    img
}

/// The DoG `L(kσ) − L(σ)` of a Gaussian blob of σ_b peaks at `σ² = (σ_b² − 0.5²)/k` (the
/// centre value of a 2-D Gaussian is ∝ 1/σ²; 0.5 is the blur assumed in the input).
fn expected_blob_sigma(sigma_blob: f64) -> f64 {
    ((sigma_blob * sigma_blob - 0.25) / 2f64.powf(1.0 / 3.0)).sqrt()
}

#[test]
fn blob_is_found_at_its_centre_and_scale() {
    for (sigma_b, upsample) in [(2.5, false), (4.0, false), (7.0, false), (1.5, true)] {
        let centre = Vector2::new(47.3, 48.6);
        let img = blob_image(96, centre, sigma_b);
        let params = SiftParams {
            upsample,
            ..SiftParams::default()
        };
        let feats = detect_and_describe(&img, &params);
        let best = feats.first().expect("the blob is detected");
        let want = expected_blob_sigma(sigma_b);
        println!(
            "σ_b {sigma_b}: at {:?}, σ {:.3} (want {want:.3}), {} features",
            best.px,
            best.scale_px,
            feats.len()
        );
        assert!((best.px - centre).norm() < 0.25, "position {:?}", best.px);
        let rel = f64::from(best.scale_px) / want;
        assert!(
            (0.95..1.05).contains(&rel),
            "σ {} want {want}",
            best.scale_px
        );
    }
}

#[test]
fn exact_90_degree_rotation_gives_the_same_keypoints_rotated() {
    // 161 = 5·2⁵ + 1: every octave samples the same scene points in both images.
    let n = 161u32;
    let scene = Scene::new(7, f64::from(n), f64::from(n));
    let a = scene.render(n, n, |p| p, |v| v);
    let mut b = GrayImage::new(n, n, 0);
    for y in 0..n {
        for x in 0..n {
            // b(x', y') = a(x, y) with x' = n − 1 − y, y' = x.
            b.set(n - 1 - y, x, a.get(x, y).expect("inside"));
        }
    }
    let params = SiftParams::default();
    let (fa, fb) = (
        detect_and_describe(&a, &params),
        detect_and_describe(&b, &params),
    );
    assert!(fa.len() > 40, "{} features", fa.len());
    let last = f64::from(n - 1);
    let (mut found, mut interior, mut same_desc) = (0, 0, 0);
    for f in &fa {
        let want = Vector2::new(last - f.px.y, f.px.x);
        let want_angle = f64::from(f.orientation_rad) + FRAC_PI_2;
        let partner = fb.iter().find(|g| {
            (g.px - want).norm() < 0.02
                && (g.scale_px / f.scale_px - 1.0).abs() < 1e-3
                && angle_diff(f64::from(g.orientation_rad), want_angle).abs() < 0.01
        });
        if let Some(g) = partner {
            found += 1;
            // Octave o > 0 covers input pixels 0 … n − 2 of each image (⌊n/2⌋ decimation),
            // so its reflected borders differ; away from them the levels are identical.
            let margin = [f.px.x, f.px.y, last - f.px.x, last - f.px.y]
                .into_iter()
                .fold(f64::INFINITY, f64::min);
            if margin < 24.0 * 2f64.powi(f.octave) {
                continue;
            }
            interior += 1;
            let d2 = squared_distance(&f.descriptor, &g.descriptor);
            same_desc += usize::from(d2 <= 8);
        }
    }
    println!(
        "{found} of {} ({} in b); {same_desc} of {interior} interior with d² ≤ 8",
        fa.len(),
        fb.len()
    );
    assert!(found as f64 >= 0.9 * fa.len() as f64);
    assert!(interior >= 25, "{interior}");
    assert!(same_desc as f64 >= 0.95 * f64::from(interior));
}

/// Pairs `(i, j)` of features whose positions agree within `tol` px under `b_from_a` and
/// whose scales agree within 15 %; of several (one location, several orientations) the one
/// whose orientation is nearest `a`'s plus `angle`.
fn correspondences(
    fa: &[SiftFeature],
    fb: &[SiftFeature],
    b_from_a: impl Fn(Vector2<f64>) -> Vector2<f64>,
    angle: f64,
    tol: f64,
) -> Vec<(usize, usize)> {
    fa.iter()
        .enumerate()
        .filter_map(|(i, f)| {
            let want = b_from_a(f.px);
            let turn = |g: &SiftFeature| {
                let d = f64::from(g.orientation_rad) - f64::from(f.orientation_rad);
                angle_diff(d, angle).abs()
            };
            fb.iter()
                .enumerate()
                .filter(|(_, g)| {
                    (g.px - want).norm() < tol
                        && (f64::from(g.scale_px / f.scale_px) - 1.0).abs() < 0.15
                })
                .min_by(|a, b| turn(a.1).total_cmp(&turn(b.1)))
                .map(|(j, _)| (i, j))
        })
        .collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn descriptors_are_invariant_to_rotation_and_brightness() {
    let (w, h) = (200u32, 160u32);
    let scene = Scene::new(11, f64::from(w), f64::from(h));
    let centre = Vector2::new(99.5, 79.5);
    let a = scene.render(w, h, |p| p, |v| v);
    let angle = 30f64.to_radians();
    let b_from_a = similarity(angle, 1.0, centre);
    let a_from_b = similarity(-angle, 1.0, centre);
    let rotated = scene.render(w, h, a_from_b, |v| v);
    let brighter = scene.render(w, h, |p| p, |v| 0.6 * v + 40.0);
    let params = SiftParams::default();
    let fa = detect_and_describe(&a, &params);
    for (name, img, angle, map) in [
        (
            "rotation 30°",
            &rotated,
            angle,
            &b_from_a as &dyn Fn(_) -> _,
        ),
        ("brightness 0.6·I + 40", &brighter, 0.0, &|p| p),
    ] {
        let fb = detect_and_describe(img, &params);
        let pairs = correspondences(&fa, &fb, map, angle, 1.0);
        let angle_err: Vec<f64> = pairs
            .iter()
            .map(|&(i, j)| {
                let d = f64::from(fb[j].orientation_rad) - f64::from(fa[i].orientation_rad);
                angle_diff(d, angle).abs()
            })
            .collect();
        let same: Vec<f64> = pairs
            .iter()
            .map(|&(i, j)| f64::from(squared_distance(&fa[i].descriptor, &fb[j].descriptor)).sqrt())
            .collect();
        let other: Vec<f64> = pairs
            .iter()
            .zip(pairs.iter().skip(1))
            .map(|(&(i, _), &(_, j))| {
                f64::from(squared_distance(&fa[i].descriptor, &fb[j].descriptor)).sqrt()
            })
            .collect();
        let good = angle_err.iter().filter(|&&e| e < 0.1).count();
        let (m_same, m_other) = (median(same), median(other));
        println!(
            "{name}: {} pairs of {} features, {good} within 0.1 rad, median distance {m_same:.0} \
             (non-corresponding {m_other:.0})",
            pairs.len(),
            fa.len()
        );
        assert!(pairs.len() as f64 > 0.5 * fa.len() as f64);
        assert!(good as f64 >= 0.85 * pairs.len() as f64);
        assert!(m_same < 0.15 * m_other, "{m_same} vs {m_other}");
    }
}

#[test]
fn matching_a_rotated_scaled_copy_gives_mostly_correct_matches() {
    let (w, h) = (240u32, 180u32);
    let scene = Scene::new(3, f64::from(w), f64::from(h));
    let centre = Vector2::new(119.5, 89.5);
    let a = scene.render(w, h, |p| p, |v| v);
    let (angle, scale) = (30f64.to_radians(), 0.8);
    let b_from_a = similarity(angle, scale, centre);
    let b = scene.render(w, h, similarity(-angle, 1.0 / scale, centre), |v| v);
    let params = SiftParams::default();
    let (fa, fb) = (
        detect_and_describe(&a, &params),
        detect_and_describe(&b, &params),
    );
    let matches = match_descriptors(&fa, &fb, 0.8);
    let correct = matches
        .iter()
        .filter(|&&(i, j, _)| (b_from_a(fa[i].px) - fb[j].px).norm() < 3.0)
        .count();
    println!(
        "{correct} of {} matches correct ({} / {} features)",
        matches.len(),
        fa.len(),
        fb.len()
    );
    assert!(matches.len() >= 40);
    assert!(correct as f64 >= 0.9 * matches.len() as f64);
}

#[test]
fn max_features_keeps_the_strongest() {
    let scene = Scene::new(5, 160.0, 120.0);
    let img = scene.render(160, 120, |p| p, |v| v);
    let all = detect_and_describe(&img, &SiftParams::default());
    let few = detect_and_describe(
        &img,
        &SiftParams {
            max_features: Some(10),
            ..SiftParams::default()
        },
    );
    assert!(all.len() > 10);
    assert_eq!(few.len(), 10);
    assert!(all.windows(2).all(|p| p[0].response >= p[1].response));
    assert_eq!(few, all[..10].to_vec());
}

#[test]
fn tiny_and_flat_images_give_no_features() {
    for (w, h) in [(1, 1), (7, 30), (12, 12), (40, 11)] {
        let img = GrayImage::new(w, h, 90);
        assert!(detect_and_describe(&img, &SiftParams::default()).is_empty());
    }
    let scene = Scene::new(1, 16.0, 16.0);
    let small = scene.render(16, 16, |p| p, |v| v);
    assert!(detect_and_describe(&small, &SiftParams::default()).len() < 5);
}

fn kitti_frame(side: &str) -> Option<GrayImage> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/kitti_odometry/seq06_frames000-050")
        .join(side)
        .join("000000.png");
    if !path.exists() {
        println!("SKIPPED: {} not present", path.display());
        return None;
    }
    Some(read_gray8_png(&path))
}

/// An 8-bit grey PNG (as the KITTI frames are), decoded with the `png` crate alone: the dataset
/// readers' converting reader is the I/O edge's, not vision's.
fn read_gray8_png(path: &std::path::Path) -> GrayImage {
    let file = std::fs::File::open(path).expect("KITTI frame opens");
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .expect("KITTI frame is a PNG");
    let mut buf = vec![0u8; reader.output_buffer_size().expect("fits in memory")];
    let info = reader.next_frame(&mut buf).expect("KITTI frame decodes");
    assert_eq!(
        (info.color_type, info.bit_depth),
        (png::ColorType::Grayscale, png::BitDepth::Eight),
        "{}: not 8-bit grey",
        path.display()
    );
    buf.truncate(info.buffer_size());
    GrayImage::from_vec(info.width, info.height, buf).expect("pixel count matches the size")
}

#[test]
fn kitti_stereo_matches_lie_on_epipolar_rows() {
    let (Some(left), Some(right)) = (kitti_frame("image_l"), kitti_frame("image_r")) else {
        return;
    };
    // OpenCV 4.x (up-sampled, ratio 0.8) on this pair: 1037 of 1122 matches (92.4 %).
    for (upsample, min_matches, min_fraction) in [(false, 300, 0.85), (true, 900, 0.9)] {
        let params = SiftParams {
            upsample,
            ..SiftParams::default()
        };
        let (fl, fr) = (
            detect_and_describe(&left, &params),
            detect_and_describe(&right, &params),
        );
        let matches = match_descriptors(&fl, &fr, 0.8);
        // Rectified pair: same row, disparity ≥ 0 (and below 200 px at 707 px focal length).
        let on_row = matches
            .iter()
            .filter(|&&(i, j, _)| {
                let d = fl[i].px - fr[j].px;
                d.y.abs() <= 1.5 && (-0.5..200.0).contains(&d.x)
            })
            .count();
        println!(
            "upsample {upsample}: {on_row} of {} matches on their epipolar row ({} / {} features)",
            matches.len(),
            fl.len(),
            fr.len()
        );
        assert!(matches.len() >= min_matches);
        assert!(on_row as f64 >= min_fraction * matches.len() as f64);
    }
}

#[test]
fn coarse_descriptors_agree_with_the_full_resolution_ones() {
    // A scene rendered at half size: many keypoints below σ = 1.8 px (octave −1).
    let (w, h) = (200u32, 160u32);
    let scene = Scene::new(13, f64::from(2 * w), f64::from(2 * h));
    let img = scene.render(w, h, |p| 2.0 * p, |v| v);
    let full = SiftParams {
        upsample: true,
        ..SiftParams::default()
    };
    let coarse = SiftParams {
        coarse_descriptors: true,
        ..full.clone()
    };
    let (fa, fb) = (
        detect_and_describe(&img, &full),
        detect_and_describe(&img, &coarse),
    );
    // The same detections; orientations and descriptors from the half-resolution gradients.
    let fine = fb.iter().filter(|f| f.octave < 0).count();
    let pairs = correspondences(&fb, &fa, |p| p, 0.0, 1e-3);
    let turn = |&(i, j): &(usize, usize)| {
        let d = f64::from(fa[j].orientation_rad) - f64::from(fb[i].orientation_rad);
        angle_diff(d, 0.0).abs()
    };
    let close: Vec<_> = pairs.iter().filter(|p| turn(p) < 0.1).copied().collect();
    let dist = |i: usize, j: usize| {
        f64::from(squared_distance(&fb[i].descriptor, &fa[j].descriptor)).sqrt()
    };
    let same = median(close.iter().map(|&(i, j)| dist(i, j)).collect());
    let other = median(close.windows(2).map(|p| dist(p[0].0, p[1].1)).collect());
    println!(
        "{} of {} features ({fine} in octave −1) located as the full ones ({} of those), {} \
         within 0.1 rad; median distance {same:.0} (non-corresponding {other:.0})",
        pairs.len(),
        fb.len(),
        fa.len(),
        close.len()
    );
    assert!(fine > 40 && fine as f64 > 0.3 * fb.len() as f64);
    assert_eq!(pairs.len(), fb.len());
    // Measured: 311 of 393 (the orientation histograms see a quarter of the samples).
    assert!(close.len() as f64 >= 0.75 * pairs.len() as f64);
    assert!(same < 0.3 * other, "{same} vs {other}");
}
