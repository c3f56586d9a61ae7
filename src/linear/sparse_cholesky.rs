//! Sparse Cholesky of the normal matrix: the fill-reducing ordering (on the 3x3 block graph, expanded to
//! scalars; see [`super::ordering`]) and the symbolic analysis are done once per solve; each iteration
//! only refactorises numerically. Heavy fill goes to faer's supernodal LLT; where faer would choose its
//! scalar simplicial LLT, the block simplicial one of [`super::block_cholesky`] runs instead.
use super::block_cholesky::AnyBlockLlt;
use super::ordering::{analyse, symbolic_for, Analysis, BlockPermutation, FillOrdering, Symbolic};
use super::{BlockPattern, NormalSolver};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{LltRef, SymbolicCholesky, SymbolicCholeskyRaw};
use faer::sparse::SparseColMatRef;
use faer::{Conj, MatMut, Par, Side};

pub struct SparseCholesky {
    pattern: BlockPattern,
    kind: Kind,
    ordering: FillOrdering,
    factored: bool,
}

enum Kind {
    Block(AnyBlockLlt),
    Faer {
        symbolic: std::sync::Arc<SymbolicCholesky<usize>>,
        l_values: Vec<f64>,
        mem: MemBuffer,
        par: Par,
    },
}

impl SparseCholesky {
    /// Orders and analyses the pattern. Fails only when memory cannot be had or METIS fails.
    pub fn new(
        pattern: BlockPattern,
        threads: usize,
        ordering: FillOrdering,
    ) -> Result<Self, String> {
        let analysis = analyse(&pattern, ordering)?;
        Self::from_analysis(pattern, threads, analysis)
    }

    /// With an ordering already found for the same block graph (any block size): only the symbolic
    /// analysis is made.
    pub fn with_blocks(
        pattern: BlockPattern,
        threads: usize,
        ordering: FillOrdering,
        blocks: &BlockPermutation,
    ) -> Result<Self, String> {
        let symbolic = symbolic_for(&pattern, blocks)?;
        Self::ready(pattern, threads, ordering, symbolic)
    }

    /// With the analysis [`analyse`] made of this pattern.
    pub fn from_analysis(
        pattern: BlockPattern,
        threads: usize,
        analysis: Analysis,
    ) -> Result<Self, String> {
        Self::ready(pattern, threads, analysis.ordering, analysis.symbolic)
    }

    fn ready(
        pattern: BlockPattern,
        threads: usize,
        ordering: FillOrdering,
        symbolic: Symbolic,
    ) -> Result<Self, String> {
        let symbolic = match symbolic {
            Symbolic::Block(b) => {
                let llt = AnyBlockLlt::new(&pattern, b)
                    .ok_or("no block solver for this block size (a bug)".to_string())?;
                return Ok(SparseCholesky {
                    pattern,
                    kind: Kind::Block(llt),
                    ordering,
                    factored: false,
                });
            }
            Symbolic::Faer(f) => f,
        };
        let par = if threads > 1 {
            Par::rayon(threads)
        } else {
            Par::Seq
        };
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(1, par),
        ]);
        let mem = MemBuffer::try_new(req)
            .map_err(|_| "out of memory for the factorisation".to_string())?;
        let l_values = vec![0.0; symbolic.len_val()];
        Ok(SparseCholesky {
            pattern,
            kind: Kind::Faer {
                symbolic,
                l_values,
                mem,
                par,
            },
            ordering,
            factored: false,
        })
    }

    /// Solves for `cols` right-hand sides at once (column-major in `rhs`) with the last successful
    /// factorisation.
    pub fn solve_columns_in_place(&mut self, rhs: &mut [f64], cols: usize) -> Result<(), String> {
        assert!(self.factored, "solve before a successful factorisation");
        let n = self.pattern.dim();
        assert_eq!(rhs.len(), n * cols);
        match &mut self.kind {
            Kind::Block(llt) => {
                rhs.chunks_exact_mut(n.max(1))
                    .for_each(|col| llt.solve_in_place(col));
            }
            Kind::Faer {
                symbolic,
                l_values,
                par,
                ..
            } => {
                let mut mem =
                    MemBuffer::try_new(symbolic.solve_in_place_scratch::<f64>(cols, *par))
                        .map_err(|_| "out of memory for the solve".to_string())?;
                let llt = LltRef::<'_, usize, f64>::new(symbolic, l_values);
                llt.solve_in_place_with_conj(
                    Conj::No,
                    MatMut::from_column_major_slice_mut(rhs, n, cols),
                    *par,
                    MemStack::new(&mut mem),
                );
            }
        }
        Ok(())
    }
}

impl NormalSolver for SparseCholesky {
    fn factorize(&mut self, upper_values: &[f64]) -> bool {
        self.factored = match &mut self.kind {
            Kind::Block(llt) => llt.factorize(upper_values),
            Kind::Faer {
                symbolic,
                l_values,
                mem,
                par,
            } => {
                let a = SparseColMatRef::new(self.pattern.symbolic(), upper_values);
                symbolic
                    .factorize_numeric_llt(
                        l_values,
                        a,
                        Side::Upper,
                        LltRegularization::default(),
                        *par,
                        MemStack::new(mem),
                        Default::default(),
                    )
                    .is_ok()
            }
        };
        self.factored
    }

    fn solve_in_place(&mut self, rhs: &mut [f64]) {
        assert!(self.factored, "solve before a successful factorisation");
        match &mut self.kind {
            Kind::Block(llt) => llt.solve_in_place(rhs),
            Kind::Faer {
                symbolic,
                l_values,
                mem,
                par,
            } => {
                let llt = LltRef::<'_, usize, f64>::new(symbolic, l_values);
                let n = rhs.len();
                llt.solve_in_place_with_conj(
                    Conj::No,
                    MatMut::from_column_major_slice_mut(rhs, n, 1),
                    *par,
                    MemStack::new(mem),
                );
            }
        }
    }

    fn describe(&self) -> String {
        let kind = match &self.kind {
            Kind::Block(_) => "block simplicial LLT",
            Kind::Faer { symbolic, .. } => match symbolic.raw() {
                SymbolicCholeskyRaw::Supernodal(_) => "faer supernodal LLT",
                SymbolicCholeskyRaw::Simplicial(_) => "faer simplicial LLT",
            },
        };
        format!(
            "sparse_normal_cholesky ({kind}, {})",
            self.ordering.describe()
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_small_spd_system() {
        // Blocks 0-1-2 in a chain; A = 4 I + off-diagonal coupling -I between neighbours.
        let p = BlockPattern::new(3, [(0, 1), (1, 2)]);
        let mut v = vec![0.0; p.nnz()];
        let eye4 = [[4.0, 0.0, 0.0], [0.0, 4.0, 0.0], [0.0, 0.0, 4.0]];
        let neg = [[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]];
        for b in 0..3 {
            p.add_block(&mut v, b, b, p.diagonal_offset(b), &eye4);
        }
        p.add_block(&mut v, 0, 1, p.off_diagonal_offset(0, 1).unwrap(), &neg);
        p.add_block(&mut v, 1, 2, p.off_diagonal_offset(1, 2).unwrap(), &neg);
        let dense = p.to_dense(&v);
        let mut s = SparseCholesky::new(p, 1, FillOrdering::Auto).unwrap();
        assert!(s.factorize(&v));
        let x_true: Vec<f64> = (0..9).map(|i| i as f64 - 3.0).collect();
        let mut b: Vec<f64> = (0..9)
            .map(|r| (0..9).map(|c| dense[r * 9 + c] * x_true[c]).sum())
            .collect();
        s.solve_in_place(&mut b);
        for (x, t) in b.iter().zip(&x_true) {
            assert!((x - t).abs() < 1e-12);
        }
        // Not positive definite: reported, not a panic.
        let mut bad = v.clone();
        let d0 = s.pattern.diagonal_index(0);
        bad[d0] = -10.0;
        assert!(!s.factorize(&bad));
    }
}
