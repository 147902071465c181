use super::*;
use proptest::prelude::*;

fn line_of(e: GraphError) -> usize {
    match e {
        GraphError::Parse { line, .. } => line,
        other => panic!("expected a parse error, got {other:?}"),
    }
}

const G2O: &str =
    "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0.5\n# comment\n\nEDGE_SE2 0 1 1 0 0.5 10 1 2 20 3 30\n";

#[test]
fn g2o_information_is_upper_triangular_row_major() {
    let (g, f) = parse(G2O).expect("parse");
    assert_eq!(f, Format::G2o);
    assert_eq!(g.nodes.len(), 2);
    let o = g.edges[0].information;
    assert_eq!(
        o,
        Matrix3::new(10.0, 1.0, 2.0, 1.0, 20.0, 3.0, 2.0, 3.0, 30.0)
    );
}

#[test]
fn toro_information_order_is_i11_i12_i22_i33_i13_i23() {
    let text = "VERTEX2 0 0 0 0\nVERTEX2 1 1 0 0\nEDGE2 0 1 1 0 0 10 1 20 30 2 3\n";
    let (g, f) = parse(text).expect("parse");
    assert_eq!(f, Format::Toro);
    assert_eq!(
        g.edges[0].information,
        Matrix3::new(10.0, 1.0, 2.0, 1.0, 20.0, 3.0, 2.0, 3.0, 30.0)
    );
}

#[test]
fn isam_information_is_r_transpose_r_and_nodes_chain_odometry() {
    let text = "ODOMETRY 0 1 1 0 1.5707963267948966 2 1 0 3 0 4\nODOMETRY 1 2 1 0 0 1 0 0 1 0 1\nLOOP 2 0 1 1 0 1 0 0 1 0 1\n";
    let (g, f) = parse(text).expect("parse");
    assert_eq!(f, Format::Isam);
    let r = Matrix3::new(2.0, 1.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0, 4.0);
    assert_eq!(g.edges[0].information, r.transpose() * r);
    assert_eq!(g.nodes.len(), 3);
    // node 2 = (1,0,π/2) ∘ (1,0,0) = (1, 1, π/2)
    assert!((g.nodes[2].x - 1.0).abs() < 1e-12 && (g.nodes[2].z - 1.0).abs() < 1e-12);
}

#[test]
fn bare_edge2_files_are_told_apart_by_their_information() {
    // the iSAM ground truth style: sqrt-information diag(50, 50, 100) is singular read as TORO
    let isam = "EDGE2 0 1 1 0 0 50 0 0 50 0 100\n";
    assert_eq!(detect(isam).expect("detect"), Format::Isam);
    // gtsam's TORO files: I11=1 I12=0 I22=1 I33=1 I13=0 I23=0 (stt = 0 as iSAM)
    let toro = "EDGE2 0 1 1 0 0 1 0 1 1 0 0\n";
    assert_eq!(detect(toro).expect("detect"), Format::Toro);
}

#[test]
fn bad_lines_are_rejected_with_their_number() {
    let cases: &[(&str, usize, &str)] = &[
        (
            "VERTEX_SE2 0 0 0 0\nEDGE_SE2 0 1 1 0 0 1 0 0 1 0\n",
            2,
            "needs 11 values",
        ),
        (
            "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 0 x 0\n",
            2,
            "not a finite number",
        ),
        (
            "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 0 0 0\n\nEDGE_SE2 0 1 1 0 0 1 0 0 -1 0 1\n",
            4,
            "positive definite",
        ),
        (
            "VERTEX_SE2 0 0 0 0\nEDGE_SE2 0 0 1 0 0 1 0 0 1 0 1\n",
            2,
            "itself",
        ),
        ("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 0 0 0 0\n", 2, "twice"),
        ("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 5 0 0 0\n", 2, "not in 0..2"),
        (
            "VERTEX_SE2 0 0 0 0\nEDGE_SE2 0 -1 1 0 0 1 0 0 1 0 1\n",
            2,
            "non-negative integer",
        ),
        (
            "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 0 0 0\nEDGE_SE2 0 7 1 0 0 1 0 0 1 0 1\n",
            3,
            "without a vertex",
        ),
        (
            "VERTEX_SE2 0 0 0 0\nVERTEX_XY 1 0 0\n",
            2,
            "unsupported record",
        ),
        (
            "ODOMETRY 0 1 1 0 0 1 0 0 1 0 1\nLOOP 1 0 1 0 inf 1 0 0 1 0 1\n",
            2,
            "not a finite number",
        ),
    ];
    for (text, line, what) in cases {
        let e = parse(text).expect_err(text);
        assert!(e.to_string().contains(what), "{text:?}: {e}");
        assert_eq!(line_of(e), *line, "{text:?}");
    }
}

#[test]
fn missing_odometry_without_vertices_is_an_error() {
    let e =
        parse("EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\nEDGE_SE2 0 2 1 0 0 1 0 0 1 0 1\n").expect_err("gap");
    assert_eq!(e, GraphError::MissingOdometry { node: 2 });
    assert_eq!(
        parse("# nothing\n").expect_err("empty"),
        GraphError::UnknownFormat
    );
}

fn graph_strategy() -> impl Strategy<Value = PoseGraph> {
    let pose = (-1e3..1e3f64, -1e3..1e3f64, -3.1..3.1f64).prop_map(|(x, z, t)| Pose2::new(x, z, t));
    (
        proptest::collection::vec(pose.clone(), 2..8),
        proptest::collection::vec(
            (
                0usize..8,
                0usize..8,
                pose,
                0.1..1e4f64,
                -0.5..0.5f64,
                0.1..1e4f64,
            ),
            1..10,
        ),
    )
        .prop_map(|(nodes, raw)| {
            let n = nodes.len();
            let edges = raw
                .into_iter()
                .filter_map(|(i, j, z, a, c, d)| {
                    let (i, j) = (i % n, j % n);
                    (i != j).then(|| Edge2 {
                        i,
                        j,
                        z,
                        information: Matrix3::new(a, c, 0.1 * c, c, d, 0.0, 0.1 * c, 0.0, a + d),
                    })
                })
                .collect();
            PoseGraph { nodes, edges }
        })
        .prop_filter("valid", |g| g.validate().is_ok())
}

proptest! {
    #[test]
    fn g2o_write_then_read_is_the_identity(g in graph_strategy()) {
        let text = write_g2o(&g);
        let (back, f) = parse(&text).expect("own output parses");
        prop_assert_eq!(f, Format::G2o);
        prop_assert_eq!(back, g);
    }
}
