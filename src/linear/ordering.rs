//! Fill-reducing orderings of the 3x3 block graph of `J^T J`. AMD is Ceres's default and best on sparse
//! trajectories; nested dissection (METIS) wins by a wide margin on crowd graphs, where many walks pass
//! every corridor and every separator is thick (`docs/SOLVER.md` has the figures). `Auto` analyses both
//! and keeps nested dissection when it is clearly smaller.
use super::block_cholesky::{has_block_solver, BlockSymbolic};
use super::BlockPattern;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::perm::PermRef;
use faer::sparse::linalg::amd;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, SymbolicCholesky, SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::SymbolicSparseColMatRef;
use faer::Side;
use serde::{Deserialize, Serialize};

/// `Auto` takes nested dissection only when its factor has less than this share of AMD's nonzeros.
/// Counted as faer stores the factor (simplicial where its flop ratio says so, as on every reference
/// graph; supernodal on dense graphs such as crowds), AMD stays on every reference graph; forcing
/// supernodal factors counted their padding and took METIS on MITb, CSAIL and FR079, whose simplicial
/// factorisations are twice as fast. Ceres follows a handed-over order through constrained AMD at a
/// cost, so only a clear gain hands METIS's order over.
pub const AUTO_ND_RATIO: f64 = 0.6;

/// `Auto` analyses nested dissection at all only when AMD's factor holds more than this many nonzeros
/// per scalar column. Below it the fill is light, METIS's analysis costs more than the factorisations
/// it could save, and it never won: the reference graphs hold 8-48 per column (city10000, the most, 48;
/// nested dissection 0.71 of AMD's), the 100k crowd 671 (nested dissection 0.46). On intel the skipped
/// analysis is 4 ms of a 19 ms solve.
pub const AUTO_ND_MIN_FILL: f64 = 100.0;

/// Which fill-reducing ordering the sparse Cholesky uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FillOrdering {
    /// AMD is analysed (symbolically: no numeric work), and where its factor holds over 100 nonzeros
    /// per column nested dissection too, kept when its factor has fewer than 0.6 times AMD's nonzeros.
    #[default]
    Auto,
    /// Approximate minimum degree (Ceres: `linear_solver_ordering_type = AMD`).
    Amd,
    /// METIS nested dissection (Ceres: `NESDIS`).
    NestedDissection,
}

crate::names!(FillOrdering, "ordering" {
    Auto => "auto",
    Amd => "amd",
    NestedDissection => "nested_dissection",
});

impl FillOrdering {
    /// How reports call a concrete (not `Auto`) ordering.
    pub fn describe(self) -> &'static str {
        match self {
            FillOrdering::Auto => "auto",
            FillOrdering::Amd => "block AMD",
            FillOrdering::NestedDissection => "block METIS nested dissection",
        }
    }
}

/// A permutation of blocks: `perm[new] = old`, `perm_inv[old] = new`.
#[derive(Clone)]
pub struct BlockPermutation {
    pub perm: Vec<usize>,
    pub perm_inv: Vec<usize>,
}

/// AMD on a symmetric block pattern (upper triangle with diagonal, CSC).
pub fn amd_order(blocks: SymbolicSparseColMatRef<'_, usize>) -> Result<BlockPermutation, String> {
    let nb = blocks.ncols();
    let mut perm = vec![0usize; nb];
    let mut perm_inv = vec![0usize; nb];
    let mut mem = MemBuffer::try_new(amd::order_scratch::<usize>(nb, blocks.row_idx().len()))
        .map_err(|_| "out of memory computing the AMD ordering".to_string())?;
    amd::order(
        &mut perm,
        &mut perm_inv,
        blocks,
        amd::Control::default(),
        MemStack::new(&mut mem),
    )
    .map_err(|e| format!("AMD ordering failed: {e:?}"))?;
    Ok(BlockPermutation { perm, perm_inv })
}

/// Without the `metis` feature there is no nested dissection.
#[cfg(not(feature = "metis"))]
pub fn nested_dissection_order(
    _blocks: SymbolicSparseColMatRef<'_, usize>,
) -> Result<BlockPermutation, String> {
    Err("this build has no nested dissection: it was built without the `metis` feature".into())
}

/// METIS `NodeND` on the same pattern, with a fixed seed so the ordering (and so the solution, bit for
/// bit) repeats.
#[cfg(feature = "metis")]
pub fn nested_dissection_order(
    blocks: SymbolicSparseColMatRef<'_, usize>,
) -> Result<BlockPermutation, String> {
    let nb = blocks.ncols();
    if nb == 0 {
        return Ok(BlockPermutation {
            perm: vec![],
            perm_inv: vec![],
        });
    }
    let too_big = || "graph too large for METIS's 32-bit indices".to_string();
    // METIS wants the full adjacency without self loops.
    let mut degree = vec![0usize; nb];
    for c in 0..nb {
        for r in blocks.row_idx_of_col(c) {
            if r != c {
                degree[r] += 1;
                degree[c] += 1;
            }
        }
    }
    let mut xadj = Vec::with_capacity(nb + 1);
    xadj.push(0i32);
    let mut total = 0usize;
    for d in &degree {
        total += d;
        xadj.push(i32::try_from(total).map_err(|_| too_big())?);
    }
    let mut fill: Vec<usize> = xadj[..nb].iter().map(|&x| x as usize).collect();
    let mut adjncy = vec![0i32; total];
    for c in 0..nb {
        for r in blocks.row_idx_of_col(c) {
            if r != c {
                adjncy[fill[r]] = c as i32;
                fill[r] += 1;
                adjncy[fill[c]] = r as i32;
                fill[c] += 1;
            }
        }
    }
    let mut n = i32::try_from(nb).map_err(|_| too_big())?;
    let mut options = [0 as metis_sys::idx_t; metis_sys::METIS_NOPTIONS as usize];
    let mut perm = vec![0i32; nb];
    let mut iperm = vec![0i32; nb];
    // METIS keeps its random state in globals: two calls at once (a sweep or a batch solving graphs in
    // parallel) would interleave it and order differently from run to run. One call at a time.
    static METIS: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _one_at_a_time = METIS
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    // SAFETY: the arrays have the sizes METIS_NodeND documents (xadj n+1, adjncy xadj[n], perm and iperm
    // n, options METIS_NOPTIONS); METIS only reads xadj/adjncy and writes perm/iperm.
    let status = unsafe {
        metis_sys::METIS_SetDefaultOptions(options.as_mut_ptr());
        options[metis_sys::moptions_et_METIS_OPTION_SEED as usize] = 1;
        metis_sys::METIS_NodeND(
            &mut n,
            xadj.as_mut_ptr(),
            adjncy.as_mut_ptr(),
            std::ptr::null_mut(),
            options.as_mut_ptr(),
            perm.as_mut_ptr(),
            iperm.as_mut_ptr(),
        )
    };
    if status != metis_sys::rstatus_et_METIS_OK {
        return Err(format!("METIS nested dissection failed (status {status})"));
    }
    // As measured (and as CHOLMOD reads it): `perm[new] = old`, `iperm[old] = new`.
    let perm: Vec<usize> = perm.iter().map(|&p| p as usize).collect();
    let perm_inv: Vec<usize> = iperm.iter().map(|&p| p as usize).collect();
    let mut seen = vec![false; nb];
    for &p in &perm {
        if p >= nb || std::mem::replace(&mut seen[p], true) {
            return Err("METIS returned an invalid permutation".into());
        }
    }
    Ok(BlockPermutation { perm, perm_inv })
}

/// The symbolic factorisation of an ordered pattern.
pub enum Symbolic {
    /// Light fill (faer's rule would pick its scalar simplicial LLT): the block simplicial LLT's.
    Block(std::sync::Arc<BlockSymbolic>),
    /// faer's own: supernodal on heavy fill, or any fill with a block size that has no block solver.
    Faer(std::sync::Arc<SymbolicCholesky<usize>>),
}

impl Symbolic {
    /// Scalar nonzeros of the factor, as faer stores it (supernodal: with its padding).
    pub fn len_val(&self) -> usize {
        match self {
            Symbolic::Block(b) => b.scalar_nnz(),
            Symbolic::Faer(f) => f.len_val(),
        }
    }
}

impl Clone for Symbolic {
    fn clone(&self) -> Self {
        match self {
            Symbolic::Block(b) => Symbolic::Block(std::sync::Arc::clone(b)),
            Symbolic::Faer(f) => Symbolic::Faer(std::sync::Arc::clone(f)),
        }
    }
}

/// A concrete ordering of a pattern, with its symbolic analysis.
#[derive(Clone)]
pub struct Analysis {
    /// Never `Auto`.
    pub ordering: FillOrdering,
    #[cfg_attr(not(feature = "ceres"), allow(dead_code))]
    pub blocks: BlockPermutation,
    /// Shared (behind `Arc`s): a GNC solve hands one analysis to every round.
    pub symbolic: Symbolic,
}

/// Orders and analyses `pattern` as `ordering` says (for `Auto`, AMD and, where its fill is heavy,
/// nested dissection: see [`AUTO_ND_MIN_FILL`] and [`AUTO_ND_RATIO`]).
pub fn analyse(pattern: &BlockPattern, ordering: FillOrdering) -> Result<Analysis, String> {
    let with = |ordering: FillOrdering| -> Result<Analysis, String> {
        let blocks = match ordering {
            FillOrdering::NestedDissection => nested_dissection_order(pattern.block_symbolic())?,
            _ => amd_order(pattern.block_symbolic())?,
        };
        let symbolic = symbolic_for(pattern, &blocks)?;
        Ok(Analysis {
            ordering,
            blocks,
            symbolic,
        })
    };
    match ordering {
        FillOrdering::Auto if cfg!(not(feature = "metis")) => with(FillOrdering::Amd),
        FillOrdering::Auto => {
            let amd = with(FillOrdering::Amd)?;
            if (amd.symbolic.len_val() as f64) <= AUTO_ND_MIN_FILL * pattern.dim() as f64 {
                return Ok(amd);
            }
            let nd = with(FillOrdering::NestedDissection)?;
            Ok(
                if (nd.symbolic.len_val() as f64) < AUTO_ND_RATIO * amd.symbolic.len_val() as f64 {
                    nd
                } else {
                    amd
                },
            )
        }
        o => with(o),
    }
}

/// The symbolic analysis under a block permutation: the block simplicial one where faer's rule would
/// take its simplicial LLT (and a block solver exists), faer's otherwise.
pub fn symbolic_for(pattern: &BlockPattern, bperm: &BlockPermutation) -> Result<Symbolic, String> {
    if has_block_solver(pattern.block_size()) {
        if let Some(block) = BlockSymbolic::new(pattern, &bperm.perm, &bperm.perm_inv) {
            return Ok(Symbolic::Block(std::sync::Arc::new(block)));
        }
    }
    faer_symbolic_for(pattern, bperm).map(|f| Symbolic::Faer(std::sync::Arc::new(f)))
}

/// faer's analysis of the scalar pattern under a block permutation, each block's scalars kept together
/// so supernodes stay aligned to blocks.
pub fn faer_symbolic_for(
    pattern: &BlockPattern,
    bperm: &BlockPermutation,
) -> Result<SymbolicCholesky<usize>, String> {
    let n = pattern.dim();
    let bs = pattern.block_size();
    let mut perm = vec![0usize; n];
    let mut perm_inv = vec![0usize; n];
    for (k, &b) in bperm.perm.iter().enumerate() {
        for r in 0..bs {
            perm[bs * k + r] = bs * b + r;
            perm_inv[bs * b + r] = bs * k + r;
        }
    }
    let params = CholeskySymbolicParams {
        supernodal_flop_ratio_threshold: SupernodalThreshold::AUTO,
        ..Default::default()
    };
    factorize_symbolic_cholesky(
        pattern.symbolic(),
        Side::Upper,
        SymmetricOrdering::Custom(PermRef::new_checked(&perm, &perm_inv, n)),
        params,
    )
    .map_err(|e| format!("symbolic Cholesky failed: {e:?}"))
}

// Both tests compare against nested dissection, which only the `metis` feature has.
#[cfg(all(test, feature = "metis"))]
mod tests {
    use super::*;
    use crate::linear::BlockPattern;

    fn is_permutation(p: &BlockPermutation) -> bool {
        let n = p.perm.len();
        (0..n).all(|k| p.perm_inv[p.perm[k]] == k)
    }

    #[test]
    fn both_orderings_are_permutations_and_repeat() {
        // A 60 x 60 grid of blocks.
        let w = 60u32;
        let mut pairs = vec![];
        for i in 0..w {
            for j in 0..w {
                if i + 1 < w {
                    pairs.push((i * w + j, (i + 1) * w + j));
                }
                if j + 1 < w {
                    pairs.push((i * w + j, i * w + j + 1));
                }
            }
        }
        let p = BlockPattern::new((w * w) as usize, pairs);
        let a = amd_order(p.block_symbolic()).unwrap();
        let n1 = nested_dissection_order(p.block_symbolic()).unwrap();
        let n2 = nested_dissection_order(p.block_symbolic()).unwrap();
        assert!(is_permutation(&a) && is_permutation(&n1));
        assert_eq!(n1.perm, n2.perm);
        // The same from several threads at once.
        std::thread::scope(|s| {
            let runs: Vec<_> = (0..4)
                .map(|_| s.spawn(|| nested_dissection_order(p.block_symbolic()).unwrap().perm))
                .collect();
            for r in runs {
                assert_eq!(r.join().unwrap(), n1.perm);
            }
        });
        // On a grid nested dissection beats minimum degree, but not by enough for `Auto`.
        let fill = |o| analyse(&p, o).unwrap().symbolic.len_val();
        let (amd, nd) = (
            fill(FillOrdering::Amd),
            fill(FillOrdering::NestedDissection),
        );
        assert!(
            nd < amd && nd as f64 > AUTO_ND_RATIO * amd as f64,
            "{nd} {amd}"
        );
        assert_eq!(
            analyse(&p, FillOrdering::Auto).unwrap().ordering,
            FillOrdering::Amd
        );
        assert_eq!(
            FillOrdering::from_name("nested_dissection"),
            Some(FillOrdering::NestedDissection)
        );
    }

    #[test]
    fn a_crowd_on_one_floor_gets_nested_dissection() {
        // 100 walkers, 300 poses each, wandering a 20 x 20 grid of places; each pose is looped to the
        // last 3 poses of other walks seen at its place, as a crowd's fingerprint loops are.
        let (walkers, steps, side) = (100usize, 300usize, 20i64);
        let mut next = crate::linear::test_lcg(12345);
        let mut rand = move |n: u64| (next() >> 33) % n;
        let mut at_place: Vec<Vec<(usize, u32)>> = vec![Vec::new(); (side * side) as usize];
        let mut pairs = vec![];
        for w in 0..walkers {
            let (mut x, mut y) = (rand(side as u64) as i64, rand(side as u64) as i64);
            for k in 0..steps {
                let id = (w * steps + k) as u32;
                if k > 0 {
                    pairs.push((id - 1, id));
                }
                let place = &mut at_place[(y * side + x) as usize];
                pairs.extend(
                    place
                        .iter()
                        .rev()
                        .filter(|(o, _)| *o != w)
                        .take(3)
                        .map(|&(_, p)| (p, id)),
                );
                place.push((w, id));
                let (dx, dy) = [(1, 0), (-1, 0), (0, 1), (0, -1)][rand(4) as usize];
                x = (x + dx).clamp(0, side - 1);
                y = (y + dy).clamp(0, side - 1);
            }
        }
        let p = BlockPattern::new(walkers * steps, pairs);
        let fill = |o| analyse(&p, o).unwrap().symbolic.len_val();
        let (amd, nd) = (
            fill(FillOrdering::Amd),
            fill(FillOrdering::NestedDissection),
        );
        eprintln!("floor fill: amd {amd}, nd {nd}");
        assert!((nd as f64) < AUTO_ND_RATIO * amd as f64, "{nd} {amd}");
        assert_eq!(
            analyse(&p, FillOrdering::Auto).unwrap().ordering,
            FillOrdering::NestedDissection
        );
    }
}

#[cfg(test)]
mod block_rule_tests {
    use super::*;

    /// The block analysis takes over exactly where faer's would be simplicial, with faer's count of
    /// nonzeros: a chain (light), a grid with random long loops (heavier), for SE(2) and SE(3) blocks.
    #[test]
    fn decides_and_counts_as_faer_does() {
        use faer::sparse::linalg::cholesky::SymbolicCholeskyRaw;
        let mut next = crate::linear::test_lcg(3);
        let mut rnd = move |n: u64| (next() >> 33) % n;
        let chain: Vec<(u32, u32)> = (0..299).map(|i| (i, i + 1)).collect();
        let loopy: Vec<(u32, u32)> = chain
            .iter()
            .copied()
            .chain((0..150).map(|_| (rnd(300) as u32, rnd(300) as u32)))
            .collect();
        let mut kinds = Vec::new();
        for pairs in [chain, loopy] {
            for bs in [3, 6] {
                let p = BlockPattern::new(300, pairs.clone()).resized(bs);
                let order = amd_order(p.block_symbolic()).unwrap();
                let faer = faer_symbolic_for(&p, &order).unwrap();
                let ours = BlockSymbolic::new(&p, &order.perm, &order.perm_inv);
                match faer.raw() {
                    SymbolicCholeskyRaw::Simplicial(_) => {
                        assert_eq!(ours.expect("simplicial").scalar_nnz(), faer.len_val());
                        kinds.push("simplicial");
                    }
                    SymbolicCholeskyRaw::Supernodal(_) => {
                        assert!(ours.is_none());
                        kinds.push("supernodal");
                    }
                }
            }
        }
        assert!(
            kinds.contains(&"simplicial") && kinds.contains(&"supernodal"),
            "{kinds:?}"
        );
    }
}
