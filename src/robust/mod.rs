//! Robust losses, Ceres's convention: an edge contributes `rho(s)` with `s = e^T Omega e` to
//! `2 * cost`, where without a loss `rho(s) = s`.
use crate::graph::EdgeKind;
use serde::{Deserialize, Serialize};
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

/// Which loss each edge kind gets (`None`: plain least squares).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RobustPolicy {
    per_kind: [Option<RobustLoss>; EdgeKind::ALL.len()],
}

impl RobustPolicy {
    pub fn none() -> Self {
        Self::default()
    }

    /// Sets the loss of one edge kind (the trivial loss is stored as none).
    pub fn set(&mut self, kind: EdgeKind, loss: Option<RobustLoss>) {
        self.per_kind[kind.index()] = loss.and_then(RobustLoss::nontrivial);
    }

    pub fn get(&self, kind: EdgeKind) -> Option<RobustLoss> {
        self.per_kind[kind.index()]
    }

    /// The loss on every loop-like kind (`EdgeKind::is_loop_like`: not odometry, priors or chain
    /// links); no loss at all for the trivial one.
    pub fn on_loops(loss: RobustLoss) -> Self {
        let mut p = Self::default();
        for k in EdgeKind::ALL.into_iter().filter(|k| k.is_loop_like()) {
            p.set(k, Some(loss));
        }
        p
    }

    pub fn is_empty(&self) -> bool {
        self.per_kind.iter().all(Option::is_none)
    }

    /// Applies one `--robust` argument: `LOSS:SCALE` (all loop kinds) or `KIND=LOSS:SCALE`.
    pub fn apply_arg(&mut self, arg: &str) -> Result<(), String> {
        match arg.split_once('=') {
            Some((kind, loss)) => {
                let k = EdgeKind::from_name(kind).ok_or_else(|| {
                    let names: Vec<&str> = EdgeKind::ALL.iter().map(|k| k.name()).collect();
                    format!("unknown edge kind {kind:?} (one of {})", names.join(", "))
                })?;
                self.set(k, Some(loss.parse()?));
            }
            None => {
                let loss: RobustLoss = arg.parse()?;
                for k in EdgeKind::ALL.into_iter().filter(|k| k.is_loop_like()) {
                    self.set(k, Some(loss));
                }
            }
        }
        Ok(())
    }

    pub fn describe(&self) -> String {
        if self.is_empty() {
            return "none".into();
        }
        EdgeKind::ALL
            .iter()
            .filter_map(|k| self.get(*k).map(|l| format!("{}={}", k.name(), l)))
            .collect::<Vec<_>>()
            .join(", ")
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
        assert_eq!(p.get(EdgeKind::Loop), Some(RobustLoss::Huber(0.5)));
        assert_eq!(p.get(EdgeKind::TrackLink), Some(RobustLoss::Huber(0.5)));
        assert_eq!(p.get(EdgeKind::Odometry), None);
        // Chain links come from clocks, not WiFi: no loop loss, unless asked for by name.
        assert_eq!(p.get(EdgeKind::ChainLink), None);
        assert_eq!(
            RobustPolicy::on_loops(RobustLoss::Cauchy(1.0)).get(EdgeKind::ChainLink),
            None
        );
        p.apply_arg("chain_link=cauchy:3").unwrap();
        assert_eq!(p.get(EdgeKind::ChainLink), Some(RobustLoss::Cauchy(3.0)));
        p.apply_arg("odometry=cauchy:2").unwrap();
        assert_eq!(p.get(EdgeKind::Odometry), Some(RobustLoss::Cauchy(2.0)));
        p.apply_arg("loop=none").unwrap();
        assert_eq!(p.get(EdgeKind::Loop), None);
        // `none` alone clears every loop kind, and leaves odometry as set.
        p.apply_arg("none").unwrap();
        assert_eq!(p.get(EdgeKind::TrackLink), None);
        assert_eq!(p.get(EdgeKind::Odometry), Some(RobustLoss::Cauchy(2.0)));
        assert!(RobustPolicy::on_loops(RobustLoss::Trivial).is_empty());
        assert_eq!(RobustLoss::Trivial.evaluate(3.0), [3.0, 1.0, 0.0]);
        assert_eq!(RobustLoss::Trivial.to_string(), "none");
        assert!(p.apply_arg("tukey:1").is_err());
        assert!(p.apply_arg("huber:-1").is_err());
        assert!(p.apply_arg("walls=huber:1").is_err());
    }
}
