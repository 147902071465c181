use super::*;

#[test]
fn street_planes_put_the_road_walls_and_the_view_ahead_on_their_planes() {
    let street = LowLevelConfig {
        patch_plane: PatchPlane::Street,
        ..LowLevelConfig::default()
    };
    let n = |x: f64, y: f64, z: f64| street_plane_normal(&street, &Vector3::new(x, y, z));
    // 1.4 m below the camera, 10 m ahead: the road, whatever the azimuth.
    assert_eq!(n(0.0, 1.4, 10.0), Some(Vector3::new(0.0, -1.0, 0.0)));
    assert_eq!(n(-6.0, 1.2, 8.0), Some(Vector3::new(0.0, -1.0, 0.0)));
    // A facade point 6 m to the right at 10 m (31° off axis), one 12 m to the left.
    assert_eq!(n(6.0, -2.0, 10.0), Some(Vector3::new(-1.0, 0.0, 0.0)));
    assert_eq!(n(-12.0, 0.0, 20.0), Some(Vector3::new(1.0, 0.0, 0.0)));
    // Ahead (11° off axis) and 0.5 m above the road: fronto-parallel.
    assert_eq!(n(4.0, 0.0, 20.0), None);
    assert_eq!(n(0.0, 0.9, 10.0), None);
    // The thesis's choice ignores all of it.
    let thesis = LowLevelConfig::default();
    assert_eq!(
        street_plane_normal(&thesis, &Vector3::new(0.0, 1.4, 10.0)),
        None
    );
}

#[test]
fn the_noise_shape_is_round_for_a_corner_and_long_along_an_edge() {
    let patch = |f: &dyn Fn(f64, f64) -> f64| {
        let px = (0..121)
            .map(|k| f(f64::from(k % 11) - 5.0, f64::from(k / 11) - 5.0) as f32)
            .collect();
        Patch::from_pixels(11, px).expect("11x11")
    };
    // Blobs: gradients in every direction.
    let blob = |x: f64, y: f64| {
        100.0 + 60.0 * (-(x * x + y * y) / 6.0).exp() + 30.0 * ((x - 2.0).powi(2) / -3.0).exp()
    };
    let c = pixel_noise_shape(&patch(&blob));
    let e = c.symmetric_eigen().eigenvalues;
    assert!(e.max() / e.min() < 3.0, "corner-like: {c:?}");
    // A soft edge along the direction (cos 30°, sin 30°): the long axis lies along it.
    let (dx, dy) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
    let edge = |x: f64, y: f64| 100.0 + 80.0 / (1.0 + (-(x * dy - y * dx) / 0.8).exp());
    let c = pixel_noise_shape(&patch(&edge));
    let eig = c.symmetric_eigen();
    let (i_max, _) = eig.eigenvalues.argmax();
    let along = eig.eigenvectors.column(i_max);
    assert!((along[0] * dx + along[1] * dy).abs() > 0.99, "{c:?}");
    assert!(
        (eig.eigenvalues.max() - MAX_NOISE_SHAPE).abs() < 1e-9,
        "capped: {c:?}"
    );
    // Nothing to match: isotropic.
    assert_eq!(pixel_noise_shape(&patch(&|_, _| 90.0)), Matrix2::identity());
}

#[test]
fn a_bad_ground_band_or_wall_angle_names_its_key() {
    let band = LowLevelConfig {
        ground_band_m: 2.0,
        ..LowLevelConfig::default()
    };
    assert_eq!(band.validate().map_err(|e| e.key), Err("ground_band_m"));
    let wall = LowLevelConfig {
        side_wall_deg: 95.0,
        ..LowLevelConfig::default()
    };
    assert_eq!(wall.validate().map_err(|e| e.key), Err("side_wall_deg"));
}
