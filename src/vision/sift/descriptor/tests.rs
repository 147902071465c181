use super::*;

fn map(w: usize, h: usize, f: impl Fn(usize, usize) -> (f32, f32)) -> GradientMap {
    let mut g = GradientMap {
        w,
        h,
        mag: vec![0.0; w * h],
        ori: vec![0.0; w * h],
    };
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let (m, o) = f(x, y);
            g.mag[y * w + x] = m;
            g.ori[y * w + x] = o;
        }
    }
    g
}

fn norm(d: &[u8; 128]) -> f32 {
    d.iter().map(|&v| f32::from(v).powi(2)).sum::<f32>().sqrt()
}

#[test]
fn gradients_along_the_keypoint_orientation_fill_bin_zero_of_every_cell() {
    let angle = 1.1f32;
    let g = map(80, 80, |_, _| (1.0, angle));
    let d = describe(&g, 40.0, 40.0, 2.0, angle, &mut Scratch::default());
    let off_bin: u32 = d
        .iter()
        .enumerate()
        .filter(|(k, _)| k % 8 != 0)
        .map(|(_, &v)| u32::from(v))
        .sum();
    assert_eq!(off_bin, 0, "{d:?}");
    assert!((0..16).all(|c| d[c * 8] > 0));
    assert!((norm(&d) - 512.0).abs() < 8.0, "{}", norm(&d));
    // Gaussian weighting: the four centre cells outweigh the corners.
    assert!(d[5 * 8] > d[0] && d[10 * 8] > d[15 * 8]);
}

#[test]
fn a_dominant_cell_is_clamped_at_0_2_before_renormalising() {
    // Strong gradients only in a small spot at the centre.
    let g = map(80, 80, |x, y| {
        let near = x.abs_diff(40) <= 1 && y.abs_diff(40) <= 1;
        (if near { 100.0 } else { 0.1 }, 0.3)
    });
    let d = describe(&g, 40.0, 40.0, 2.0, 0.0, &mut Scratch::default());
    let max = *d.iter().max().expect("128 values");
    // Without the clamp the centre bins would hold nearly all of the norm (≈ 255 after the
    // saturation); with it they are limited by the renormalised 0.2 share.
    assert!(max < 255, "{max}");
    assert!(d.iter().filter(|&&v| v > 0).count() > 16);
}

#[test]
fn rotating_the_gradient_field_with_the_keypoint_keeps_the_descriptor() {
    let (w, c) = (81usize, 40usize);
    let field = |x: f32, y: f32| {
        let m = 1.0 + 0.5 * (0.3 * x).sin() * (0.21 * y).cos();
        let o = (0.17 * x + 0.05 * y * y).rem_euclid(std::f32::consts::TAU);
        (m, o)
    };
    let g = map(w, w, |x, y| field(x as f32 - c as f32, y as f32 - c as f32));
    // Rotate by +90° (image axes): point (dx, dy) → (−dy, dx), direction + π/2.
    let r = map(w, w, |x, y| {
        let (dx, dy) = (x as f32 - c as f32, y as f32 - c as f32);
        let (m, o) = field(dy, -dx);
        (
            m,
            (o + std::f32::consts::FRAC_PI_2).rem_euclid(std::f32::consts::TAU),
        )
    });
    let angle = 0.4f32;
    let mut scratch = Scratch::default();
    let a = describe(&g, c as f32, c as f32, 2.5, angle, &mut scratch);
    let b = describe(
        &r,
        c as f32,
        c as f32,
        2.5,
        angle + std::f32::consts::FRAC_PI_2,
        &mut scratch,
    );
    let d2: u32 = a
        .iter()
        .zip(&b)
        .map(|(&x, &y)| (i32::from(x) - i32::from(y)).pow(2) as u32)
        .sum();
    assert!(d2 <= 16, "d² {d2}");
    let other = describe(&g, c as f32, c as f32, 2.5, angle + 0.7, &mut scratch);
    let d2o: u32 = a
        .iter()
        .zip(&other)
        .map(|(&x, &y)| (i32::from(x) - i32::from(y)).pow(2) as u32)
        .sum();
    assert!(d2o > 2000, "another orientation should differ: d² {d2o}");
}
