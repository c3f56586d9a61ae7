//! Upper bounds for the keys whose huge values break a later stage. Each is positive and finite by
//! `validate.rs`, but a value far beyond its range would make a grid of billions of cells (an abort on
//! allocation), a search that runs for hours, a raster whose step overflows, or a singular loop.
use super::Config;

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
/// far larger variance leaves its information matrix singular in floating point.
const LOOP_SCALE_MAX: f64 = 1e3;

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
        ] {
            if v > max {
                // pi/4 as 0.7854, 0.25 as itself.
                let digits = format!("{max:.4}");
                let shown = digits.trim_end_matches('0').trim_end_matches('.');
                let got = crate::dataset::limits::shown(v);
                return Err(format!("{k} must be at most {shown}{unit}, got {got}"));
            }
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
        ] {
            let e = Config::parse(toml, Path::new("c.toml"))
                .unwrap_err()
                .to_string();
            assert!(e.contains(expect), "{toml}: {e}");
        }
        assert!(Config::default().validate().is_ok());
    }
}
