//! Parallel, deterministic per-iteration kernels: evaluation into the residual / Jacobian
//! buffers, JᵀJ + Jᵀr assembly, and the products J·v and Jᵀ·t used by PCG.
//!
//! Residual rows and Jacobian rows are stored already scaled by sqrt(weight).

use crate::family::ResidualFamily;
use crate::structure::{LowerPattern, NONE, Structure};

/// Columns per task of the column-wise kernels (assembly, Jᵀ·t). Each column is summed
/// on its own, so the bits do not depend on it; small enough that a 10k-column problem
/// still splits evenly over the threads (4096 left 3 tasks for 2 threads at 16k).
const COLUMNS_PER_TASK: usize = 512;
use rayon::prelude::*;

/// Blocks per rayon task at least: blocks are tiny, the scheduling overhead is not.
const MIN_BLOCKS: usize = 512;

pub(crate) type Families<'p, 'a> = &'p [(Box<dyn ResidualFamily + 'a>, f64)];

/// Evaluate every block at `x` into `r` (and `jac` if given), weighted.
pub(crate) fn evaluate(
    fams: Families,
    s: &Structure,
    x: &[f64],
    r: &mut [f64],
    mut jac: Option<&mut [f64]>,
) {
    for ((family, _), lay) in fams.iter().zip(&s.families) {
        if lay.rows == 0 || lay.len == 0 {
            continue;
        }
        let (rows, arity, sw) = (lay.rows, lay.arity, lay.sqrt_weight);
        let rf = &mut r[lay.res_offset..lay.res_offset + rows * lay.len];
        let family: &dyn ResidualFamily = family.as_ref();
        match jac.as_deref_mut() {
            Some(jac) if arity > 0 => {
                let jf = &mut jac[lay.jac_offset..lay.jac_offset + rows * arity * lay.len];
                rf.par_chunks_mut(rows)
                    .zip(jf.par_chunks_mut(rows * arity))
                    .enumerate()
                    .with_min_len(MIN_BLOCKS)
                    .for_each(|(b, (rb, jb))| {
                        family.evaluate(b, x, rb, Some(jb));
                        if sw != 1.0 {
                            rb.iter_mut().for_each(|v| *v *= sw);
                            jb.iter_mut().for_each(|v| *v *= sw);
                        }
                    });
            }
            _ => {
                rf.par_chunks_mut(rows)
                    .enumerate()
                    .with_min_len(MIN_BLOCKS)
                    .for_each(|(b, rb)| {
                        family.evaluate(b, x, rb, None);
                        if sw != 1.0 {
                            rb.iter_mut().for_each(|v| *v *= sw);
                        }
                    });
            }
        }
    }
}

/// Split `vals` into the pieces belonging to each COLUMNS_PER_TASK columns.
fn split_by_columns<'v>(p: &LowerPattern, mut vals: &'v mut [f64]) -> Vec<&'v mut [f64]> {
    let n = p.col_ptr.len() - 1;
    let mut out = Vec::with_capacity(n.div_ceil(COLUMNS_PER_TASK));
    let mut c0 = 0;
    while c0 < n {
        let c1 = (c0 + COLUMNS_PER_TASK).min(n);
        let len = (p.col_ptr[c1] - p.col_ptr[c0]) as usize;
        let (head, tail) = vals.split_at_mut(len);
        out.push(head);
        vals = tail;
        c0 = c1;
    }
    out
}

thread_local! {
    /// Row → position-in-column map, one per worker thread, sized to the problem.
    static POS: std::cell::RefCell<Vec<u32>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Lower triangle of JᵀJ into `h` (pattern `p`) and Jᵀr into `g`. Each column is summed
/// in the fixed order of its occurrence list.
pub(crate) fn assemble(
    s: &Structure,
    p: &LowerPattern,
    jac: &[f64],
    r: &[f64],
    h: &mut [f64],
    g: &mut [f64],
) {
    let n = s.n_free;
    let pieces = split_by_columns(p, h);
    pieces
        .into_par_iter()
        .zip(g.par_chunks_mut(COLUMNS_PER_TASK))
        .enumerate()
        .for_each(|(ch, (hv, gv))| {
            POS.with_borrow_mut(|map| {
                if map.len() < n {
                    map.resize(n, 0);
                }
                let c0 = ch * COLUMNS_PER_TASK;
                let c1 = (c0 + COLUMNS_PER_TASK).min(n);
                let base = p.col_ptr[c0] as usize;
                let mut pos: Vec<(u32, u32)> = Vec::new();
                for j in c0..c1 {
                    let (lo, hi) = (p.col_ptr[j] as usize, p.col_ptr[j + 1] as usize);
                    // Only entries of column j's own pattern are read back below, so
                    // stale values from earlier columns never matter.
                    for (q, &i) in p.row_idx[lo..hi].iter().enumerate() {
                        map[i as usize] = q as u32;
                    }
                    let col = &mut hv[lo - base..hi - base];
                    col.fill(0.0);
                    let mut gj = 0.0;
                    for o in &s.occ[s.occ_ptr[j]..s.occ_ptr[j + 1]] {
                        let fam = &s.families[o.fam as usize];
                        let (rows, arity, b, k) =
                            (fam.rows, fam.arity, o.block as usize, o.slot as usize);
                        let cols = &fam.cols[b * arity..(b + 1) * arity];
                        // The block's slots with columns ≥ j, ascending (fixed ones,
                        // NONE, sort last): one run, no test per slot on the pattern.
                        let order = &fam.sorted_slots[b * arity..(b + 1) * arity];
                        pos.clear();
                        for &l in &order[o.rank as usize..] {
                            let c = cols[l as usize];
                            if c == NONE {
                                break;
                            }
                            pos.push((l as u32, map[c as usize]));
                        }
                        let jb = fam.jac_offset + b * rows * arity;
                        let rb = fam.res_offset + b * rows;
                        for row in 0..rows {
                            let jr = &jac[jb + row * arity..jb + (row + 1) * arity];
                            let a = jr[k];
                            gj += a * r[rb + row];
                            for &(l, q) in &pos {
                                col[q as usize] += a * jr[l as usize];
                            }
                        }
                    }
                    gv[j - c0] = gj;
                }
            })
        });
}

/// t = J v (t has one entry per residual row).
pub(crate) fn jv(s: &Structure, jac: &[f64], v: &[f64], t: &mut [f64]) {
    for lay in &s.families {
        if lay.rows == 0 || lay.len == 0 {
            continue;
        }
        let (rows, arity) = (lay.rows, lay.arity);
        let tf = &mut t[lay.res_offset..lay.res_offset + rows * lay.len];
        tf.par_chunks_mut(rows)
            .enumerate()
            .with_min_len(MIN_BLOCKS)
            .for_each(|(b, tb)| {
                let cols = &lay.cols[b * arity..(b + 1) * arity];
                let jb = lay.jac_offset + b * rows * arity;
                for (row, out) in tb.iter_mut().enumerate() {
                    let jr = &jac[jb + row * arity..jb + (row + 1) * arity];
                    let mut acc = 0.0;
                    for (l, &c) in cols.iter().enumerate() {
                        if c != NONE {
                            acc += jr[l] * v[c as usize];
                        }
                    }
                    *out = acc;
                }
            });
    }
}

/// y = Jᵀ t.
pub(crate) fn jtv(s: &Structure, jac: &[f64], t: &[f64], y: &mut [f64]) {
    y.par_chunks_mut(COLUMNS_PER_TASK)
        .enumerate()
        .for_each(|(ch, yv)| {
            for (jj, out) in yv.iter_mut().enumerate() {
                let j = ch * COLUMNS_PER_TASK + jj;
                let mut acc = 0.0;
                for o in &s.occ[s.occ_ptr[j]..s.occ_ptr[j + 1]] {
                    let fam = &s.families[o.fam as usize];
                    let (rows, arity, b, k) =
                        (fam.rows, fam.arity, o.block as usize, o.slot as usize);
                    let jb = fam.jac_offset + b * rows * arity;
                    let rb = fam.res_offset + b * rows;
                    for row in 0..rows {
                        acc += jac[jb + row * arity + k] * t[rb + row];
                    }
                }
                *out = acc;
            }
        });
}
