use super::*;

fn env(pairs: &[(&str, &str)]) -> impl Iterator<Item = (String, String)> {
    pairs
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect::<Vec<_>>()
        .into_iter()
}

#[test]
fn embedded_default_is_valid() {
    let c = Config::default_config().expect("default");
    assert_eq!(c.output.rate_hz, 1);
    assert_eq!(c.camera.source, CameraSource::None);
    assert!(c.gateway().emit.sentences.gga);
}

#[test]
fn layers_apply_in_order() {
    let dir = std::env::temp_dir().join(format!("navgate-cfg-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let file = dir.join("a.toml");
    std::fs::write(&file, "[output]\nrate_hz = 5\ntalker = \"GN\"\n").expect("write");
    let c = Config::load(
        Some(&file),
        env(&[
            ("NAVGATE_OUTPUT_RATE_HZ", "10"),
            ("NAVGATE_OUTPUT_SENTENCES", "GGA,RMC"),
            ("PATH", "/bin"),
        ]),
        &[("gps.path", "/dev/pts/7".to_string())],
    )
    .expect("load");
    assert_eq!(c.output.rate_hz, 10);
    assert_eq!(c.output.talker, Talker::GN);
    assert_eq!(
        c.output.sentences,
        vec![SentenceName::GGA, SentenceName::RMC]
    );
    assert_eq!(c.gps.path, PathBuf::from("/dev/pts/7"));
}

#[test]
fn errors_name_key_value_and_allowed() {
    let e = Config::load(None, env(&[("NAVGATE_OUTPUT_RATE_HZ", "3")]), &[]).expect_err("bad rate");
    assert_eq!(e.to_string(), "`output.rate_hz` = 3: allowed: 1, 2, 5, 10");
    let e = Config::load(None, env(&[("NAVGATE_OUTPUT_RAT_HZ", "3")]), &[]).expect_err("unknown");
    let m = e.to_string();
    assert!(
        m.contains("output") && m.contains("rat_hz") && m.contains("rate_hz"),
        "{m}"
    );
    let e = Config::load(None, env(&[("NAVGATE_OUTPUT_TALKER", "GX")]), &[]).expect_err("talker");
    let m = e.to_string();
    assert!(
        m.contains("output.talker") && m.contains("GX") && m.contains("GP"),
        "{m}"
    );
    let e =
        Config::load(None, env(&[("NAVGATE_CAMERA_SOURCE", "webcam")]), &[]).expect_err("camera");
    assert!(
        e.to_string().contains("camera.source") && e.to_string().contains("none"),
        "{e}"
    );
    let e = Config::load(None, env(&[("NAVGATE_GPS_BAUD", "1200")]), &[]).expect_err("baud");
    assert_eq!(
        e.to_string(),
        "`gps.baud` = 1200: allowed: 4800, 9600, 19200, 38400, 57600, 115200"
    );
    let e = Config::load(None, env(&[("NAVGATE_FOO_BAR", "1")]), &[]).expect_err("section");
    assert!(e.to_string().contains("NAVGATE_FOO_BAR"), "{e}");
}

#[test]
fn syntax_error_names_the_file_and_line() {
    let dir = std::env::temp_dir().join(format!("navgate-cfg-syntax-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let file = dir.join("bad.toml");
    std::fs::write(&file, "[output]\nrate_hz = = 5\n").expect("write");
    let e = Config::load(Some(&file), std::iter::empty(), &[]).expect_err("syntax");
    let m = e.to_string();
    assert!(m.contains("bad.toml") && m.contains("line 2"), "{m}");
}

#[test]
fn maps_keys_layer_and_their_errors_name_the_key() {
    let c = Config::default_config().expect("default");
    assert_eq!(
        (
            c.maps.store.as_str(),
            c.maps.keep_versions,
            c.maps.active.as_str()
        ),
        ("", 5, "")
    );
    let c = Config::load(
        None,
        env(&[
            ("NAVGATE_MAPS_STORE", "/tmp/m.sqlite"),
            ("NAVGATE_MAPS_ACTIVE", "bus-12"),
        ]),
        &[("maps.keep_versions", "9".to_string())],
    )
    .expect("load");
    assert_eq!(c.maps.store, "/tmp/m.sqlite");
    assert_eq!(c.maps.active, "bus-12");
    assert_eq!(c.maps.keep_versions, 9);
    let e = Config::load(None, env(&[("NAVGATE_MAPS_KEEP_VERSIONS", "0")]), &[]).expect_err("0");
    assert_eq!(e.to_string(), "`maps.keep_versions` = 0: allowed: 1 to 100");
    let e = Config::load(None, env(&[("NAVGATE_MAPS_ACTIVE", "a/b")]), &[]).expect_err("name");
    assert!(
        e.to_string()
            .starts_with("`maps.active` = \"a/b\": allowed: empty"),
        "{e}"
    );
    let e = Config::load(None, env(&[("NAVGATE_MAPS_STOER", "x")]), &[]).expect_err("unknown");
    assert!(
        e.to_string().contains("stoer") && e.to_string().contains("maps"),
        "{e}"
    );
}
