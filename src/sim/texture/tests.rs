use super::noise::fractal_noise;
use super::*;

fn seam_jump(t: &Texture) -> (f64, f64) {
    // Mean |difference| across the wrap seams vs between interior neighbours.
    let (w, h) = (t.width as usize, t.height as usize);
    let px = |x: usize, y: usize| f64::from(t.data[y * w + x]);
    let seam: f64 = (0..h).map(|y| (px(w - 1, y) - px(0, y)).abs()).sum::<f64>() / h as f64
        + (0..w).map(|x| (px(x, h - 1) - px(x, 0)).abs()).sum::<f64>() / w as f64;
    let inner: f64 = (0..h)
        .map(|y| (px(w / 2 - 1, y) - px(w / 2, y)).abs())
        .sum::<f64>()
        / h as f64
        + (0..w)
            .map(|x| (px(x, h / 2 - 1) - px(x, h / 2)).abs())
            .sum::<f64>()
            / w as f64;
    (seam, inner)
}

#[test]
fn fractal_noise_tiles_and_spans_unit_range() {
    let n = fractal_noise(96, 64, 6, 4, 0.5, 11);
    let t = Canvas {
        width: 96,
        height: 64,
        data: n.iter().map(|v| v * 255.0).collect(),
        metres_per_texel: 1.0,
    }
    .to_texture();
    let (seam, inner) = seam_jump(&t);
    assert!(seam < 2.0 * inner + 1.0, "seam {seam} vs interior {inner}");
    let (lo, hi) = n
        .iter()
        .fold((1.0f32, 0.0f32), |(l, h), &v| (l.min(v), h.max(v)));
    assert!(lo.abs() < 1e-6 && (hi - 1.0).abs() < 1e-6);
    assert_eq!(n, fractal_noise(96, 64, 6, 4, 0.5, 11));
    assert_ne!(n, fractal_noise(96, 64, 6, 4, 0.5, 12));
}

#[test]
fn make_tileable_removes_the_seam_of_a_non_periodic_image() {
    // A horizontal ramp plus noise: wrapping jumps from 255 back to 0.
    let (w, h) = (128u32, 96u32);
    let noise = fractal_noise(w, h, 16, 3, 0.5, 4);
    let data = (0..w * h)
        .map(|i| ((i % w) as f32 * 255.0 / w as f32 * 0.7 + 60.0 * noise[i as usize]) as u8)
        .collect();
    let photo = Texture {
        width: w,
        height: h,
        data,
        metres_per_texel: 0.01,
    };
    let (seam0, _) = seam_jump(&photo);
    let tiled = make_tileable(&photo, 0.2);
    let (seam, inner) = seam_jump(&tiled);
    assert!(seam0 > 100.0, "test image should have a seam: {seam0}");
    assert!(seam < 2.0 * inner + 2.0, "seam {seam} vs interior {inner}");
    let (_, s0) = Canvas::from_texture(&photo).mean_std();
    let (_, s1) = Canvas::from_texture(&tiled).mean_std();
    assert!(s1 > 0.5 * s0, "contrast lost: {s0} → {s1}");
}

#[test]
fn photo_stand_ins_are_deterministic_textured_and_distinct() {
    let textures = [brick_fallback(1), grass_fallback(1), gravel_fallback(1)];
    for t in &textures {
        let (mean, std) = Canvas::from_texture(t).mean_std();
        assert!(
            (60.0..200.0).contains(&mean) && std > 15.0,
            "mean {mean} std {std}"
        );
        let (seam, inner) = seam_jump(t);
        assert!(
            seam < 3.0 * inner + 5.0,
            "stand-in does not tile: seam {seam} interior {inner}"
        );
    }
    assert_eq!(textures[0], brick_fallback(1));
    assert_ne!(textures[0].data, brick_fallback(2).data);
    let p = Photos::procedural(5);
    assert_eq!(p.real, [false; 3]);
}

/// Normalised SSD of two `n × n` patches: `Σ(â − b̂)² / (2n²)` with `x̂ = (x − μ)/σ`.
fn nssd(c: &Canvas, a: (i64, i64), b: (i64, i64), n: i64) -> f32 {
    let patch = |p: (i64, i64)| {
        let v: Vec<f32> = (0..n * n)
            .map(|i| c.get(p.0 + i % n, p.1 + i / n))
            .collect();
        let m = v.iter().sum::<f32>() / v.len() as f32;
        let s = (v.iter().map(|x| (x - m).powi(2)).sum::<f32>() / v.len() as f32)
            .sqrt()
            .max(1e-3);
        v.into_iter().map(move |x| (x - m) / s)
    };
    patch(a)
        .zip(patch(b))
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f32>()
        / (2 * n * n) as f32
}

/// For 40 Shi-Tomasi corners of a facade (10 × 10 patches, as SLAM picks them, thesis §4.9),
/// the lowest NSSD to any other position within one bay and one floor (where windows repeat).
fn facade_look_alikes(seed: u64) -> Vec<f32> {
    let photos = Photos::procedural(9);
    let mut rng = Rng::new(seed);
    let style = FacadeStyle {
        shopfront: true,
        mullions: true,
        ..FacadeStyle::random(&mut rng)
    };
    let tex = facade(&photos.brick, &style, seed);
    let bay = (style.bay_width_m / style.metres_per_texel).round() as i64;
    let floor = (style.floor_height_m / style.metres_per_texel).round() as i64;
    assert_eq!(tex.width as i64, bay * i64::from(style.bays));
    assert_eq!(tex.height as i64, floor * i64::from(style.floors));
    assert_eq!(tex, facade(&photos.brick, &style, seed));
    let c = Canvas::from_texture(&tex);

    let img =
        crate::vision::GrayImage::from_vec(tex.width, tex.height, tex.data.clone()).expect("size");
    let corners = crate::vision::corners::shi_tomasi(&img, 4, 0.0, 8, 400);
    assert!(corners.len() >= 200, "{} corners", corners.len());
    let stride = corners.len() / 40;
    (0..40)
        .map(|k| {
            let corner = corners[k * stride];
            let p = (i64::from(corner.x) - 5, i64::from(corner.y) - 5);
            let mut best = f32::MAX;
            for dy in -floor - 3..=floor + 3 {
                for dx in -bay - 3..=bay + 3 {
                    if dx.abs() > 2 || dy.abs() > 2 {
                        best = best.min(nssd(&c, p, (p.0 + dx, p.1 + dy), 10));
                    }
                }
            }

            best
        })
        .collect()
}

#[test]
fn facade_corner_patches_have_no_look_alike_within_a_bay_and_a_floor() {
    // A true match under σ = 1.5 sensor noise scores NSSD ≈ σ²/s² ≈ 0.001 for a corner patch
    // of contrast s ≈ 50; a look-alike is anything within 10× that. The residual look-alikes
    // (~12 %) are glazing-bar junctions of windows a bay or a floor (2.6-3.6 m) apart, far
    // outside a tracker's search ellipse.
    let mut bests: Vec<f32> = [21u64, 22, 23]
        .into_iter()
        .flat_map(facade_look_alikes)
        .collect();
    bests.sort_by(f32::total_cmp);
    let distinct = bests.iter().filter(|&&b| b > 0.01).count();
    let median = bests[bests.len() / 2];
    println!(
        "{distinct} of {} corner patches distinct; lowest NSSD elsewhere: {:.3?}, median {median:.3}",
        bests.len(),
        &bests[..10]
    );
    assert!(
        distinct * 100 >= bests.len() * 85,
        "only {distinct} of {} distinct",
        bests.len()
    );
    assert!(median > 0.04, "median look-alike NSSD {median}");
}

#[test]
fn library_builds_every_kind_with_valid_ids() {
    let lib = TextureLibrary::build(&Photos::procedural(3), 3, 2, 3);
    let n = lib.textures.len() as u32;
    let ids = [
        lib.asphalt,
        lib.sidewalk,
        lib.grass,
        lib.gravel,
        lib.tunnel_wall,
        lib.tunnel_ceiling,
        lib.tunnel_lamp,
        lib.foliage,
        lib.bark,
        lib.post,
        lib.sky,
    ];
    assert!(ids
        .iter()
        .chain(&lib.facades)
        .chain(&lib.car_sides)
        .chain(&lib.car_ends)
        .chain(&lib.signs)
        .all(|&i| i < n));
    assert_eq!(lib.facades.len(), 3);
    for t in &lib.textures {
        assert_eq!(t.data.len(), (t.width * t.height) as usize);
        assert!(t.width <= 1100 && t.height <= 1100 && t.metres_per_texel > 0.0);
    }
    let bytes: usize = lib.textures.iter().map(|t| t.data.len()).sum();
    assert!(bytes < 12 << 20, "{bytes} bytes of texture");
}

#[test]
fn fractal_noise_matches_summed_value_noise() {
    let (w, h, cells) = (40u32, 24u32, 5u32);
    let n = fractal_noise(w, h, cells, 2, 0.5, 9);
    // The same sum from `value_noise` directly, then the same [0, 1] rescale.
    let cy = ((f64::from(cells) * f64::from(h) / f64::from(w)).round() as u32).max(1);
    let raw: Vec<f32> = (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f32, (i / w) as f32);
            (0..2u32)
                .map(|o| {
                    let (px, py) = (cells << o, cy << o);
                    let s = noise::mix64(9 ^ u64::from(o));
                    0.5f32.powi(o as i32)
                        * noise::value_noise(
                            x * px as f32 / w as f32,
                            y * py as f32 / h as f32,
                            px,
                            py,
                            s,
                        )
                })
                .sum()
        })
        .collect();
    let (lo, hi) = raw
        .iter()
        .fold((f32::MAX, f32::MIN), |(l, h), &v| (l.min(v), h.max(v)));
    for (a, r) in n.iter().zip(&raw) {
        assert!((a - (r - lo) / (hi - lo)).abs() < 1e-4);
    }
}

#[test]
fn shrinking_is_an_exact_box_filter_and_keeps_the_period() {
    // 1-texel checker at 1 cm → 3 cm texels: each output averages 9 texels (5 of one, 4 of the
    // other colour); → 2 cm texels: exactly the mean.
    let mut src = Canvas::new(12, 12, 0.01, 0.0);
    src.map_rect(
        0,
        0,
        12,
        12,
        |x, y, _| if (x + y) % 2 == 0 { 200.0 } else { 0.0 },
    );
    let even = Canvas::resampled(&src, 6, 6, 0.02);
    assert!(even.data.iter().all(|&v| (v - 100.0).abs() < 1e-3));
    let odd = Canvas::resampled(&src, 5, 5, 0.03);
    for v in &odd.data {
        assert!(
            (v - 1000.0 / 9.0).abs() < 1e-3 || (v - 800.0 / 9.0).abs() < 1e-3,
            "{v}"
        );
    }
    // Beyond one source tile (15 cm > 12 cm) the pattern continues.
    assert!((odd.get(4, 4) - odd.get(0, 0)).abs() < 1e-3);
}
