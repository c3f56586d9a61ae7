//! A run in words, as `rfslam run` prints it: what was found, how the solve ended, what each optional
//! stage did, the seconds per stage and the accuracy (what Ceres's `FullReport()` is to a solve).
use super::PipelineResult;

impl PipelineResult {
    /// The summary, one line per item, ending in the accuracy table when there is ground truth.
    /// `name` is the dataset's, and `io` the seconds the caller spent reading the input and writing the
    /// outputs, when it timed them.
    pub fn full_report(&self, name: &str, io: Option<[f64; 2]>) -> String {
        let rss_threshold = self.setup.config.fingerprint.threshold();
        let r = self;
        let mut out: Vec<String> = Vec::new();
        let (reading, writing) = match io {
            Some([read, write]) => (
                format!("reading {read:.3}; "),
                format!("; writing {write:.3}"),
            ),
            None => (String::new(), String::new()),
        };
        let c = &r.counts;
        out.push(format!(
            "{}: {} users, {} nodes, {:.1} APs per fingerprint (theta_r {} dBm); {} loop candidates: {} fingerprint loops, {} turning loops ({} turns); {} track links",
            name, c.users, c.nodes, c.mean_aps_per_fingerprint, rss_threshold, c.loop_candidates, c.fingerprint_loops, c.turning_loops, c.turns_detected, c.track_links
        ));
        if c.chain_links > 0 {
            let longest = r.joins.chain.iter().map(|l| l.gap).fold(0.0, f64::max);
            out.push(format!(
                "chain: {} links between one phone's consecutive walks (pauses up to {longest:.1} s)",
                c.chain_links
            ));
        }
        if let Some(why) = r.setup.reason {
            out.push(format!(
                "start protocol: {} (start.protocol = \"auto\": {why}; set it to choose)",
                r.setup.protocol.name()
            ));
        }
        if !r.setup.choices.is_empty() {
            out.push(format!(
                "beyond the paper, as start.protocol = \"{}\" does by default: {} (set them to choose)",
                r.setup.protocol.name(),
                r.setup.choices.join(", ")
            ));
        }
        for n in &r.notes {
            out.push(format!("note: {n}"));
        }
        if let Some(p) = &r.joins.placement {
            out.push(format!(
                "placement: {} of {} walks placed from WiFi ({} matches; {} walk pairs with a consensus offset; {} links between placed walks){}",
                p.placed(),
                p.offsets.len(),
                p.matches,
                p.pairs.len(),
                p.links.len(),
                if r.localized.is_empty() {
                    String::new()
                } else {
                    format!("; {} more localised on their map", r.localized.len())
                }
            ));
        }
        if let Some(s) = &r.seeded {
            let errors = s.placed_errors.map_or(String::new(), |e| {
                format!(
                    "; placed walks {:.2} m median, {:.2} m p90 from the truth",
                    e.median, e.p90
                )
            });
            let n = |k: usize, one: &str, many: &str| {
                format!("{k} {}", if k == 1 { one } else { many })
            };
            out.push(format!(
                "seeded starts: {}; {} placed onto the map in {}, {} not placed{errors}",
                n(s.seeds.len(), "seed", "seeds"),
                n(s.placed.len(), "walk", "walks"),
                n(s.rounds, "round", "rounds"),
                s.unplaced.len()
            ));
        }
        if let Some(o) = &r.evaluation.overlap {
            out.push(format!(
                "overlap (ground truth, evaluation only): walks within {} m of each other at {}+ nodes form {} groups; the largest holds {} of {} walks, the most one frame can link at that precision",
                o.radius,
                o.min_nodes,
                o.groups.len(),
                o.largest(),
                o.walks
            ));
        }
        if let Some(p) = &r.evaluation.placement {
            out.push(format!(
                "placed (ground truth, evaluation only): {} of the largest group's {} walks; the placed walks {:.2} m median, {:.2} m p90 after one rigid alignment, {:.0} % of them over 10 m off",
                p.group_placed,
                p.group,
                p.median,
                p.p90,
                100.0 * p.beyond_10m
            ));
        }
        let s = &r.solve.solution.summary;
        out.push(format!(
            "solver ({}): chi2 {:.4e} -> {:.4e} in {} iterations, {} ({})",
            s.backend,
            s.initial_chi2,
            s.final_chi2,
            s.iterations,
            s.termination.map(|t| t.name()).unwrap_or(""),
            s.message
        ));
        if let Some(v) = &r.solve.variances {
            out.push(format!(
                "variance components ({} rounds, {}):",
                v.rounds.len(),
                if v.converged {
                    "converged"
                } else {
                    "not converged"
                }
            ));
            out.push(v.table().trim_end().to_string());
        }
        if let Some(sc) = &r.solve.scales {
            let users: Vec<&str> = r.motion.tracks.iter().map(|t| t.user.as_str()).collect();
            out.push(sc.summary_line(&users));
        }
        if let Some(a) = &r.motion.axes {
            out.push(format!(
                "building axes: walking directions {:.1} deg + k x 90 (strength {:.2}); step headings within {:.1} deg of one snapped to it",
                a.theta.to_degrees(),
                a.strength,
                a.gate.to_degrees()
            ));
        }
        if let Some(f) = &r.estimate.refit {
            let rot: Vec<f64> = f.moves.iter().map(|m| m.rotation.abs()).collect();
            let scale: Vec<f64> = f.moves.iter().map(|m| (m.scale - 1.0).abs()).collect();
            let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
            out.push(format!(
                "walk refit: {} walks moved {:.2} m on average (mean |rotation| {:.3} rad, mean |scale - 1| {:.3}); fitted scales' median {:.3}{}",
                f.moves.len(),
                f.mean_shift,
                mean(&rot),
                mean(&scale),
                f.common_scale,
                if f.common_scale_divided {
                    ", divided out (refit.keep_common_scale)"
                } else {
                    ""
                }
            ));
        }
        if let Some(u) = &r.estimate.uncertainty {
            out.push(u.summary_line());
        }
        if !r.localized.is_empty() {
            let matched: usize = r.localized.iter().map(|w| w.placed.matched).sum();
            let nodes: usize = r.localized.iter().map(|w| w.placed.poses.len()).sum();
            let tied = r.localized.iter().filter(|w| w.ties > 0).count();
            out.push(if r.joins.placement.is_some() {
                format!(
                    "localisation: {} walk(s) the WiFi pairs left out placed on the placed walks' map ({matched} of {nodes} nodes matched near their fitted place; trajectories written, in the radio map a run writes, not in the graph)",
                    r.localized.len()
                )
            } else {
                format!(
                    "localisation: {} walk(s) with no waypoint placed on the anchored walks' map ({matched} of {nodes} nodes matched near their fitted place; {tied} held by chain links to anchored walks; trajectories written, not in the graph or the radio map)",
                    r.localized.len()
                )
            });
        }
        if let Some(f) = r.joins.frames.as_ref().filter(|f| f.aligned() > 0) {
            let turned: Vec<String> = r
                .motion
                .tracks
                .iter()
                .zip(&f.yaws)
                .enumerate()
                .filter(|(k, _)| Some(*k) != f.reference)
                .filter_map(|(_, (t, y))| y.map(|y| format!("{} {y:+.3}", t.user)))
                .collect();
            out.push(format!(
                "frames: {} track(s) turned into {}'s frame by WiFi ({} votes, {} supported pairs), rad: {}",
                turned.len(),
                f.reference
                    .map(|k| r.motion.tracks[k].user.as_str())
                    .unwrap_or("the compass"),
                f.votes,
                f.pairs.len(),
                turned.join(", ")
            ));
        }
        let t = &r.times;
        out.push(format!(
            "time (s): {reading}motion {:.3}, training {:.3}{}, loop detection {:.3}, turning matching {:.3}, optimization {:.3}, refit {:.3}{}, pipeline total {:.3}{writing}",
            t.motion,
            t.training,
            if r.joins.frames.is_some() {
                format!(", frames {:.3}", t.frames)
            } else {
                String::new()
            },
            t.loop_detection,
            t.turning_matching,
            t.optimization,
            t.refit,
            if r.localized.is_empty() {
                String::new()
            } else {
                format!(", localisation {:.3}", t.localization)
            },
            t.total
        ));
        if let Some(acc) = &r.evaluation.accuracy {
            out.push(acc.table().trim_end().to_string());
        }
        if let Some(p) = r
            .evaluation
            .loop_precision
            .as_ref()
            .filter(|p| p[0].loops > 0)
        {
            out.push(
                "loop precision (the truth distance between each kept loop's two ends):".into(),
            );
            out.push(
                crate::stages::evaluate::loops::table(p)
                    .trim_end()
                    .to_string(),
            );
        }
        let mut text = out.join("\n");
        text.push('\n');
        text
    }
}
