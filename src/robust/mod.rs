//! Robust losses, Ceres's convention: an edge contributes `rho(s)` with `s = e^T Omega e` to
//! `2 * cost`, where without a loss `rho(s) = s`.
use crate::graph::{EdgeKind, PoseGraph};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::str::FromStr;

/// A robust loss with its scale `a` (in units of the whitened residual norm).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "loss", content = "scale", rename_all = "snake_case")]
pub enum RobustLoss {
    /// `rho(s) = s` for `s <= a^2`, else `2 a sqrt(s) - a^2`.
    Huber(f64),
    /// `rho(s) = a^2 log(1 + s / a^2)`.
    Cauchy(f64),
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
            RobustLoss::Trivial => [s, 1.0, 0.0],
        }
    }

    /// The scale `a`; none for the trivial loss.
    pub fn scale(&self) -> Option<f64> {
        match *self {
            RobustLoss::Huber(a) | RobustLoss::Cauchy(a) => Some(a),
            RobustLoss::Trivial => None,
        }
    }

    /// `huber`, `cauchy` or `none`.
    pub fn name(&self) -> &'static str {
        match self {
            RobustLoss::Huber(_) => "huber",
            RobustLoss::Cauchy(_) => "cauchy",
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
    /// `huber:1.0` or `cauchy:2.5` (scale defaults to 1), or `none`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s == "none" || s == "trivial" {
            return Ok(RobustLoss::Trivial);
        }
        let (name, scale) = match s.split_once(':') {
            Some((n, v)) => (
                n,
                v.parse::<f64>()
                    .map_err(|_| format!("robust loss scale {v:?} is not a number"))?,
            ),
            None => (s, 1.0),
        };
        if !(scale.is_finite() && scale > 0.0) {
            return Err(format!(
                "robust loss scale must be positive and finite, got {scale}"
            ));
        }
        match name {
            "huber" => Ok(RobustLoss::Huber(scale)),
            "cauchy" => Ok(RobustLoss::Cauchy(scale)),
            other => Err(format!(
                "unknown robust loss {other:?} (use huber, cauchy or none)"
            )),
        }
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

    /// The loss of an edge of `kind` in the group named `group`.
    pub fn loss(&self, group: &str, kind: EdgeKind) -> Option<RobustLoss> {
        match self.by_group.get(group) {
            Some(l) => l.nontrivial(),
            None => self.by_kind.get(&kind).copied(),
        }
    }

    /// The loss of each of `graph`'s groups, indexed by [`crate::GroupId::index`].
    pub fn per_group(&self, graph: &PoseGraph) -> Vec<Option<RobustLoss>> {
        graph
            .groups()
            .iter()
            .map(|g| self.loss(&g.name, g.kind))
            .collect()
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
        assert!(p.apply_arg("huber:-1").is_err());
        assert!(p.apply_arg("two words=huber:1").is_err());
    }
}
