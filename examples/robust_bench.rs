//! The outlier benchmark of docs/SOLVER.md: each graph with Vertigo-style false loops, solved with each
//! loss on its loops; the vertex position RMSE against the graph's clean solution after one rigid
//! alignment, the solve time, and the shares of false loops rejected and of true loops kept.
//!
//!   cargo run --release --example robust_bench -- ../shared/data/posegraph/*.g2o \
//!       [--counts 0,10,100,1000] [--kind random|local|grouped] [--losses none,cauchy:1,dcs:1,gnc:tls]
//!       [--backend rust|ceres] [--seed 1]
use rfslam_graph::outliers::{
    add_false_loops, aligned_rmse, extent, rejection_shares, OutlierKind,
};
use rfslam_graph::robust::{RobustLoss, RobustPolicy};
use rfslam_graph::{backends, io, optimizers, SolverOptions};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut files = Vec::new();
    let mut counts = vec![0, 10, 100, 1000];
    let mut kind = OutlierKind::Random;
    let mut losses = vec![
        "none".to_string(),
        "cauchy:1".into(),
        "dcs:1".into(),
        "gnc:tls".into(),
    ];
    let mut backend = "rust".to_string();
    let mut seed = 1u64;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or(format!("{a} needs a value"));
        match a.as_str() {
            "--counts" => {
                counts = value()?
                    .split(',')
                    .map(str::parse)
                    .collect::<Result<_, _>>()?
            }
            "--kind" => kind = value()?.parse()?,
            "--losses" => losses = value()?.split(',').map(String::from).collect(),
            "--backend" => backend = value()?,
            "--seed" => seed = value()?.parse()?,
            _ => files.push(a),
        }
    }
    if files.is_empty() {
        return Err(
            "usage: robust_bench FILE.g2o... [--counts ..] [--kind ..] [--losses ..]".into(),
        );
    }
    let losses: Vec<(String, Option<RobustLoss>)> = losses
        .into_iter()
        .map(|l| {
            let loss: RobustLoss = l.parse()?;
            Ok::<_, String>((l, loss.nontrivial()))
        })
        .collect::<Result<_, _>>()?;
    let b = backends::by_name(&backend)?;
    println!("| graph | false loops ({kind:?}) | loss | RMSE (m) | solve time (s) | false rejected | true kept |");
    println!("|---|---|---|---|---|---|---|");
    for file in &files {
        let loaded = io::read_graph(file.as_ref())?;
        let name = std::path::Path::new(file)
            .file_stem()
            .map_or(file.clone(), |s| s.to_string_lossy().into());
        let clean = optimizers::solve(&loaded.graph, b.as_ref(), &SolverOptions::default())?;
        let size = extent(&clean.poses);
        for &count in &counts {
            let noisy = add_false_loops(&loaded.graph, count, kind, seed)?;
            for (label, loss) in &losses {
                let options = SolverOptions {
                    robust: loss.map_or_else(RobustPolicy::none, RobustPolicy::on_loops),
                    ..Default::default()
                };
                let t = Instant::now();
                let sol = optimizers::solve(&noisy.graph, b.as_ref(), &options);
                let seconds = t.elapsed().as_secs_f64();
                let sol = match sol {
                    Ok(s) => s,
                    Err(e) => {
                        println!("| {name} | {count} | {label} | failed: {e} | | | |");
                        continue;
                    }
                };
                let rmse = aligned_rmse(&sol.poses, &clean.poses);
                let weights = if sol.summary.edge_weights.is_empty() {
                    vec![1.0; noisy.graph.edges().len()]
                } else {
                    sol.summary.edge_weights.clone()
                };
                let (rejected, kept) = rejection_shares(&noisy.graph, &weights, &noisy.false_loops);
                let rejected = if count == 0 {
                    "-".to_string()
                } else {
                    format!("{:.1} %", 100.0 * rejected)
                };
                println!(
                    "| {name} | {count} | {label} | {rmse:.3} | {seconds:.3} | {rejected} | {:.1} % |",
                    100.0 * kept
                );
            }
        }
        eprintln!("{name}: extent {size:.1} m, 1 % = {:.3} m", 0.01 * size);
    }
    Ok(())
}
