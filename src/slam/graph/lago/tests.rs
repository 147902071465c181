use super::*;
use crate::slam::graph::testutil::random_graph;

#[test]
fn noise_free_graph_with_many_turns_is_recovered_exactly() {
    // turns up to 1 rad a step: headings wind several times around, loops need k ≠ 0
    let (g, truth) = random_graph(21, 120, 80, [0.0, 0.0, 0.0], 1.0);
    let nodes = initialise(&g).expect("lago");
    for (p, t) in nodes.iter().zip(&truth) {
        assert!(
            (p.x - t.x).abs() < 1e-7 && (p.z - t.z).abs() < 1e-7,
            "{p:?} vs {t:?}"
        );
        assert!(wrap_angle(p.theta - t.theta).abs() < 1e-9);
    }
}

#[test]
fn noisy_graph_starts_far_below_the_odometry_cost() {
    let (g, _) = random_graph(22, 300, 200, [0.05, 0.05, 0.05], 0.5);
    let nodes = initialise(&g).expect("lago");
    let lago = crate::slam::graph::cost::cost_at(&nodes, &g.edges);
    assert!(lago < 0.1 * g.cost(), "{lago} vs {}", g.cost());
}

#[test]
fn disconnected_node_is_an_error() {
    let (mut g, _) = random_graph(23, 10, 0, [0.0, 0.0, 0.0], 0.3);
    g.nodes.push(Pose2::IDENTITY);
    assert_eq!(initialise(&g), Err(GraphError::Disconnected { node: 10 }));
}
