//! Dense Cholesky of the normal matrix (faer), for small graphs and as a reference in tests.
use super::{BlockPattern, NormalSolver};
use faer::linalg::solvers::{Llt, Solve};
use faer::{Mat, Side};

pub struct DenseCholesky {
    pattern: BlockPattern,
    llt: Option<Llt<f64>>,
}

impl DenseCholesky {
    pub fn new(pattern: BlockPattern) -> Self {
        DenseCholesky { pattern, llt: None }
    }
}

impl NormalSolver for DenseCholesky {
    fn factorize(&mut self, upper_values: &[f64]) -> bool {
        let n = self.pattern.dim();
        let d = self.pattern.to_dense(upper_values);
        let m = Mat::from_fn(n, n, |r, c| d[r * n + c]);
        self.llt = m.llt(Side::Lower).ok();
        self.llt.is_some()
    }

    fn solve_in_place(&mut self, rhs: &mut [f64]) {
        let llt = self
            .llt
            .as_ref()
            .expect("solve before a successful factorisation");
        let n = rhs.len();
        let b = Mat::from_fn(n, 1, |r, _| rhs[r]);
        let x = llt.solve(&b);
        for (r, v) in rhs.iter_mut().enumerate() {
            *v = x[(r, 0)];
        }
    }

    fn describe(&self) -> String {
        "dense_normal_cholesky (faer LLT)".into()
    }
}
