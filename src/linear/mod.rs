//! Linear algebra for the normal equations `(J^T J + D) dx = -J^T r`: the 3x3 block sparsity pattern of
//! `J^T J`, and Cholesky factorisations of it (faer's supernodal sparse LLT, or dense for small graphs).
pub mod block_cholesky;
pub mod block_pattern;
pub mod dense_cholesky;
pub mod ordering;
pub mod sparse_cholesky;

pub use block_pattern::{block_rows, BlockPattern};
pub use dense_cholesky::DenseCholesky;
pub use ordering::FillOrdering;
pub use sparse_cholesky::SparseCholesky;

/// A factorisation of the (damped) normal matrix, given as the upper triangle in the pattern's CSC order.
pub trait NormalSolver {
    /// Factorises; `false` when the matrix is not numerically positive definite.
    fn factorize(&mut self, upper_values: &[f64]) -> bool;
    /// Solves in place with the last successful factorisation.
    fn solve_in_place(&mut self, rhs: &mut [f64]);
    /// What to call it in reports.
    fn describe(&self) -> String;
}

/// A seeded 64-bit generator for the tests' random graphs and values (Knuth's MMIX LCG): the same
/// numbers on every machine, with no dependency.
#[cfg(test)]
pub(crate) fn test_lcg(mut seed: u64) -> impl FnMut() -> u64 {
    move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        seed
    }
}
