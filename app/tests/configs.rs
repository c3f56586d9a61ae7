//! The configs shipped in `configs/` load, say what the docs say they do, and are the settings the
//! documented figures were measured with.
mod common;

use rfslam::config::{Config, FingerprintConfig, MotionSource, RssWeighting, StartProtocol};
use std::path::{Path, PathBuf};

fn shipped(name: &str) -> Config {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("configs")
        .join(name);
    Config::load(&path).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// What `tests/pipeline.rs` runs the ILC floors with (docs/MOTION.md's figures).
fn short_walks(protocol: StartProtocol) -> Config {
    let mut c = Config::default();
    c.start.protocol = protocol;
    c.motion.source = MotionSource::Step;
    c.turning.window = 10;
    c
}

/// The same with the paper's graph pinned (the keys the anchored protocol would otherwise decide).
fn papers_graph(protocol: StartProtocol) -> Config {
    let c = short_walks(protocol).with_papers_methods();
    assert_eq!(
        c.fingerprint,
        FingerprintConfig::new(-70.0, RssWeighting::Raw)
    );
    assert_eq!(
        (c.motion.building_axes, c.refit.enabled, c.chain.enabled),
        (Some(false), Some(false), Some(false))
    );
    c
}

#[test]
fn every_shipped_config_is_what_its_name_says() {
    assert_eq!(
        shipped("anchored.toml"),
        papers_graph(StartProtocol::Anchored)
    );
    assert_eq!(shipped("unknown.toml"), short_walks(StartProtocol::Unknown));
    let mut map = papers_graph(StartProtocol::Anchored);
    map.fingerprint = FingerprintConfig::new(-80.0, RssWeighting::Offset);
    assert_eq!(shipped("localization_map.toml"), map);
    let mut refit = papers_graph(StartProtocol::Anchored);
    refit.refit.enabled = Some(true);
    assert_eq!(shipped("anchored_refit.toml"), refit);
    refit.motion.building_axes = Some(true);
    assert_eq!(shipped("anchored_axes_refit.toml"), refit);
    refit.chain.enabled = Some(true);
    assert_eq!(shipped("anchored_axes_refit_chain.toml"), refit);
    refit.fingerprint = FingerprintConfig::new(-80.0, RssWeighting::Offset);
    assert_eq!(shipped("anchored_axes_refit_chain_offset.toml"), refit);
    refit.loops.method = Some(rfslam::config::LoopMethod::Consensus);
    assert_eq!(shipped("anchored_consensus.toml"), refit);
    // The best of them is what the anchored protocol does when nothing is set.
    assert_eq!(
        short_walks(StartProtocol::Anchored).for_protocol(StartProtocol::Anchored),
        refit.for_protocol(StartProtocol::Anchored)
    );
    let mut noturn = Config::default();
    noturn.turning.enabled = false;
    assert_eq!(shipped("noturn.toml"), noturn);
    let mut scales = Config::default();
    scales.motion.estimate_scale = true;
    assert_eq!(shipped("scales.toml"), scales);
    scales.solver.estimate_variances = vec![
        rfslam::config::edge_groups::EdgeGroup::FingerprintLoop,
        rfslam::config::edge_groups::EdgeGroup::TurningLoop,
    ];
    assert_eq!(shipped("scales_loop_variances.toml"), scales);
    let mut frames = Config::default();
    frames.frames.enabled = true;
    assert_eq!(shipped("frames.toml"), frames);
}

#[test]
fn every_config_the_docs_name_is_shipped() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut named = Vec::new();
    let mut docs = vec!["README.md".to_string()];
    for e in std::fs::read_dir(root.join("docs")).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        if name.ends_with(".md") {
            docs.push(format!("docs/{name}"));
        }
    }
    docs.sort();
    for doc in &docs {
        let text = std::fs::read_to_string(root.join(doc)).unwrap();
        for (i, _) in text.match_indices("configs/") {
            let name: String = text[i + 8..]
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == '.')
                .collect();
            if let Some(name) = name.strip_suffix('.').or(Some(&name)) {
                if name.ends_with(".toml") {
                    named.push((doc, name.to_string()));
                }
            }
        }
    }
    assert!(named.len() >= 5, "{named:?}");
    for (doc, name) in named {
        assert!(
            root.join("configs").join(&name).is_file(),
            "{doc} names configs/{name}, which is not shipped"
        );
    }
}

#[test]
fn config_prints_what_a_protocol_fills_in() {
    let print = |args: &[&str]| {
        let o = std::process::Command::new(common::rfslam_bin())
            .arg("config")
            .args(args)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        Config::parse(
            &String::from_utf8_lossy(&o.stdout),
            Path::new("printed.toml"),
        )
        .unwrap()
    };
    assert_eq!(print(&["--print"]), Config::default());
    let anchored = print(&["--protocol", "anchored"]);
    assert_eq!(
        anchored,
        Config::default().for_protocol(StartProtocol::Anchored)
    );
    assert_eq!(anchored.refit.enabled, Some(true));
    // Over a file: what it sets stays.
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("configs/anchored.toml");
    let pinned = print(&["--config", path.to_str().unwrap(), "--protocol", "anchored"]);
    assert_eq!(
        pinned,
        shipped("anchored.toml").for_protocol(StartProtocol::Anchored)
    );
    assert_eq!(
        print(&["--protocol", "common"]).fingerprint,
        FingerprintConfig::new(-70.0, RssWeighting::Raw)
    );
}
