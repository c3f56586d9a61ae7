//! Powell's dogleg, as Ceres's `DoglegStrategy` with `TRADITIONAL_DOGLEG`: in the coordinates
//! `D S^-1 dx` (`S` the Jacobi scaling, `D` the square root of the clamped diagonal of `(J S)^T (J S)`)
//! the trust region is a ball of the radius; the step is the Gauss–Newton step when it fits, else the
//! point where the path from the origin through the Cauchy point to the Gauss–Newton step leaves the
//! ball. A rejected step shrinks the radius and reuses the factorisation.
use super::normal_equations::Tangent;
use super::trust_region::{Core, Strategy};
use super::SolverOptions;

/// Ceres's `kMinMu` and `kMaxMu`: the Gauss–Newton solve is regularised by `mu D^2`, `mu` raised tenfold
/// while the factorisation fails.
const MIN_MU: f64 = super::MIN_GAUSS_NEWTON_MU;
const MAX_MU: f64 = 1.0;
const MU_INCREASE: f64 = 10.0;
const INCREASE_THRESHOLD: f64 = 0.75;
const DECREASE_THRESHOLD: f64 = 0.25;

pub(super) struct Dogleg {
    radius: f64,
    mu: f64,
    /// Whether the gradient, Cauchy point and Gauss–Newton step of the current point are still valid.
    reuse: bool,
    /// `D` per scalar.
    diagonal: Vec<f64>,
    /// `D^-1 S g`.
    gradient: Vec<f64>,
    /// The Gauss–Newton step in `D S^-1` coordinates.
    gauss_newton: Vec<f64>,
    /// The Cauchy point is `-alpha * gradient`.
    alpha: f64,
    step_norm: f64,
}

impl Dogleg {
    pub(super) fn new(o: &SolverOptions) -> Self {
        Dogleg {
            radius: o.initial_trust_region_radius,
            mu: MIN_MU,
            reuse: false,
            diagonal: Vec::new(),
            gradient: Vec::new(),
            gauss_newton: Vec::new(),
            alpha: 0.0,
            step_norm: 0.0,
        }
    }

    /// Gradient, Cauchy point and Gauss–Newton step at the current linearisation.
    fn prepare<P: Tangent<D>, const D: usize>(
        &mut self,
        core: &mut Core<'_, P, D>,
        a: &mut [f64],
        dx: &mut [f64],
    ) -> Option<()> {
        let n = core.p.dim();
        let pat = &core.p.pattern;
        let (min, max) = core.o.diagonal_bounds();
        self.diagonal = (0..n)
            .map(|k| {
                let s = core.scaling[k];
                (s * s * core.lin.h[pat.diagonal_index(k)])
                    .clamp(min, max)
                    .sqrt()
            })
            .collect();
        self.gradient = (0..n)
            .map(|k| core.scaling[k] * core.lin.g[k] / self.diagonal[k])
            .collect();
        // alpha = |g|^2 / |J S D^-1 g|^2 (all in the scaled coordinates).
        for (k, d) in dx.iter_mut().enumerate() {
            *d = core.scaling[k] * self.gradient[k] / self.diagonal[k];
        }
        let jg = core.lin.jacobian_norm_squared(core.p, dx);
        self.alpha = self.gradient.iter().map(|v| v * v).sum::<f64>() / jg;
        while self.mu < MAX_MU {
            if core.damped_step(self.mu, a, dx).is_some() {
                // dx = -(J^T J + mu D^2 S^-2)^-1 g; in D S^-1 coordinates:
                self.gauss_newton = (0..n)
                    .map(|k| self.diagonal[k] * dx[k] / core.scaling[k])
                    .collect();
                return Some(());
            }
            self.mu *= MU_INCREASE;
        }
        None
    }

    /// The traditional dogleg step in `D S^-1` coordinates, written to `dx` unscaled.
    fn interpolate<P: Tangent<D>, const D: usize>(
        &mut self,
        core: &Core<'_, P, D>,
        dx: &mut [f64],
    ) {
        let g = &self.gradient;
        let gn = &self.gauss_newton;
        let gradient_norm = g.iter().map(|v| v * v).sum::<f64>().sqrt();
        let gn_norm = gn.iter().map(|v| v * v).sum::<f64>().sqrt();
        let r = self.radius;
        let mut on_segment = false;
        let (cg, cgn) = if gn_norm <= r {
            // The Gauss–Newton step lies inside the trust region.
            self.step_norm = gn_norm;
            (0.0, 1.0)
        } else if gradient_norm * self.alpha >= r {
            // So does neither it nor the Cauchy point: the gradient step to the boundary.
            self.step_norm = r;
            (-(r / gradient_norm), 0.0)
        } else {
            // The Cauchy point inside, the Gauss–Newton step outside: where their segment meets the
            // boundary, `a + beta (b - a)` with `a = -alpha g`, `b = gn`.
            let b_dot_a = -self.alpha * g.iter().zip(gn).map(|(x, y)| x * y).sum::<f64>();
            let a_sq = (self.alpha * gradient_norm).powi(2);
            let b_minus_a_sq = a_sq - 2.0 * b_dot_a + gn_norm.powi(2);
            let c = b_dot_a - a_sq;
            let d = (c * c + b_minus_a_sq * (r * r - a_sq)).sqrt();
            on_segment = true;
            let beta = if c <= 0.0 {
                (d - c) / b_minus_a_sq
            } else {
                (r * r - a_sq) / (d + c)
            };
            (-self.alpha * (1.0 - beta), beta)
        };
        let mut norm_sq = 0.0;
        for k in 0..dx.len() {
            let step = cg * g[k] + cgn * gn[k];
            norm_sq += step * step;
            dx[k] = step / self.diagonal[k] * core.scaling[k];
        }
        if on_segment {
            self.step_norm = norm_sq.sqrt();
        }
    }
}

impl<P: Tangent<D>, const D: usize> Strategy<P, D> for Dogleg {
    fn compute_step(
        &mut self,
        core: &mut Core<'_, P, D>,
        a: &mut [f64],
        dx: &mut [f64],
    ) -> Option<()> {
        if !self.reuse {
            self.reuse = true;
            self.prepare(core, a, dx)?;
        }
        self.interpolate(core, dx);
        dx.iter().all(|v| v.is_finite()).then_some(())
    }

    fn step_accepted(&mut self, quality: f64, _: &SolverOptions) {
        if quality < DECREASE_THRESHOLD {
            self.radius *= 0.5;
        }
        if quality > INCREASE_THRESHOLD {
            self.radius = self.radius.max(3.0 * self.step_norm);
        }
        // Back towards a pure Gauss–Newton solve.
        self.mu = MIN_MU.max(2.0 * self.mu / MU_INCREASE);
        self.reuse = false;
    }

    fn step_rejected(&mut self) {
        self.radius *= 0.5;
        self.reuse = true;
    }

    fn step_invalid(&mut self) {
        self.mu *= MU_INCREASE;
        self.reuse = false;
    }

    fn radius(&self) -> f64 {
        self.radius
    }
}
