use super::*;

#[test]
fn fast_atan2_is_within_its_bound_over_all_directions() {
    let mut max_err = 0.0f64;
    for k in 0..20_000 {
        let a = k as f64 * std::f64::consts::TAU / 20_000.0;
        for r in [1e-3, 1.0, 250.0] {
            let (y, x) = ((r * a.sin()) as f32, (r * a.cos()) as f32);
            let got = f64::from(fast_atan2(y, x));
            assert!((0.0..std::f64::consts::TAU).contains(&got), "{got}");
            let want = f64::from(y)
                .atan2(f64::from(x))
                .rem_euclid(std::f64::consts::TAU);
            let mut e = (got - want).abs();
            e = e.min(std::f64::consts::TAU - e);
            max_err = max_err.max(e);
        }
    }
    assert!(max_err < 2e-5, "{max_err}");
    assert_eq!(fast_atan2(0.0, 0.0), 0.0);
}

fn uniform_map(w: usize, h: usize, ori: impl Fn(usize, usize) -> f32) -> GradientMap {
    let mut g = GradientMap {
        w,
        h,
        mag: vec![1.0; w * h],
        ori: vec![0.0; w * h],
    };
    for y in 0..h {
        for x in 0..w {
            g.ori[y * w + x] = ori(x, y);
        }
    }
    g
}

#[test]
fn one_direction_gives_one_orientation_at_the_bin_centre() {
    for deg in [0.0f32, 30.0, 250.0, 350.0] {
        let g = uniform_map(60, 60, |_, _| deg.to_radians());
        let mut out = Vec::new();
        orientations(&g, 30.2, 29.7, 2.0, &mut out);
        assert_eq!(out.len(), 1, "{deg}: {out:?}");
        assert!((out[0].to_degrees() - deg).abs() < 1e-3, "{deg}: {out:?}");
    }
}

#[test]
fn a_direction_between_bins_is_interpolated() {
    // Half the window at 40°, half at 50°: the peak lies between the bins.
    let g = uniform_map(60, 60, |x, _| {
        if x < 30 { 40f32 } else { 50f32 }.to_radians()
    });
    let mut out = Vec::new();
    orientations(&g, 29.5, 30.0, 2.0, &mut out);
    assert_eq!(out.len(), 1, "{out:?}");
    assert!((out[0].to_degrees() - 45.0).abs() < 0.5, "{out:?}");
}

#[test]
fn two_equal_directions_give_two_orientations() {
    let g = uniform_map(60, 60, |x, _| {
        if x < 30 { 20f32 } else { 200f32 }.to_radians()
    });
    let mut out = Vec::new();
    orientations(&g, 29.5, 30.0, 2.0, &mut out);
    out.sort_by(f32::total_cmp);
    assert_eq!(out.len(), 2, "{out:?}");
    assert!((out[0].to_degrees() - 20.0).abs() < 0.5 && (out[1].to_degrees() - 200.0).abs() < 0.5);
    // A weaker second direction (below 80 % of the peak) is not reported.
    let g = uniform_map(60, 60, |x, _| {
        if x < 27 { 20f32 } else { 200f32 }.to_radians()
    });
    out.clear();
    orientations(&g, 29.5, 30.0, 2.0, &mut out);
    assert_eq!(out.len(), 1, "{out:?}");
}

#[test]
fn gradient_map_of_a_ramp() {
    let (w, h) = (8, 6);
    let p = Plane {
        w,
        h,
        data: (0..w * h)
            .map(|i| 0.1 * (i % w) as f32 - 0.2 * (i / w) as f32)
            .collect(),
    };
    let g = gradient_map(&p);
    let i = 3 * w + 4;
    // Lx = 0.2, Ly = −0.4 (y down): direction below the x axis on the screen.
    assert!((g.mag[i] - (0.2f32.powi(2) + 0.4f32.powi(2)).sqrt()).abs() < 1e-6);
    let want = (-0.4f32).atan2(0.2).rem_euclid(std::f32::consts::TAU);
    assert!((g.ori[i] - want).abs() < 2e-5);
    assert_eq!(g.mag[0], 0.0);
}
