//! Patch matching cost (thesis eq. 4.57 over 3σ ellipses, eq. 4.48-4.49) and the patch
//! transforms (§4.8.4), at 320x240 with the default 11 × 11 patch.
//!
//! Budget: all matching in ~1 ms per frame (30 landmarks × 2 images, ellipses of 5-15 px radius).
//! Reports ns per NSSD candidate (sizes 7, 11, 15), a 10-px-radius ellipse search (≈ 314
//! candidates + 4 sub-pixel neighbours), one capture of a 23 × 23 source window (529
//! undistortions) and one fronto-parallel / affine warp of an 11 × 11 patch.
//!
//! Run: `cargo bench --bench patch`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use nalgebra::{Isometry3, Matrix2, Translation3, UnitQuaternion, Vector2, Vector3};
use navgate::camera::projection::focal_px_for_hfov;
use navgate::camera::{CameraIntrinsics, Distortion};
use navgate::vision::patch::{search_ellipse, Patch, SearchRegion, SearchResult};
use navgate::vision::warp::{warp_affine, warp_fronto_parallel, PatchSource};
use navgate::vision::GrayImage;

fn texture(width: u32, height: u32) -> GrayImage {
    let mut img = GrayImage::new(width, height, 0);
    for y in 0..height {
        for x in 0..width {
            let (u, v) = (f64::from(x), f64::from(y));
            let g = 128.0
                + 45.0 * (0.61 * u + 0.27 * v).sin()
                + 35.0 * (-0.19 * u + 0.83 * v + 1.3).sin()
                + 25.0 * (0.47 * u - 0.52 * v + 0.4).cos();
            img.set(x, y, g.round().clamp(0.0, 255.0) as u8);
        }
    }
    img
}

fn thesis_camera() -> CameraIntrinsics {
    let distortion = Distortion::THESIS;
    let fx = focal_px_for_hfov(&distortion, 159.5, 100f64.to_radians()).expect("100° lens");
    CameraIntrinsics {
        width: 320,
        height: 240,
        fx,
        fy: fx,
        cx: 159.5,
        cy: 119.5,
        distortion,
    }
}

fn bench(c: &mut Criterion) {
    let img = texture(320, 240);
    for size in [7, 11, 15] {
        let template = Patch::extract(&img, 100, 90, size).expect("fits");
        c.bench_function(&format!("nssd_candidate_{size}x{size}"), |b| {
            b.iter(|| template.score_at(black_box(&img), black_box(160), black_box(120)))
        });
    }
    let template = Patch::extract(&img, 160, 120, 11).expect("fits");
    let sigma_px = 10.0 / 3.0;
    let region = SearchRegion::new(
        Vector2::new(161.3, 118.6),
        Matrix2::identity() * (sigma_px * sigma_px),
        3.0,
    )
    .expect("spd");
    let SearchResult::Found(_) = search_ellipse(&img, &template, &region, 0.5) else {
        panic!("the bench search must find its patch");
    };
    let b = region.bounding_box(320, 240, 11).expect("inside");
    let inside = (b.y0..=b.y1)
        .flat_map(|y| (b.x0..=b.x1).map(move |x| (x, y)))
        .filter(|&(x, y)| region.contains(x, y))
        .count();
    eprintln!("search_ellipse_r10px_11x11 scores {inside} candidates (+4 sub-pixel neighbours)");
    c.bench_function("search_ellipse_r10px_11x11", |b| {
        b.iter(|| search_ellipse(black_box(&img), &template, black_box(&region), 0.5))
    });

    let cam = thesis_camera();
    let source = PatchSource::capture(&img, &cam, 200, 150, 11, 8.0).expect("fits");
    let now_from_capture = Isometry3::from_parts(
        Translation3::new(0.3, 0.0, -1.5),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.1),
    );
    c.bench_function("patch_source_capture_11x11", |b| {
        b.iter(|| PatchSource::capture(black_box(&img), &cam, 200, 150, 11, 8.0))
    });
    c.bench_function("warp_fronto_parallel_11x11", |b| {
        b.iter(|| warp_fronto_parallel(&source, &cam, black_box(&now_from_capture), 11))
    });
    c.bench_function("warp_affine_11x11", |b| {
        b.iter(|| warp_affine(&source, &cam, black_box(&now_from_capture), 11))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
