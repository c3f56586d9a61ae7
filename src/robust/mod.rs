//! Robust losses, Ceres's convention: an edge contributes `rho(s)` with `s = e^T Omega e` to
//! `2 * cost`, where without a loss `rho(s) = s`. Huber, Cauchy and DCS are closed-form losses that
//! both backends evaluate; GNC ([`gnc`]) is an outer loop above the backends that reweights edges
//! between solves.
pub mod gnc;

use crate::graph::{EdgeKind, PoseGraph};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::str::FromStr;

/// The scales a loss takes ([`RobustLoss::check`]).
pub const SCALE_RANGE: std::ops::RangeInclusive<f64> = 1e-150..=1e150;

/// A robust loss with its scale `a` (in units of the whitened residual norm).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "loss", content = "scale", rename_all = "snake_case")]
pub enum RobustLoss {
    /// `rho(s) = s` for `s <= a^2`, else `2 a sqrt(s) - a^2`.
    Huber(f64),
    /// `rho(s) = a^2 log(1 + s / a^2)`.
    Cauchy(f64),
    /// Dynamic covariance scaling (Agarwal, Tipaldi, Spinello, Stachniss, Burgard, ICRA 2013) with its
    /// `phi`: the edge's information is scaled by `w = d^2`, `d = min(1, 2 phi / (phi + s))`, which is
    /// the loss whose derivative is that weight: `rho(s) = s` for `s <= phi`, else
    /// `3 phi - 4 phi^2 / (phi + s)` (bounded by `3 phi`: a false loop adds at most that).
    Dcs(f64),
    /// Graduated non-convexity (Yang, Antonante, Tzoumas, Carlone, RA-L 2020) with the truncated
    /// least-squares loss `rho(s) = min(s, c2)`, `c2` the threshold on `s`: an outer loop
    /// ([`gnc`]) from the convex surrogate to the loss, each round a weighted least-squares solve.
    GncTls(f64),
    /// GNC with the Geman–McClure loss `rho(s) = c2 s / (c2 + s)`.
    GncGm(f64),
    /// `rho(s) = s`: plain least squares (Ceres's `TrivialLoss`), to switch a default loss off. A policy
    /// stores it as no loss at all.
    #[serde(rename = "none", alias = "trivial")]
    Trivial,
}

impl RobustLoss {
    /// `[rho(s), rho'(s), rho''(s)]`, as Ceres's `LossFunction::Evaluate`.
    pub fn evaluate(&self, s: f64) -> [f64; 3] {
        match *self {
            RobustLoss::Huber(a) => {
                let b = a * a;
                if s > b {
                    let r = s.sqrt();
                    [
                        2.0 * a * r - b,
                        (a / r).max(f64::MIN_POSITIVE),
                        -0.5 * a / (s * r),
                    ]
                } else {
                    [s, 1.0, 0.0]
                }
            }
            RobustLoss::Cauchy(a) => {
                let b = a * a;
                let c = 1.0 / b;
                let sum = 1.0 + s * c;
                let inv = 1.0 / sum;
                [b * sum.ln(), inv.max(f64::MIN_POSITIVE), -c * inv * inv]
            }
            // rho = s up to phi, then 3 phi - 4 phi^2 / (phi + s):
            // rho' = 4 phi^2 / (phi + s)^2 (DCS's weight), rho'' = -8 phi^2 / (phi + s)^3.
            RobustLoss::Dcs(phi) => {
                if s <= phi {
                    [s, 1.0, 0.0]
                } else {
                    let q = phi + s;
                    let p2 = phi * phi;
                    [
                        3.0 * phi - 4.0 * p2 / q,
                        (4.0 * p2 / (q * q)).max(f64::MIN_POSITIVE),
                        -8.0 * p2 / (q * q * q),
                    ]
                }
            }
            // GNC's losses at the end of their schedule (the backends never minimise them directly).
            RobustLoss::GncTls(c2) => {
                if s <= c2 {
                    [s, 1.0, 0.0]
                } else {
                    [c2, f64::MIN_POSITIVE, 0.0]
                }
            }
            RobustLoss::GncGm(c2) => {
                let q = c2 + s;
                [
                    c2 * s / q,
                    (c2 * c2 / (q * q)).max(f64::MIN_POSITIVE),
                    -2.0 * c2 * c2 / (q * q * q),
                ]
            }
            RobustLoss::Trivial => [s, 1.0, 0.0],
        }
    }

    /// The weight the loss gives an edge at `s`: `rho'(s)`, the factor on its information in the
    /// Gauss–Newton model (1 without a loss; DCS's `d^2`).
    pub fn weight(&self, s: f64) -> f64 {
        self.evaluate(s)[1]
    }

    /// Whether the loss rejects edges, rather than only down-weighting them: DCS and GNC, whose weight
    /// falls to zero as `s` grows. Huber and Cauchy are M-estimators whose answer is their own minimum.
    pub fn rejects(&self) -> bool {
        matches!(
            self,
            RobustLoss::Dcs(_) | RobustLoss::GncTls(_) | RobustLoss::GncGm(_)
        )
    }

    /// Whether this is a GNC loss, which [`crate::optimizers::solve`] runs as an outer loop.
    pub fn is_gnc(&self) -> bool {
        matches!(self, RobustLoss::GncTls(_) | RobustLoss::GncGm(_))
    }

    /// The scale `a`; none for the trivial loss.
    pub fn scale(&self) -> Option<f64> {
        match *self {
            RobustLoss::Huber(a)
            | RobustLoss::Cauchy(a)
            | RobustLoss::Dcs(a)
            | RobustLoss::GncTls(a)
            | RobustLoss::GncGm(a) => Some(a),
            RobustLoss::Trivial => None,
        }
    }

    /// The scale must lie in [`SCALE_RANGE`]: near the ends of f64, Cauchy's `a^2` or `1 / a^2`
    /// overflows and both backends evaluate NaN.
    pub fn check(&self) -> Result<(), String> {
        match self.scale() {
            Some(a) if !(a.is_finite() && a > 0.0) => Err(format!(
                "robust loss scale must be positive and finite, got {a}"
            )),
            Some(a) if !SCALE_RANGE.contains(&a) => Err(format!(
                "robust loss scale must lie within 1e-150 and 1e150, got {a:e}"
            )),
            _ => Ok(()),
        }
    }

    /// `huber`, `cauchy`, `dcs`, `gnc:tls`, `gnc:gm` or `none`.
    pub fn name(&self) -> &'static str {
        match self {
            RobustLoss::Huber(_) => "huber",
            RobustLoss::Cauchy(_) => "cauchy",
            RobustLoss::Dcs(_) => "dcs",
            RobustLoss::GncTls(_) => "gnc:tls",
            RobustLoss::GncGm(_) => "gnc:gm",
            RobustLoss::Trivial => "none",
        }
    }

    /// `None` for the trivial loss: what a policy stores.
    pub fn nontrivial(self) -> Option<RobustLoss> {
        (self != RobustLoss::Trivial).then_some(self)
    }
}

impl fmt::Display for RobustLoss {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.scale() {
            Some(a) => write!(f, "{}:{a}", self.name()),
            None => f.write_str(self.name()),
        }
    }
}

impl FromStr for RobustLoss {
    type Err = String;
    /// `huber:1.0`, `cauchy:2.5`, `dcs:1` (the scale defaults to 1), `gnc:tls` or `gnc:gm` (the
    /// threshold on `e^T Omega e` defaults to [`gnc::DEFAULT_THRESHOLD`]; `gnc:tls:9` sets it), or
    /// `none`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s == "none" || s == "trivial" {
            return Ok(RobustLoss::Trivial);
        }
        let (name, value) = match s.strip_prefix("gnc:") {
            Some(rest) => match rest.split_once(':') {
                Some((n, v)) => (format!("gnc:{n}"), Some(v)),
                None => (s.to_string(), None),
            },
            None => match s.split_once(':') {
                Some((n, v)) => (n.to_string(), Some(v)),
                None => (s.to_string(), None),
            },
        };
        let default = if name.starts_with("gnc:") {
            gnc::DEFAULT_THRESHOLD
        } else {
            1.0
        };
        let scale = match value {
            Some(v) => v
                .parse::<f64>()
                .map_err(|_| format!("robust loss scale {v:?} is not a number"))?,
            None => default,
        };
        let loss = match name.as_str() {
            "huber" => RobustLoss::Huber(scale),
            "cauchy" => RobustLoss::Cauchy(scale),
            "dcs" => RobustLoss::Dcs(scale),
            "gnc:tls" => RobustLoss::GncTls(scale),
            "gnc:gm" => RobustLoss::GncGm(scale),
            "switchable" => return Err(
                "switchable constraints are not implemented: use dcs:PHI, their closed form (Agarwal et al. 2013), or gnc:tls".into(),
            ),
            other => return Err(format!(
                "unknown robust loss {other:?} (use huber, cauchy, dcs, gnc:tls, gnc:gm or none)"
            )),
        };
        loss.check().map(|()| loss)
    }
}

/// Which loss each edge gets: a loss set for its group wins, else the one set for its kind, else
/// none (plain least squares).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RobustPolicy {
    #[serde(default)]
    by_kind: BTreeMap<EdgeKind, RobustLoss>,
    /// `Trivial` here switches a kind's loss off for the group.
    #[serde(default)]
    by_group: BTreeMap<String, RobustLoss>,
}

impl RobustPolicy {
    /// No loss on any edge.
    pub fn none() -> Self {
        Self::default()
    }

    /// `loss` on every edge of kind [`EdgeKind::Loop`].
    pub fn on_loops(loss: RobustLoss) -> Self {
        let mut p = Self::default();
        p.set_kind(EdgeKind::Loop, Some(loss));
        p
    }

    /// Sets the loss of every edge of `kind` whose group sets none (`None` or the trivial loss: none).
    pub fn set_kind(&mut self, kind: EdgeKind, loss: Option<RobustLoss>) {
        match loss.and_then(RobustLoss::nontrivial) {
            Some(l) => self.by_kind.insert(kind, l),
            None => self.by_kind.remove(&kind),
        };
    }

    /// Sets the loss of one group, whatever its kind's (`Some(RobustLoss::Trivial)`: no loss;
    /// `None`: the kind's again).
    pub fn set_group(&mut self, group: &str, loss: Option<RobustLoss>) {
        match loss {
            Some(l) => self.by_group.insert(group.to_string(), l),
            None => self.by_group.remove(group),
        };
    }

    /// The groups given a loss of their own (or none against their kind's), by name.
    pub fn groups(&self) -> impl Iterator<Item = &str> {
        self.by_group.keys().map(String::as_str)
    }

    /// Of [`RobustPolicy::groups`], those that no group in `present` is called: a misspelt name would
    /// otherwise set no edge's loss, silently.
    pub fn unknown_groups<'a>(&'a self, present: &[&str]) -> Vec<&'a str> {
        self.groups().filter(|g| !present.contains(g)).collect()
    }

    /// The loss of an edge of `kind` in the group named `group`.
    pub fn loss(&self, group: &str, kind: EdgeKind) -> Option<RobustLoss> {
        match self.by_group.get(group) {
            Some(l) => l.nontrivial(),
            None => self.by_kind.get(&kind).copied(),
        }
    }

    /// The loss of each of `graph`'s groups, indexed by [`crate::GroupId::index`].
    pub fn per_group<P: crate::Pose>(&self, graph: &PoseGraph<P>) -> Vec<Option<RobustLoss>> {
        graph
            .groups()
            .iter()
            .map(|g| self.loss(&g.name, g.kind))
            .collect()
    }

    /// Every loss's [`RobustLoss::check`], naming the first that fails.
    pub fn check(&self) -> Result<(), String> {
        (self.by_kind.values())
            .chain(self.by_group.values())
            .try_for_each(RobustLoss::check)
    }

    /// Whether some group or kind has a GNC loss.
    pub fn has_gnc(&self) -> bool {
        self.by_kind
            .values()
            .chain(self.by_group.values())
            .any(RobustLoss::is_gnc)
    }

    /// Whether some group of `graph` has a loss and every such loss [`RobustLoss::rejects`].
    pub fn only_rejecting<P: crate::Pose>(&self, graph: &PoseGraph<P>) -> bool {
        let losses: Vec<RobustLoss> = self.per_group(graph).into_iter().flatten().collect();
        !losses.is_empty() && losses.iter().all(RobustLoss::rejects)
    }

    /// Whether no edge can get a loss.
    pub fn is_empty(&self) -> bool {
        self.by_kind.is_empty() && self.by_group.values().all(|l| l.nontrivial().is_none())
    }

    /// Applies one `--robust` argument: `LOSS[:SCALE]` (every loop edge), `KIND=LOSS` (`odometry`,
    /// `loop`, `prior`: every edge of that kind) or `GROUP=LOSS` (one group). A group's own loss wins
    /// over its kind's, whatever the order.
    pub fn apply_arg(&mut self, arg: &str) -> Result<(), String> {
        match arg.split_once('=') {
            Some((name, loss)) => {
                let loss: RobustLoss = loss.parse()?;
                let plain = |c: char| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.');
                if name.is_empty() || !name.chars().all(plain) {
                    return Err(format!("{name:?} is not an edge kind or group name"));
                }
                match EdgeKind::from_name(name) {
                    Some(kind) => {
                        self.set_kind(kind, Some(loss));
                        self.set_group(name, None);
                    }
                    None => self.set_group(name, Some(loss)),
                }
            }
            None => self.set_kind(EdgeKind::Loop, Some(arg.parse()?)),
        }
        Ok(())
    }

    /// `loop=cauchy:1, clock=none`: the kinds' losses, then the groups', or `none`.
    pub fn describe(&self) -> String {
        if self.is_empty() {
            return "none".into();
        }
        let kinds = self
            .by_kind
            .iter()
            .map(|(k, l)| format!("{}={l}", k.name()));
        let groups = self.by_group.iter().map(|(g, l)| format!("{g}={l}"));
        kinds.chain(groups).collect::<Vec<_>>().join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scales_whose_square_overflows_are_rejected_everywhere() {
        // Cauchy at 1e308 used to give NaN costs: an error on the rust backend, silent on Ceres.
        for arg in ["cauchy:1e308", "huber:1e-300", "gnc:tls:1e200"] {
            let e = arg.parse::<RobustLoss>().unwrap_err();
            assert!(e.contains("within 1e-150 and 1e150"), "{arg}: {e}");
        }
        assert!("cauchy:1e150".parse::<RobustLoss>().is_ok());
        let mut options = crate::SolverOptions::default();
        options
            .robust
            .set_group("fingerprint_loop", Some(RobustLoss::Cauchy(1e308)));
        let e = options.validate().unwrap_err().to_string();
        assert!(e.contains("got 1e308"), "{e}");
    }

    #[test]
    fn losses_by_value() {
        let h = RobustLoss::Huber(2.0);
        assert_eq!(h.evaluate(1.0), [1.0, 1.0, 0.0]);
        let [r, d1, _] = h.evaluate(16.0);
        assert!((r - (2.0 * 2.0 * 4.0 - 4.0)).abs() < 1e-12);
        assert!((d1 - 0.5).abs() < 1e-12);
        let c = RobustLoss::Cauchy(1.0);
        let [r, d1, d2] = c.evaluate(3.0);
        assert!((r - 4f64.ln()).abs() < 1e-12);
        assert!((d1 - 0.25).abs() < 1e-12);
        assert!((d2 + 1.0 / 16.0).abs() < 1e-12);
        // DCS: quadratic up to phi, then weight (2 phi / (phi + s))^2, rho continuous and bounded.
        let d = RobustLoss::Dcs(2.0);
        assert_eq!(d.evaluate(1.5), [1.5, 1.0, 0.0]);
        let [r, w, _] = d.evaluate(6.0);
        assert!((w - (4.0f64 / 8.0).powi(2)).abs() < 1e-15);
        assert!((r - (6.0 - 16.0 / 8.0)).abs() < 1e-12);
        assert!((d.evaluate(2.0 + 1e-9)[0] - 2.0).abs() < 1e-8);
        assert!(d.evaluate(1e12)[0] < 6.0);
        // The derivative is the weight, numerically.
        for l in [d, RobustLoss::GncGm(3.0), RobustLoss::Cauchy(1.5)] {
            let h = 1e-6;
            let num = (l.evaluate(7.0 + h)[0] - l.evaluate(7.0 - h)[0]) / (2.0 * h);
            assert!((num - l.weight(7.0)).abs() < 1e-7, "{l}");
        }
    }

    #[test]
    fn parses_arguments() {
        let mut p = RobustPolicy::none();
        p.apply_arg("huber:0.5").unwrap();
        assert_eq!(p.loss("loop", EdgeKind::Loop), Some(RobustLoss::Huber(0.5)));
        assert_eq!(p.loss("wifi", EdgeKind::Loop), Some(RobustLoss::Huber(0.5)));
        assert_eq!(p.loss("odometry", EdgeKind::Odometry), None);
        // A group can leave its kind's loss, or take another.
        p.apply_arg("clock=none").unwrap();
        assert_eq!(p.loss("clock", EdgeKind::Loop), None);
        p.apply_arg("clock=cauchy:3").unwrap();
        assert_eq!(
            p.loss("clock", EdgeKind::Loop),
            Some(RobustLoss::Cauchy(3.0))
        );
        p.apply_arg("odometry=cauchy:2").unwrap();
        assert_eq!(
            p.loss("odometry", EdgeKind::Odometry),
            Some(RobustLoss::Cauchy(2.0))
        );
        assert_eq!(
            p.loss("wheel", EdgeKind::Odometry),
            Some(RobustLoss::Cauchy(2.0))
        );
        p.apply_arg("loop=none").unwrap();
        assert_eq!(p.loss("loop", EdgeKind::Loop), None);
        assert_eq!(
            p.loss("clock", EdgeKind::Loop),
            Some(RobustLoss::Cauchy(3.0))
        );
        assert!(RobustPolicy::on_loops(RobustLoss::Trivial).is_empty());
        assert_eq!(RobustLoss::Trivial.evaluate(3.0), [3.0, 1.0, 0.0]);
        assert_eq!(RobustLoss::Trivial.to_string(), "none");
        assert!(p.apply_arg("tukey:1").is_err());
        assert_eq!("dcs:2".parse(), Ok(RobustLoss::Dcs(2.0)));
        assert_eq!("dcs".parse(), Ok(RobustLoss::Dcs(1.0)));
        assert_eq!(
            "gnc:tls".parse(),
            Ok(RobustLoss::GncTls(gnc::DEFAULT_THRESHOLD))
        );
        assert_eq!("gnc:gm:4".parse(), Ok(RobustLoss::GncGm(4.0)));
        for l in [
            RobustLoss::Dcs(2.0),
            RobustLoss::GncTls(3.0),
            RobustLoss::GncGm(4.0),
        ] {
            assert_eq!(l.to_string().parse(), Ok(l), "{l}");
        }
        assert!(p.apply_arg("gnc:tukey").is_err());
        assert!(p.apply_arg("switchable").unwrap_err().contains("dcs"));
        assert!(p.apply_arg("huber:-1").is_err());
        assert!(p.apply_arg("two words=huber:1").is_err());
    }
}
