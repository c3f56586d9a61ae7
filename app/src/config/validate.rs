//! Values that make no sense are errors before anything runs, naming the key.
#[cfg(test)]
use super::LoopConfig;
use super::{Config, LinkXyVariance, RssWeighting};
use crate::error::{Error, Result};

impl Config {
    /// Values that make no sense are errors before anything runs.
    pub fn validate(&self) -> Result<()> {
        (self.check()).map_err(|m| Error::Options(crate::dataset::limits::short_numbers(&m)))
    }

    fn check(&self) -> std::result::Result<(), String> {
        // An unset refit is on under anchored starts, so the option asks for covariances there too.
        if self.refit.enabled != Some(false) && self.refit.map_uncertainty && !self.solver.marginals
        {
            return Err(
                "refit.map_uncertainty needs the nodes' covariances: set solver.marginals = true"
                    .into(),
            );
        }
        let f = &self.fingerprint;
        if !(f.threshold() >= crate::dataset::limits::RSS_MIN && f.threshold() < 0.0) {
            return Err(format!(
                "fingerprint.rss_threshold must be a negative dBm value, at least {}, got {}",
                crate::dataset::limits::RSS_MIN,
                f.threshold()
            ));
        }
        // Below the weakest RSS a receiver reports, the floor would outweigh every reading.
        if f.offset_floor.is_nan() || f.offset_floor < crate::dataset::limits::RSS_MIN {
            return Err(format!(
                "fingerprint.offset_floor must be at least {} dBm (no receiver reports less), got {}",
                crate::dataset::limits::RSS_MIN,
                f.offset_floor
            ));
        }
        if f.weighting() == RssWeighting::Offset && f.offset_floor >= f.threshold() {
            return Err(format!(
                "fingerprint.offset_floor ({}) must lie below fingerprint.rss_threshold ({}) under offset weighting{}",
                f.offset_floor,
                f.threshold(),
                if f.weighting.is_none() {
                    " (fingerprint.weighting = \"raw\" is the paper's)"
                } else {
                    ""
                }
            ));
        }
        if !(self.model.bin_size > 0.0 && self.model.bin_size <= 1.0) {
            return Err(format!(
                "model.bin_size must be in (0, 1], got {}",
                self.model.bin_size
            ));
        }
        if !(0.0..=1.0).contains(&self.loops.paper.similarity_threshold) {
            return Err(format!(
                "loops.similarity_threshold must be in [0, 1], got {}",
                self.loops.paper.similarity_threshold
            ));
        }
        for (k, v) in [
            (
                "model.max_training_distance",
                self.model.max_training_distance,
            ),
            ("loops.max_distance", self.loops.paper.max_distance),
            (
                "loops.max_heading_difference",
                self.loops.paper.max_heading_difference,
            ),
            (
                "loops.orientation_variance",
                self.loops.orientation_variance,
            ),
            ("turning.fitness_threshold", self.turning.fitness_threshold),
            ("turning.xy_variance", self.turning.xy_variance),
            ("turning.angle_threshold", self.turning.angle_threshold),
            ("motion.scale_sigma", self.motion.scale_sigma),
            ("motion.axis_gate", self.motion.axis_gate),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{k} must be positive, got {v}"));
            }
        }
        self.motion
            .step_length
            .validate()
            .map_err(|e| format!("motion.step_length: {e}"))?;
        for (k, n) in [
            ("motion.tango_noise", &self.motion.tango_noise),
            ("motion.pdr_noise", &self.motion.pdr_noise),
        ] {
            n.validate().map_err(|e| format!("{k}: {e}"))?;
        }
        if self.motion.axis_gate >= std::f64::consts::FRAC_PI_4 {
            return Err(format!(
                "motion.axis_gate must be below pi/4 (half the angle between two walking directions), got {}",
                self.motion.axis_gate
            ));
        }
        if !(0.0..=1.0).contains(&self.motion.axis_min_strength) {
            return Err(format!(
                "motion.axis_min_strength must be in [0, 1], got {}",
                self.motion.axis_min_strength
            ));
        }
        let l = &self.loops.consensus;
        for (k, v) in [
            ("loops.gate", l.gate),
            ("loops.consensus_radius", l.consensus_radius),
            ("loops.variance_scale", l.variance_scale),
            ("loops.along_scale", l.along_scale),
            ("loops.across_scale", l.across_scale),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{k} must be positive, got {v}"));
            }
        }
        if !(0.0..=90.0).contains(&l.parallel_angle) {
            return Err(format!(
                "loops.parallel_angle must be in [0, 90] degrees, got {}",
                l.parallel_angle
            ));
        }
        if !(0.0..=1.0).contains(&l.min_similarity) {
            return Err(format!(
                "loops.min_similarity must be in [0, 1], got {}",
                l.min_similarity
            ));
        }
        if l.min_inlier_nodes == 0 {
            return Err("loops.min_inlier_nodes must be at least 1".into());
        }
        if l.smoothing > 10 {
            return Err(format!(
                "loops.smoothing must be at most 10 scans, got {}",
                l.smoothing
            ));
        }
        if !(self.loops.min_travel_same_track.is_finite()
            && self.loops.min_travel_same_track >= 0.0)
        {
            return Err(format!(
                "loops.min_travel_same_track must be zero or positive, got {}",
                self.loops.min_travel_same_track
            ));
        }
        if let Some(c) = self.loops.pair_cap {
            if !(c.is_finite() && c > 0.0) {
                return Err(format!("loops.pair_cap must be positive, got {c}"));
            }
        }
        if self.turning.window < 4 {
            return Err(format!(
                "turning.window must be at least 4 poses, got {}",
                self.turning.window
            ));
        }
        for (k, v) in [
            ("start.anchor_xy_variance", self.start.anchor_xy_variance),
            (
                "start.anchor_heading_variance",
                self.start.anchor_heading_variance,
            ),
            (
                "start.link_heading_variance",
                self.start.link_heading_variance,
            ),
            (
                "start.link_heading_variance_vio",
                self.start.link_heading_variance_vio,
            ),
        ]
        .into_iter()
        .chain(match self.start.link_xy_variance {
            LinkXyVariance::Fixed(v) => Some(("start.link_xy_variance", v)),
            LinkXyVariance::Model => None,
        }) {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{k} must be positive, got {v}"));
            }
        }
        let pl = &self.placement;
        if !(0.0..=1.0).contains(&pl.similarity_threshold)
            || !(0.0..=1.0).contains(&pl.min_inlier_fraction)
        {
            return Err(
                "placement.similarity_threshold and min_inlier_fraction must be in [0, 1]".into(),
            );
        }
        for (k, v) in [
            ("placement.consensus_radius", pl.consensus_radius),
            ("placement.robust_scale", pl.robust_scale),
            ("placement.reject_residual", pl.reject_residual),
            ("placement.link_xy_variance", pl.link_xy_variance),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{k} must be positive, got {v}"));
            }
        }
        if pl.min_inliers == 0 {
            return Err("placement.min_inliers must be at least 1".into());
        }
        if pl.localize_margin.is_nan() || pl.localize_margin < 0.0 {
            return Err("placement.localize_margin must be at least 0 (inf: none)".into());
        }
        let r = &self.refit;
        for (k, v) in [
            ("refit.kernel_sigma", r.kernel_sigma),
            ("refit.similarity_power", r.similarity_power),
            ("refit.rotation_sigma", r.rotation_sigma),
            ("refit.scale_sigma", r.scale_sigma),
            ("refit.translation_sigma", r.translation_sigma),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{k} must be positive, got {v}"));
            }
        }
        if !(0.0..1.0).contains(&r.damping) || !(0.0..1.0).contains(&r.min_similarity) {
            return Err(format!(
                "refit.damping and refit.min_similarity must be in [0, 1), got {} and {}",
                r.damping, r.min_similarity
            ));
        }
        if r.matches == 0 {
            return Err("refit.matches must be at least 1".into());
        }
        let lo = &self.localize;
        for (k, v) in [
            ("localize.kernel_sigma", lo.kernel_sigma),
            ("localize.similarity_power", lo.similarity_power),
            ("localize.fix_variance", lo.fix_variance),
            ("localize.prior_loss", lo.prior_loss),
            ("localize.heading_variance", lo.heading_variance),
            ("localize.field_sigma", lo.field_sigma),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{k} must be positive, got {v}"));
            }
        }
        for (k, v) in [
            ("localize.max_rotation", lo.max_rotation),
            ("localize.rotation_step", lo.rotation_step),
            ("localize.field_weight", lo.field_weight),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{k} must be zero or positive, got {v}"));
            }
        }
        if !(0.0..1.0).contains(&lo.similarity_threshold) {
            return Err(format!(
                "localize.similarity_threshold must be in [0, 1), got {}",
                lo.similarity_threshold
            ));
        }
        if lo.matches == 0 || lo.rounds == 0 {
            return Err("localize.matches and localize.rounds must be at least 1".into());
        }
        let ch = &self.chain;
        for (k, v) in [("chain.max_gap", ch.max_gap), ("chain.sigma", ch.sigma)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{k} must be positive, got {v}"));
            }
        }
        if !(ch.speed.is_finite() && ch.speed >= 0.0) {
            return Err(format!(
                "chain.speed must be zero or positive, got {}",
                ch.speed
            ));
        }
        let fr = &self.frames;
        if !(0.0..1.0).contains(&fr.min_similarity) {
            return Err(format!(
                "frames.min_similarity must be in [0, 1), got {}",
                fr.min_similarity
            ));
        }
        if !(fr.min_distance.is_finite() && fr.min_distance > 0.0) {
            return Err(format!(
                "frames.min_distance must be positive, got {}",
                fr.min_distance
            ));
        }
        if fr.matches == 0 || fr.min_support == 0 {
            return Err("frames.matches and frames.min_support must be at least 1".into());
        }
        let st = &self.start;
        if !(st.seed_fraction > 0.0 && st.seed_fraction <= 1.0) {
            return Err(format!(
                "start.seed_fraction must be in (0, 1], got {}",
                st.seed_fraction
            ));
        }
        for (k, v) in [
            ("start.grow_matched", st.grow_matched),
            (
                "placement.localize_matched",
                self.placement.localize_matched,
            ),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(format!("{k} must be in [0, 1], got {v}"));
            }
        }
        if !(st.placed_xy_variance.is_finite() && st.placed_xy_variance > 0.0) {
            return Err(format!(
                "start.placed_xy_variance must be positive, got {}",
                st.placed_xy_variance
            ));
        }
        let mut named = st.seed_walks.clone();
        named.sort();
        if let Some(w) = named.windows(2).find(|w| w[0] == w[1]) {
            return Err(format!("start.seed_walks names {:?} twice", w[0]));
        }
        if !st.grow_margin.is_finite() {
            return Err(format!(
                "start.grow_margin must be finite, got {}",
                st.grow_margin
            ));
        }
        if self.trust.folds < 2 {
            return Err(format!(
                "trust.folds must be at least 2, got {}",
                self.trust.folds
            ));
        }
        if !(self.trust.min_gain.is_finite() && self.trust.min_gain >= 0.0) {
            return Err(format!(
                "trust.min_gain must be zero or positive, got {}",
                self.trust.min_gain
            ));
        }
        if let Some(problem) = self.floor_plan.problems().into_iter().next() {
            return Err(problem);
        }
        for (k, loss) in [
            ("solver.loop_loss", self.solver.loop_loss),
            ("placement.loop_loss", Some(pl.loop_loss)),
        ] {
            if let Some(e) = loss.and_then(|l| l.check().err()) {
                return Err(format!("{k}: {e}"));
            }
        }
        self.check_bounds()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn the_refit_map_uncertainty_needs_the_marginals() {
        let mut c = Config::default();
        c.refit.enabled = Some(true);
        c.refit.map_uncertainty = true;
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("solver.marginals"), "{e}");
        c.solver.marginals = true;
        assert!(c.validate().is_ok());
    }

    #[test]
    fn unknown_keys_and_bad_values_are_errors_with_lines() {
        let e = Config::parse(
            "[loops]\nsimilarity_threshold = 0.8\nsimilarity_treshold = 0.8\n",
            Path::new("c.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("c.toml:3:") && e.contains("unknown field"),
            "{e}"
        );
        let e = Config::parse("[model]\nbin_size = -1.0\n", Path::new("c.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("bin_size"), "{e}");
        let e = Config::parse("[motion]\nscale_sigma = 0.0\n", Path::new("c.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("motion.scale_sigma must be positive"), "{e}");
        // The common start's link: a variance or the model's, nothing else.
        let parse = |t: &str| Config::parse(t, Path::new("c.toml"));
        let c = parse("[start]\nlink_xy_variance = \"model\"\n").unwrap();
        assert_eq!(c.start.link_xy_variance, LinkXyVariance::Model);
        let c = parse("[start]\nlink_xy_variance = 2\n").unwrap();
        assert_eq!(c.start.link_xy_variance, LinkXyVariance::Fixed(2.0));
        let e = parse("[start]\nlink_xy_variance = \"modl\"\n").unwrap_err();
        let e = e.to_string();
        assert!(
            e.contains("c.toml:2:") && e.contains("expected a variance in m^2 or \"model\""),
            "{e}"
        );
        let e = parse("[start]\nlink_xy_variance = true\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("c.toml:2:") && e.contains("a variance in m^2 or \"model\""),
            "{e}"
        );
        let e = parse("[start]\nlink_xy_variance = 0\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("start.link_xy_variance must be positive"), "{e}");
        for (text, wanted) in [
            (
                "[motion.step_length]\nmodel = \"fixed\"\nmetres = 0.0\n",
                "c.toml:3: motion.step_length: metres must be in [0.1, 3] m (a fixed step length), got 0",
            ),
            (
                "[chain]\nenabled = true\nsigma = 0.0\n",
                "c.toml:3: chain.sigma must be positive, got 0",
            ),
            (
                "[chain]\nspeed = -1.0\n",
                "c.toml:2: chain.speed must be zero or positive, got -1",
            ),
            (
                "[frames]\nenabled = true\nmin_similarity = 1.0\n",
                "c.toml:3: frames.min_similarity must be in [0, 1), got 1",
            ),
            (
                "[frames]\nmin_distance = 0.0\n",
                "c.toml:2: frames.min_distance must be positive, got 0",
            ),
            (
                "[frames]\nmin_support = 0\n",
                "c.toml:2: frames.matches and frames.min_support must be at least 1",
            ),
            (
                "[start]\nseed_fraction = 0.0\n",
                "c.toml:2: start.seed_fraction must be in (0, 1], got 0",
            ),
            (
                "[trust]\nfolds = 1\n",
                "c.toml:2: trust.folds must be at least 2, got 1",
            ),
            (
                "[localize]\nkernel_sigma = 0.0\n",
                "c.toml:2: localize.kernel_sigma must be positive, got 0",
            ),
            (
                "[localize]\nmax_rotation = -0.1\n",
                "c.toml:2: localize.max_rotation must be zero or positive, got -0.1",
            ),
            (
                "[localize]\nrounds = 0\n",
                "c.toml:2: localize.matches and localize.rounds must be at least 1",
            ),
            (
                "[start]\nunanchored = \"drop\"\n",
                "unknown variant",
            ),
            (
                "[motion.tango_noise]\nsigma_xy0 = 0.0\nsigma_xy_per_m = 0.05\nsigma_theta0 = 0.0\n\
                 sigma_theta_per_rad = 0.02\nsigma_theta_per_m = 0.005\n",
                "c.toml:2: motion.tango_noise: sigma_xy0 and sigma_theta0 must be positive",
            ),
        ] {
            let e = Config::parse(text, Path::new("c.toml"))
                .unwrap_err()
                .to_string();
            assert!(e.contains(wanted), "{e}");
        }
        let e = Config::parse(
            "[fingerprint]\nrss_threshold = \"low\"\n",
            Path::new("c.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("c.toml:2:"), "{e}");
        let c = Config::parse(
            "[fingerprint]\nrss_threshold = -80.0\n",
            Path::new("c.toml"),
        )
        .unwrap();
        assert_eq!(c.fingerprint.rss_threshold, Some(-80.0));
        assert_eq!(c.loops, LoopConfig::default());
    }

    #[test]
    fn a_loop_loss_reads_back_and_a_bad_scale_is_an_error() {
        let parse = |t: &str| Config::parse(t, Path::new("c.toml"));
        for off in [
            "[solver]\nloop_loss = { loss = \"none\" }\n",
            "[placement]\nloop_loss = { loss = \"trivial\" }\n",
        ] {
            let c = parse(off).unwrap();
            assert_eq!(parse(&c.to_commented_toml()).unwrap(), c);
        }
        let e = parse("[solver]\nloop_loss = { loss = \"huber\", scale = -1.0 }\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("solver.loop_loss") && e.contains("-1"), "{e}");
    }
}
