//! Numeric supernodal Cholesky on faer's symbolic structure, parallel over the
//! elimination tree.
//!
//! faer's own supernodal LLᵀ is left-looking and sequential; on two cores it leaves
//! half the machine idle during the numeric factorization, which is most of a
//! Gauss-Newton solve. This module computes the same factor (same value layout, so
//! faer's triangular solves read it) with the same left-looking scheme, but runs
//! independent subtrees of the supernodal elimination tree at the same time and splits
//! the large separator supernodes at the top of the tree into column panels.
//!
//! Determinism: every entry of the factor is computed by one fixed sequence of
//! operations (descendants in ascending order; panels and row chunks cut by the
//! structure alone), whatever the number of threads or the order in which tasks run.
//! Threads only decide *when* a supernode is computed, never *how*.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{LltParams, LltRegularization};
use faer::reborrow::{Reborrow, ReborrowMut};
use faer::sparse::linalg::cholesky::supernodal::SymbolicSupernodalCholesky;
use faer::{Accum, MatMut, MatRef, Par, Spec};
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering as AtomicOrdering};

/// Defines a kernel twice, for the baseline target and for AVX2 + FMA, and calls the
/// latter when the CPU has them (checked per call: one cached flag). The portable build
/// targets SSE2, which leaves these loops at two lanes; the dense kernels (gemm) already
/// choose their instructions at run time. Rust never fuses a multiply and an add on its
/// own, so both versions do the same operations in the same order: the same bits.
macro_rules! with_avx2 {
    ($(#[$m:meta])* fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block) => {
        $(#[$m])*
        fn $name($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            fn portable($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2,fma")]
                unsafe fn avx2($($arg: $ty),*) $(-> $ret)? {
                    portable($($arg),*)
                }
                if !portable_only()
                    && std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
                {
                    // SAFETY: the CPU has the features `avx2` was compiled for.
                    return unsafe { avx2($($arg),*) };
                }
            }
            portable($($arg),*)
        }
    };
}

/// Tests set this to run the portable kernels on an AVX2 machine (and compare bits).
#[cfg(test)]
static PORTABLE_ONLY: AtomicBool = AtomicBool::new(false);

#[inline]
fn portable_only() -> bool {
    #[cfg(test)]
    return PORTABLE_ONLY.load(AtomicOrdering::Relaxed);
    #[cfg(not(test))]
    false
}

const NONE: u32 = u32::MAX;
/// Flag of a forward-solve destination that is a row of x (else a buffer position).
const OWN: u32 = 1 << 31;
/// Columns per panel of a large supernode: updates and the assembly of A are done
/// per panel, in parallel; a panel's temporary product is at most rows × PANEL.
const PANEL: usize = 64;
/// Rows per chunk of the triangular solve that finishes a large supernode.
const ROW_CHUNK: usize = 256;
/// Below this many multiply-adds an update is done with plain loops (a dense-kernel
/// call costs more than the work).
const SMALL_UPDATE: usize = 2048;
/// Supernodes with at most this many columns are factored by plain column loops: for
/// the many small supernodes at the leaves, the dense kernels' set-up dominates.
const SMALL_SUPERNODE: usize = 16;

/// The factor's structure plus the schedule of the parallel numeric factorization.
pub(crate) struct SupernodalPlan {
    n: usize,
    begin: Vec<usize>,
    pat_ptr: Vec<usize>,
    val_ptr: Vec<usize>,
    row_idx: Vec<u32>,
    /// Supernodes d < s whose pattern has a row in s's columns, ascending, per s.
    desc_ptr: Vec<usize>,
    desc: Vec<u32>,
    /// For each (s, d) pair of `desc`: where d's rows in s's columns start in d's
    /// pattern, and how many there are.
    desc_first: Vec<u32>,
    desc_count: Vec<u32>,
    /// Tasks: either a whole small subtree (supernodes ascending) or one supernode.
    task_ptr: Vec<usize>,
    task_nodes: Vec<u32>,
    /// Whether a task is a single large supernode (split into panels).
    task_single: Vec<bool>,
    /// Task that depends on this one (NONE for roots of the forest).
    task_parent: Vec<u32>,
    /// Number of tasks each task waits for.
    task_deps: Vec<u32>,
    /// Where the forward solve sends each pattern entry's update (parallel to
    /// `row_idx`): `OWN | row` for a row of the entry's own task (subtracted from x in
    /// place), else the position in the task's contribution buffer. Precomputed so the
    /// solve does no search per entry.
    scatter_to: Vec<u32>,
    /// The same for each contribution-buffer entry, folded into the parent task
    /// (parallel to the buffers, `out_ptr`).
    fold_to: Vec<u32>,
    /// Offsets of each task's contribution buffer in the forward solve: one entry per
    /// pattern row of the task's top supernode (every row outside the task that any of
    /// its supernodes touches is one of them).
    out_ptr: Vec<usize>,
    /// Tasks that depend on each task (for the backward solve, which runs top-down).
    task_children_ptr: Vec<usize>,
    task_children: Vec<u32>,
}

/// The children of every node of a forest given by parent links (NONE for roots), in
/// compressed form: node v's children, ascending, are `children[ptr[v]..ptr[v + 1]]`.
fn children_of(parent: &[u32]) -> (Vec<usize>, Vec<u32>) {
    let n = parent.len();
    let mut ptr = vec![0usize; n + 1];
    for &p in parent {
        if p != NONE {
            ptr[p as usize + 1] += 1;
        }
    }
    for v in 0..n {
        ptr[v + 1] += ptr[v];
    }
    let mut children = vec![0u32; ptr[n]];
    let mut fill = ptr.clone();
    for (v, &p) in parent.iter().enumerate() {
        if p != NONE {
            children[fill[p as usize]] = v as u32;
            fill[p as usize] += 1;
        }
    }
    (ptr, children)
}

/// A non-positive pivot: the matrix is not (numerically) positive definite.
#[derive(Debug)]
pub(crate) struct NotPositive;

/// The factor values, shared between tasks. Each supernode's block is written by its
/// own task only and read by the tasks of its ancestors only after it is complete
/// (ordered by the dependency counters), so the blocks never alias mutably.
struct Shared {
    ptr: *mut f64,
    len: usize,
}
// SAFETY: see the struct comment; access goes through `block`/`block_mut`, whose callers
// uphold the one-writer, read-after-completion discipline.
unsafe impl Sync for Shared {}
unsafe impl Send for Shared {}

impl Shared {
    /// SAFETY: the range must be a completed block nobody writes concurrently.
    unsafe fn block(&self, from: usize, to: usize) -> &[f64] {
        debug_assert!(from <= to && to <= self.len);
        unsafe { std::slice::from_raw_parts(self.ptr.add(from), to - from) }
    }
    /// SAFETY: entry i must be final (nobody writes it concurrently).
    unsafe fn get(&self, i: usize) -> f64 {
        debug_assert!(i < self.len);
        unsafe { self.ptr.add(i).read() }
    }
    /// SAFETY: entry i must belong to the calling task alone.
    unsafe fn sub(&self, i: usize, v: f64) {
        debug_assert!(i < self.len);
        unsafe { *self.ptr.add(i) -= v }
    }
    /// SAFETY: the range must belong to the calling task alone.
    #[allow(clippy::mut_from_ref)]
    unsafe fn block_mut(&self, from: usize, to: usize) -> &mut [f64] {
        debug_assert!(from <= to && to <= self.len);
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(from), to - from) }
    }
}

/// Lower triangle of A in compressed columns (sorted rows, diagonal first).
pub(crate) struct LowerRef<'a> {
    pub col_ptr: &'a [u32],
    pub row_idx: &'a [u32],
    pub values: &'a [f64],
}

impl SupernodalPlan {
    pub fn new(sym: &SymbolicSupernodalCholesky<u32>) -> Self {
        let ns = sym.n_supernodes();
        let n = sym.nrows();
        let mut begin: Vec<usize> = sym.supernode_begin().iter().map(|&b| b as usize).collect();
        begin.push(sym.supernode_end().last().map_or(0, |&e| e as usize));
        let pat_ptr: Vec<usize> = sym
            .col_ptr_for_row_idx()
            .iter()
            .map(|&b| b as usize)
            .collect();
        let val_ptr: Vec<usize> = sym.col_ptr_for_val().iter().map(|&b| b as usize).collect();
        let row_idx: Vec<u32> = sym.row_idx().to_vec();
        let mut super_of = vec![0u32; n];
        for s in 0..ns {
            for c in begin[s]..begin[s + 1] {
                super_of[c] = s as u32;
            }
        }
        // Descendant lists (transpose of the supernode-level row structure).
        let mut count = vec![0usize; ns + 1];
        let mut parent = vec![NONE; ns];
        for d in 0..ns {
            let pat = &row_idx[pat_ptr[d]..pat_ptr[d + 1]];
            let mut last = NONE;
            for &r in pat {
                let s = super_of[r as usize];
                if s != last {
                    count[s as usize + 1] += 1;
                    last = s;
                }
            }
            if let Some(&r) = pat.first() {
                parent[d] = super_of[r as usize];
            }
        }
        for s in 0..ns {
            count[s + 1] += count[s];
        }
        let desc_ptr = count.clone();
        let mut fill = count;
        let mut desc = vec![0u32; desc_ptr[ns]];
        let mut desc_first = vec![0u32; desc_ptr[ns]];
        let mut desc_count = vec![0u32; desc_ptr[ns]];
        for d in 0..ns {
            let mut last = NONE;
            for (k, &r) in row_idx[pat_ptr[d]..pat_ptr[d + 1]].iter().enumerate() {
                let s = super_of[r as usize];
                if s != last {
                    desc[fill[s as usize]] = d as u32;
                    desc_first[fill[s as usize]] = k as u32;
                    fill[s as usize] += 1;
                    last = s;
                }
                desc_count[fill[s as usize] - 1] += 1;
            }
        }

        // Work per supernode (multiply-adds of its columns) and per subtree.
        let mut work = vec![0.0f64; ns];
        for s in 0..ns {
            let c = (begin[s + 1] - begin[s]) as f64;
            let p = (pat_ptr[s + 1] - pat_ptr[s]) as f64;
            // Σ_k (c − k + p)² over the supernode's columns, in closed form.
            work[s] = c * (c + 1.0) * (2.0 * c + 1.0) / 6.0 + p * c * (c + 1.0) + p * p * c;
        }
        let mut subtree = work.clone();
        for s in 0..ns {
            if parent[s] != NONE {
                subtree[parent[s] as usize] += subtree[s];
            }
        }
        let total: f64 = work.iter().sum();
        // Subtrees below this much work are one sequential task; enough of them that
        // two (or a few) threads stay busy until the top of the tree.
        let grain = (total / 256.0).max(1e5);
        let (children_ptr, children) = children_of(&parent);
        // A supernode heads a group when its subtree is small and its parent's is not
        // (or it is a root); supernodes above the groups are single tasks.
        let small = |s: usize| subtree[s] <= grain;
        let mut task_of = vec![NONE; ns];
        let mut task_ptr = vec![0usize];
        let mut task_nodes: Vec<u32> = Vec::with_capacity(ns);
        let mut task_single = Vec::new();
        let mut stack = Vec::new();
        for s in 0..ns {
            let head = small(s) && (parent[s] == NONE || !small(parent[s] as usize));
            let single = !small(s);
            if head {
                let t = task_single.len() as u32;
                let start = task_nodes.len();
                stack.push(s as u32);
                while let Some(v) = stack.pop() {
                    task_nodes.push(v);
                    task_of[v as usize] = t;
                    stack.extend_from_slice(
                        &children[children_ptr[v as usize]..children_ptr[v as usize + 1]],
                    );
                }
                task_nodes[start..].sort_unstable();
                task_ptr.push(task_nodes.len());
                task_single.push(false);
            } else if single {
                let t = task_single.len() as u32;
                task_nodes.push(s as u32);
                task_of[s] = t;
                task_ptr.push(task_nodes.len());
                task_single.push(true);
            }
        }
        let nt = task_single.len();
        let mut task_parent = vec![NONE; nt];
        let mut task_deps = vec![0u32; nt];
        for t in 0..nt {
            // The task's top supernode is its largest index.
            let top = task_nodes[task_ptr[t + 1] - 1] as usize;
            if parent[top] != NONE {
                let pt = task_of[parent[top] as usize];
                task_parent[t] = pt;
                task_deps[pt as usize] += 1;
            }
        }
        let (task_children_ptr, task_children) = children_of(&task_parent);
        let task_of_col: Vec<u32> = super_of.iter().map(|&s| task_of[s as usize]).collect();
        drop(super_of);
        let mut out_ptr = vec![0usize; nt + 1];
        for t in 0..nt {
            let top = task_nodes[task_ptr[t + 1] - 1] as usize;
            out_ptr[t + 1] = out_ptr[t] + (pat_ptr[top + 1] - pat_ptr[top]);
        }
        assert!(n < OWN as usize, "more than 2^31 unknowns");
        // Every row a task's supernodes touch outside the task is in its top supernode's
        // pattern (the task is a subtree): `destinations` finds it there.
        let destinations = |t: usize, rows: &[u32], to: &mut Vec<u32>| {
            let top = task_nodes[task_ptr[t + 1] - 1] as usize;
            let out_pat = &row_idx[pat_ptr[top]..pat_ptr[top + 1]];
            let mut from = 0usize;
            for &r in rows {
                if task_of_col[r as usize] as usize == t {
                    to.push(OWN | r);
                } else {
                    from += out_pat[from..].partition_point(|&x| x < r);
                    debug_assert_eq!(out_pat.get(from), Some(&r));
                    to.push(from as u32);
                }
            }
        };
        let mut scatter_to = Vec::with_capacity(row_idx.len());
        for s in 0..ns {
            let rows = &row_idx[pat_ptr[s]..pat_ptr[s + 1]];
            destinations(task_of[s] as usize, rows, &mut scatter_to);
        }
        let mut fold_to = Vec::with_capacity(out_ptr[nt]);
        for t in 0..nt {
            let top = task_nodes[task_ptr[t + 1] - 1] as usize;
            let rows = &row_idx[pat_ptr[top]..pat_ptr[top + 1]];
            match task_parent[t] {
                // A root's top supernode has an empty pattern: nothing leaves it.
                NONE => debug_assert!(rows.is_empty()),
                up => destinations(up as usize, rows, &mut fold_to),
            }
        }
        drop(task_of_col);
        SupernodalPlan {
            scatter_to,
            fold_to,
            out_ptr,
            task_children_ptr,
            task_children,
            n,
            begin,
            pat_ptr,
            val_ptr,
            row_idx,
            desc_ptr,
            desc,
            desc_first,
            desc_count,
            task_ptr,
            task_nodes,
            task_single,
            task_parent,
            task_deps,
        }
    }

    /// Factorize A (lower triangle, same pattern as the symbolic analysis) into
    /// `values` (faer's supernodal layout).
    pub fn factorize(&self, a: &LowerRef<'_>, values: &mut [f64]) -> Result<(), NotPositive> {
        assert_eq!(values.len(), *self.val_ptr.last().unwrap_or(&0));
        let shared = Shared {
            ptr: values.as_mut_ptr(),
            len: values.len(),
        };
        let pending: Vec<AtomicU32> = self.task_deps.iter().map(|&d| AtomicU32::new(d)).collect();
        let failed = AtomicBool::new(false);
        let ready: Vec<u32> = (0..self.task_single.len() as u32)
            .filter(|&t| self.task_deps[t as usize] == 0)
            .collect();
        let ctx = Ctx {
            plan: self,
            a,
            shared: &shared,
            pending: &pending,
            failed: &failed,
        };
        rayon::scope(|sc| {
            for &t in &ready {
                let ctx = &ctx;
                sc.spawn(move |sc| ctx.run_task(t, sc));
            }
        });
        if failed.load(AtomicOrdering::Relaxed) {
            Err(NotPositive)
        } else {
            Ok(())
        }
    }
}

impl SupernodalPlan {
    /// Overwrite `x` with A⁻¹x for the factor in `values`: the forward solve runs
    /// bottom-up over the task tree (right-looking: each supernode, once solved, streams
    /// its columns once and scatters the product), the backward solve top-down (each
    /// reads its ancestors); independent subtrees run on different threads, and every
    /// entry is computed in one fixed order.
    pub fn solve_in_place(&self, values: &[f64], x: &mut [f64]) {
        assert_eq!(x.len(), self.n);
        let xs = Shared {
            ptr: x.as_mut_ptr(),
            len: x.len(),
        };
        let nt = self.task_single.len();
        // Forward: L y = b.
        let pending: Vec<AtomicU32> = self.task_deps.iter().map(|&d| AtomicU32::new(d)).collect();
        let mut out = vec![0.0f64; self.out_ptr[nt]];
        let outs = Shared {
            ptr: out.as_mut_ptr(),
            len: out.len(),
        };
        rayon::scope(|sc| {
            for t in 0..nt {
                if self.task_deps[t] == 0 {
                    let (xs, outs, pending) = (&xs, &outs, &pending);
                    sc.spawn(move |sc| self.forward_task(t, values, xs, outs, pending, sc));
                }
            }
        });
        drop(out);
        // Backward: Lᵀ x = y.
        rayon::scope(|sc| {
            for t in 0..nt {
                if self.task_parent[t] == NONE {
                    let xs = &xs;
                    sc.spawn(move |sc| self.backward_task(t, values, xs, sc));
                }
            }
        });
    }

    /// Forward solve of task t. Rows of the task's own supernodes are updated in place;
    /// updates of rows outside the task go to its contribution buffer (indexed like the
    /// top supernode's pattern), which the parent task folds in, in child order, before
    /// its own supernodes: so no two threads ever write one entry, and each entry sums
    /// its terms in the same order whatever the schedule.
    fn forward_task<'s>(
        &'s self,
        t: usize,
        values: &'s [f64],
        xs: &'s Shared,
        outs: &'s Shared,
        pending: &'s [AtomicU32],
        sc: &rayon::Scope<'s>,
    ) {
        // SAFETY: task t's buffer is written by task t only; its children's buffers are
        // complete (they finished before t was spawned) and read here only.
        let out = unsafe { outs.block_mut(self.out_ptr[t], self.out_ptr[t + 1]) };
        out.fill(0.0);
        // Subtracts the updates `vals` at their precomputed destinations: own rows in x,
        // the others in the buffer.
        let scatter = |to: &[u32], vals: &[f64], out: &mut [f64]| {
            for (&d, &v) in to.iter().zip(vals) {
                if d & OWN != 0 {
                    // SAFETY: row d & !OWN belongs to a supernode of this task.
                    unsafe { xs.sub((d & !OWN) as usize, v) };
                } else {
                    out[d as usize] += v;
                }
            }
        };
        for &c in &self.task_children[self.task_children_ptr[t]..self.task_children_ptr[t + 1]] {
            let c = c as usize;
            let (b0, b1) = (self.out_ptr[c], self.out_ptr[c + 1]);
            // SAFETY: see above.
            let cbuf = unsafe { outs.block(b0, b1) };
            scatter(&self.fold_to[b0..b1], cbuf, out);
        }
        let mut prod: Vec<f64> = Vec::new();
        for &s in &self.task_nodes[self.task_ptr[t]..self.task_ptr[t + 1]] {
            let s = s as usize;
            let (s0, s1, pat, ls) = self.supernode_view(s, values);
            let (nc, nr) = (s1 - s0, s1 - s0 + pat.len());
            // SAFETY: x[s0..s1] belongs to supernode s, all its updates are in.
            let xs_s = unsafe { xs.block_mut(s0, s1) };
            for j in 0..nc {
                let v = xs_s[j] / ls[j * nr + j];
                xs_s[j] = v;
                for i in j + 1..nc {
                    xs_s[i] -= ls[j * nr + i] * v;
                }
            }
            prod.clear();
            prod.resize(pat.len(), 0.0);
            below_diagonal_product(ls, nc, nr, xs_s, &mut prod);
            scatter(
                &self.scatter_to[self.pat_ptr[s]..self.pat_ptr[s + 1]],
                &prod,
                out,
            );
        }
        let up = self.task_parent[t];
        if up != NONE && pending[up as usize].fetch_sub(1, AtomicOrdering::AcqRel) == 1 {
            sc.spawn(move |sc| self.forward_task(up as usize, values, xs, outs, pending, sc));
        }
    }

    /// Supernode s's columns [s0, s1), its pattern rows and its block of the factor
    /// (column-major, s1 − s0 + pattern rows tall).
    fn supernode_view<'v>(
        &'v self,
        s: usize,
        values: &'v [f64],
    ) -> (usize, usize, &'v [u32], &'v [f64]) {
        (
            self.begin[s],
            self.begin[s + 1],
            &self.row_idx[self.pat_ptr[s]..self.pat_ptr[s + 1]],
            &values[self.val_ptr[s]..self.val_ptr[s + 1]],
        )
    }

    fn backward_task<'s>(
        &'s self,
        t: usize,
        values: &'s [f64],
        xs: &'s Shared,
        sc: &rayon::Scope<'s>,
    ) {
        let (mut gathered, mut tmp) = (Vec::new(), Vec::new());
        for &s in self.task_nodes[self.task_ptr[t]..self.task_ptr[t + 1]]
            .iter()
            .rev()
        {
            let s = s as usize;
            let (s0, s1, pat, ls) = self.supernode_view(s, values);
            let (nc, nr) = (s1 - s0, s1 - s0 + pat.len());
            // SAFETY (reads below): the pattern rows belong to ancestors, which are
            // final; x[s0..s1] belongs to s. Other entries may be written concurrently,
            // so single entries are read, never a slice over all of x.
            let get = |i: usize| unsafe { xs.get(i) };
            // The ancestors' entries, gathered once: every column's dot product then
            // reads two contiguous slices.
            gathered.clear();
            gathered.extend(pat.iter().map(|&r| get(r as usize)));
            tmp.clear();
            tmp.extend(
                (0..nc).map(|j| get(s0 + j) - dot(&ls[j * nr + nc..(j + 1) * nr], &gathered)),
            );
            for j in (0..nc).rev() {
                let v = tmp[j] - dot(&ls[j * nr + j + 1..j * nr + nc], &tmp[j + 1..]);
                tmp[j] = v / ls[j * nr + j];
            }
            // SAFETY: x[s0..s1] belongs to supernode s.
            let xs_s = unsafe { xs.block_mut(s0, s1) };
            xs_s.copy_from_slice(&tmp);
        }
        for &c in &self.task_children[self.task_children_ptr[t]..self.task_children_ptr[t + 1]] {
            sc.spawn(move |sc| self.backward_task(c as usize, values, xs, sc));
        }
    }
}

struct Ctx<'a> {
    plan: &'a SupernodalPlan,
    a: &'a LowerRef<'a>,
    shared: &'a Shared,
    pending: &'a [AtomicU32],
    failed: &'a AtomicBool,
}

thread_local! {
    static ROW_MAP: std::cell::RefCell<Vec<u32>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Where the rows of a supernode's block are: columns by offset, pattern rows through
/// a global→local map (small tasks) or a binary search (large ones, whose panels run
/// on several threads).
enum Locate<'m> {
    Map(&'m [u32]),
    Search,
}

impl<'a> Ctx<'a> {
    fn run_task<'s>(&'s self, t: u32, sc: &rayon::Scope<'s>) {
        let p = self.plan;
        let t = t as usize;
        if !self.failed.load(AtomicOrdering::Relaxed) {
            let nodes = &p.task_nodes[p.task_ptr[t]..p.task_ptr[t + 1]];
            let ok = if p.task_single[t] {
                self.supernode(nodes[0] as usize, true)
            } else {
                ROW_MAP.with(|m| {
                    let mut m = m.borrow_mut();
                    if m.len() < p.n {
                        m.resize(p.n, NONE);
                    }
                    nodes
                        .iter()
                        .all(|&s| self.supernode_mapped(s as usize, &mut m))
                })
            };
            if !ok {
                self.failed.store(true, AtomicOrdering::Relaxed);
            }
        }
        let up = p.task_parent[t];
        if up != NONE && self.pending[up as usize].fetch_sub(1, AtomicOrdering::AcqRel) == 1 {
            sc.spawn(move |sc| self.run_task(up, sc));
        }
    }

    fn supernode_mapped(&self, s: usize, map: &mut [u32]) -> bool {
        self.with_row_map(s, map, |loc| self.supernode_with(s, false, loc))
    }

    /// Runs `f` with `map` holding the local row of every pattern row of supernode s
    /// (reset to NONE afterwards, so the map can serve the next supernode).
    fn with_row_map<R>(&self, s: usize, map: &mut [u32], f: impl FnOnce(&Locate<'_>) -> R) -> R {
        let p = self.plan;
        let nc = p.begin[s + 1] - p.begin[s];
        let pat = &p.row_idx[p.pat_ptr[s]..p.pat_ptr[s + 1]];
        for (i, &r) in pat.iter().enumerate() {
            map[r as usize] = (nc + i) as u32;
        }
        let out = f(&Locate::Map(map));
        for &r in pat {
            map[r as usize] = NONE;
        }
        out
    }

    fn supernode(&self, s: usize, parallel: bool) -> bool {
        self.supernode_with(s, parallel, &Locate::Search)
    }

    /// Assemble, update from descendants, factor the diagonal block and solve for the
    /// rows below it: supernode `s` complete.
    fn supernode_with(&self, s: usize, parallel: bool, loc: &Locate<'_>) -> bool {
        let p = self.plan;
        let (s0, s1) = (p.begin[s], p.begin[s + 1]);
        let nc = s1 - s0;
        let pat = &p.row_idx[p.pat_ptr[s]..p.pat_ptr[s + 1]];
        let nr = nc + pat.len();
        // SAFETY: supernode s's block belongs to this task.
        let block = unsafe { self.shared.block_mut(p.val_ptr[s], p.val_ptr[s + 1]) };
        debug_assert_eq!(block.len(), nr * nc);
        let panel_width = if parallel { PANEL } else { nc.max(1) };
        let do_panel = |lo: usize, cols: &mut [f64]| {
            let hi = (lo + panel_width).min(nc);
            self.panel(s, lo, hi, cols, nr, loc);
        };
        if parallel && nc > PANEL {
            use rayon::prelude::*;
            block
                .par_chunks_mut(PANEL * nr)
                .enumerate()
                .for_each(|(k, cols)| do_panel(k * PANEL, cols));
        } else {
            do_panel(0, block);
        }
        if nc <= SMALL_SUPERNODE {
            return factor_small(block, nr, nc);
        }
        // Diagonal block and the rows below it.
        let ls = MatMut::from_column_major_slice_mut(block, nr, nc);
        let (mut top, bot) = ls.split_at_row_mut(nc);
        let req = faer::linalg::cholesky::llt::factor::cholesky_in_place_scratch::<f64>(
            nc,
            Par::Seq,
            Spec::<LltParams, f64>::default(),
        );
        let mut mem = MemBuffer::new(req);
        if faer::linalg::cholesky::llt::factor::cholesky_in_place(
            top.rb_mut(),
            LltRegularization::default(),
            Par::Seq,
            MemStack::new(&mut mem),
            Spec::<LltParams, f64>::default(),
        )
        .is_err()
        {
            return false;
        }
        let top = top.rb();
        if parallel && bot.nrows() > ROW_CHUNK {
            use rayon::prelude::*;
            bot.par_row_chunks_mut(ROW_CHUNK).for_each(|chunk| {
                faer::linalg::triangular_solve::solve_lower_triangular_in_place(
                    top,
                    chunk.transpose_mut(),
                    Par::Seq,
                );
            });
        } else {
            faer::linalg::triangular_solve::solve_lower_triangular_in_place(
                top,
                bot.transpose_mut(),
                Par::Seq,
            );
        }
        true
    }

    /// Columns [lo, hi) of supernode s (their storage `cols`, column-major with `nr`
    /// rows): A's entries, then every descendant's update, in ascending order.
    fn panel(&self, s: usize, lo: usize, hi: usize, cols: &mut [f64], nr: usize, loc: &Locate<'_>) {
        if let Locate::Search = loc {
            // A panel of a large supernode: a thread-local row map costs one pass over
            // the pattern, and saves a binary search per row of every update (13 % of
            // the numeric time at 16k unknowns). Panels never nest, so the map is free
            // unless this thread is inside a group task's map (then search instead).
            let n = self.plan.n;
            let mapped = ROW_MAP.with(|m| {
                let Ok(mut m) = m.try_borrow_mut() else {
                    return false;
                };
                if m.len() < n {
                    m.resize(n, NONE);
                }
                self.with_row_map(s, &mut m, |loc| {
                    self.panel_located(s, lo, hi, cols, nr, loc)
                });
                true
            });
            if mapped {
                return;
            }
        }
        self.panel_located(s, lo, hi, cols, nr, loc);
    }

    fn panel_located(
        &self,
        s: usize,
        lo: usize,
        hi: usize,
        cols: &mut [f64],
        nr: usize,
        loc: &Locate<'_>,
    ) {
        let p = self.plan;
        let (s0, s1) = (p.begin[s], p.begin[s + 1]);
        let nc = s1 - s0;
        let pat = &p.row_idx[p.pat_ptr[s]..p.pat_ptr[s + 1]];
        let local = |r: usize| -> usize {
            if r < s1 {
                r - s0
            } else {
                match loc {
                    Locate::Map(m) => m[r] as usize,
                    Locate::Search => nc + pat.partition_point(|&x| (x as usize) < r),
                }
            }
        };
        cols.fill(0.0);
        let a = self.a;
        for j in s0 + lo..s0 + hi {
            let cj = (j - s0 - lo) * nr;
            let (b, e) = (a.col_ptr[j] as usize, a.col_ptr[j + 1] as usize);
            for k in b..e {
                let i = a.row_idx[k] as usize;
                // Pattern rows of A past the diagonal block are found by search: they
                // are few (A is much sparser than L).
                cols[cj + local(i)] += a.values[k];
            }
        }
        let (c_lo, c_hi) = ((s0 + lo) as u32, (s0 + hi) as u32);
        let mut rloc: Vec<u32> = Vec::new();
        let mut runs: Vec<(usize, usize)> = Vec::new();
        let mut tmp: Vec<f64> = Vec::new();
        let whole = lo == 0 && hi == nc;
        for k in p.desc_ptr[s]..p.desc_ptr[s + 1] {
            let d = p.desc[k] as usize;
            let dpat = &p.row_idx[p.pat_ptr[d]..p.pat_ptr[d + 1]];
            let (first, c) = if whole {
                (p.desc_first[k] as usize, p.desc_count[k] as usize)
            } else {
                let (f0, n0) = (p.desc_first[k] as usize, p.desc_count[k] as usize);
                let range = &dpat[f0..f0 + n0];
                let a = range.partition_point(|&x| x < c_lo);
                let b = range.partition_point(|&x| x < c_hi);
                (f0 + a, b - a)
            };
            if c == 0 {
                continue;
            }
            let rows = &dpat[first..];
            let m = rows.len();
            let dnc = p.begin[d + 1] - p.begin[d];
            let dnr = dnc + dpat.len();
            // SAFETY: d is a descendant of s, so its task completed before this one.
            let ld = unsafe { self.shared.block(p.val_ptr[d], p.val_ptr[d + 1]) };
            rloc.clear();
            match loc {
                Locate::Map(_) => rloc.extend(rows.iter().map(|&r| local(r as usize) as u32)),
                Locate::Search => {
                    // Rows ascend: continue each search where the previous one ended.
                    let mut from = 0usize;
                    for &r in rows {
                        if (r as usize) < s1 {
                            rloc.push(r - s0 as u32);
                        } else {
                            from += pat[from..].partition_point(|&x| x < r);
                            rloc.push((nc + from) as u32);
                        }
                    }
                }
            }
            let r0 = dnc + first;
            // Runs of consecutive target rows (vertex blocks give runs of 3 or more):
            // the scatters below subtract whole slices, without a lookup per entry.
            runs.clear();
            let mut a = 0;
            while a < m {
                let mut b = a + 1;
                while b < m && rloc[b] == rloc[b - 1] + 1 {
                    b += 1;
                }
                runs.push((a, b));
                a = b;
            }
            let scatter = |cols: &mut [f64], j: usize, src: &[f64]| {
                // Rows j.. of column j; src[i] is row i's update.
                subtract_runs(cols, (rloc[j] as usize - lo) * nr, &runs, &rloc, j, src);
            };
            if m * c * dnc <= SMALL_UPDATE {
                // Column j of the update: Σ_k L[rows, k] · L[row_j, k], rows ≥ row_j.
                tmp.clear();
                tmp.resize(m, 0.0);
                for j in 0..c {
                    small_update_column(&mut tmp[j..m], ld, dnr, dnc, r0 + j);
                    // tmp[i] (i ≥ j) is row i's update.
                    scatter(cols, j, &tmp);
                }
            } else {
                tmp.clear();
                tmp.resize(m * c, 0.0);
                let ldm = MatRef::from_column_major_slice_with_stride(ld, dnr, dnc, dnr);
                let lhs = ldm.subrows(r0, m);
                let rhs = ldm.subrows(r0, c).transpose();
                let mut t = MatMut::from_column_major_slice_mut(&mut tmp, m, c);
                faer::linalg::matmul::matmul(t.rb_mut(), Accum::Replace, lhs, rhs, 1.0, Par::Seq);
                for j in 0..c {
                    scatter(cols, j, &tmp[j * m..(j + 1) * m]);
                }
            }
        }
    }
}

with_avx2! {
/// Σ aᵢbᵢ over the common length with four independent partial sums: a single running
/// sum waits one add latency per entry, which made the backward solve latency-bound.
/// The summation order is fixed by the lengths alone (deterministic).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 4];
    let (ac, bc) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ar, br) = (ac.remainder(), bc.remainder());
    for (x, y) in ac.zip(bc) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    let mut tail = 0.0;
    for (x, y) in ar.iter().zip(br) {
        tail += x * y;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}
}

with_avx2! {
/// prod += L₂₁ x for a supernode block (nr rows, nc columns, column-major, the first nc
/// rows the diagonal block): four columns per pass, so `prod` is loaded and stored a
/// quarter as often.
fn below_diagonal_product(ls: &[f64], nc: usize, nr: usize, x: &[f64], prod: &mut [f64]) {
    let np = nr - nc;
    let prod = &mut prod[..np];
    let col = |j: usize| &ls[j * nr + nc..j * nr + nc + np];
    let mut j = 0;
    while j + 4 <= nc {
        let (c0, c1, c2, c3) = (col(j), col(j + 1), col(j + 2), col(j + 3));
        let (x0, x1, x2, x3) = (x[j], x[j + 1], x[j + 2], x[j + 3]);
        for i in 0..np {
            prod[i] += (c0[i] * x0 + c1[i] * x1) + (c2[i] * x2 + c3[i] * x3);
        }
        j += 4;
    }
    while j < nc {
        let (c, xj) = (col(j), x[j]);
        for i in 0..np {
            prod[i] += c[i] * xj;
        }
        j += 1;
    }
}
}

with_avx2! {
/// Cholesky of a narrow supernode in place: the column-major block `nr × nc` holds the
/// diagonal block on top and the pattern rows below; both are finished in one sweep
/// (right-looking by columns, each column update a contiguous axpy).
fn factor_small(block: &mut [f64], nr: usize, nc: usize) -> bool {
    for j in 0..nc {
        let (done, rest) = block.split_at_mut((j + 1) * nr);
        let col = &mut done[j * nr..];
        let d = col[j];
        if d.is_nan() || d <= 0.0 || d.is_infinite() {
            return false;
        }
        let d = d.sqrt();
        let inv = 1.0 / d;
        col[j] = d;
        for x in &mut col[j + 1..] {
            *x *= inv;
        }
        let col = &done[j * nr..];
        for k in j + 1..nc {
            let b = col[k];
            let dst = &mut rest[(k - j - 1) * nr..(k - j) * nr];
            for (x, &y) in dst[k..].iter_mut().zip(&col[k..]) {
                *x -= y * b;
            }
        }
    }
    true
}
}

with_avx2! {
    /// acc = Σ_k L[r.., k] · L[r, k] over the dnc columns of a descendant block (column
    /// r's part of a small update), rows r.. of each column contiguous.
    fn small_update_column(acc: &mut [f64], ld: &[f64], dnr: usize, dnc: usize, r: usize) {
        let m = acc.len();
        acc.fill(0.0);
        for k in 0..dnc {
            let colk = &ld[k * dnr + r..k * dnr + r + m];
            let b = colk[0];
            for (x, &y) in acc.iter_mut().zip(colk) {
                *x += y * b;
            }
        }
    }
}

with_avx2! {
    /// cols[dst + rloc[i]] −= src[i] for the rows i ≥ j, by runs of consecutive target
    /// rows (`runs`: half-open ranges of i).
    fn subtract_runs(
        cols: &mut [f64],
        dst: usize,
        runs: &[(usize, usize)],
        rloc: &[u32],
        j: usize,
        src: &[f64],
    ) {
        for &(a, b) in runs.iter().filter(|r| r.1 > j) {
            let a = a.max(j);
            let t = dst + rloc[a] as usize;
            for (x, &y) in cols[t..t + (b - a)].iter_mut().zip(&src[a..b]) {
                *x -= y;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::linear::{Factor, nested_dissection_order};
    use crate::structure::LowerPattern;

    /// A mesh-shaped SPD matrix: a k×k grid of nodes with `b` unknowns each, coupled to
    /// the 8 grid neighbours (a stencil like JᵀJ of an edge-based energy), random
    /// off-diagonal values and a dominant diagonal; rows/columns in ND order.
    fn grid_matrix(k: usize, b: usize, seed: u64) -> (LowerPattern, Vec<f64>) {
        let n = k * k * b;
        let mut state = seed;
        let mut rnd = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let node = |i: usize, j: usize| i * k + j;
        let mut cols: Vec<Vec<u32>> = vec![Vec::new(); n];
        for i in 0..k {
            for j in 0..k {
                for (di, dj) in [(0i64, 0i64), (0, 1), (1, -1), (1, 0), (1, 1)] {
                    let (ii, jj) = (i as i64 + di, j as i64 + dj);
                    if ii < 0 || jj < 0 || ii >= k as i64 || jj >= k as i64 {
                        continue;
                    }
                    let (u, v) = (node(i, j), node(ii as usize, jj as usize));
                    for p in 0..b {
                        for q in 0..b {
                            let (r, c) = (v * b + q, u * b + p);
                            let (r, c) = if r >= c { (r, c) } else { (c, r) };
                            cols[c].push(r as u32);
                        }
                    }
                }
            }
        }
        let mut pattern = LowerPattern {
            col_ptr: vec![0],
            row_idx: Vec::new(),
        };
        for c in cols.iter_mut() {
            c.sort_unstable();
            c.dedup();
            pattern.row_idx.extend_from_slice(c);
            pattern.col_ptr.push(pattern.row_idx.len() as u32);
        }
        // Reorder by nested dissection, as the engine does.
        let order = nested_dissection_order(&pattern, 0);
        let mut new_of_old = vec![0u32; n];
        for (new, &old) in order.iter().enumerate() {
            new_of_old[old as usize] = new as u32;
        }
        let mut cols2: Vec<Vec<(u32, f64)>> = vec![Vec::new(); n];
        let mut diag = vec![1.0; n];
        for c in 0..n {
            for &r in &pattern.row_idx[pattern.col_ptr[c] as usize..pattern.col_ptr[c + 1] as usize]
            {
                if r as usize == c {
                    continue;
                }
                let v = rnd();
                diag[c] += v.abs();
                diag[r as usize] += v.abs();
                let (nr, nc) = (new_of_old[r as usize], new_of_old[c]);
                let (nr, nc) = if nr >= nc { (nr, nc) } else { (nc, nr) };
                cols2[nc as usize].push((nr, v));
            }
        }
        for c in 0..n {
            cols2[new_of_old[c] as usize].push((new_of_old[c], diag[c]));
        }
        let mut p = LowerPattern {
            col_ptr: vec![0],
            row_idx: Vec::new(),
        };
        let mut vals = Vec::new();
        for c in cols2.iter_mut() {
            c.sort_unstable_by_key(|e| e.0);
            for &(r, v) in c.iter() {
                p.row_idx.push(r);
                vals.push(v);
            }
            p.col_ptr.push(p.row_idx.len() as u32);
        }
        (p, vals)
    }

    fn solve(f: &mut Factor, n: usize) -> Vec<f64> {
        let mut x: Vec<f64> = (0..n).map(|i| ((i * 7919) % 101) as f64 - 50.0).collect();
        f.solve_in_place(&mut x);
        x
    }

    /// The tree-parallel factor equals faer's sequential one up to summation order:
    /// both solve the same system to within a few ulps times the condition number
    /// (diagonally dominant here, so small), and the factor values agree to 1e-12.
    #[test]
    fn tree_parallel_factor_matches_faer() {
        for (k, b) in [(6, 2), (40, 3), (70, 2)] {
            let (p, vals) = grid_matrix(k, b, 7 + k as u64);
            let n = p.col_ptr.len() - 1;
            let mut ours = Factor::new(&p, true, u64::MAX).unwrap();
            let mut theirs = Factor::new(&p, false, u64::MAX).unwrap();
            ours.factorize(&p, &vals).unwrap();
            theirs.factorize(&p, &vals).unwrap();
            let (xa, xb) = (solve(&mut ours, n), solve(&mut theirs, n));
            let scale = xb.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let diff = xa
                .iter()
                .zip(&xb)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            assert!(
                diff <= 1e-12 * scale,
                "k={k} b={b}: solutions differ by {diff:e}"
            );
            let vd = ours
                .values()
                .iter()
                .zip(&theirs.values())
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs() / (1.0 + b.abs())));
            assert!(vd <= 1e-12, "k={k} b={b}: factor values differ by {vd:e}");
        }
    }

    /// The AVX2 and the portable kernels do the same operations in the same order.
    #[test]
    fn avx2_and_portable_kernels_give_the_same_bits() {
        let (p, vals) = grid_matrix(40, 3, 5);
        let n = p.col_ptr.len() - 1;
        let run = |portable: bool| {
            super::PORTABLE_ONLY.store(portable, super::AtomicOrdering::Relaxed);
            let mut f = Factor::new(&p, true, u64::MAX).unwrap();
            f.factorize(&p, &vals).unwrap();
            let x = solve(&mut f, n);
            super::PORTABLE_ONLY.store(false, super::AtomicOrdering::Relaxed);
            (f.values(), x)
        };
        let (va, xa) = run(false);
        let (vb, xb) = run(true);
        assert!(va.iter().zip(&vb).all(|(a, b)| a.to_bits() == b.to_bits()));
        assert!(xa.iter().zip(&xb).all(|(a, b)| a.to_bits() == b.to_bits()));
    }

    /// Bit-for-bit the same factor on 1 and on 2 threads.
    #[test]
    fn tree_parallel_factor_is_thread_count_independent() {
        let (p, vals) = grid_matrix(60, 3, 3);
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut f = Factor::new(&p, true, u64::MAX).unwrap();
                f.factorize(&p, &vals).unwrap();
                f.values()
            })
        };
        let (a, b) = (run(1), run(2));
        assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
    }

    /// An indefinite matrix is reported, not factored into garbage.
    #[test]
    fn indefinite_matrix_is_rejected() {
        let (p, mut vals) = grid_matrix(30, 2, 5);
        // Make one diagonal entry deep in the order strongly negative.
        let j = (p.col_ptr.len() - 1) / 2;
        vals[p.col_ptr[j] as usize] = -100.0;
        let mut f = Factor::new(&p, true, u64::MAX).unwrap();
        assert!(f.factorize(&p, &vals).is_err());
        assert!(!f.valid);
    }
}
