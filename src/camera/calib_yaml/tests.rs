use super::*;

const F: &str = "test";

fn scalar(s: &str) -> Yaml {
    Yaml::Scalar(s.to_string())
}

#[test]
fn parses_the_opencv_dialect() {
    let text = "%YAML:1.0\n---\n# comment\nimage_width: 640 # trailing\nname: \"a # b\"\nK1: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 5.3e+02, 0., 3.2e+02,\n       0., 5.3e+02, 2.4e+02, 0., 0., 1. ]\nimageSize: [ 640, 480 ]\nnested:\n  inner:\n    x: 1\n  y: [[1, 2], [3]]\nlist:\n  - 1\n  - [2, 3]\nlist0:\n- a\nempty:\n";
    let root = parse(F, text).expect("parses");
    assert_eq!(root.get("image_width"), Some(&scalar("640")));
    assert_eq!(root.get("name"), Some(&scalar("a # b")));
    let Some(Yaml::Map(k)) = root.get("K1") else {
        panic!("K1 is a map: {root:?}");
    };
    assert_eq!(k.tag.as_deref(), Some("opencv-matrix"));
    let data = k
        .get("data")
        .expect("data")
        .as_f64_seq(F, "data", Some(9))
        .expect("numbers");
    assert_eq!(
        data,
        vec![530.0, 0.0, 320.0, 0.0, 530.0, 240.0, 0.0, 0.0, 1.0]
    );
    assert_eq!(
        root.get("imageSize"),
        Some(&Yaml::Seq(vec![scalar("640"), scalar("480")]))
    );
    let Some(Yaml::Map(nested)) = root.get("nested") else {
        panic!("nested");
    };
    assert!(matches!(nested.get("inner"), Some(Yaml::Map(m)) if m.get("x") == Some(&scalar("1"))));
    assert_eq!(
        nested.get("y"),
        Some(&Yaml::Seq(vec![
            Yaml::Seq(vec![scalar("1"), scalar("2")]),
            Yaml::Seq(vec![scalar("3")])
        ]))
    );
    assert_eq!(
        root.get("list"),
        Some(&Yaml::Seq(vec![
            scalar("1"),
            Yaml::Seq(vec![scalar("2"), scalar("3")])
        ]))
    );
    assert_eq!(root.get("list0"), Some(&Yaml::Seq(vec![scalar("a")])));
    assert_eq!(root.get("empty"), Some(&scalar("")));
    assert_eq!(
        root.entries.iter().map(|e| e.1).collect::<Vec<_>>(),
        vec![4, 5, 6, 12, 13, 17, 20, 22]
    );
}

#[test]
fn rejects_malformed_documents_with_the_line() {
    for (text, line, needle) in [
        ("a: 1\n  b: 2\n", 2, "indentation"),
        ("a: 1\na: 2\n", 2, "duplicate key `a`"),
        ("a: [1, 2\nb: 3\n", 1, "unclosed"),
        ("a: [1,, 2]\n", 1, "empty item"),
        ("a: [1] x\n", 1, "after `]`"),
        ("just text\n", 1, "key: value"),
        ("a: &anchor 1\n", 1, "unsupported"),
        ("a: {x: 1}\n", 1, "unsupported"),
        ("a:\n\t b: 1\n", 2, "tab"),
        ("a:\n  - x: 1\n", 2, "scalar"),
        ("- 1\n", 1, "sequence item"),
    ] {
        match parse(F, text) {
            Err(CalibError::Syntax {
                line: got, message, ..
            }) => {
                assert_eq!(got, line, "{text:?}: {message}");
                assert!(message.contains(needle), "{text:?}: {message}");
            }
            other => panic!("{text:?}: {other:?}"),
        }
    }
}

#[test]
fn typed_accessors_name_the_field() {
    let root = parse(F, "n: abc\ninf: .inf\nseq: [1, x]\nm:\n  a: 1\nz: 0\n").expect("parses");
    let field = |e: CalibError| e.field_name().map(str::to_string);
    let n = root.get("n").expect("n");
    assert_eq!(field(n.as_f64(F, "n").expect_err("nan")), Some("n".into()));
    let inf = root.get("inf").expect("inf");
    assert!(inf.as_f64(F, "inf").is_err());
    let seq = root.get("seq").expect("seq");
    assert_eq!(
        field(seq.as_f64_seq(F, "seq", None).expect_err("x")),
        Some("seq[1]".into())
    );
    assert!(seq
        .as_f64_seq(F, "seq", Some(3))
        .expect_err("len")
        .to_string()
        .contains("expected 3 numbers, found 2"));
    let m = root.get("m").expect("m");
    assert!(m
        .as_str(F, "m")
        .expect_err("map")
        .to_string()
        .contains("found a mapping"));
    assert!(root.get("z").expect("z").as_positive_u32(F, "z").is_err());
    assert_eq!(
        field(require(F, &root, "missing").expect_err("missing")),
        Some("missing".into())
    );
}

#[test]
fn empty_and_comment_only_documents_are_empty_maps() {
    assert_eq!(parse(F, "").expect("empty"), YamlMap::default());
    assert_eq!(
        parse(F, "%YAML:1.0\n# nothing\n---\n").expect("empty"),
        YamlMap::default()
    );
}
