//! What a run writes for other tools: `graph_initial.g2o` with its edge sidecar re-solves to the run's
//! own optimum, every graph file holds only record types g2o registers, and the TUM trajectories read
//! back as the CSV ones.
mod common;

use rfslam::run_folder::read_tum;
use std::path::Path;

fn rfslam(args: &[&str]) -> std::process::Output {
    common::rfslam_ok(args)
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// A reader that knows only what g2o's `types_slam2d` registers (`VERTEX_SE2`, `EDGE_SE2`,
/// `EDGE_PRIOR_SE2`, with their field counts) and g2o's `FIX`: any other tag, a field that is not a
/// number, or an edge to an undeclared vertex fails. Returns (vertices, edges, priors).
fn read_with_g2o_tags(text: &str) -> (usize, usize, usize) {
    let mut vertices = std::collections::BTreeSet::new();
    let (mut edges, mut priors) = (0, 0);
    for (i, line) in text.lines().enumerate() {
        let f: Vec<&str> = line.split_whitespace().collect();
        let Some(tag) = f.first() else { continue };
        let numbers = |from: usize| {
            f[from..]
                .iter()
                .all(|v| v.parse::<f64>().is_ok_and(f64::is_finite))
        };
        let id = |k: usize| f[k].parse::<u64>().expect("an integer id");
        match *tag {
            "VERTEX_SE2" => {
                assert!(f.len() == 5 && numbers(1), "line {}: {line}", i + 1);
                vertices.insert(id(1));
            }
            "EDGE_SE2" => {
                assert!(f.len() == 12 && numbers(1), "line {}: {line}", i + 1);
                assert!(vertices.contains(&id(1)) && vertices.contains(&id(2)));
                edges += 1;
            }
            "EDGE_PRIOR_SE2" => {
                assert!(f.len() == 11 && numbers(1), "line {}: {line}", i + 1);
                assert!(vertices.contains(&id(1)));
                priors += 1;
            }
            "FIX" => assert!(f.len() >= 2 && (1..f.len()).all(|k| vertices.contains(&id(k)))),
            other => panic!("line {}: {other} is not a record type g2o registers", i + 1),
        }
    }
    (vertices.len(), edges, priors)
}

fn check_run(out: &Path, expect_priors: bool) {
    for name in ["graph.g2o", "graph_initial.g2o"] {
        let (v, e, p) = read_with_g2o_tags(&std::fs::read_to_string(out.join(name)).unwrap());
        assert!(v > 0 && e > 0, "{name}");
        assert_eq!(p > 0, expect_priors, "{name}: {p} priors");
    }
    // The initial graph re-solved with the sidecar's groups and losses, the run's iteration limit.
    let report = json(&out.join("report.json"));
    let run_chi2 = report["solver"]["final_chi2"].as_f64().unwrap();
    let max_iterations = report["parameters"]["solver"]["max_iterations"]
        .as_u64()
        .unwrap()
        .to_string();
    let backend = report["solver"]["backend"].as_str().unwrap().to_string();
    let solved = out.join("resolved.json");
    rfslam(&[
        "solve",
        out.join("graph_initial.g2o").to_str().unwrap(),
        "--edges",
        out.join("graph_edges.csv").to_str().unwrap(),
        "--backend",
        &backend,
        "--max-iterations",
        &max_iterations,
        "--report-json",
        solved.to_str().unwrap(),
        "--quiet",
    ]);
    let chi2 = json(&solved)["final_chi2"].as_f64().unwrap();
    assert!(
        ((chi2 - run_chi2) / run_chi2).abs() < 1e-6,
        "re-solved {chi2}, the run {run_chi2}"
    );
    // The vertex sidecar names every vertex once.
    let vertices = std::fs::read_to_string(out.join("graph_vertices.csv")).unwrap();
    let (n, _, _) = read_with_g2o_tags(&std::fs::read_to_string(out.join("graph.g2o")).unwrap());
    assert_eq!(vertices.lines().count(), n + 1);
    assert!(vertices.starts_with("vertex,user,node,t\n"));
    // Each walk's TUM files hold the CSV's estimate, odometry and truth, pose for pose.
    let traj = out.join("trajectories");
    let mut walks = 0;
    for entry in std::fs::read_dir(&traj).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_none_or(|e| e != "csv") {
            continue;
        }
        let stem = p.file_stem().unwrap().to_string_lossy().into_owned();
        let csv = std::fs::read_to_string(&p).unwrap();
        let rows: Vec<Vec<String>> = csv
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(String::from).collect())
            .collect();
        let read = |suffix: &str| {
            let path = traj.join(format!("{stem}{suffix}.tum"));
            std::fs::read_to_string(&path).map(|t| read_tum(&t).unwrap())
        };
        let estimate = read("").unwrap();
        let odometry = read(".odometry").unwrap();
        assert_eq!(estimate.len(), rows.len(), "{stem}");
        let num = |s: &str| s.parse::<f64>().unwrap();
        for ((r, e), o) in rows.iter().zip(&estimate).zip(&odometry) {
            assert_eq!(e.0, num(&r[0]));
            assert_eq!((e.1.x, e.1.y), (num(&r[1]), num(&r[2])));
            assert!(rfslam_graph::variables::wrap_angle(e.1.theta - num(&r[3])).abs() < 1e-12);
            assert_eq!((o.1.x, o.1.y), (num(&r[4]), num(&r[5])));
        }
        let with_truth: Vec<&Vec<String>> = rows.iter().filter(|r| !r[7].is_empty()).collect();
        match read(".truth") {
            Ok(truth) => {
                assert_eq!(truth.len(), with_truth.len(), "{stem}");
                for (g, r) in truth.iter().zip(with_truth) {
                    assert_eq!((g.0, g.1.x, g.1.y), (num(&r[0]), num(&r[7]), num(&r[8])));
                }
            }
            Err(_) => assert!(with_truth.is_empty(), "{stem} has truth but no .truth.tum"),
        }
        walks += 1;
    }
    assert!(walks > 0);
}

#[test]
fn a_simulated_run_reloads_elsewhere() {
    let dir = common::scratch("interchange_sim");
    let data = dir.join("sim");
    common::simulate(&data, &["--seed", "2", "--users", "3", "--duration", "150"]);
    let out = dir.join("out");
    common::run_rust(&data, &out);
    check_run(&out, false);
}

#[test]
fn an_anchored_ilc_floor_reloads_elsewhere() {
    let Some(floor) =
        common::shared_or_skip("ilc20/site2/F3", "an_anchored_ilc_floor_reloads_elsewhere")
    else {
        return;
    };
    let dir = common::scratch("interchange_ilc");
    let out = dir.join("out");
    let backend = if cfg!(feature = "ceres") {
        "ceres"
    } else {
        "rust"
    };
    rfslam(&[
        "run",
        floor.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        backend,
    ]);
    check_run(&out, true);
}
