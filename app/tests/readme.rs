//! Every `rfslam` command in the README runs as written: its placeholders (DATASET, OUT, ...) stand for
//! a small simulated building, in the order the README gives them.
//! And the docs' `cargo` commands name test targets and packages that exist.
mod common;

use std::path::Path;

/// The README's shell lines that run rfslam, as arguments: `rfslam ...` and `cargo run --release --
/// ...` (the demo), comments cut.
fn readme_commands(readme: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let mut in_sh = false;
    for line in readme.lines() {
        if line.starts_with("```") {
            in_sh = line == "```sh";
            continue;
        }
        if !in_sh {
            continue;
        }
        let line = line.split(" #").next().unwrap_or("").trim();
        for command in line.split("&&").map(str::trim) {
            let args = if let Some(rest) = command.strip_prefix("rfslam ") {
                rest
            } else if let Some((_, rest)) = command.split_once("cargo run --release -- ") {
                rest
            } else {
                continue;
            };
            out.push(args.split_whitespace().map(String::from).collect());
        }
    }
    out
}

#[test]
fn every_rfslam_command_in_the_readme_runs_as_written() {
    let readme = std::fs::read_to_string(common::root().join("README.md")).unwrap();
    let commands = readme_commands(&readme);
    let names: Vec<&str> = commands.iter().map(|c| c[0].as_str()).collect();
    // The README's uses: the demo, a run, a batch, an evaluation, a localisation and three solves.
    for wanted in ["demo", "run", "batch", "eval", "localize", "solve"] {
        assert!(
            names.contains(&wanted),
            "no `rfslam {wanted}` in the README: {names:?}"
        );
    }

    let dir = common::scratch("readme");
    let data = dir.join("building");
    common::simulate(&data, &["--seed", "4", "--users", "3", "--duration", "150"]);
    std::fs::write(dir.join("buildings.list"), format!("{}\n", data.display())).unwrap();
    for args in &commands {
        let args: Vec<String> = args
            .iter()
            .map(|a| {
                let a = a.replace("DATASET", data.to_str().unwrap());
                let a = match a.strip_prefix("OUT") {
                    Some(rest) if rest.is_empty() || rest.starts_with('/') => format!("out{rest}"),
                    _ => a,
                };
                match a.as_str() {
                    "ALL" => "all".to_string(),
                    "WALK" => data.to_str().unwrap().to_string(),
                    _ => a,
                }
            })
            .collect();
        // `rfslam solve graph.g2o`: the run's graph stands for the user's.
        if args[0] == "solve" && args[1] == "graph.g2o" && !dir.join("graph.g2o").exists() {
            std::fs::copy(dir.join("out/graph.g2o"), dir.join("graph.g2o")).unwrap();
        }
        let o = std::process::Command::new(common::rfslam_bin())
            .args(&args)
            .current_dir(&dir)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "rfslam {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&o.stderr)
        );
        println!("ok: rfslam {}", args.join(" "));
        if args[0] == "eval" {
            // `rfslam eval` measures the run's trajectories as the run measured itself.
            let eval: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            let report: serde_json::Value = serde_json::from_str(
                &std::fs::read_to_string(dir.join("out/report.json")).unwrap(),
            )
            .unwrap();
            let rmse = |v: &serde_json::Value| v["estimate"]["rmse"].as_f64().unwrap();
            let (evaluated, reported) = (rmse(&eval["absolute"]), rmse(&report["accuracy"]));
            assert!(
                evaluated > 0.0 && (evaluated - reported).abs() < 1e-6 * reported,
                "eval {evaluated} m, report {reported} m"
            );
        }
    }
    for written in [
        "rfslam-demo/tango/report.json",
        "rfslam-demo/step/report.json",
        "out/report.json",
        "all/summary.csv",
        "solved.g2o",
    ] {
        assert!(
            Path::new(&dir.join(written)).is_file(),
            "{written} not written"
        );
    }
}

/// The docs' shell commands, from code spans (which may wrap lines) and fenced blocks, whitespace
/// collapsed.
fn doc_commands(text: &str) -> Vec<String> {
    let (mut spans, mut prose, mut fenced) = (Vec::new(), String::new(), false);
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
        } else if fenced {
            spans.push(line.to_string());
        } else {
            prose.push_str(line);
            prose.push(' ');
        }
    }
    spans.extend(prose.split('`').skip(1).step_by(2).map(String::from));
    spans
        .iter()
        .map(|s| s.split_whitespace().collect::<Vec<_>>().join(" "))
        .collect()
}

#[test]
fn the_docs_commands_name_test_targets_and_packages_that_exist() {
    let root = common::root();
    let mut files = vec![root.join("README.md")];
    for e in std::fs::read_dir(root.join("docs")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "md") {
            files.push(p);
        }
    }
    files.sort();
    let mut checked = 0;
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        for c in doc_commands(&text) {
            let words: Vec<&str> = c.split(' ').collect();
            for w in words.windows(2) {
                if w[0] == "--test" {
                    let t = w[1];
                    assert!(
                        root.join(format!("app/tests/{t}.rs")).is_file()
                            || root.join(format!("tests/{t}.rs")).is_file(),
                        "{}: `{c}` names no test target {t}",
                        f.display()
                    );
                    checked += 1;
                }
                if w[0] == "--path" && c.starts_with("cargo install") {
                    let p = root.join(w[1]);
                    assert!(
                        p.join("src/main.rs").is_file() || p.join("src/bin").is_dir(),
                        "{}: `{c}` installs a package with no binary",
                        f.display()
                    );
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 10, "only {checked} commands checked");
}
