use super::*;
use crate::noise::Information;

fn info() -> Information {
    Information::identity()
}

#[test]
fn rejects_bad_structure() {
    let mut g = PoseGraph::new();
    g.add_vertex(0, Pose2::IDENTITY).unwrap();
    assert_eq!(
        g.add_vertex(0, Pose2::IDENTITY),
        Err(GraphError::DuplicateVertex(0))
    );
    assert_eq!(
        g.add_vertex(1, Pose2::new(f64::NAN, 0.0, 0.0)),
        Err(GraphError::NonFinitePose(1))
    );
    assert_eq!(
        g.add_edge(Some(0), 7, Pose2::IDENTITY, info(), EdgeKind::Odometry),
        Err(GraphError::UnknownVertex(7))
    );
    assert_eq!(
        g.add_edge(Some(0), 0, Pose2::IDENTITY, info(), EdgeKind::Odometry),
        Err(GraphError::SelfLoop(0))
    );
}

#[test]
fn gauge_fixes_first_vertex_of_each_free_component() {
    let mut g = PoseGraph::new();
    for id in [10, 11, 12, 20, 21, 30] {
        g.add_vertex(id, Pose2::IDENTITY).unwrap();
    }
    g.add_edge(Some(10), 11, Pose2::IDENTITY, info(), EdgeKind::Odometry)
        .unwrap();
    g.add_edge(Some(12), 11, Pose2::IDENTITY, info(), EdgeKind::Odometry)
        .unwrap();
    g.add_edge(Some(21), 20, Pose2::IDENTITY, info(), EdgeKind::Odometry)
        .unwrap();
    g.add_edge(None, 30, Pose2::IDENTITY, info(), EdgeKind::Prior)
        .unwrap();
    let comps = g.components();
    assert_eq!(comps.len(), 3);
    assert_eq!((comps[0].first_id, comps[0].vertices), (10, 3));
    assert_eq!((comps[1].first_id, comps[1].vertices), (20, 2));
    assert!(comps[2].anchored);
    let w = g.components_warning().unwrap();
    assert_eq!(g.fix_gauge(), vec![10, 20]);
    assert!(
        w.contains("3 connected components, 2 with no prior")
            && w.contains("from vertex 10 (3 vertices), from vertex 20 (2 vertices)")
            && !w.contains("vertex 30"),
        "{w}"
    );
    // Components that all have priors share the priors' frame: nothing to warn about.
    let mut anchored = PoseGraph::new();
    for id in [1, 2] {
        anchored.add_vertex(id, Pose2::IDENTITY).unwrap();
        anchored
            .add_edge(None, id, Pose2::IDENTITY, info(), EdgeKind::Prior)
            .unwrap();
    }
    assert_eq!(anchored.components().len(), 2);
    assert_eq!(anchored.components_warning(), None);
}

#[test]
fn chi2_by_value() {
    let mut g = PoseGraph::new();
    g.add_vertex(0, Pose2::IDENTITY).unwrap();
    g.add_vertex(1, Pose2::new(1.0, 0.0, 0.0)).unwrap();
    let inf = Information::from_upper_triangle([2.0, 0.0, 0.0, 3.0, 0.0, 4.0]).unwrap();
    g.add_edge(
        Some(0),
        1,
        Pose2::new(1.5, 0.5, 0.1),
        inf,
        EdgeKind::Odometry,
    )
    .unwrap();
    // e = R(-0.1) (-0.5, -0.5), wrap(-0.1)
    let (s, c) = 0.1f64.sin_cos();
    let ex = c * -0.5 + s * -0.5;
    let ey = -s * -0.5 + c * -0.5;
    let expect = 2.0 * ex * ex + 3.0 * ey * ey + 4.0 * 0.01;
    assert!((g.chi2() - expect).abs() < 1e-12);
}

#[test]
fn retained_edges_keep_their_order_and_the_vertices() {
    let mut g = PoseGraph::new();
    for id in 0..3 {
        g.add_vertex(id, Pose2::new(id as f64, 0.0, 0.0)).unwrap();
    }
    let m = |x: f64| Pose2::new(x, 0.0, 0.0);
    g.add_edge(Some(0), 1, m(1.0), info(), EdgeKind::Odometry)
        .unwrap();
    g.add_edge(Some(1), 2, m(2.0), info(), EdgeKind::Odometry)
        .unwrap();
    g.add_edge(Some(0), 2, m(3.0), info(), EdgeKind::Loop)
        .unwrap();
    g.retain_edges(|i, e| i != 1 && e.kind != EdgeKind::Prior);
    let kept: Vec<f64> = g.edges().iter().map(|e| e.measurement.x).collect();
    assert_eq!(kept, [1.0, 3.0]);
    assert_eq!(g.vertices().len(), 3);
}
