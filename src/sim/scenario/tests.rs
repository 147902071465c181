use super::*;

fn city_loop_text() -> &'static str {
    builtin("city-loop").expect("shipped")
}

/// The city-loop text with `from` replaced by `to` (which must occur).
fn edited(from: &str, to: &str) -> String {
    let text = city_loop_text();
    assert!(text.contains(from), "fixture lacks {from}");
    text.replacen(from, to, 1)
}

fn error_of(text: &str) -> String {
    Scenario::from_toml(text, "test.toml")
        .expect_err("must be rejected")
        .to_string()
}

#[test]
fn every_shipped_scenario_parses() {
    for (name, _) in BUILTIN {
        let s = Scenario::builtin(name)
            .expect("listed")
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(s.scenario.name, name);
        assert!(!s.lighting.is_empty());
    }
    assert!(Scenario::builtin("atlantis").is_none());
}

#[test]
fn unknown_key_is_named_with_its_table() {
    let msg = error_of(&edited(
        "sidewalk_m = 3.0",
        "sidewalk_m = 3.0\nsidewalks = 2",
    ));
    assert!(
        msg.contains("`city.sidewalks`") && msg.contains("unknown field"),
        "{msg}"
    );
    let msg = error_of(&edited(
        "kind = \"bus\"",
        "kind = \"bus\"\ncolour = \"red\"",
    ));
    assert!(
        msg.contains("vehicle[1]") && msg.contains("colour"),
        "{msg}"
    );
}

#[test]
fn wrong_type_and_missing_key_are_named() {
    let msg = error_of(&edited("laps = 3", "laps = \"three\""));
    assert!(msg.contains("route.laps"), "{msg}");
    let msg = error_of(&edited("speed_limit_kmh = 40.0\n", ""));
    assert!(
        msg.contains("route") && msg.contains("speed_limit_kmh"),
        "{msg}"
    );
    let msg = error_of(&edited("kind = \"bus\"", "kind = \"tram\""));
    assert!(
        msg.contains("vehicle[1].kind") && msg.contains("bus"),
        "{msg}"
    );
}

#[test]
fn out_of_range_values_name_key_value_and_allowed() {
    let msg = error_of(&edited(
        "ns_street_widths_m = [14.0, 12.0,",
        "ns_street_widths_m = [14.0, 35.0,",
    ));
    assert!(
        msg.contains("`city.ns_street_widths_m[1]` = 35") && msg.contains("8 to 30"),
        "{msg}"
    );
    let msg = error_of(&edited(
        "ew_street_widths_m = [16.0, 8.0, 12.0, 14.0]",
        "ew_street_widths_m = [16.0, 8.0]",
    ));
    assert!(
        msg.contains("city.ew_street_widths_m") && msg.contains("4 widths"),
        "{msg}"
    );
    let msg = error_of(&edited("width = 320", "width = 400"));
    assert!(
        msg.contains("camera.width") && msg.contains("320x240 or 640x480"),
        "{msg}"
    );
    let msg = error_of(&edited("height_m = [8.0, 24.0]", "height_m = [8.0, 60.0]"));
    assert!(
        msg.contains("city.buildings.height_m") && msg.contains("40"),
        "{msg}"
    );
    let msg = error_of(&edited("speed_limit_kmh = 40.0", "speed_limit_kmh = 140.0"));
    assert!(
        msg.contains("route.speed_limit_kmh") && msg.contains("5 to 130"),
        "{msg}"
    );
    let msg = error_of(&edited("waypoint = 3", "waypoint = 8"));
    assert!(
        msg.contains("route.stop[1].waypoint") && msg.contains("0 to 7"),
        "{msg}"
    );
    let msg = error_of(&edited("laps = [1, 3]", "laps = [1, 4]"));
    assert!(
        msg.contains("route.stop[1].laps") && msg.contains("laps 1 to 3"),
        "{msg}"
    );
}

#[test]
fn route_geometry_errors_name_the_waypoint() {
    // [2, 0] -> [3, 2] is not along one street.
    let msg = error_of(&edited(
        "waypoints = [[2, 2], [4, 2], [4, 3]",
        "waypoints = [[2, 2], [4, 2], [3, 3]",
    ));
    assert!(
        msg.contains("route.waypoints[1]") && msg.contains("one street"),
        "{msg}"
    );
    let msg = error_of(&edited(
        "waypoints = [[2, 2], [4, 2], [4, 3]",
        "waypoints = [[2, 2], [4, 2], [3, 2], [3, 3]",
    ));
    assert!(
        msg.contains("route.waypoints[1]") && msg.contains("U-turn"),
        "{msg}"
    );
    let msg = error_of(&edited(
        "waypoints = [[0, 1], [0, 0], [2, 0], [2, 2]]",
        "waypoints = [[0, 1], [1, 0], [2, 0], [2, 2]]",
    ));
    assert!(msg.contains("vehicle[0].waypoints[0]"), "{msg}");
    let msg = error_of(&edited(
        "spans = [[[0, 1], [1, 1]]]\n\n[gps]",
        "spans = [[[0, 1], [9, 1]]]\n\n[gps]",
    ));
    assert!(
        msg.contains("outage[0].spans[0]") && msg.contains("i <= 4"),
        "{msg}"
    );
}

#[test]
fn syntax_errors_say_so() {
    let msg = error_of("[scenario\nname = 1");
    assert!(
        msg.contains("not valid TOML") || msg.contains("test.toml"),
        "{msg}"
    );
}

#[test]
fn lighting_repeats_the_last_entry_for_later_laps() {
    let s = Scenario::builtin("bus-line")
        .expect("shipped")
        .expect("valid");
    assert_eq!(s.lighting.len(), 3);
    assert_eq!(s.lighting_for_lap(2), s.lighting[2]);
    assert_eq!(s.lighting_for_lap(7), s.lighting[2]);
    assert_ne!(
        s.lighting_for_lap(0).time_of_day_h,
        s.lighting_for_lap(1).time_of_day_h
    );
}

#[test]
fn highway_limits_and_corner_radii_that_do_not_fit_are_named() {
    let hw = builtin("highway").expect("shipped");
    let s = Scenario::from_toml(hw, "highway.toml").expect("valid");
    assert_eq!(s.route.speed_limit_kmh, 130.0);
    let msg = error_of(&hw.replacen("radius_m = 55.0", "radius_m = 120.0", 1));
    assert!(
        msg.contains("`route.curve[0].radius_m` = 120") && msg.contains("at most 56.3 m"),
        "{msg}"
    );
    let msg = error_of(&hw.replacen("turn_radius_m = 14.0", "turn_radius_m = 20.0", 1));
    assert!(
        msg.contains("`route.turn_radius_m`") && msg.contains("tunnel walls"),
        "{msg}"
    );
    let msg = error_of(&hw.replacen("radius_m = 55.0", "radius_m = 301.0", 1));
    assert!(
        msg.contains("route.curve[0].radius_m") && msg.contains("3 to 300"),
        "{msg}"
    );
    let msg = error_of(&hw.replacen("waypoint = 5\n", "waypoint = 1\n", 1));
    assert!(msg.contains("route.curve[1].waypoint"), "{msg}");
    let msg = error_of(&hw.replacen("speed_kmh = 100.0", "speed_kmh = 131.0", 1));
    assert!(
        msg.contains("vehicle[0].speed_kmh") && msg.contains("1 to 130"),
        "{msg}"
    );
}
