//! Up-looking simplicial Cholesky on the block graph, `A = L L^T` with `B x B` dense blocks. Where fill
//! is light (faer would pick its scalar simplicial LLT), the index work of a scalar factorisation is most
//! of its time: here it is done once per block, and each block's rows and their topological order are
//! found once, in the analysis, not at every factorisation.
//!
//! Row `k` of `L` solves `L[..k, ..k] z = A[..k, k]` over the pattern of row `k` (its elimination-tree
//! reach), with `L[k, i] = z_i^T`; then `L[k, k] = chol(A[k, k] - sum_i z_i^T z_i)`.
use super::BlockPattern;
use nalgebra::{Cholesky, SMatrix, SVector};

type Block<const B: usize> = SMatrix<f64, B, B>;

/// faer's rule for its supernodal factorisation: more than this many flops per nonzero of `L`.
const FAER_SUPERNODAL_FLOPS_PER_NONZERO: f64 = 40.0;

/// The block sizes with a block solver: headings, positions, SE(2), SE(3).
pub fn has_block_solver(bs: usize) -> bool {
    matches!(bs, 1 | 2 | 3 | 6)
}

/// Where block `(i, k)` of the permuted upper triangle comes from in the pattern's values.
#[derive(Clone, Copy)]
struct Source {
    /// Permuted block row (`< k`).
    row: u32,
    /// The stored block's column (original numbering), its position among the blocks above that
    /// column's diagonal, and whether `A[i, k]` is its transpose.
    col: u32,
    position: u32,
    transposed: bool,
}

/// The analysis, for any block size: the permuted sources of `A`, each row's reach, `L`'s layout.
pub struct BlockSymbolic {
    /// `perm[new] = old`.
    perm: Vec<usize>,
    /// Per permuted column `k`: the off-diagonal sources (`src_ptr[k]..src_ptr[k + 1]`).
    src_ptr: Vec<usize>,
    src: Vec<Source>,
    /// Row `k`'s pattern in topological order: the column `i` and where `L[k, i]` is stored.
    row_ptr: Vec<usize>,
    row_col: Vec<u32>,
    row_dest: Vec<usize>,
    /// `L` below the diagonal by columns, rows ascending.
    l_ptr: Vec<usize>,
    l_row: Vec<u32>,
    /// Scalar nonzeros of `L` (diagonal blocks' lower triangles included), as faer counts them.
    scalar_nnz: usize,
}

impl BlockSymbolic {
    /// The analysis under the block permutation `perm[new] = old`, `perm_inv[old] = new`; `None` where
    /// faer would take its supernodal factorisation (heavy fill, where supernodes pay), decided from the
    /// column counts before any row pattern is stored.
    pub fn new(pattern: &BlockPattern, perm: &[usize], perm_inv: &[usize]) -> Option<Self> {
        let nb = pattern.n_blocks();
        let bs = pattern.block_size();
        // Permuted upper-triangle columns, rows ascending, with where each block's values are.
        let mut cols: Vec<Vec<Source>> = vec![Vec::new(); nb];
        for b in 0..nb as u32 {
            for (k, &a) in pattern.above(b).iter().enumerate() {
                let (pa, pb) = (perm_inv[a as usize], perm_inv[b as usize]);
                let (row, col) = if pa < pb { (pa, pb) } else { (pb, pa) };
                cols[col].push(Source {
                    row: row as u32,
                    col: b,
                    position: k as u32,
                    transposed: pa > pb,
                });
            }
        }
        let mut src_ptr = Vec::with_capacity(nb + 1);
        let mut src = Vec::new();
        src_ptr.push(0);
        for c in &mut cols {
            c.sort_unstable_by_key(|s| s.row);
            src.extend_from_slice(c);
            src_ptr.push(src.len());
        }
        drop(cols);
        let parent = elimination_tree(nb, &src_ptr, &src);
        // Column counts first (no pattern stored), for faer's rule.
        let mut reach = Reach::new(nb);
        let mut count = vec![0usize; nb];
        for k in 0..nb {
            for &i in reach.of(k, &src[src_ptr[k]..src_ptr[k + 1]], &parent) {
                count[i as usize] += 1;
            }
        }
        let (mut flops, mut scalar_nnz) = (0f64, 0usize);
        for &c in &count {
            for r in 0..bs {
                let col = (bs - r + bs * c) as f64;
                flops += col + col * (col + 1.0) / 2.0;
                scalar_nnz += bs - r + bs * c;
            }
        }
        if nb > 0 && flops / scalar_nnz as f64 > FAER_SUPERNODAL_FLOPS_PER_NONZERO {
            return None;
        }
        let mut l_ptr = Vec::with_capacity(nb + 1);
        l_ptr.push(0);
        for c in &count {
            l_ptr.push(l_ptr.last().unwrap() + c);
        }
        let mut next = l_ptr[..nb].to_vec();
        let total = l_ptr[nb];
        let mut l_row = vec![0u32; total];
        let mut row_col = Vec::with_capacity(total);
        let mut row_dest = Vec::with_capacity(total);
        let mut row_ptr = Vec::with_capacity(nb + 1);
        row_ptr.push(0);
        for k in 0..nb {
            for &i in reach.of(k, &src[src_ptr[k]..src_ptr[k + 1]], &parent) {
                let i = i as usize;
                l_row[next[i]] = k as u32;
                row_col.push(i as u32);
                row_dest.push(next[i]);
                next[i] += 1;
            }
            row_ptr.push(row_col.len());
        }
        Some(BlockSymbolic {
            perm: perm.to_vec(),
            src_ptr,
            src,
            row_ptr,
            row_col,
            row_dest,
            l_ptr,
            l_row,
            scalar_nnz,
        })
    }

    /// Scalar nonzeros of `L`, as faer's simplicial analysis counts them.
    pub fn scalar_nnz(&self) -> usize {
        self.scalar_nnz
    }
}

const NONE: usize = usize::MAX;

/// Liu's elimination tree of the permuted upper triangle, with path compression.
fn elimination_tree(nb: usize, src_ptr: &[usize], src: &[Source]) -> Vec<usize> {
    let mut parent = vec![NONE; nb];
    let mut ancestor = vec![NONE; nb];
    for k in 0..nb {
        for s in &src[src_ptr[k]..src_ptr[k + 1]] {
            let mut i = s.row as usize;
            while i != NONE && i < k {
                let next = ancestor[i];
                ancestor[i] = k;
                if next == NONE {
                    parent[i] = k;
                }
                i = next;
            }
        }
    }
    parent
}

/// The pattern of row `k` of `L`: the tree paths from `A[.., k]`'s rows up to `k`, in topological
/// order (each node after all of its descendants in the row).
struct Reach {
    flag: Vec<usize>,
    stack: Vec<u32>,
    path: Vec<u32>,
    top: usize,
}

impl Reach {
    fn new(nb: usize) -> Self {
        Reach {
            flag: vec![NONE; nb],
            stack: vec![0; nb],
            path: Vec::new(),
            top: nb,
        }
    }

    fn of(&mut self, k: usize, column: &[Source], parent: &[usize]) -> &[u32] {
        self.flag[k] = k;
        self.top = self.stack.len();
        for s in column {
            let mut i = s.row as usize;
            self.path.clear();
            while self.flag[i] != k {
                self.path.push(i as u32);
                self.flag[i] = k;
                i = parent[i];
            }
            for &p in self.path.iter().rev() {
                self.top -= 1;
                self.stack[self.top] = p;
            }
        }
        &self.stack[self.top..]
    }
}

/// The numeric factor for block size `B`, on a shared analysis.
pub struct BlockLlt<const B: usize> {
    symbolic: std::sync::Arc<BlockSymbolic>,
    /// Column pointers of the values (one per scalar column), and each original block's diagonal offset.
    col_start: Vec<usize>,
    diag_off: Vec<usize>,
    l_val: Vec<Block<B>>,
    /// The inverse of each diagonal block's lower Cholesky factor.
    diag_inv: Vec<Block<B>>,
    work: Vec<Block<B>>,
    rhs: Vec<SVector<f64, B>>,
}

impl<const B: usize> BlockLlt<B> {
    pub fn new(pattern: &BlockPattern, symbolic: std::sync::Arc<BlockSymbolic>) -> Self {
        assert_eq!(pattern.block_size(), B);
        let nb = pattern.n_blocks();
        BlockLlt {
            col_start: (0..pattern.dim()).map(|c| pattern.col_start(c)).collect(),
            diag_off: (0..nb as u32).map(|b| pattern.diagonal_offset(b)).collect(),
            l_val: vec![Block::<B>::zeros(); symbolic.l_row.len()],
            diag_inv: vec![Block::<B>::zeros(); nb],
            work: vec![Block::<B>::zeros(); nb],
            rhs: vec![SVector::<f64, B>::zeros(); nb],
            symbolic,
        }
    }

    /// Block `(a, b)` of the values as stored at column block `b`, offset `off` (`a < b`: full; on the
    /// diagonal the upper triangle, mirrored).
    #[inline]
    fn stored(&self, values: &[f64], b: usize, off: usize, diagonal: bool) -> Block<B> {
        let mut m = Block::<B>::zeros();
        for c in 0..B {
            let start = self.col_start[B * b + c] + off;
            let rows = if diagonal { c + 1 } else { B };
            for r in 0..rows {
                m[(r, c)] = values[start + r];
            }
        }
        if diagonal {
            for c in 0..B {
                for r in c + 1..B {
                    m[(r, c)] = m[(c, r)];
                }
            }
        }
        m
    }

    /// Factorises; `false` when a diagonal block's Schur complement is not positive definite.
    pub fn factorize(&mut self, values: &[f64]) -> bool {
        let sym = std::sync::Arc::clone(&self.symbolic);
        for k in 0..sym.perm.len() {
            for s in &sym.src[sym.src_ptr[k]..sym.src_ptr[k + 1]] {
                let m = self.stored(values, s.col as usize, B * s.position as usize, false);
                self.work[s.row as usize] = if s.transposed { m.transpose() } else { m };
            }
            let b = sym.perm[k];
            let mut schur = self.stored(values, b, self.diag_off[b], true);
            for p in sym.row_ptr[k]..sym.row_ptr[k + 1] {
                let i = sym.row_col[p] as usize;
                let dest = sym.row_dest[p];
                let z = self.diag_inv[i] * self.work[i];
                self.work[i] = Block::<B>::zeros();
                for q in sym.l_ptr[i]..dest {
                    let r = sym.l_row[q] as usize;
                    self.work[r] -= self.l_val[q] * z;
                }
                schur -= z.transpose() * z;
                self.l_val[dest] = z.transpose();
            }
            let Some(chol) = Cholesky::new(schur) else {
                return false;
            };
            let Some(inv) = chol.l().solve_lower_triangular(&Block::<B>::identity()) else {
                return false;
            };
            if !inv.iter().all(|v| v.is_finite()) {
                return false;
            }
            self.diag_inv[k] = inv;
        }
        true
    }

    /// Solves `A x = rhs` in place (original scalar order) with the last factorisation.
    pub fn solve_in_place(&mut self, rhs: &mut [f64]) {
        let sym = &*self.symbolic;
        let nb = sym.perm.len();
        let mut y = std::mem::take(&mut self.rhs);
        for (k, v) in y.iter_mut().enumerate() {
            v.copy_from_slice(&rhs[B * sym.perm[k]..][..B]);
        }
        // L y = b, then L^T x = y.
        for j in 0..nb {
            let yj = self.diag_inv[j] * y[j];
            y[j] = yj;
            for q in sym.l_ptr[j]..sym.l_ptr[j + 1] {
                y[sym.l_row[q] as usize] -= self.l_val[q] * yj;
            }
        }
        for j in (0..nb).rev() {
            let mut t = y[j];
            for q in sym.l_ptr[j]..sym.l_ptr[j + 1] {
                t -= self.l_val[q].transpose() * y[sym.l_row[q] as usize];
            }
            y[j] = self.diag_inv[j].transpose() * t;
        }
        for (k, v) in y.iter().enumerate() {
            rhs[B * sym.perm[k]..][..B].copy_from_slice(v.as_slice());
        }
        self.rhs = y;
    }
}

/// A block LLT of whichever block size the pattern has.
pub enum AnyBlockLlt {
    B1(BlockLlt<1>),
    B2(BlockLlt<2>),
    B3(BlockLlt<3>),
    B6(BlockLlt<6>),
}

impl AnyBlockLlt {
    /// `None` for a block size without a block solver ([`has_block_solver`]).
    pub fn new(pattern: &BlockPattern, symbolic: std::sync::Arc<BlockSymbolic>) -> Option<Self> {
        Some(match pattern.block_size() {
            1 => Self::B1(BlockLlt::new(pattern, symbolic)),
            2 => Self::B2(BlockLlt::new(pattern, symbolic)),
            3 => Self::B3(BlockLlt::new(pattern, symbolic)),
            6 => Self::B6(BlockLlt::new(pattern, symbolic)),
            _ => return None,
        })
    }

    pub fn factorize(&mut self, values: &[f64]) -> bool {
        match self {
            Self::B1(l) => l.factorize(values),
            Self::B2(l) => l.factorize(values),
            Self::B3(l) => l.factorize(values),
            Self::B6(l) => l.factorize(values),
        }
    }

    pub fn solve_in_place(&mut self, rhs: &mut [f64]) {
        match self {
            Self::B1(l) => l.solve_in_place(rhs),
            Self::B2(l) => l.solve_in_place(rhs),
            Self::B3(l) => l.solve_in_place(rhs),
            Self::B6(l) => l.solve_in_place(rhs),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Against a dense solve, on a ring with chords (fill beyond the pattern) plus two lone blocks (a
    /// forest, not a tree) in a shuffled order, for every block size a solver uses.
    fn solves_like_a_dense_cholesky<const D: usize>() {
        let n = 42u32;
        let pairs: Vec<(u32, u32)> = (0..40)
            .map(|i| (i, (i + 1) % 40))
            .chain((0..40).step_by(7).map(|i| (i, (i + 17) % 40)))
            .collect();
        let p = BlockPattern::new(n as usize, pairs.clone()).resized(D);
        let mut v = vec![0.0; p.nnz()];
        let mut next = crate::linear::test_lcg(7);
        let mut rnd = || (next() >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
        for &(a, b) in &pairs {
            let (a, b) = (a.min(b), a.max(b));
            let m = SMatrix::<f64, D, D>::from_fn(|_, _| rnd());
            p.add_matrix(&mut v, a, b, p.off_diagonal_offset(a, b).unwrap(), &m);
        }
        for b in 0..n {
            let d = SMatrix::<f64, D, D>::from_fn(|r, c| {
                if r == c {
                    4.0 * D as f64 + r as f64
                } else {
                    0.1
                }
            });
            p.add_matrix(&mut v, b, b, p.diagonal_offset(b), &d);
        }
        // A fixed shuffle (i -> 17 i mod 42) stands in for a fill-reducing order.
        let perm: Vec<usize> = (0..n as usize).map(|i| 17 * i % n as usize).collect();
        let mut perm_inv = vec![0; n as usize];
        for (new, &old) in perm.iter().enumerate() {
            perm_inv[old] = new;
        }
        let symbolic = BlockSymbolic::new(&p, &perm, &perm_inv).expect("light fill");
        let mut llt = BlockLlt::<D>::new(&p, std::sync::Arc::new(symbolic));
        assert!(llt.factorize(&v));
        let dim = p.dim();
        let dense = p.to_dense(&v);
        let x_true: Vec<f64> = (0..dim).map(|i| (i % 11) as f64 - 5.0).collect();
        let mut b: Vec<f64> = (0..dim)
            .map(|r| (0..dim).map(|c| dense[r * dim + c] * x_true[c]).sum())
            .collect();
        llt.solve_in_place(&mut b);
        for (x, t) in b.iter().zip(&x_true) {
            assert!((x - t).abs() < 1e-11, "block size {D}: {x} {t}");
        }
        // Not positive definite: reported.
        let mut bad = v.clone();
        bad[p.diagonal_index(0)] = -100.0;
        assert!(!llt.factorize(&bad));
    }

    #[test]
    fn solves_like_a_dense_cholesky_for_each_block_size() {
        solves_like_a_dense_cholesky::<1>();
        solves_like_a_dense_cholesky::<2>();
        solves_like_a_dense_cholesky::<3>();
        solves_like_a_dense_cholesky::<6>();
    }
}
