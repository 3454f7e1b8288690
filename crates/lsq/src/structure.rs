//! The fixed structure of a problem: which free variable (column) each block slot touches,
//! the column structure of J (which blocks touch a column) and the pattern of the lower
//! triangle of JᵀJ. Built once per solve; every per-iteration kernel (evaluation,
//! assembly, J·v, Jᵀ·v) reads it and none of them allocates per entry.
//!
//! Determinism: every floating-point sum is taken in an order fixed by this structure
//! (never by how rayon splits the work), so results are bit-for-bit identical for any
//! number of threads.

use rayon::prelude::*;

/// Marker for a slot whose variable is fixed (no column in the linear system).
pub(crate) const NONE: u32 = u32::MAX;

/// Columns per parallel work item; fixed so that chunked reductions do not depend on
/// the thread count.
pub(crate) const CHUNK: usize = 4096;

/// One family's place in the global residual and Jacobian buffers.
pub(crate) struct FamilyLayout {
    pub rows: usize,
    pub arity: usize,
    pub len: usize,
    pub sqrt_weight: f64,
    /// Column (compact free-variable index) of each slot, `len * arity`, or [`NONE`].
    pub cols: Vec<u32>,
    /// Per block, its slots in ascending column order (fixed slots last), `len * arity`:
    /// the slots a column's assembly needs (columns ≥ its own) are then one run.
    pub sorted_slots: Vec<u16>,
    /// Offset of the family's first residual row in the global residual vector.
    pub res_offset: usize,
    /// Offset of the family's first Jacobian entry in the global Jacobian buffer.
    pub jac_offset: usize,
}

/// One occurrence of a column in a block: (family, slot, block), and where the block's
/// slots with columns ≥ this one start in its `sorted_slots` (set by
/// [`Structure::relabel`], which the engine always calls before assembling).
#[derive(Clone, Copy, Default)]
pub(crate) struct Occ {
    pub fam: u32,
    pub slot: u16,
    pub rank: u16,
    pub block: u32,
}

pub(crate) struct Structure {
    pub n_free: usize,
    pub n_residuals: usize,
    pub n_jac: usize,
    pub families: Vec<FamilyLayout>,
    /// Column of each variable or NONE if fixed.
    pub col_of_var: Vec<u32>,
    /// Variable of each column.
    pub var_of_col: Vec<u32>,
    /// Column structure of J: occurrences of column c are `occ[occ_ptr[c]..occ_ptr[c+1]]`,
    /// in (family, block, slot) order.
    pub occ_ptr: Vec<usize>,
    pub occ: Vec<Occ>,
}

/// Lower triangle of JᵀJ in compressed-column form with sorted row indices; the first
/// entry of every column is its diagonal.
pub(crate) struct LowerPattern {
    pub col_ptr: Vec<u32>,
    pub row_idx: Vec<u32>,
}

impl LowerPattern {
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// The same symmetric pattern with rows and columns renamed (`new_of_old`, a
    /// permutation): entry (i, j) goes to column min, row max, rows sorted, so the
    /// diagonal stays first. Equal to rebuilding the pattern from the relabelled
    /// structure, without its per-column merge of block columns.
    pub fn permuted(&self, new_of_old: &[u32]) -> LowerPattern {
        let n = self.col_ptr.len() - 1;
        let mut col_ptr = vec![0u32; n + 1];
        for j in 0..n {
            let nj = new_of_old[j];
            for &i in &self.row_idx[self.col_ptr[j] as usize..self.col_ptr[j + 1] as usize] {
                col_ptr[new_of_old[i as usize].min(nj) as usize + 1] += 1;
            }
        }
        for c in 0..n {
            col_ptr[c + 1] += col_ptr[c];
        }
        let mut fill = col_ptr.clone();
        let mut row_idx = vec![0u32; self.nnz()];
        for j in 0..n {
            let nj = new_of_old[j];
            for &i in &self.row_idx[self.col_ptr[j] as usize..self.col_ptr[j + 1] as usize] {
                let ni = new_of_old[i as usize];
                let slot = &mut fill[ni.min(nj) as usize];
                row_idx[*slot as usize] = ni.max(nj);
                *slot += 1;
            }
        }
        // Sort each column's rows, in parallel over runs of columns.
        let mut pieces = Vec::with_capacity(n.div_ceil(CHUNK));
        let mut rest = &mut row_idx[..];
        for c0 in (0..n).step_by(CHUNK) {
            let c1 = (c0 + CHUNK).min(n);
            let (head, tail) = rest.split_at_mut((col_ptr[c1] - col_ptr[c0]) as usize);
            pieces.push((c0, c1, head));
            rest = tail;
        }
        pieces.into_par_iter().for_each(|(c0, c1, piece)| {
            let base = col_ptr[c0] as usize;
            for c in c0..c1 {
                piece[col_ptr[c] as usize - base..col_ptr[c + 1] as usize - base].sort_unstable();
            }
        });
        LowerPattern { col_ptr, row_idx }
    }
}

impl Structure {
    /// `block_vars[f]` holds the global variable indices of family `f`, `len * arity`.
    pub fn new(
        n_variables: usize,
        fixed: &[bool],
        dims: &[(usize, usize, usize, f64)],
        block_vars: Vec<Vec<u32>>,
    ) -> Self {
        let mut col_of_var = vec![NONE; n_variables];
        let mut var_of_col = Vec::new();
        for v in 0..n_variables {
            if !fixed.get(v).copied().unwrap_or(false) {
                col_of_var[v] = var_of_col.len() as u32;
                var_of_col.push(v as u32);
            }
        }
        let mut families = Vec::with_capacity(dims.len());
        let mut res_offset = 0;
        let mut jac_offset = 0;
        for (&(rows, arity, len, weight), vars) in dims.iter().zip(block_vars) {
            let mut cols = vars;
            for c in cols.iter_mut() {
                *c = col_of_var[*c as usize];
            }
            families.push(FamilyLayout {
                rows,
                arity,
                len,
                sqrt_weight: weight.sqrt(),
                cols,
                sorted_slots: Vec::new(),
                res_offset,
                jac_offset,
            });
            res_offset += rows * len;
            jac_offset += rows * arity * len;
        }
        let mut s = Structure {
            n_free: var_of_col.len(),
            n_residuals: res_offset,
            n_jac: jac_offset,
            families,
            col_of_var,
            var_of_col,
            occ_ptr: Vec::new(),
            occ: Vec::new(),
        };
        s.build_occurrences();
        s
    }

    fn build_occurrences(&mut self) {
        let n = self.n_free;
        let mut count = vec![0usize; n + 1];
        for fam in &self.families {
            if fam.rows == 0 {
                continue;
            }
            for &c in &fam.cols {
                if c != NONE {
                    count[c as usize + 1] += 1;
                }
            }
        }
        for c in 0..n {
            count[c + 1] += count[c];
        }
        let total = count[n];
        let mut fill = count.clone();
        let mut occ = vec![Occ::default(); total];
        for (f, fam) in self.families.iter().enumerate() {
            if fam.rows == 0 {
                continue;
            }
            for (e, &c) in fam.cols.iter().enumerate() {
                if c != NONE {
                    let p = &mut fill[c as usize];
                    occ[*p] = Occ {
                        fam: f as u32,
                        slot: (e % fam.arity) as u16,
                        // Set by `relabel`, which fixes the final columns.
                        rank: 0,
                        block: (e / fam.arity) as u32,
                    };
                    *p += 1;
                }
            }
        }
        self.occ_ptr = count;
        self.occ = occ;
    }

    /// Rename columns: column `c` becomes `new_of_old[c]` (a permutation). Each column's
    /// occurrence list moves with it, in the same (family, block, slot) order; the
    /// blocks' sorted slots and the occurrences' ranks are set for the new columns.
    pub fn relabel(&mut self, new_of_old: &[u32]) {
        let n = self.n_free;
        let remap = |c: &mut u32| {
            if *c != NONE {
                *c = new_of_old[*c as usize];
            }
        };
        for fam in &mut self.families {
            fam.cols.par_iter_mut().for_each(remap);
            let arity = fam.arity;
            let mut sorted = vec![0u16; fam.cols.len()];
            if arity > 0 {
                sorted
                    .par_chunks_mut(arity)
                    .zip(fam.cols.par_chunks(arity))
                    .for_each(|(order, cols)| {
                        for (k, o) in order.iter_mut().enumerate() {
                            *o = k as u16;
                        }
                        // NONE is u32::MAX, so fixed slots sort last.
                        order.sort_unstable_by_key(|&k| (cols[k as usize], k));
                    });
            }
            fam.sorted_slots = sorted;
        }
        self.col_of_var.par_iter_mut().for_each(remap);
        let mut var_of_col = vec![0u32; n];
        for (v, &c) in self.col_of_var.iter().enumerate() {
            if c != NONE {
                var_of_col[c as usize] = v as u32;
            }
        }
        self.var_of_col = var_of_col;
        let mut old_of_new = vec![0u32; n];
        for (old, &new) in new_of_old.iter().enumerate() {
            old_of_new[new as usize] = old as u32;
        }
        let (old_ptr, old_occ) = (&self.occ_ptr, &self.occ);
        let mut ptr = vec![0usize; n + 1];
        for c in 0..n {
            let o = old_of_new[c] as usize;
            ptr[c + 1] = ptr[c] + (old_ptr[o + 1] - old_ptr[o]);
        }
        let mut occ = vec![Occ::default(); old_occ.len()];
        // Chunks of CHUNK new columns, each filled by one task.
        let mut pieces = Vec::with_capacity(n.div_ceil(CHUNK));
        let mut rest = &mut occ[..];
        for c0 in (0..n).step_by(CHUNK) {
            let c1 = (c0 + CHUNK).min(n);
            let (head, tail) = rest.split_at_mut(ptr[c1] - ptr[c0]);
            pieces.push((c0, c1, head));
            rest = tail;
        }
        let families = &self.families;
        pieces.into_par_iter().for_each(|(c0, c1, piece)| {
            let base = ptr[c0];
            for c in c0..c1 {
                let o = old_of_new[c] as usize;
                let dst = &mut piece[ptr[c] - base..ptr[c + 1] - base];
                dst.copy_from_slice(&old_occ[old_ptr[o]..old_ptr[o + 1]]);
                for e in dst.iter_mut() {
                    let fam = &families[e.fam as usize];
                    let (b, arity) = (e.block as usize, fam.arity);
                    let cols = &fam.cols[b * arity..(b + 1) * arity];
                    let order = &fam.sorted_slots[b * arity..(b + 1) * arity];
                    // The first slot whose column is ≥ c (c itself or an equal one).
                    e.rank = order.partition_point(|&k| cols[k as usize] < c as u32) as u16;
                }
            }
        });
        self.occ_ptr = ptr;
        self.occ = occ;
    }

    /// Pattern of the lower triangle of JᵀJ (plus every diagonal entry).
    pub fn lower_pattern(&self) -> LowerPattern {
        let n = self.n_free;
        let chunks: Vec<(Vec<u32>, Vec<u32>)> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|ch| {
                let c0 = ch * CHUNK;
                let c1 = (c0 + CHUNK).min(n);
                let mut counts = Vec::with_capacity(c1 - c0);
                let mut rows = Vec::new();
                let mut col = Vec::new();
                for j in c0..c1 {
                    col.clear();
                    col.push(j as u32);
                    for o in &self.occ[self.occ_ptr[j]..self.occ_ptr[j + 1]] {
                        let fam = &self.families[o.fam as usize];
                        let b = o.block as usize;
                        for &c in &fam.cols[b * fam.arity..(b + 1) * fam.arity] {
                            if c != NONE && c as usize > j {
                                col.push(c);
                            }
                        }
                    }
                    col[1..].sort_unstable();
                    col.dedup();
                    counts.push(col.len() as u32);
                    rows.extend_from_slice(&col);
                }
                (counts, rows)
            })
            .collect();
        let total: usize = chunks.iter().map(|c| c.1.len()).sum();
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::with_capacity(total);
        col_ptr.push(0u32);
        let mut acc = 0u32;
        for (counts, rows) in chunks {
            for k in counts {
                acc += k;
                col_ptr.push(acc);
            }
            row_idx.extend_from_slice(&rows);
        }
        LowerPattern { col_ptr, row_idx }
    }
}

/// Deterministic parallel sum of `f(i)` over `0..n`: fixed chunks, partial sums added in
/// chunk order.
pub(crate) fn det_sum(n: usize, f: impl Fn(usize) -> f64 + Sync) -> f64 {
    let parts: Vec<f64> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|ch| {
            let mut s = 0.0;
            for i in ch * CHUNK..((ch + 1) * CHUNK).min(n) {
                s += f(i);
            }
            s
        })
        .collect();
    parts.iter().sum()
}

/// Deterministic parallel max of `f(i)` (max is order independent, but keep the shape).
pub(crate) fn det_max(n: usize, f: impl Fn(usize) -> f64 + Sync) -> f64 {
    (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|ch| {
            let mut s = 0.0f64;
            for i in ch * CHUNK..((ch + 1) * CHUNK).min(n) {
                s = s.max(f(i));
            }
            s
        })
        .reduce(|| 0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Blocks on a k × k grid of 2-unknown nodes: one per grid edge (4 slots) and one
    /// per cell (8 slots), a few nodes fixed; more columns than one CHUNK.
    fn grid_structure(k: usize) -> Structure {
        let node = |i: usize, j: usize| (i * k + j) as u32;
        let vars = |nodes: &[u32]| -> Vec<u32> {
            nodes.iter().flat_map(|&v| [2 * v, 2 * v + 1]).collect()
        };
        let (mut edges, mut cells) = (Vec::new(), Vec::new());
        for i in 0..k {
            for j in 0..k {
                if j + 1 < k {
                    edges.extend(vars(&[node(i, j), node(i, j + 1)]));
                }
                if i + 1 < k {
                    edges.extend(vars(&[node(i, j), node(i + 1, j)]));
                }
                if i + 1 < k && j + 1 < k {
                    let c = [
                        node(i, j),
                        node(i, j + 1),
                        node(i + 1, j),
                        node(i + 1, j + 1),
                    ];
                    cells.extend(vars(&c));
                }
            }
        }
        let n_var = 2 * k * k;
        let fixed: Vec<bool> = (0..n_var).map(|v| v % 97 == 5).collect();
        let dims = [(1, 4, edges.len() / 4, 1.0), (2, 8, cells.len() / 8, 0.5)];
        Structure::new(n_var, &fixed, &dims, vec![edges, cells])
    }

    #[test]
    fn permuted_pattern_equals_the_pattern_of_the_relabelled_structure() {
        let mut s = grid_structure(70);
        let n = s.n_free;
        assert!(n > CHUNK);
        let p0 = s.lower_pattern();
        // A scrambled permutation (multiplicative, n and the step coprime).
        let step = (1..)
            .map(|k| 7919 * k + 1)
            .find(|&m| gcd(m, n) == 1)
            .unwrap();
        let new_of_old: Vec<u32> = (0..n).map(|c| ((c * step) % n) as u32).collect();
        let permuted = p0.permuted(&new_of_old);
        s.relabel(&new_of_old);
        let rebuilt = s.lower_pattern();
        assert_eq!(permuted.col_ptr, rebuilt.col_ptr);
        assert_eq!(permuted.row_idx, rebuilt.row_idx);
        // Diagonal first in every column (faer and the assembly rely on it).
        for c in 0..n {
            assert_eq!(permuted.row_idx[permuted.col_ptr[c] as usize], c as u32);
        }
    }

    fn gcd(a: usize, b: usize) -> usize {
        if b == 0 { a } else { gcd(b, a % b) }
    }
}
