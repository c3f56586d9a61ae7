//! Upper bounds for the keys whose huge values break a later stage. Each is positive and finite by
//! `validate.rs`, but a value far beyond its range would make a grid of billions of cells (an abort on
//! allocation), a search that runs for hours, a raster whose step overflows, or a singular loop.
use super::Config;
use crate::dataset::limits::shown;

/// The largest refit prior deviations: its grids span two deviations each way, the translation's in
/// 1 m steps, so 10 m already scores 41 x 41 shifts per walk.
const REFIT_ROTATION_SIGMA_MAX: f64 = std::f64::consts::FRAC_PI_4;
const REFIT_SCALE_SIGMA_MAX: f64 = 0.25;
const REFIT_TRANSLATION_SIGMA_MAX: f64 = 10.0;
/// The localisation's rotation search: at most half a turn each way, in at most this many steps.
const LOCALIZE_ROTATION_STEPS_MAX: f64 = 720.0;
/// The localisation's kernels, metres: beyond a building's size they say nothing, and the raster's
/// margin (three deviations) would swamp the map.
const LOCALIZE_SIGMA_MAX: f64 = 100.0;
/// The loops' variance multipliers: a loop 1000 times looser than calibrated says nothing, and a
/// far larger variance leaves its information matrix singular in floating point; 1000 times tighter
/// and the solver's steps fail.
const LOOP_SCALE_MAX: f64 = 1e3;
const LOOP_SCALE_MIN: f64 = 1e-3;
/// The tightest prior variance, m^2 or rad^2 (a millimetre, a milliradian): no phone measures finer,
/// and far tighter variances overflow their information matrices.
const VARIANCE_MIN: f64 = 1e-6;
/// The finest similarity bins of the variance model: a thousand, of which few can hold
/// `model.min_bin_samples`; a finer width allocates a table without end.
const BIN_SIZE_MIN: f64 = 1e-3;
/// The similarity weights' largest power: 0.9^64 is 0.001, so beyond it only exact duplicates weigh,
/// and every weight underflows to zero.
const SIMILARITY_POWER_MAX: f64 = 64.0;

impl Config {
    pub(super) fn check_bounds(&self) -> Result<(), String> {
        let (r, lo, l) = (&self.refit, &self.localize, &self.loops.consensus);
        for (k, v, max, unit) in [
            ("loops.variance_scale", l.variance_scale, LOOP_SCALE_MAX, ""),
            ("loops.along_scale", l.along_scale, LOOP_SCALE_MAX, ""),
            ("loops.across_scale", l.across_scale, LOOP_SCALE_MAX, ""),
            (
                "refit.rotation_sigma",
                r.rotation_sigma,
                REFIT_ROTATION_SIGMA_MAX,
                " rad",
            ),
            (
                "refit.scale_sigma",
                r.scale_sigma,
                REFIT_SCALE_SIGMA_MAX,
                "",
            ),
            (
                "refit.translation_sigma",
                r.translation_sigma,
                REFIT_TRANSLATION_SIGMA_MAX,
                " m",
            ),
            (
                "localize.max_rotation",
                lo.max_rotation,
                std::f64::consts::PI,
                " rad",
            ),
            (
                "localize.field_sigma",
                lo.field_sigma,
                LOCALIZE_SIGMA_MAX,
                " m",
            ),
            (
                "localize.kernel_sigma",
                lo.kernel_sigma,
                LOCALIZE_SIGMA_MAX,
                " m",
            ),
            (
                "refit.similarity_power",
                r.similarity_power,
                SIMILARITY_POWER_MAX,
                "",
            ),
            (
                "localize.similarity_power",
                lo.similarity_power,
                SIMILARITY_POWER_MAX,
                "",
            ),
        ] {
            if v > max {
                // pi/4 as 0.7854, 0.25 as itself.
                let digits = format!("{max:.4}");
                let bound = digits.trim_end_matches('0').trim_end_matches('.');
                let got = shown(v);
                return Err(format!("{k} must be at most {bound}{unit}, got {got}"));
            }
        }
        self.check_minima()?;
        // The backends' own limits, here so that the error names the config's line.
        use rfslam_graph::optimizers::{MAX_ITERATIONS, MAX_THREADS};
        if !(1..=MAX_THREADS).contains(&self.solver.threads) {
            let n = self.solver.threads;
            return Err(format!(
                "solver.threads must be in 1..={MAX_THREADS}, got {n}"
            ));
        }
        if self.solver.max_iterations > MAX_ITERATIONS {
            let n = self.solver.max_iterations;
            return Err(format!(
                "solver.max_iterations must be at most {MAX_ITERATIONS}, got {n}"
            ));
        }
        if lo.rotation_step > 0.0
            && lo.max_rotation / lo.rotation_step > LOCALIZE_ROTATION_STEPS_MAX
        {
            return Err(format!(
                "localize.rotation_step ({}) is too fine for localize.max_rotation ({}): at most {LOCALIZE_ROTATION_STEPS_MAX} steps each way",
                lo.rotation_step, lo.max_rotation
            ));
        }
        Ok(())
    }

    /// Positive keys whose tiny values break a later stage (already positive by `validate.rs`).
    fn check_minima(&self) -> Result<(), String> {
        let (l, st) = (&self.loops, &self.start);
        // "model" takes var(d|s), learned from the data: no value of the user's to check.
        let link = match st.link_xy_variance {
            super::LinkXyVariance::Fixed(v) => v,
            super::LinkXyVariance::Model => f64::INFINITY,
        };
        let v = VARIANCE_MIN;
        for (k, value, min, unit) in [
            ("model.bin_size", self.model.bin_size, BIN_SIZE_MIN, ""),
            (
                "loops.variance_scale",
                l.consensus.variance_scale,
                LOOP_SCALE_MIN,
                "",
            ),
            (
                "loops.along_scale",
                l.consensus.along_scale,
                LOOP_SCALE_MIN,
                "",
            ),
            (
                "loops.across_scale",
                l.consensus.across_scale,
                LOOP_SCALE_MIN,
                "",
            ),
            (
                "loops.orientation_variance",
                l.orientation_variance,
                v,
                " rad^2",
            ),
            ("turning.xy_variance", self.turning.xy_variance, v, " m^2"),
            ("start.anchor_xy_variance", st.anchor_xy_variance, v, " m^2"),
            (
                "start.anchor_heading_variance",
                st.anchor_heading_variance,
                v,
                " rad^2",
            ),
            (
                "start.link_heading_variance",
                st.link_heading_variance,
                v,
                " rad^2",
            ),
            (
                "start.link_heading_variance_vio",
                st.link_heading_variance_vio,
                v,
                " rad^2",
            ),
            ("start.link_xy_variance", link, v, " m^2"),
            ("start.placed_xy_variance", st.placed_xy_variance, v, " m^2"),
            (
                "placement.link_xy_variance",
                self.placement.link_xy_variance,
                v,
                " m^2",
            ),
            (
                "localize.fix_variance",
                self.localize.fix_variance,
                v,
                " m^2",
            ),
            (
                "localize.heading_variance",
                self.localize.heading_variance,
                v,
                " rad^2",
            ),
            // A millimetre, as floor_plan.distance_sigma.
            (
                "floor_plan.prior_sigma",
                self.floor_plan.prior_sigma,
                1e-3,
                " m",
            ),
        ] {
            if value < min {
                let (min, got) = (shown(min), shown(value));
                return Err(format!("{k} must be at least {min}{unit}, got {got}"));
            }
        }
        // The localisation priors' Cauchy scale, by the robust losses' own rule.
        let loss = rfslam_graph::robust::RobustLoss::Cauchy(self.localize.prior_loss);
        loss.check()
            .map_err(|e| format!("localize.prior_loss: {e}"))
    }
}

#[cfg(test)]
mod tests {
    use super::super::Config;
    use std::path::Path;

    #[test]
    fn keys_that_size_a_search_are_bounded() {
        for (toml, expect) in [
            (
                "[refit]\ntranslation_sigma = 1000\n",
                "refit.translation_sigma must be at most 10",
            ),
            (
                "[fingerprint]\noffset_floor = -1e308\n",
                "c.toml:2: fingerprint.offset_floor must be at least -200 dBm (no receiver reports less), got -1e308",
            ),
            (
                "[floor_plan]\nparticles = 4000000000\n",
                "c.toml:2: floor_plan.particles must be at most 100000, got 4000000000",
            ),
            (
                "[floor_plan]\nmethod = \"distance\"\ndistance_rounds = 0\n",
                "c.toml:3: floor_plan.distance_rounds must be at least 1, got 0",
            ),
            (
                "[floor_plan]\nrounds = 4000000000\n",
                "c.toml:2: floor_plan.rounds must be at most 20, got 4000000000",
            ),
            (
                "[refit]\nscale_sigma = 1e308\n",
                "c.toml:2: refit.scale_sigma must be at most 0.25, got 1e308",
            ),
            (
                "[refit]\nrotation_sigma = 2\n",
                "refit.rotation_sigma must be at most 0.7854 rad",
            ),
            (
                "[localize]\nmax_rotation = 10\n",
                "localize.max_rotation must be at most 3.1416 rad",
            ),
            (
                "[localize]\nfield_sigma = 1e200\n",
                "localize.field_sigma must be at most 100",
            ),
            (
                "[localize]\nrotation_step = 1e-6\n",
                "localize.rotation_step (0.000001) is too fine",
            ),
            (
                "[loops]\nvariance_scale = 1e308\n",
                "loops.variance_scale must be at most 1000",
            ),
            (
                "[solver]\nthreads = 100000\n",
                "c.toml:2: solver.threads must be in 1..=1024, got 100000",
            ),
            (
                "[fingerprint]\nrss_threshold = -1e308\n",
                "c.toml:2: fingerprint.rss_threshold must be a negative dBm value, at least -200, got -1e308",
            ),
            // Tiny positive values: a panic on allocation, singular priors, failed solves.
            (
                "[model]\nbin_size = 1e-308\n",
                "c.toml:2: model.bin_size must be at least 0.001, got 1e-308",
            ),
            (
                "[loops]\nacross_scale = 1e-308\n",
                "loops.across_scale must be at least 0.001, got 1e-308",
            ),
            (
                "[start]\nanchor_heading_variance = 1e-308\n",
                "c.toml:2: start.anchor_heading_variance must be at least 1e-6 rad^2, got 1e-308",
            ),
            (
                "[placement]\nlink_xy_variance = 1e-308\n",
                "placement.link_xy_variance must be at least 1e-6 m^2",
            ),
            (
                "[placement]\nlocalize_margin = nan\n",
                "placement.localize_margin must be at least 0 (inf: none)",
            ),
            (
                "[placement]\nlocalize_matched = 1.5\n",
                "placement.localize_matched must be in [0, 1], got 1.5",
            ),
            (
                "[floor_plan]\nprior_sigma = 1e-308\n",
                "floor_plan.prior_sigma must be at least 0.001 m",
            ),
            (
                "[localize]\nsimilarity_power = 1e308\n",
                "localize.similarity_power must be at most 64, got 1e308",
            ),
            (
                "[localize]\nprior_loss = 1e-308\n",
                "localize.prior_loss: robust loss scale must lie within 1e-150 and 1e150, got 1e-308",
            ),
            (
                "[solver.loop_loss]\nloss = \"cauchy\"\nscale = 1e308\n",
                "solver.loop_loss: robust loss scale must lie within 1e-150 and 1e150",
            ),
        ] {
            let e = Config::parse(toml, Path::new("c.toml"))
                .unwrap_err()
                .to_string();
            assert!(e.contains(expect), "{toml}: {e}");
        }
        assert!(Config::default().validate().is_ok());
    }
}
