//! Before the first iteration: the input checked, the structure relabelled to a
//! fill-reducing order (or taken from a workspace), the factor's memory cap.

use crate::linear::{amd_order, nested_dissection_order};
use crate::structure::{LowerPattern, Structure};
use crate::workspace::Workspace;
use crate::{FactorCap, LsqError, Ordering, Problem, SolverOptions};
use rayon::prelude::*;

/// Rows, arity, block count and weight of each family, in the problem's order.
pub(super) type FamilyDims = Vec<(usize, usize, usize, f64)>;

pub(super) fn family_dims(problem: &Problem<'_>) -> FamilyDims {
    problem
        .families
        .iter()
        .map(|(f, w)| (f.rows(), f.arity(), f.len(), *w))
        .collect()
}

/// Validated input: the variables of every block.
pub(super) fn validate(problem: &Problem<'_>, x: &[f64]) -> Result<Vec<Vec<u32>>, LsqError> {
    let n = problem.n_variables;
    if x.len() != n {
        return Err(LsqError::BadStartLength {
            got: x.len(),
            expected: n,
        });
    }
    if !problem.fixed.is_empty() && problem.fixed.len() != n {
        return Err(LsqError::BadFixedMask {
            got: problem.fixed.len(),
            expected: n,
        });
    }
    if n >= u32::MAX as usize {
        return Err(LsqError::TooLarge {
            what: "variables",
            count: n,
        });
    }
    if let Some(index) = x.iter().position(|v| !v.is_finite()) {
        return Err(LsqError::NonFiniteStart { index });
    }
    let mut out = Vec::with_capacity(problem.families.len());
    for (family, weight) in &problem.families {
        if !weight.is_finite() || *weight < 0.0 {
            return Err(LsqError::BadWeight {
                family: family.name().to_string(),
                weight: *weight,
            });
        }
        let (len, arity) = (family.len(), family.arity());
        if arity > u16::MAX as usize {
            return Err(LsqError::TooLarge {
                what: "variables in one residual block",
                count: arity,
            });
        }
        if len >= u32::MAX as usize {
            return Err(LsqError::TooLarge {
                what: "blocks in one family",
                count: len,
            });
        }
        let mut vars = vec![0u32; len * arity];
        if arity > 0 {
            // In parallel (a million blocks take ~0.1 s); the first bad block in block
            // order is the one reported, whatever the schedule.
            let bad = vars
                .par_chunks_mut(arity)
                .enumerate()
                .with_min_len(4096)
                .map_init(
                    || vec![0usize; arity],
                    |buf, (b, out)| {
                        family.variables(b, buf);
                        for (k, &v) in buf.iter().enumerate() {
                            if v >= n {
                                return Some((b, v));
                            }
                            out[k] = v as u32;
                        }
                        None
                    },
                )
                .find_first(|bad| bad.is_some())
                .flatten();
            if let Some((block, index)) = bad {
                return Err(LsqError::VariableOutOfRange {
                    family: family.name().to_string(),
                    block,
                    index,
                    n,
                });
            }
        }
        out.push(vars);
    }
    Ok(out)
}

/// The problem's structure relabelled to a fill-reducing elimination order, and the
/// pattern of JᵀJ's lower triangle in that order.
fn ordered_structure(
    problem: &Problem<'_>,
    dims: &[(usize, usize, usize, f64)],
    block_vars: Vec<Vec<u32>>,
    opt: &SolverOptions,
) -> Result<(Structure, LowerPattern), LsqError> {
    let mut s = Structure::new(problem.n_variables, &problem.fixed, dims, block_vars);
    if s.n_residuals >= u32::MAX as usize {
        return Err(LsqError::TooLarge {
            what: "residual rows",
            count: s.n_residuals,
        });
    }
    let n = s.n_free;
    let pattern = if n > 0 {
        let p0 = s.lower_pattern();
        let order = match opt.ordering {
            Ordering::Amd => amd_order(&p0),
            Ordering::Auto if n < Ordering::AUTO_NESTED_DISSECTION_FROM => amd_order(&p0),
            Ordering::Auto | Ordering::NestedDissection => nested_dissection_order(&p0, 0),
            Ordering::EliminateFirst { variables } => nested_dissection_order(&p0, variables),
        };
        let mut new_of_old = vec![0u32; n];
        for (new, &old) in order.iter().enumerate() {
            new_of_old[old as usize] = new as u32;
        }
        // The structure and the pattern are renamed independently, at the same time.
        let ((), pattern) = rayon::join(|| s.relabel(&new_of_old), || p0.permuted(&new_of_old));
        pattern
    } else {
        LowerPattern {
            col_ptr: vec![0],
            row_idx: Vec::new(),
        }
    };
    Ok((s, pattern))
}

/// The structure and pattern of this solve: the workspace's when they fit (with the
/// kept factor), otherwise ordered afresh.
pub(super) fn structure(
    problem: &Problem<'_>,
    dims: &FamilyDims,
    block_vars: Vec<Vec<u32>>,
    opt: &SolverOptions,
    workspace: Option<&mut Workspace>,
) -> Result<(Structure, LowerPattern, Option<super::step::KeptFactor>), LsqError> {
    let kept = workspace.and_then(|w| {
        w.take_matching(
            problem.n_variables,
            &problem.fixed,
            dims,
            &block_vars,
            opt.ordering,
            opt.parallel_factorization,
        )
    });
    Ok(match kept {
        Some(k) => (
            k.structure,
            k.pattern,
            Some(super::step::KeptFactor {
                factor: k.factor,
                fac_diag: k.fac_diag,
                fac_mu: k.fac_mu,
                pcg_gain: k.pcg_gain,
            }),
        ),
        None => {
            let (s, pattern) = ordered_structure(problem, dims, block_vars, opt)?;
            (s, pattern, None)
        }
    })
}

/// The factor's memory cap: the option, or what the machine has free.
pub(super) fn factor_cap(opt: &SolverOptions) -> FactorCap {
    match opt.max_factor_bytes {
        Some(b) => FactorCap::Option(b),
        None => crate::memory::available_bytes()
            .map_or(FactorCap::Option(u64::MAX), FactorCap::Available),
    }
}
