//! The C-SLAM-RF pipeline as a short sequence of named stages (`run`), each stage's glue in the file
//! named after it, calling its method in `crate::stages`: setup -> motion -> fingerprints -> model
//! (training) -> [frames | placement | chain] -> loops (detection) -> turning (matching) -> graph ->
//! optimization -> [trust] -> [floor plan] -> [refit] -> [localization of unanchored walks] -> evaluation. `stages` is their
//! table, `result` what they produce, grouped by stage.
mod chain;
pub mod diagnostics;
mod evaluation;
mod fingerprints;
mod floor_plan;
mod frames;
mod graph;
mod localization;
mod loops;
mod model;
mod motion;
mod optimization;
mod placement;
pub mod progress;
pub mod provenance;
mod refit;
mod result;
mod seeded;
pub mod setup;
mod stages;
mod summary;
mod trust;
mod turning;

pub use optimization::{solver_options, Uncertainty};
pub use result::{
    Counts, Estimate, Evaluation, Joins, Loops, Motion, PipelineResult, PlanUsed, Radio, Setup,
    Solve,
};
pub use stages::StageTimes;

use crate::config::{Config, StartProtocol};
use crate::dataset::Dataset;
use crate::error::Result;
use crate::stages::graph::WalkJoins;
use crate::stages::model::VarianceModel;
use stages::{Stages, Step};

/// What to run with.
#[derive(Clone, Debug, Default)]
pub struct PipelineOptions {
    /// The configuration as given: the keys it leaves unset, the start protocol decides.
    pub config: Config,
    /// A model trained elsewhere (`--model`), used instead of training on this dataset.
    pub model: Option<VarianceModel>,
    /// How to show progress.
    pub progress: progress::Progress,
    /// An input's path and fingerprint (`provenance::input_fingerprint`), when the caller has hashed it
    /// already: a batch's resume check does, and hashing a large input again takes seconds. Used only
    /// for the dataset read from that path.
    pub input_fingerprint: Option<(std::path::PathBuf, String)>,
    /// Seeded starts: the dataset's users anchored where an earlier round placed them, each with its
    /// anchor's position variance, m^2 (the seeded protocol sets it).
    pub placed_walks: Vec<(usize, f64)>,
}

/// Runs the pipeline on a dataset.
pub fn run(ds: &Dataset, opts: &PipelineOptions) -> Result<PipelineResult> {
    if setup::resolve(opts.config.start.protocol, ds).0 == StartProtocol::Seeded {
        return seeded::run(ds, opts);
    }
    run_on(ds, ds, opts)
}

/// Runs the pipeline on `view`, scored against `truth`'s ground truth: the same walks, `view` holding
/// only the waypoints the run may use (the seeded protocol's anchors).
fn run_on(view: &Dataset, truth: &Dataset, opts: &PipelineOptions) -> Result<PipelineResult> {
    let ds = view;
    let started_at = std::time::SystemTime::now();
    let setup = setup::setup(&opts.config, ds)?;
    let cfg = &setup.config;
    let mut s = Stages::start(&opts.progress);
    s.warnings.extend(setup.unused.iter().cloned());
    let plan = floor_plan::load(ds, cfg)?;

    let walks = s.run(Step::Motion, |w| motion::build(ds, cfg, w))?;
    let fps = s.run(Step::Fingerprints, |w| {
        fingerprints::fingerprints(ds, &walks, cfg, w)
    });
    let model = s.run(Step::Training, |w| {
        model::model(
            ds,
            &walks.tracks,
            fps.for_loops(),
            opts.model.as_ref(),
            cfg,
            w,
        )
    })?;
    let (walks, frames) = if frames::applies(cfg, &mut s.warnings) {
        let (walks, f) = s.run(Step::Frames, |w| frames::align(ds, walks, &fps, cfg, w));
        (walks, Some(f))
    } else {
        frames::check(ds, &walks, &fps, cfg, &mut s.warnings);
        (walks, None)
    };
    // Before the placement leaves any walk out.
    let overlap = evaluation::overlap(truth, &walks, cfg);
    let (mut walks, fps, mut placed) = if cfg.start.protocol == StartProtocol::Unknown {
        let (walks, fps, p) = s.run(Step::Placement, |w| {
            placement::place(ds, walks, fps, cfg, w)
        })?;
        (walks, fps, Some(p))
    } else {
        (walks, fps, None)
    };
    let (chain, unanchored_links) = chain::links(ds, &walks, cfg, &mut s.warnings);
    let candidates = s.run(Step::LoopDetection, |_| {
        loops::candidates(&walks.tracks, &fps, &cfg.loops)
    });
    let loops = s.run(Step::TurningMatching, |w| {
        turning::turning_loops(&candidates, &walks.tracks, &model, cfg, w)
    });
    let placed_anchors: Vec<(usize, f64)> = (walks.user_of_track.iter().enumerate())
        .filter_map(|(t, u)| Some((t, opts.placed_walks.iter().find(|p| p.0 == *u)?.1)))
        .collect();
    let walk_joins = WalkJoins {
        loops: &loops.edges,
        placed_pairs: placed.as_ref().map_or(&[], |p| p.pairs.as_slice()),
        chain: &chain,
        placed_anchors: &placed_anchors,
    };
    let built = s.run(Step::Graph, |w| {
        graph::build(ds, &walks, &fps.raw, walk_joins, &model, cfg, w)
    })?;
    let solved = s.run(Step::Optimization, |w| optimization::solve(built, cfg, w))?;
    s.iterations(&solved.solution.summary);
    let (solved, trust) = match cfg.trust.enabled {
        true => {
            let (solved, report) = s.run(Step::Trust, |w| trust::check(solved, cfg, w))?;
            (solved, Some(report))
        }
        false => (solved, None),
    };
    let poses = optimization::per_track(&walks.tracks, &solved);
    let refit = s.run_if(cfg.refit.is_enabled(), Step::Refit, |_| {
        refit::refit(&walks.tracks, &poses, &fps.raw, &chain, &solved, cfg)
    });
    // The plan after the refit: it matches the walks where the refit put them, and the second solve
    // starts there (the refit's report kept, its poses replaced by that solve's, when the plan is used).
    let (solved, poses, refit, plan_report) = match &plan {
        Some(p) => {
            let fell_back = trust.as_ref().is_some_and(|t| t.fell_back);
            let from = refit.as_ref().map_or(&poses, |(moved, _)| moved);
            let start = floor_plan::Start {
                poses: from,
                fell_back,
            };
            let (solved, r) = s.run(Step::FloorPlan, |w| {
                floor_plan::apply(p, ds, &walks, solved, start, cfg, w)
            })?;
            if r.not_used.is_some() {
                // Not used: the first solve and the refit stand as they were.
                (solved, poses, refit, Some(r))
            } else {
                let poses = optimization::per_track(&walks.tracks, &solved);
                let refit = refit.map(|(_, report)| (poses.clone(), report));
                (solved, poses, refit, Some(r))
            }
        }
        None => (solved, poses, refit, None),
    };
    let estimate = refit::estimate(&walks.tracks, &solved, poses, refit);
    let plan = plan.zip(plan_report).map(|(p, mut report)| {
        report.estimate_inside = floor_plan::estimate_inside(&p, &estimate.poses);
        PlanUsed {
            report,
            area: p.area,
        }
    });
    let unanchored = std::mem::take(&mut walks.unanchored);
    let localized = s.run_if(
        !unanchored.is_empty(),
        Step::Localization,
        |w| match placed.as_mut() {
            Some(p) => placement::localize_rest(
                ds,
                &walks,
                &estimate,
                unanchored,
                p,
                cfg,
                &opts.progress,
                w,
            ),
            None => localization::localize_walks(
                ds,
                &walks,
                &estimate,
                unanchored,
                &unanchored_links,
                cfg,
                w,
            ),
        },
    );
    let localized = localized.unwrap_or_default();
    let evaluation = s.run(Step::Evaluation, |_| {
        evaluation::evaluate(
            truth,
            &walks,
            &loops,
            &estimate,
            frames.as_ref(),
            overlap,
            &localized,
            cfg,
        )
    });

    let (times, notes, warnings) = s.finish(&opts.config);
    let provenance = crate::pipeline::provenance::Provenance::of_run(
        &opts.config,
        cfg,
        &ds.source,
        opts.input_fingerprint
            .as_ref()
            .filter(|(path, _)| *path == ds.source)
            .map(|(_, f)| f.as_str()),
        started_at,
    )?;
    let mut result = PipelineResult {
        motion: walks.into(),
        radio: Radio {
            fingerprints: fps.raw,
            model,
        },
        joins: Joins::of(frames, placed, chain),
        loops,
        solve: solved,
        trust,
        seeded: None,
        estimate,
        floor_plan: plan,
        localized,
        evaluation,
        setup,
        counts: Counts::default(),
        times,
        notes,
        warnings,
        provenance,
    };
    result.counts = Counts::of(&result, ds.num_scans(), candidates.len());
    Ok(result)
}

impl Joins {
    /// What joined the walks: the frame alignment, the placement (unknown starts) and the chain links.
    fn of(
        frames: Option<crate::stages::frames::FrameAlignment>,
        placed: Option<placement::Placed>,
        chain: Vec<crate::stages::chain::ChainLink>,
    ) -> Joins {
        let (placement, unplaced) =
            placed.map_or((None, Vec::new()), |p| (Some(p.placement), p.unplaced));
        Joins {
            frames,
            placement,
            unplaced,
            chain,
        }
    }
}
