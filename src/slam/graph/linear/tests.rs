use super::*;
use crate::slam::graph::cost::{edge_cost, residual};
use crate::slam::graph::testutil::random_graph;
use crate::slam::graph::wrap_angle;
use crate::slam::graph::Edge2;
use nalgebra::Matrix3;

#[test]
fn one_loop_closes_exactly_and_the_cost_falls() {
    // a square of 40 steps whose odometry under-turns; the loop edge says "back at the start"
    let mut nodes = vec![Pose2::IDENTITY];
    let mut edges = Vec::new();
    let info = Matrix3::from_diagonal(&nalgebra::Vector3::new(100.0, 100.0, 400.0));
    for k in 1..=40 {
        let turn = if k % 10 == 0 {
            std::f64::consts::FRAC_PI_2 * 0.97
        } else {
            0.0
        };
        let z = Pose2::new(1.0, 0.0, turn);
        nodes.push(nodes[k - 1].compose(&z));
        edges.push(Edge2 {
            i: k - 1,
            j: k,
            z,
            information: info,
        });
    }
    edges.push(Edge2 {
        i: 0,
        j: 40,
        z: Pose2::IDENTITY,
        information: info,
    });
    let mut g = PoseGraph { nodes, edges };
    let before = g.cost();
    correct(&mut g).expect("valid");
    let r = residual(&g.nodes[0], &g.nodes[40], &Pose2::IDENTITY);
    assert!(r.amax() < 1e-9, "loop residual {r}");
    assert!(g.cost() < 0.5 * before, "{} vs {before}", g.cost());
    // equal traces: node k takes k/40 of the heading error
    let dtheta = wrap_angle(g.nodes[20].theta - 2.0 * std::f64::consts::FRAC_PI_2 * 0.97);
    let total = 4.0 * std::f64::consts::FRAC_PI_2 * 0.03;
    assert!(
        (wrap_angle(dtheta) - 0.5 * total).abs() < 1e-9,
        "{dtheta} vs {}",
        0.5 * total
    );
    assert!(edge_cost(&g.nodes, &g.edges[40]) < 1e-12);
}

#[test]
fn lowers_the_cost_of_a_random_graph_but_stays_above_the_optimum() {
    let (mut g, _) = random_graph(41, 200, 40, [0.05, 0.05, 0.02], 0.3);
    let mut optimum = g.clone();
    crate::slam::graph::gauss_newton::gauss_newton(&mut optimum, 100, 1e-12).expect("gn");
    let before = g.cost();
    correct(&mut g).expect("valid");
    assert!(
        g.cost() < before && g.cost() >= optimum.cost(),
        "{} {before} {}",
        g.cost(),
        optimum.cost()
    );
}
