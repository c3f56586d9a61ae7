//! The floor's walking directions (beyond the paper): corridors of most buildings run along two
//! perpendicular axes, so people walk mostly along four directions. Those are learned from all walks'
//! own dead-reckoned steps (the circular mean of four times each step's heading, weighted by its length),
//! and a step whose compass heading lies within `gate` of one takes that direction: the compass's bias and
//! local magnetic disturbance are removed wherever a walk follows a corridor (heuristic drift elimination,
//! Borenstein et al. 2009, with the directions learned instead of given). No map and no ground truth are
//! used. When the steps show no such structure (`strength` below the configured minimum) the headings are
//! left as measured.
use super::Track;
use rfslam_graph::variables::wrap_angle;
use serde::Serialize;
use std::f64::consts::FRAC_PI_2;

/// Four walking directions `theta + k pi/2`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct BuildingAxes {
    /// The first direction, rad in `(-pi/4, pi/4]`.
    pub theta: f64,
    /// How strongly the steps follow the directions: the length of the mean of `exp(4 i heading)` (1 when
    /// every step does, about 0 for steps in all directions).
    pub strength: f64,
    /// Steps within this of a direction take it, rad.
    pub gate: f64,
}

impl BuildingAxes {
    /// The directions the steps of `tracks`' dense tracks follow; `None` without steps.
    pub fn learn<'a>(
        tracks: impl IntoIterator<Item = &'a Track>,
        gate: f64,
    ) -> Option<BuildingAxes> {
        let (mut c, mut s, mut total) = (0.0, 0.0, 0.0);
        for t in tracks {
            for w in t.dense.windows(2) {
                let (dx, dy) = (w[1].1.x - w[0].1.x, w[1].1.y - w[0].1.y);
                let l = (dx * dx + dy * dy).sqrt();
                if l > 0.0 {
                    let h = 4.0 * dy.atan2(dx);
                    c += l * h.cos();
                    s += l * h.sin();
                    total += l;
                }
            }
        }
        if total <= 0.0 {
            return None;
        }
        Some(BuildingAxes {
            theta: Self::fold(s.atan2(c) / 4.0),
            strength: (c * c + s * s).sqrt() / total,
            gate,
        })
    }

    /// The directions, when the steps follow them at least `min_strength` strongly; else why not (a
    /// warning: the headings are then left as measured).
    pub fn learn_checked<'a>(
        tracks: impl IntoIterator<Item = &'a Track>,
        gate: f64,
        min_strength: f64,
    ) -> Result<BuildingAxes, String> {
        match Self::learn(tracks, gate) {
            Some(a) if a.strength >= min_strength => Ok(a),
            Some(a) => Err(format!(
                "the steps follow no four walking directions (strength {:.2}, below {min_strength}): headings left as measured",
                a.strength
            )),
            None => Err("no step-counter steps to learn the walking directions from: headings left as measured".into()),
        }
    }

    /// An angle folded into `(-pi/4, pi/4]`.
    fn fold(a: f64) -> f64 {
        let k = ((a - FRAC_PI_2 / 2.0) / FRAC_PI_2).ceil();
        a - k * FRAC_PI_2
    }

    /// `heading` moved onto the nearest direction when within the gate, as measured otherwise.
    pub fn snap(&self, heading: f64) -> f64 {
        let off = Self::fold(heading - self.theta);
        if off.abs() <= self.gate {
            wrap_angle(heading - off)
        } else {
            heading
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rfslam_graph::variables::Pose2;

    #[test]
    fn learns_the_directions_and_snaps_within_the_gate() {
        // Steps along 10 degrees and its perpendiculars, with a few diagonal ones.
        let a = 10f64.to_radians();
        let mut dense = vec![(0.0, Pose2::new(0.0, 0.0, 0.0))];
        let mut p = [0.0, 0.0];
        for k in 0..40 {
            let h = if k % 10 == 9 {
                a + 0.8
            } else {
                a + (k / 10) as f64 * FRAC_PI_2 + if k % 2 == 0 { 0.05 } else { -0.05 }
            };
            p = [p[0] + 0.7 * h.cos(), p[1] + 0.7 * h.sin()];
            dense.push((k as f64, Pose2::new(p[0], p[1], h)));
        }
        let track = Track {
            dense,
            ..Default::default()
        };
        let axes = BuildingAxes::learn([&track], 0.3).unwrap();
        assert!((axes.theta - a).abs() < 0.02, "{}", axes.theta);
        assert!(
            axes.strength > 0.6 && axes.strength < 1.0,
            "{}",
            axes.strength
        );
        // Near a direction (here the one at 10 + 180 degrees): snapped; between two: kept.
        let s = axes.snap(a + std::f64::consts::PI + 0.2);
        assert!(
            (wrap_angle(s - a - std::f64::consts::PI)).abs() < 0.02,
            "{s}"
        );
        assert_eq!(axes.snap(a + 0.7), a + 0.7);
        // Folding stays in (-pi/4, pi/4].
        for x in [-3.0, -0.8, 0.0, 0.78, 1.6, 3.1] {
            let f = BuildingAxes::fold(x);
            assert!(
                f > -FRAC_PI_2 / 2.0 - 1e-12 && f <= FRAC_PI_2 / 2.0 + 1e-12,
                "{x}: {f}"
            );
            assert!((((x - f) / FRAC_PI_2).round() * FRAC_PI_2 - (x - f)).abs() < 1e-9);
        }
        assert!(BuildingAxes::learn(std::iter::empty(), 0.3).is_none());
        let track = Track {
            dense: vec![(0.0, Pose2::IDENTITY), (1.0, Pose2::new(0.7, 0.0, 0.0))],
            ..Default::default()
        };
        assert!(BuildingAxes::learn_checked([&track], 0.3, 0.3).is_ok());
        let e = BuildingAxes::learn_checked([&track], 0.3, 1.1).unwrap_err();
        assert!(e.contains("strength 1.00, below 1.1"), "{e}");
    }
}
