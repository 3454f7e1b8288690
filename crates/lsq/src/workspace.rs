//! What one solve leaves for the next solve of a problem with the same sparsity pattern.
//!
//! A continuation (a fading regularization weight, as the planar-panel generators use)
//! solves the same residual families at other weights, round after round: the blocks
//! touch the same variables, so the structure, the fill-reducing ordering and the
//! symbolic Cholesky factorization are the same every time. Ordering and symbolic
//! analysis are a large part of one solve (METIS and faer's analysis are sequential),
//! so [`crate::solve_in`] keeps them in a [`Workspace`] and reuses them when the next
//! problem has the same structure, and the last numeric factor with them (it may serve
//! as the first step's PCG preconditioner, under the engine's usual reuse rule).

use crate::linear::Factor;
use crate::options::Ordering;
use crate::structure::{LowerPattern, Structure};
use rayon::prelude::*;

/// Ordering, symbolic factorization and last numeric factor of the previous solve,
/// reused by [`crate::solve_in`] when the next problem has the same structure: the same
/// number of variables, the same fixed mask, the same families (rows, arity, block
/// count) and every block slot on the same variable. Weights, values and the variables'
/// values may differ. A problem with another structure replaces what is kept.
///
/// Reuse never changes a result: the ordering depends on the structure alone, so a
/// fresh solve would compute the same one (the bits are the same with and without a
/// workspace, except that a kept factor may serve as the first step's PCG
/// preconditioner, which changes the last bits of the step).
#[derive(Default)]
pub struct Workspace {
    pub(crate) kept: Option<Kept>,
    reuses: usize,
}

impl Workspace {
    pub fn new() -> Self {
        Self::default()
    }

    /// How many solves reused the kept ordering and symbolic factorization.
    pub fn reuses(&self) -> usize {
        self.reuses
    }
}

/// One solve's structure (already relabelled to elimination order), the pattern of
/// JᵀJ, the factor and what the PCG reuse rule needs to know about it.
pub(crate) struct Kept {
    pub ordering: Ordering,
    pub parallel_factorization: bool,
    pub fixed: Vec<bool>,
    pub structure: Structure,
    pub pattern: LowerPattern,
    pub factor: Option<Factor>,
    /// diag(JᵀJ) when the factor was made, and its damping.
    pub fac_diag: Vec<f64>,
    pub fac_mu: f64,
    pub pcg_gain: f64,
}

impl Workspace {
    /// The kept state if it fits this problem (`dims`: rows, arity, len, weight per
    /// family; `block_vars`: the validated variables of every block), with the
    /// weights set to the new ones. Otherwise nothing, and what was kept is dropped.
    pub(crate) fn take_matching(
        &mut self,
        n_variables: usize,
        fixed: &[bool],
        dims: &[(usize, usize, usize, f64)],
        block_vars: &[Vec<u32>],
        ordering: Ordering,
        parallel_factorization: bool,
    ) -> Option<Kept> {
        let mut kept = self.kept.take()?;
        let s = &kept.structure;
        let same_fixed = if fixed.is_empty() {
            kept.fixed.is_empty()
        } else {
            kept.fixed.as_slice() == fixed
        };
        let fits = kept.ordering == ordering
            && kept.parallel_factorization == parallel_factorization
            && s.col_of_var.len() == n_variables
            && same_fixed
            && s.families.len() == dims.len()
            && s.families
                .iter()
                .zip(dims)
                .all(|(lay, &(rows, arity, len, _))| {
                    (lay.rows, lay.arity, lay.len) == (rows, arity, len)
                })
            // Slot by slot: the kept column of the slot is the (relabelled) column of
            // the new block's variable (NONE for a fixed one, on both sides).
            && s.families.iter().zip(block_vars).all(|(lay, vars)| {
                lay.cols.len() == vars.len()
                    && lay
                        .cols
                        .par_iter()
                        .zip(vars.par_iter())
                        .with_min_len(1 << 14)
                        .all(|(&c, &v)| s.col_of_var[v as usize] == c)
            });
        if !fits {
            return None;
        }
        for (lay, &(_, _, _, w)) in kept.structure.families.iter_mut().zip(dims) {
            lay.sqrt_weight = w.sqrt();
        }
        self.reuses += 1;
        Some(kept)
    }
}
