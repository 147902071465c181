use super::*;

fn impulse(w: usize, h: usize, x: usize, y: usize) -> Plane {
    let mut p = Plane::zeros(w, h);
    p.data[y * w + x] = 1.0;
    p
}

#[test]
fn kernel_is_normalised_with_the_requested_sigma() {
    for sigma in [0.8f32, 1.226, 1.6, 3.09] {
        let k = gaussian_half_kernel(sigma);
        assert_eq!(k.len() - 1, (4.0 * sigma).round() as usize);
        let sum = k[0] + 2.0 * k[1..].iter().sum::<f32>();
        let var: f32 = 2.0
            * k.iter()
                .enumerate()
                .map(|(i, v)| (i * i) as f32 * v)
                .sum::<f32>();
        assert!((sum - 1.0).abs() < 1e-6);
        assert!(
            (var.sqrt() / sigma - 1.0).abs() < 1e-3,
            "σ {sigma}: {}",
            var.sqrt()
        );
    }
}

#[test]
fn blur_of_an_impulse_is_the_separable_gaussian() {
    let (w, h, sigma) = (41, 37, 2.0f32);
    let mut out = Plane::zeros(0, 0);
    blur(&impulse(w, h, 20, 18), sigma, &mut out, &mut Vec::new());
    let k = gaussian_half_kernel(sigma);
    for y in 0..h {
        for x in 0..w {
            let (dx, dy) = (x.abs_diff(20), y.abs_diff(18));
            let want = k.get(dx).copied().unwrap_or(0.0) * k.get(dy).copied().unwrap_or(0.0);
            assert!((out.at(x, y) - want).abs() < 1e-7, "({x}, {y})");
        }
    }
}

#[test]
fn blurs_compose_by_adding_variances() {
    let (w, h) = (64, 64);
    let mut src = Plane::zeros(w, h);
    for (i, v) in src.data.iter_mut().enumerate() {
        let (x, y) = ((i % w) as f32, (i / w) as f32);
        *v = 0.5 + 0.3 * (0.7 * x).sin() * (0.45 * y + 0.3).cos();
    }
    let (a, b) = (1.2f32, 1.6f32);
    let (mut once, mut twice, mut direct) =
        (Plane::zeros(0, 0), Plane::zeros(0, 0), Plane::zeros(0, 0));
    blur(&src, a, &mut once, &mut Vec::new());
    blur(&once, b, &mut twice, &mut Vec::new());
    blur(&src, (a * a + b * b).sqrt(), &mut direct, &mut Vec::new());
    let max_err = (16..48)
        .flat_map(|y| (16..48).map(move |x| (x, y)))
        .map(|(x, y)| (twice.at(x, y) - direct.at(x, y)).abs())
        .fold(0.0f32, f32::max);
    assert!(max_err < 2e-4, "{max_err}");
}

#[test]
fn reflection_does_not_repeat_the_edge() {
    assert_eq!(reflect(-1, 5), 1);
    assert_eq!(reflect(-4, 5), 4);
    assert_eq!(reflect(5, 5), 3);
    assert_eq!(reflect(-9, 5), 1);
    assert_eq!(reflect(13, 5), 3);
    assert_eq!(reflect(7, 1), 0);
}

#[test]
fn upsampling_keeps_the_input_on_even_pixels_and_decimation_inverts_it() {
    let src = Plane {
        w: 3,
        h: 2,
        data: vec![0.0, 0.2, 0.4, 0.6, 0.8, 1.0],
    };
    let up = upsample2(&src);
    assert_eq!((up.w, up.h), (6, 4));
    assert_eq!(up.at(2, 2), 0.8);
    assert!((up.at(1, 0) - 0.1).abs() < 1e-7);
    assert!((up.at(1, 1) - 0.4).abs() < 1e-7);
    assert_eq!(up.at(5, 3), 1.0);
    assert_eq!(downsample2(&up), src);
}

#[test]
fn octaves_follow_opencv_and_each_starts_at_twice_the_blur() {
    assert_eq!(octave_count(320, 240, false), 6);
    assert_eq!(octave_count(320, 240, true), 7);
    assert_eq!(octave_count(1226, 370, false), 7);
    let sig = incremental_sigmas(3, 1.6);
    let total: f32 = sig[1..=3].iter().map(|s| s * s).sum::<f32>() + 1.6 * 1.6;
    assert!((total.sqrt() - 3.2).abs() < 1e-5);
    let img = GrayImage::from_vec(64, 48, (0..64 * 48).map(|i| (i * 7 % 251) as u8).collect())
        .expect("64x48");
    let spec = PyramidSpec {
        scales_per_octave: 3,
        sigma: 1.6,
        assumed_blur: 0.5,
        upsample: false,
    };
    let oct = build(&img, &spec);
    assert_eq!(oct.len(), octave_count(64, 48, false));
    assert_eq!((oct[1].gauss[0].w, oct[1].gauss[0].h), (32, 24));
    assert_eq!(oct[1].gauss[0].at(5, 7), oct[0].gauss[3].at(10, 14));
    assert!(oct.iter().all(|o| o.gauss.len() == 6 && o.dog.len() == 5));
    let d = &oct[0].dog[2];
    assert_eq!(
        d.at(9, 9),
        oct[0].gauss[3].at(9, 9) - oct[0].gauss[2].at(9, 9)
    );
}

/// Rows then columns, each output sample summed directly over the reflected taps.
fn naive_blur(src: &Plane, sigma: f32) -> Plane {
    let k = gaussian_half_kernel(sigma);
    let r = k.len() as isize - 1;
    let (w, h) = (src.w, src.h);
    let tap = |d: isize| k[d.unsigned_abs()];
    let mut rows = Plane::zeros(w, h);
    for y in 0..h {
        for x in 0..w {
            rows.data[y * w + x] = (-r..=r)
                .map(|d| tap(d) * src.at(reflect(x as isize + d, w), y))
                .sum();
        }
    }
    let mut out = Plane::zeros(w, h);
    for y in 0..h {
        for x in 0..w {
            out.data[y * w + x] = (-r..=r)
                .map(|d| tap(d) * rows.at(x, reflect(y as isize + d, h)))
                .sum();
        }
    }
    out
}

#[test]
fn ring_buffered_blur_and_its_dog_match_the_direct_sums_for_any_height() {
    // σ = 2.45: r = 10, a ring of 21 lines; heights below, at and above it.
    let sigma = 2.45f32;
    let mut tmp = Vec::new();
    for (w, h) in [(9, 1), (13, 4), (11, 21), (10, 22), (17, 60)] {
        let mut src = Plane::zeros(w, h);
        for (i, v) in src.data.iter_mut().enumerate() {
            *v = ((i * 37 + 11) % 101) as f32 / 100.0;
        }
        let (mut out, mut dog) = (Plane::zeros(0, 0), Plane::zeros(0, 0));
        blur_and_dog(&src, sigma, &mut out, &mut dog, &mut tmp);
        let want = naive_blur(&src, sigma);
        assert_eq!((out.w, out.h, dog.w, dog.h), (w, h, w, h));
        for (i, (a, b)) in out.data.iter().zip(&want.data).enumerate() {
            assert!((a - b).abs() < 1e-5, "{w}x{h} at {i}: {a} vs {b}");
        }
        for ((d, o), s) in dog.data.iter().zip(&out.data).zip(&src.data) {
            assert_eq!(*d, o - s);
        }
    }
}
