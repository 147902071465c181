//! SIFT at the thesis resolution: `detect_and_describe` on 320x240 views of real frames
//! (KITTI 06 frame 0 and Middlebury Motorcycle left: centre crop to 4:3, area-resampled), in
//! the default mode (first octave = input), up-sampled (OpenCV's first octave) and
//! up-sampled with `coarse_descriptors` (orientations and descriptors at half resolution), and
//! `match_descriptors` between two consecutive KITTI frames.
//!
//! Budget: ≤ 15 ms per 320x240 image on one core; OpenCV's `SIFT_create()` on one thread
//! beside it: `tools/sift-compare`.
//!
//! Run: `cargo bench --bench sift` (falls back to a synthetic texture, named so, when
//! `../shared/data` is missing).

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use navgate::sensors::dataset::read_gray_png;
use navgate::vision::sift::{detect_and_describe, match_descriptors, SiftParams};
use navgate::vision::GrayImage;
use std::path::PathBuf;
use std::time::Duration;

/// Centre crop to 4:3, then area resampling (each output pixel averages the input area it
/// covers, fractional pixels weighted) to 320x240.
fn view_320x240(img: &GrayImage) -> GrayImage {
    let (w, h) = (f64::from(img.width), f64::from(img.height));
    let cw = w.min((h * 4.0 / 3.0).round());
    let ch = (cw * 0.75).round();
    let (x0, y0) = (((w - cw) / 2.0).floor(), ((h - ch) / 2.0).floor());
    let (sx, sy) = (cw / 320.0, ch / 240.0);
    let mut out = GrayImage::new(320, 240, 0);
    let overlap = |lo: f64, hi: f64, p: f64| (hi.min(p + 1.0) - lo.max(p)).max(0.0);
    for oy in 0..240u32 {
        let (ya, yb) = (y0 + f64::from(oy) * sy, y0 + f64::from(oy + 1) * sy);
        for ox in 0..320u32 {
            let (xa, xb) = (x0 + f64::from(ox) * sx, x0 + f64::from(ox + 1) * sx);
            let (mut sum, mut area) = (0.0, 0.0);
            for py in ya.floor() as u32..(yb.ceil() as u32).min(img.height) {
                let wy = overlap(ya, yb, f64::from(py));
                for px in xa.floor() as u32..(xb.ceil() as u32).min(img.width) {
                    let a = wy * overlap(xa, xb, f64::from(px));
                    sum += a * f64::from(img.get(px, py).unwrap_or(0));
                    area += a;
                }
            }
            out.set(ox, oy, (sum / area).round() as u8);
        }
    }
    out
}

fn synthetic(seed: f64) -> GrayImage {
    let mut img = GrayImage::new(320, 240, 0);
    for y in 0..240 {
        for x in 0..320 {
            let (u, v) = (f64::from(x), f64::from(y));
            let g = 128.0
                + 45.0 * (0.21 * u + 0.07 * v + seed).sin() * (0.05 * v).cos()
                + 35.0 * (-0.09 * u + 0.33 * v + 1.3).sin()
                + 25.0 * ((0.011 * (u - 160.0).powi(2) + 0.017 * (v - 120.0).powi(2)).sqrt()).cos();
            img.set(x, y, g.round().clamp(0.0, 255.0) as u8);
        }
    }
    img
}

/// The 320x240 view of a shared-data image, or a synthetic texture when it is missing.
fn load(rel: &str, seed: f64) -> (String, GrayImage) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data")
        .join(rel);
    match read_gray_png(&path) {
        Ok(img) => ("".into(), view_320x240(&img)),
        Err(_) => {
            println!(
                "SKIPPED: {} not present, benchmarking a synthetic texture",
                path.display()
            );
            ("synthetic_".into(), synthetic(seed))
        }
    }
}

fn bench(c: &mut Criterion) {
    let (tag_k, kitti0) = load("kitti_odometry/seq06_frames000-050/image_l/000000.png", 0.0);
    let (_, kitti1) = load("kitti_odometry/seq06_frames000-050/image_l/000001.png", 0.4);
    let (tag_m, moto) = load(
        "stereo_pairs_misc/middlebury_motorcycle/motorcycle_left.png",
        1.0,
    );
    let default = SiftParams::default();
    let upsample = SiftParams {
        upsample: true,
        ..SiftParams::default()
    };
    let coarse = SiftParams {
        coarse_descriptors: true,
        ..upsample.clone()
    };
    for (name, img) in [
        (format!("{tag_k}kitti"), &kitti0),
        (format!("{tag_m}middlebury"), &moto),
    ] {
        for (mode, params) in [
            ("default", &default),
            ("upsample", &upsample),
            ("upsample_coarse", &coarse),
        ] {
            let n = detect_and_describe(img, params).len();
            println!("sift {name} 320x240 {mode}: {n} features");
            c.bench_function(&format!("sift_320x240_{name}_{mode}"), |b| {
                b.iter(|| detect_and_describe(black_box(img), params))
            });
        }
    }
    let (fa, fb) = (
        detect_and_describe(&kitti0, &default),
        detect_and_describe(&kitti1, &default),
    );
    println!("match_descriptors: {} x {} features", fa.len(), fb.len());
    c.bench_function(
        &format!("match_descriptors_{tag_k}kitti_consecutive"),
        |b| b.iter(|| match_descriptors(black_box(&fa), black_box(&fb), 0.8)),
    );
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(Duration::from_secs(4));
    targets = bench
}
criterion_main!(benches);
