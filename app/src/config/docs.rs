//! What each key means, and the configuration printed as commented TOML (`rfslam config --print`). A
//! key the start protocol decides gets its defaults from its row of [`super::PROTOCOL_KEYS`].
use super::Config;

/// What each key means, printed beside its default.
pub const DOCS: &[(&str, &str)] = &[
    ("fingerprint.rss_threshold", "theta_r: readings weaker than this are dropped, dBm (paper: -70)"),
    ("fingerprint.weighting", "how RSS enters the cosine similarity: raw (paper, dBm as is) or offset (rss - offset_floor)"),
    ("fingerprint.offset_floor", "the floor subtracted under `offset` weighting, dBm"),
    ("model.bin_size", "r: width of the similarity bins of var(d|s) (paper: 0.2)"),
    ("model.window", "fixed: bins [k r, (k+1) r); centered: the samples within r/2 of s (the paper's \"interval r around s\"), tabulated every 0.01"),
    ("model.max_training_distance", "training pairs travel less than this along one track, m (paper: 100)"),
    ("model.min_bin_samples", "a bin with fewer samples borrows the variance of its nearest well-filled bin towards lower similarity"),
    ("model.max_pairs_per_track", "training pairs per track at most (evenly thinned beyond)"),
    ("loops.method", "how loops are found: paper (theta_s within the odometric and heading gates) or consensus (beyond the paper, for walks anchored apart: each node's most similar node of every walk within loops.gate in the anchored dead reckoning, kept where the walk pair's matches agree on one offset; docs/LOOPS.md)"),
    ("loops.similarity_threshold", "theta_s: a pair at least this similar is a loop candidate (paper: 0.7)"),
    ("loops.max_distance", "candidates are at most this far apart in odometry, m (paper: 50)"),
    ("loops.max_heading_difference", "candidates differ by at most this in heading, rad (paper: 0.3)"),
    ("loops.min_travel_same_track", "pairs of one track must be at least this far apart along it, m (beyond the paper: nearer pairs are odometry's job)"),
    ("loops.orientation_variance", "heading variance of loop and link edges, rad^2 (paper: 1000, i.e. unknown)"),
    ("loops.link_tracks", "join the first nodes of all tracks (the paper's common start)"),
    ("loops.max_per_node", "keep each fingerprint's most similar candidates only, at most this many (beyond the paper: a crowd revisiting one place would otherwise add loops quadratically); 0: no limit"),
    ("loops.gate", "consensus: candidates lie at most this far apart in the anchored dead reckoning, m (chosen leave-one-floor-out on ILC 2.0)"),
    ("loops.smoothing", "consensus: each fingerprint is summed with this many scans either side in its walk before the cosine (0: none)"),
    ("loops.min_similarity", "consensus: a candidate is at least this similar"),
    ("loops.consensus_radius", "consensus: a walk pair's candidates agree when their offsets lie within this of each other, m"),
    ("loops.min_inlier_nodes", "consensus: a walk pair is kept when its agreeing candidates hold at least this many distinct nodes of each walk"),
    ("loops.variance_scale", "consensus: a loop's position variance is this times var(d|s), so that 95 % ellipses hold about 95 % of loops (chosen leave-one-floor-out on ILC 2.0)"),
    ("loops.pair_cap", "the loops joining one pair of tracks carry together at most the information of this many loops: with n > pair_cap loops each variance is multiplied by n / pair_cap (beyond the paper: two short crowdsourced walks through one place give many near-identical matches whose errors are one error, not n)"),
    ("turning.enabled", "look for turning-based loops"),
    ("turning.window", "w: poses per turning window (paper: 40)"),
    ("turning.angle_threshold", "heading change that makes a turn, rad (paper: pi/3)"),
    ("turning.fitness_threshold", "theta_f: ICP fitness below this makes a turning loop, m^2 (paper: 0.5)"),
    ("turning.xy_variance", "position variance of turning loops, m^2 (paper: 5.0); a loop the model already gives less keeps its own"),
    ("turning.near_turn", "a candidate pose within this many poses of a detected turn is at that turn"),
    ("motion.source", "auto (tango when the user has odometry.csv, else step), tango or step"),
    ("motion.step_length", "step-counter step length: {model = \"fixed\", metres = 0.7} (paper) or {model = \"weinberg\", k, min, max}"),
    ("motion.tango_noise", "odometry noise of Tango-style tracks: sigma_xy0 + sigma_xy_per_m * sqrt(d), ... (see src/motion/noise.rs)"),
    ("motion.pdr_noise", "odometry noise of step-counter tracks"),
    ("motion.estimate_scale", "estimate one odometry scale per track with the poses (beyond the paper: a step length or VIO scale error stretches a whole track, which odometry edges cannot express)"),
    ("motion.scale_sigma", "standard deviation of the per-track scale's prior around 1 (0.05: good to about 5 %)"),
    ("motion.building_axes", "step-counter PDR: learn the floor's four walking directions from all walks' steps and snap compass headings near one onto it (beyond the paper: removes the compass's bias and local disturbance along corridors; no map used)"),
    ("motion.axis_gate", "building axes: a heading within this of a walking direction is snapped to it, rad (0.35: 20 degrees)"),
    ("motion.axis_min_strength", "building axes: below this strength (the mean of exp(4i heading) over the steps, 1 for a perfectly rectilinear floor) headings are left as measured"),
    ("solver.backend", "ceres or rust"),
    ("start.protocol", "auto (default: common for datasets whose users start together, as rfslam datasets do; for walks that start apart, as ILC floors' and `rfslam simulate --start-anywhere`'s, anchored when at least half the walks have a waypoint (the others are localised on their map, see start.unanchored), else unknown), common (the paper: all users start at one place, first nodes linked), anchored (each track's first node gets a prior at its first ground-truth waypoint) or unknown (no ground truth: walks placed from WiFi, see [placement])"),
    ("start.unanchored", "anchored starts: what becomes of a walk with no ground-truth waypoint: localize (placed on the anchored walks' radio map after their solve, as `rfslam localize` places a walk; written beside them, not part of the graph or the radio map) or leave_out"),
    ("start.anchor_xy_variance", "position variance of an anchor prior, m^2"),
    ("start.anchor_heading_variance", "heading variance of an anchor prior (the compass: 0.04 is 12 degrees, from a phone compass's median deviation of ~8 degrees from the walking direction), rad^2; under `unknown`, of the compass prior on each walk's first node"),
    ("placement.similarity_threshold", "unknown starts: fingerprint pairs of two walks at least this similar give translation hypotheses (no odometric gating)"),
    ("placement.max_per_node", "unknown starts: hypotheses per fingerprint at most (its most similar matches)"),
    ("placement.consensus_radius", "unknown starts: hypotheses of a pair of walks within this of each other agree, m"),
    ("placement.min_inliers", "unknown starts: agreeing hypotheses a pair of walks needs for an offset"),
    ("placement.min_inlier_fraction", "unknown starts: and the share of the pair's hypotheses they must be"),
    ("placement.robust_scale", "unknown starts: Cauchy scale of the synchronisation of pair offsets into walk translations, m"),
    ("placement.reject_residual", "unknown starts: pair offsets farther than this from the synchronised translations are dropped, m"),
    ("placement.iterations", "unknown starts: reweighting iterations of the synchronisation at most"),
    ("placement.link_xy_variance", "unknown starts: position variance of the edge joining the first nodes of two placed walks, m^2"),
    ("placement.loop_loss", "walks without a common start (start.protocol anchored or unknown): robust loss on loop and link edges (unless solver.loop_loss is set); {loss = \"none\"} for plain least squares"),
    ("refit.enabled", "after the solve, move each walk as a whole (rotation and scale about its first node, a small translation) to where its fingerprints agree best with every other walk's (beyond the paper: corrects a short walk's compass bias and step length from all its matches at once; for crowdsourced walks, see docs/MOTION.md)"),
    ("refit.matches", "refit: most similar nodes of other walks per node"),
    ("refit.min_similarity", "refit: matches below this similarity are ignored"),
    ("refit.kernel_sigma", "refit: a match of similarity s at distance d supports a place by s^similarity_power * exp(-d^2 / (2 kernel_sigma^2)), m"),
    ("refit.similarity_power", "refit: see kernel_sigma"),
    ("refit.rotation_sigma", "refit: prior standard deviation of a walk's rotation, rad"),
    ("refit.scale_sigma", "refit: prior standard deviation of a walk's scale around 1"),
    ("refit.translation_sigma", "refit: prior standard deviation of a walk's translation, m"),
    ("refit.damping", "refit: each walk moves (1 - damping) of its fitted move (0.5: two walks that disagree meet half way instead of swapping)"),
    ("refit.map_uncertainty", "refit: each match's kernel convolved with the matched node's position covariance, so nodes the solve was unsure of count less; needs solver.marginals = true (beyond the paper; docs/MOTION.md)"),
    ("refit.keep_common_scale", "refit: divide the fitted scales by their median, so the walks' common scale stays the dead reckoning's (nothing in the fit observes it, and on real floors the kernel fit shrinks walks by 1-4 % at the median, docs/MOTION.md)"),
    ("chain.enabled", "anchored starts: link each phone's walks recorded back to back, the end of one to the start of the next (beyond the paper: pins a walk's turn and stretch about its anchor; walks need their phone, from ILC headers or user.toml; a phone whose walks overlap in time is not chained; the links take no robust loss: they come from clocks, not WiFi)"),
    ("chain.max_gap", "chain: walks at most this long apart (last node to first node) are linked, s"),
    ("chain.sigma", "chain: standard deviation of a link's position at no pause, m"),
    ("frames.enabled", "common start: turn each Tango-style track's frame about its start so its WiFi matches agree with the other tracks' (beyond the paper: a VIO session starts in a yaw of its own, which the loop gates cannot bridge; step-counter tracks share the compass's north and hold it)"),
    ("frames.min_similarity", "frames: a match votes for the yaw between two frames when at least this similar"),
    ("frames.matches", "frames: the most similar nodes of other tracks each node takes"),
    ("frames.min_distance", "frames: both nodes of a vote at least this far from their track's start, m"),
    ("frames.min_support", "frames: two tracks' yaw is used when this many distinct nodes of each agree on it"),
    ("chain.speed", "chain: and its growth per second of pause (the walker may have moved), m/s"),
    ("localize.matches", "localisation: the most similar map fingerprints each node of the walk takes"),
    ("localize.similarity_threshold", "localisation: map fingerprints less similar than this are ignored"),
    ("localize.kernel_sigma", "localisation: a map fingerprint of similarity s at distance d supports a place by s^similarity_power * exp(-d^2 / (2 kernel_sigma^2)), m (a narrow kernel asks the matches to agree on one place)"),
    ("localize.similarity_power", "localisation: see kernel_sigma (a high power lets the best matches speak)"),
    ("localize.max_rotation", "localisation: the walk's rotation about its centroid is searched within +-this, rad (the compass's bias)"),
    ("localize.rotation_step", "localisation: in steps of this, rad"),
    ("localize.fix_variance", "localisation: position variance of a node's prior at its matches near the fitted walk, m^2"),
    ("localize.prior_loss", "localisation: Cauchy scale on those priors (whitened)"),
    ("localize.heading_variance", "localisation: heading variance of the compass prior on each node, rad^2"),
    ("localize.rounds", "localisation: at most this many rounds of taking the priors again around the solved walk"),
    ("localize.field_weight", "localisation: weight of the similarity field in the walk's fit, 0 for none (beyond the paper): a placed node also scores how alike its fingerprint is to all map fingerprints around that place against the map's average, so a place that looks unlike the walk counts against it"),
    ("localize.field_sigma", "localisation: the similarity field's spatial kernel (standard deviation), m"),
    ("localize.map_uncertainty", "localisation on a map with position covariances (solver.marginals): each match's kernel convolved with its map position's covariance, so uncertain map fingerprints count less (beyond the paper)"),
    ("solver.estimate_variances", "edge kinds whose variances are estimated from the solved graph (variance components, Foerstner), e.g. [\"odometry\", \"fingerprint_loop\", \"turning_loop\"]: odometry and prior scale position and heading, loops and links position; empty: the noise models as given (paper)"),
    ("solver.marginals", "compute each pose's marginal covariance at the solution (the diagonal blocks of (J^T J)^-1, robust losses applied, as ceres::Covariance; beyond the paper): trajectories/*.csv and the radio map get cov_xx, cov_xy, cov_yy (m^2)"),
    ("solver.max_iterations", "minimiser iterations at most"),
    ("solver.minimizer", "dogleg (Powell's, Ceres's DOGLEG), lm (Levenberg-Marquardt, Ceres's default) or gn (Gauss-Newton with a line search; rust backend only); docs/SOLVER.md"),
    ("solver.init", "initial guess: auto (LAGO, unless a robust loss is set or the odometry is better), lago, or odometry (the composed odometry, as Ceres starts)"),
    ("solver.threads", "solver threads"),
    ("solver.ordering", "sparse Cholesky ordering: auto (nested_dissection when its factor has under 0.6 of amd's nonzeros), amd (Ceres's default), nested_dissection (METIS; crowds)"),
    ("solver.loop_loss", "robust loss on loop edges, e.g. {loss = \"huber\", scale = 1.0}, or {loss = \"none\"}"),
];

/// The doc of `key` (`section.key`), with its protocol defaults when the protocol decides it.
pub fn doc_of(key: &str) -> Option<String> {
    let (_, doc) = DOCS.iter().find(|(k, _)| *k == key)?;
    Some(match super::protocol::protocol_key(key) {
        Some(row) => format!("{doc}; {}", super::protocol::default_clause(row)),
        None => doc.to_string(),
    })
}

impl Config {
    /// The defaults (or this config) as TOML, each key with its meaning.
    pub fn to_commented_toml(&self) -> String {
        let text = toml::to_string_pretty(self).expect("config serialises");
        // Optional keys left unset do not serialise: they are listed, commented out, at the end of their
        // table, so every key is shown where it belongs.
        // Looked up by full path: a bare key such as `enabled` is in several tables.
        let value: toml::Value = toml::from_str(&text).expect("printed config reads back");
        let present = |k: &str| {
            k.split('.')
                .try_fold(&value, |v, part| v.get(part))
                .is_some()
        };
        let unset: Vec<&str> = DOCS
            .iter()
            .map(|(k, _)| *k)
            .filter(|k| !present(k))
            .collect();
        let unset_in = |table: &str| -> String {
            unset
                .iter()
                .filter(|k| k.rsplit_once('.').map_or("", |(t, _)| t) == table)
                .map(|k| format!("# {}\n# {k} is unset\n", doc_of(k).unwrap_or_default()))
                .collect()
        };
        let mut out =
            String::from("# rfslam configuration: every key, its value and what it means.\n");
        let mut section = String::new();
        let mut table = String::new();
        for line in text.lines() {
            let t = line.trim();
            if t.starts_with('[') {
                let name = t.trim_matches(|c| c == '[' || c == ']').to_string();
                // The table being left: its unset keys go before the blank line that ends it.
                let unset_here = unset_in(&table);
                if !unset_here.is_empty() {
                    if out.ends_with("\n\n") {
                        out.pop();
                        out += &unset_here;
                        out.push('\n');
                    } else {
                        out += &unset_here;
                    }
                }
                section = name.split('.').next().unwrap_or("").to_string();
                table = name;
            }
            let key = t.split('=').next().unwrap_or("").trim();
            let full = if t.starts_with('[') {
                table.clone()
            } else {
                format!("{section}.{key}")
            };
            if let Some(doc) = doc_of(&full) {
                out += &format!("# {doc}\n");
            }
            out += line;
            out.push('\n');
        }
        out += &unset_in(&table);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn printed_defaults_document_every_key_and_read_back() {
        let c = Config::default();
        let text = c.to_commented_toml();
        for (k, _) in DOCS {
            assert!(text.contains(&format!("# {}", doc_of(k).unwrap())), "{k}");
        }
        assert_eq!(Config::parse(&text, Path::new("x.toml")).unwrap(), c);
        // Tables that are printed are not also listed as unset; options that are unset are.
        assert!(!text.contains("# motion.step_length is unset"), "{text}");
        assert!(text.contains("# loops.pair_cap is unset"), "{text}");
        // Each unset key is listed in its own table, not after the last one.
        let at = |s: &str| text.find(s).unwrap();
        assert!(at("[loops]") < at("# loops.pair_cap is unset"));
        assert!(at("# loops.pair_cap is unset") < at("[turning]"));
        assert!(at("[solver]") < at("# solver.loop_loss is unset"));
        assert!(at("# solver.loop_loss is unset") < at("[start]"));
        assert!(Config::parse(&text, Path::new("printed.toml")).is_ok());
        // Every serialised key has a doc.
        let value: toml::Value = toml::from_str(&toml::to_string(&c).unwrap()).unwrap();
        for (section, table) in value.as_table().unwrap() {
            for key in table.as_table().unwrap().keys() {
                let full = format!("{section}.{key}");
                assert!(
                    DOCS.iter().any(|(k, _)| *k == full),
                    "{full} has no documentation"
                );
            }
        }
    }
}
