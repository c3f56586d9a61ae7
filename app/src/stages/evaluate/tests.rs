use super::*;

#[test]
fn statistics_by_value() {
    let s = ErrorStats::from_errors(&[1.0, 2.0, 3.0, 4.0]);
    assert_eq!(s.count, 4);
    assert_eq!(s.mean, 2.5);
    assert_eq!(s.median, 2.5);
    assert_eq!(s.max, 4.0);
    assert!((s.std - 1.25f64.sqrt()).abs() < 1e-12);
    assert!((s.rmse - 7.5f64.sqrt()).abs() < 1e-12);
    assert!((s.p90 - 3.7).abs() < 1e-12);
    assert_eq!(ErrorStats::from_errors(&[]).count, 0);
}

#[test]
fn one_alignment_for_all_users() {
    use crate::dataset::GroundTruth;
    use crate::stages::motion::Node;
    // Two users whose estimate is the truth rotated by 90 degrees and shifted: after alignment, zero.
    let a = Pose2::new(3.0, -2.0, std::f64::consts::FRAC_PI_2);
    let truth = [
        vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]],
        vec![[0.0, 1.0], [0.0, 2.0]],
    ];
    let mut tracks = Vec::new();
    let mut est = Vec::new();
    let mut logs = Vec::new();
    for (u, pts) in truth.iter().enumerate() {
        let nodes: Vec<Node> = pts
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let q = a.inverse().transform_point(*p);
                Node {
                    t: k as f64,
                    scan: k,
                    pose: Pose2::new(q[0], q[1], 0.0),
                    distance: 0.0,
                }
            })
            .collect();
        est.push(nodes.iter().map(|n| n.pose).collect::<Vec<_>>());
        tracks.push(Track {
            user: format!("u{u}"),
            nodes,
            ..Default::default()
        });
        logs.push(UserLog {
            ground_truth: pts
                .iter()
                .enumerate()
                .map(|(k, p)| GroundTruth {
                    t: k as f64,
                    x: p[0],
                    y: p[1],
                })
                .collect(),
            ..Default::default()
        });
    }
    let refs: Vec<&UserLog> = logs.iter().collect();
    let acc = accuracy(&tracks, &est, &refs, true).unwrap();
    assert!(acc.estimate.max < 1e-9, "{:?}", acc.estimate);
    let scaled = acc.estimate_scaled.as_ref().unwrap();
    assert!((scaled.scale - 1.0).abs() < 1e-9 && scaled.errors.max < 1e-9);
    assert_eq!(acc.per_user.len(), 2);
    // A map 2 % too large: the rigid alignment leaves an error the similarity alignment removes.
    let big: Vec<Vec<Pose2>> = est
        .iter()
        .map(|t| {
            t.iter()
                .map(|p| Pose2::new(1.02 * p.x, 1.02 * p.y, p.theta))
                .collect()
        })
        .collect();
    let acc_big = accuracy(&tracks, &big, &refs, true).unwrap();
    let scaled = acc_big.estimate_scaled.unwrap();
    assert!(acc_big.estimate.max > 1e-3, "{:?}", acc_big.estimate);
    assert!((scaled.scale - 1.0 / 1.02).abs() < 1e-9 && scaled.errors.max < 1e-9);
    assert!(accuracy(&tracks, &est, &refs, false)
        .unwrap()
        .estimate_scaled
        .is_none());
    assert_eq!(acc.estimate.count, 5);
    // Interpolation between ground-truth samples.
    assert_eq!(
        ground_truth_at(&logs[0].ground_truth, 0.5),
        Some([0.5, 0.0])
    );
    assert_eq!(ground_truth_at(&logs[0].ground_truth, 5.0), None);
}

#[test]
fn overlap_groups_link_walks_through_shared_places() {
    use crate::dataset::GroundTruth;
    use crate::stages::motion::Node;
    // Walks along y = 0 (x 0..10), y = 1 (x 8..18: 1 m from the first at x 8, 9, 10) and y = 50.
    let walk = |x0: f64, y: f64| -> (Track, UserLog) {
        let nodes: Vec<Node> = (0..11)
            .map(|k| Node {
                t: k as f64,
                scan: k,
                pose: Pose2::IDENTITY,
                distance: 0.0,
            })
            .collect();
        let log = UserLog {
            ground_truth: (0..11)
                .map(|k| GroundTruth {
                    t: k as f64,
                    x: x0 + k as f64,
                    y,
                })
                .collect(),
            ..Default::default()
        };
        (
            Track {
                nodes,
                ..Default::default()
            },
            log,
        )
    };
    let (mut tracks, logs): (Vec<Track>, Vec<UserLog>) =
        [walk(0.0, 0.0), walk(8.0, 1.0), walk(0.0, 50.0)]
            .into_iter()
            .unzip();
    for (k, t) in tracks.iter_mut().enumerate() {
        t.user = format!("walker{k}");
    }
    let refs: Vec<&UserLog> = logs.iter().collect();
    let o = overlap_groups(&tracks, &refs, 1.2, 3).unwrap();
    assert_eq!((o.walks, o.groups.clone(), o.largest()), (3, vec![2, 1], 2));
    // One walker's log split into the first two walks: one user, in a group of one.
    let mut split = tracks.clone();
    split[1].user = "walker0".into();
    let o = overlap_groups(&split, &refs, 1.2, 3).unwrap();
    assert_eq!(
        (o.walks, o.groups.clone(), o.largest_walks),
        (2, vec![1, 1], vec!["walker0".to_string()])
    );
    // Nowhere closer than 1 m, and only three nodes within 1.2 m.
    assert_eq!(
        overlap_groups(&tracks, &refs, 0.9, 1).unwrap().groups,
        vec![1, 1, 1]
    );
    assert_eq!(
        overlap_groups(&tracks, &refs, 1.2, 4).unwrap().groups,
        vec![1, 1, 1]
    );
}
