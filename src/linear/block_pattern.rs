//! The sparsity of `J^T J` for a pose graph: one 3x3 (6x6 in 3-D) block per pair of free poses joined by an edge, stored
//! as the upper triangle of a scalar CSC matrix so each block's entries have fixed, precomputed slots.
//! The same block graph with 1x1 or 2x2 blocks carries the initial guess's heading and position systems.
use crate::graph::PoseGraph;
use crate::variables::Pose;
use faer::sparse::SymbolicSparseColMatRef;
use nalgebra::{Matrix3, SMatrix};

/// A 3x3 matrix as the row arrays [`BlockPattern::add_block`] takes.
#[inline]
pub fn block_rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    [
        [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
        [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
        [m[(2, 0)], m[(2, 1)], m[(2, 2)]],
    ]
}

/// Upper-triangular CSC pattern of a symmetric matrix made of square blocks (3x3 unless resized).
#[derive(Clone, Debug)]
pub struct BlockPattern {
    n_blocks: usize,
    /// Scalars per block.
    bs: usize,
    /// For block column `b`, the blocks `a < b` with a nonzero block `(a, b)`, ascending.
    above: Vec<Vec<u32>>,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    /// Same structure at block level (with diagonal), for the fill-reducing ordering.
    block_col_ptr: Vec<usize>,
    block_row_idx: Vec<usize>,
}

impl BlockPattern {
    /// The pattern of a pose graph's free poses, with each vertex's block (`None` when fixed) and each
    /// block's vertex.
    pub fn of_free_poses<P: Pose>(graph: &PoseGraph<P>) -> (Self, Vec<Option<u32>>, Vec<usize>) {
        let mut block_of = vec![None; graph.vertices().len()];
        let mut free = Vec::new();
        for (i, v) in graph.vertices().iter().enumerate() {
            if !v.fixed {
                block_of[i] = Some(free.len() as u32);
                free.push(i);
            }
        }
        let pairs: Vec<(u32, u32)> = graph
            .edges()
            .iter()
            .filter_map(|e| Some((block_of[e.from?]?, block_of[e.to]?)))
            .collect();
        let pattern = BlockPattern::new(free.len(), pairs);
        let pattern = if P::DOF == 3 {
            pattern
        } else {
            pattern.resized(P::DOF)
        };
        (pattern, block_of, free)
    }

    /// From the block pairs that interact (any order, duplicates allowed).
    pub fn new(n_blocks: usize, pairs: impl IntoIterator<Item = (u32, u32)>) -> Self {
        let mut above: Vec<Vec<u32>> = vec![Vec::new(); n_blocks];
        for (a, b) in pairs {
            if a == b {
                continue;
            }
            let (lo, hi) = if a < b { (a, b) } else { (b, a) };
            above[hi as usize].push(lo);
        }
        for col in &mut above {
            col.sort_unstable();
            col.dedup();
        }
        Self::from_above(n_blocks, 3, above)
    }

    /// The same block graph with `bs x bs` blocks.
    pub fn resized(&self, bs: usize) -> Self {
        Self::from_above(self.n_blocks, bs, self.above.clone())
    }

    fn from_above(n_blocks: usize, bs: usize, above: Vec<Vec<u32>>) -> Self {
        let mut col_ptr = Vec::with_capacity(bs * n_blocks + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0);
        for (b, col) in above.iter().enumerate() {
            for c in 0..bs {
                for &a in col {
                    row_idx.extend((0..bs).map(|r| bs * a as usize + r));
                }
                row_idx.extend((0..=c).map(|r| bs * b + r));
                col_ptr.push(row_idx.len());
            }
        }
        let mut block_col_ptr = Vec::with_capacity(n_blocks + 1);
        let mut block_row_idx = Vec::new();
        block_col_ptr.push(0);
        for (b, col) in above.iter().enumerate() {
            block_row_idx.extend(col.iter().map(|&a| a as usize));
            block_row_idx.push(b);
            block_col_ptr.push(block_row_idx.len());
        }
        BlockPattern {
            n_blocks,
            bs,
            above,
            col_ptr,
            row_idx,
            block_col_ptr,
            block_row_idx,
        }
    }

    #[cfg_attr(not(feature = "ceres"), allow(dead_code))]
    pub fn n_blocks(&self) -> usize {
        self.n_blocks
    }

    /// Scalars per block.
    pub fn block_size(&self) -> usize {
        self.bs
    }

    /// Scalar dimension.
    pub fn dim(&self) -> usize {
        self.bs * self.n_blocks
    }

    /// Number of stored (upper-triangle) scalar entries.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    pub fn symbolic(&self) -> SymbolicSparseColMatRef<'_, usize> {
        SymbolicSparseColMatRef::new_checked(
            self.dim(),
            self.dim(),
            &self.col_ptr,
            None,
            &self.row_idx,
        )
    }

    pub fn block_symbolic(&self) -> SymbolicSparseColMatRef<'_, usize> {
        SymbolicSparseColMatRef::new_checked(
            self.n_blocks,
            self.n_blocks,
            &self.block_col_ptr,
            None,
            &self.block_row_idx,
        )
    }

    /// Where block `(a, b)`, `a < b`, starts in column `bs b + c`: entry `(bs a + r, bs b + c)` is at
    /// `col_ptr[bs b + c] + off + r` with `off` returned here. `None` if the pair does not interact.
    pub fn off_diagonal_offset(&self, a: u32, b: u32) -> Option<usize> {
        debug_assert!(a < b);
        self.above[b as usize]
            .binary_search(&a)
            .ok()
            .map(|k| self.bs * k)
    }

    /// The blocks `a < b` that interact with block `b`, ascending (block `(a, b)` at offset `bs` times the
    /// position).
    pub fn above(&self, b: u32) -> &[u32] {
        &self.above[b as usize]
    }

    /// Where scalar column `c`'s entries start in the values.
    pub fn col_start(&self, c: usize) -> usize {
        self.col_ptr[c]
    }

    /// Offset of the diagonal block within each of its columns.
    pub fn diagonal_offset(&self, b: u32) -> usize {
        self.bs * self.above[b as usize].len()
    }

    /// Adds `v` at entry `(r, c)` of block `(a, b)`, `a <= b` (on the diagonal block, `r <= c`), whose
    /// offset is `off` (see [`Self::off_diagonal_offset`], [`Self::diagonal_offset`]).
    #[inline]
    pub fn add_entry(&self, values: &mut [f64], b: u32, off: usize, r: usize, c: usize, v: f64) {
        values[self.col_ptr[self.bs * b as usize + c] + off + r] += v;
    }

    /// Index of the diagonal entry of scalar column `k` (the last entry of an upper-triangular column).
    pub fn diagonal_index(&self, k: usize) -> usize {
        self.col_ptr[k + 1] - 1
    }

    /// Adds a 3x3 block `m` (row-major) at block `(a, b)` with `a <= b`, into `values`. For the diagonal
    /// only the upper triangle is stored.
    #[inline]
    pub fn add_block(&self, values: &mut [f64], a: u32, b: u32, off: usize, m: &[[f64; 3]; 3]) {
        debug_assert_eq!(self.bs, 3);
        let base = 3 * b as usize;
        if a == b {
            for c in 0..3 {
                let start = self.col_ptr[base + c] + off;
                for (r, row) in m.iter().enumerate().take(c + 1) {
                    values[start + r] += row[c];
                }
            }
        } else {
            for c in 0..3 {
                let start = self.col_ptr[base + c] + off;
                for (r, row) in m.iter().enumerate() {
                    values[start + r] += row[c];
                }
            }
        }
    }

    /// Adds a `D x D` block `m` at block `(a, b)` with `a <= b`, as [`Self::add_block`] does.
    #[inline]
    pub fn add_matrix<const D: usize>(
        &self,
        values: &mut [f64],
        a: u32,
        b: u32,
        off: usize,
        m: &SMatrix<f64, D, D>,
    ) {
        debug_assert_eq!(self.bs, D);
        let base = D * b as usize;
        for c in 0..D {
            let start = self.col_ptr[base + c] + off;
            let rows = if a == b { c + 1 } else { D };
            for r in 0..rows {
                values[start + r] += m[(r, c)];
            }
        }
    }

    /// Dense copy (full symmetric), row-major, for the dense solver and tests.
    pub fn to_dense(&self, values: &[f64]) -> Vec<f64> {
        let n = self.dim();
        let mut d = vec![0.0; n * n];
        for c in 0..n {
            let range = self.col_ptr[c]..self.col_ptr[c + 1];
            for (&r, &v) in self.row_idx[range.clone()].iter().zip(&values[range]) {
                d[r * n + c] = v;
                d[c * n + r] = v;
            }
        }
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slots_are_consistent_with_the_csc_pattern() {
        let p = BlockPattern::new(3, [(0, 2), (2, 0), (1, 2)]);
        assert_eq!(p.dim(), 9);
        // Column block 2 has blocks 0 and 1 above it, plus its diagonal.
        assert_eq!(p.off_diagonal_offset(0, 2), Some(0));
        assert_eq!(p.off_diagonal_offset(1, 2), Some(3));
        assert_eq!(p.off_diagonal_offset(0, 1), None);
        assert_eq!(p.diagonal_offset(2), 6);
        let mut v = vec![0.0; p.nnz()];
        let m = [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]];
        p.add_block(&mut v, 0, 2, 0, &m);
        p.add_block(&mut v, 2, 2, p.diagonal_offset(2), &m);
        let d = p.to_dense(&v);
        assert_eq!(d[6], 1.0); // (0, 6)
        assert_eq!(d[2 * 9 + 8], 9.0); // (2, 8)
        assert_eq!(d[6 * 9 + 7], 2.0); // (6, 7) from the upper triangle of the diagonal block
        assert_eq!(d[7 * 9 + 6], 2.0);
        assert_eq!(v[p.diagonal_index(8)], 9.0);
    }
}
