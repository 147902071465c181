use super::*;
use crate::camera::testutil::thesis_rig;
use crate::vision::patch::Patch;
use crate::vision::search::{search_points, SearchResult};
use crate::vision::testutil::{render_plane, Plane};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};

/// The road 1.4 m below the cameras and a facade seen obliquely: the rigid window's disparity
/// is off by a large fraction of a pixel, the plane fit's is not, and its plane is the surface.
#[test]
fn the_plane_fit_recovers_disparity_and_normal_on_the_road_and_a_facade() {
    let rig = thesis_rig(320, 240);
    let right_from_left = Isometry3::from_parts(
        Translation3::from(rig.right_from_left_t),
        UnitQuaternion::identity(),
    );
    for (p0, n, name) in [
        (
            Vector3::new(1.2, 1.4, 6.0),
            Vector3::new(0.0, -1.0, 0.0),
            "road",
        ),
        (
            Vector3::new(4.5, -0.5, 7.0),
            Vector3::new(-1.0, 0.0, -0.3),
            "facade",
        ),
    ] {
        // The road at 6 m spans 0.14 m per image row: a coarser texture keeps it resolved.
        let mut plane = Plane::new(p0, n);
        plane.scale = if name == "road" { 4.0 } else { 1.0 };
        let left = render_plane(&rig.left, &Isometry3::identity(), &plane);
        let right = render_plane(&rig.right, &right_from_left, &plane);
        let px0 = rig.left.project(&p0).expect("in view");
        let (cx, cy) = (px0.x.round() as i32, px0.y.round() as i32);
        let xn_of = |x: i32, y: i32| {
            rig.left
                .undistort_pixel(Vector2::new(f64::from(x), f64::from(y)), 1e-9)
        };
        let xn0 = xn_of(cx, cy).expect("undistorts");
        // Truth: the left ray of the centre pixel on the plane, seen by the right camera.
        let ray0 = Vector3::new(xn0.x, xn0.y, 1.0);
        let p_true = ray0 * (plane.n.dot(&plane.p0) / plane.n.dot(&ray0));
        let truth = rig
            .right
            .project(&(p_true + rig.right_from_left_t))
            .expect("in view");
        // The rigid window over the integer pixels within a row of the epipolar curve (as a new
        // landmark's search does).
        let tpl = Patch::extract(&left, cx, cy, 11).expect("fits");
        let seg = rig
            .epipolar_search(Vector2::new(f64::from(cx), f64::from(cy)), 1.0, 100.0)
            .expect("curve");
        let mut cands: Vec<(i32, i32)> = Vec::new();
        for q in &seg.samples_px {
            for dy in -1..=1 {
                let c = (q.x.round() as i32, q.y.round() as i32 + dy);
                if !cands.contains(&c) {
                    cands.push(c);
                }
            }
        }
        let SearchResult::Found(rigid) = search_points(&right, &tpl, &cands, 1.0) else {
            panic!("{name}: no rigid match");
        };
        // Start at the rigid match's depth, on the road for the road (as `patch_plane = street`
        // guesses), fronto-parallel otherwise.
        let centre_px = Vector2::new(f64::from(cx), f64::from(cy));
        let p_start = crate::camera::triangulate(&rig, centre_px, rigid.px)
            .expect("triangulates")
            .p_left;
        let n_start = if name == "road" { n } else { Vector3::z() };
        let m0 = n_start / n_start.dot(&p_start);
        let fit = fit_stereo_plane(
            &rig,
            &left,
            &right,
            (cx, cy),
            xn_of,
            m0,
            &StereoPlaneParams::default(),
        )
        .unwrap_or_else(|| panic!("{name}: the fit failed"));
        let px = fit.right_of(&rig, xn0).expect("projects");
        let (rigid_err, fit_err) = ((rigid.px - truth).norm(), (px - truth).norm());
        let cos = fit.plane_m.normalize().dot(&plane.n).abs();
        println!("{name}: rigid {rigid_err:.3} px, plane fit {fit_err:.3} px, normal cos {cos:.3}, rms {:.2}", fit.rms);
        assert!(fit_err < 0.05, "{name}: fit error {fit_err} px");
        assert!(
            fit_err < 0.5 * rigid_err,
            "{name}: {fit_err} against rigid {rigid_err} px"
        );
        assert!(
            cos > 10f64.to_radians().cos(),
            "{name}: normal {:?}",
            fit.plane_m.normalize()
        );
    }
}

/// A flat image gives singular normal equations: refused.
#[test]
fn a_flat_patch_is_refused() {
    let rig = thesis_rig(320, 240);
    let flat = GrayImage::new(320, 240, 90);
    let xn_of = |x: i32, y: i32| {
        rig.left
            .undistort_pixel(Vector2::new(f64::from(x), f64::from(y)), 1e-9)
    };
    let m0 = Vector3::new(0.0, 0.0, 0.1);
    assert!(fit_stereo_plane(
        &rig,
        &flat,
        &flat,
        (160, 120),
        xn_of,
        m0,
        &StereoPlaneParams::default()
    )
    .is_none());
}
