//! Fill-reducing orderings and the sparse Cholesky factor (faer).
//!
//! The columns are relabelled by the ordering *before* JᵀJ is ever assembled, so the
//! matrix handed to faer is already in elimination order: faer gets
//! `SymmetricOrdering::Identity` and never makes its own permuted copy of the matrix
//! (at a million unknowns that copy alone would cost a few hundred MB per factorization).

use crate::structure::LowerPattern;
use crate::supernodal::{LowerRef, SupernodalPlan};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LltRef, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::sparse::linalg::{SupernodalThreshold, amd};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

/// Approximate minimum degree on the pattern (faer). Returns new→old.
pub(crate) fn amd_order(p: &LowerPattern) -> Vec<u32> {
    let n = p.col_ptr.len() - 1;
    let mut fwd = vec![0u32; n];
    let mut inv = vec![0u32; n];
    if n == 0 {
        return fwd;
    }
    let a = SymbolicSparseColMatRef::new_checked(n, n, &p.col_ptr, None, &p.row_idx);
    let req = amd::order_maybe_unsorted_scratch::<u32>(n, p.nnz());
    let mut mem = MemBuffer::new(req);
    match amd::order_maybe_unsorted(
        &mut fwd,
        &mut inv,
        a,
        amd::Control::default(),
        MemStack::new(&mut mem),
    ) {
        Ok(_) => fwd,
        // AMD only fails on index overflow; the identity is a valid (if poor) ordering.
        Err(_) => (0..n as u32).collect(),
    }
}

/// Nested dissection (METIS_NodeND) on the compressed variable graph. Variables whose
/// JᵀJ column patterns are identical (all unknowns of one mesh vertex) are merged into
/// one graph node; the returned order (new→old) keeps each such group consecutive, so
/// faer's supernodes follow the vertex blocks. Falls back to AMD if METIS fails.
///
/// With `first > 0`, the groups of unknowns below `first` go first if no two of them
/// are coupled (an independent set, e.g. points that only meet per-polygon unknowns):
/// eliminating them costs one small dense block each and couples their neighbours
/// pairwise, and nested dissection then orders the rest on that reduced graph (the
/// Schur complement's pattern). METIS on the whole graph cannot see that these
/// eliminations are nearly free and puts many of them in separators. If they are
/// coupled, `first` is ignored.
pub(crate) fn nested_dissection_order(p: &LowerPattern, first: usize) -> Vec<u32> {
    let n = p.col_ptr.len() - 1;
    if n <= 1 {
        return (0..n as u32).collect();
    }
    // Order-independent hash of each column's full (symmetric) pattern, self included.
    let mix = cpmesh_rng::SplitMix64::mix;
    let mut h1 = vec![0u64; n];
    let mut h2 = vec![0u64; n];
    let mut deg = vec![0u32; n];
    for j in 0..n {
        for &i in &p.row_idx[p.col_ptr[j] as usize..p.col_ptr[j + 1] as usize] {
            let i = i as usize;
            let (a, b) = (mix(i as u64), mix(j as u64));
            h1[j] = h1[j].wrapping_add(a);
            h2[j] ^= a.rotate_left(17);
            deg[j] += 1;
            if i != j {
                h1[i] = h1[i].wrapping_add(b);
                h2[i] ^= b.rotate_left(17);
                deg[i] += 1;
            }
        }
    }
    let mut by_key: Vec<u32> = (0..n as u32).collect();
    by_key.sort_unstable_by_key(|&v| (deg[v as usize], h1[v as usize], h2[v as usize], v));
    drop(deg);
    // group[v]: supernode id; groups numbered by their smallest member for determinism.
    let mut rep_of = vec![0u32; n];
    let mut k = 0;
    while k < by_key.len() {
        let v0 = by_key[k] as usize;
        let mut e = k + 1;
        while e < by_key.len() && {
            let v = by_key[e] as usize;
            h1[v] == h1[v0] && h2[v] == h2[v0]
        } {
            e += 1;
        }
        // by_key is sorted by index inside equal keys, so by_key[k] is the smallest member.
        for &v in &by_key[k..e] {
            rep_of[v as usize] = v0 as u32;
        }
        k = e;
    }
    drop((h1, h2, by_key));
    let mut group_of_rep = vec![u32::MAX; n];
    let mut members: Vec<Vec<u32>> = Vec::new();
    for v in 0..n {
        let r = rep_of[v] as usize;
        if group_of_rep[r] == u32::MAX {
            group_of_rep[r] = members.len() as u32;
            members.push(Vec::new());
        }
        members[group_of_rep[r] as usize].push(v as u32);
    }
    let ng = members.len();
    // Compressed graph: an edge between two groups appears exactly once as a lower entry
    // (i, j) between their representatives.
    let is_rep = |v: usize| rep_of[v] as usize == v;
    let mut gdeg = vec![0 as metis_sys::idx_t; ng + 1];
    for j in 0..n {
        if !is_rep(j) {
            continue;
        }
        for &i in &p.row_idx[p.col_ptr[j] as usize + 1..p.col_ptr[j + 1] as usize] {
            if is_rep(i as usize) {
                gdeg[group_of_rep[j] as usize + 1] += 1;
                gdeg[group_of_rep[i as usize] as usize + 1] += 1;
            }
        }
    }
    for g in 0..ng {
        gdeg[g + 1] += gdeg[g];
    }
    let xadj = gdeg.clone();
    let mut adjncy = vec![0 as metis_sys::idx_t; gdeg[ng] as usize];
    for j in 0..n {
        if !is_rep(j) {
            continue;
        }
        for &i in &p.row_idx[p.col_ptr[j] as usize + 1..p.col_ptr[j + 1] as usize] {
            if is_rep(i as usize) {
                let (gj, gi) = (group_of_rep[j] as usize, group_of_rep[i as usize] as usize);
                adjncy[gdeg[gj] as usize] = gi as metis_sys::idx_t;
                gdeg[gj] += 1;
                adjncy[gdeg[gi] as usize] = gj as metis_sys::idx_t;
                gdeg[gi] += 1;
            }
        }
    }
    drop((rep_of, group_of_rep, gdeg));
    let vwgt: Vec<Idx> = members.iter().map(|m| m.len() as Idx).collect();
    if first > 0
        && let Some((head, rest, reduced)) = eliminate_first(&xadj, &adjncy, &members, first)
    {
        let rest_wgt: Vec<Idx> = rest.iter().map(|&g| vwgt[g as usize]).collect();
        let mut order: Vec<u32> = head
            .iter()
            .flat_map(|&g| members[g as usize].iter().copied())
            .collect();
        let perm = ordered_graph(reduced.0, reduced.1, rest_wgt);
        let Some(perm) = perm else {
            return amd_order(p);
        };
        for &k in &perm {
            order.extend_from_slice(&members[rest[k as usize] as usize]);
        }
        return order;
    }
    let Some(perm) = ordered_graph(xadj, adjncy, vwgt) else {
        return amd_order(p);
    };
    // METIS: row i of the permuted matrix is row perm[i] of the original (new→old).
    let mut order = Vec::with_capacity(n);
    for &g in &perm {
        order.extend_from_slice(&members[g as usize]);
    }
    order
}

/// The groups to eliminate first (all members below `first`, pairwise uncoupled), the
/// other groups, and the reduced graph on the others (CSR over their positions in the
/// second list): their own edges plus, per eliminated group, a clique on its
/// neighbours. None when no group qualifies or two such groups are coupled.
#[allow(clippy::type_complexity)]
fn eliminate_first(
    xadj: &[Idx],
    adjncy: &[Idx],
    members: &[Vec<u32>],
    first: usize,
) -> Option<(Vec<u32>, Vec<u32>, (Vec<Idx>, Vec<Idx>))> {
    let ng = members.len();
    let is_head: Vec<bool> = members
        .iter()
        .map(|m| m.iter().all(|&v| (v as usize) < first))
        .collect();
    let neighbours = |g: usize| &adjncy[xadj[g] as usize..xadj[g + 1] as usize];
    let mut head = Vec::new();
    let mut rest = Vec::new();
    let mut at = vec![u32::MAX; ng];
    for g in 0..ng {
        if is_head[g] {
            if neighbours(g).iter().any(|&h| is_head[h as usize]) {
                return None;
            }
            head.push(g as u32);
        } else {
            at[g] = rest.len() as u32;
            rest.push(g as u32);
        }
    }
    if head.is_empty() {
        return None;
    }
    let mut adj: Vec<Vec<Idx>> = rest
        .iter()
        .map(|&g| {
            neighbours(g as usize)
                .iter()
                .filter(|&&h| !is_head[h as usize])
                .map(|&h| at[h as usize] as Idx)
                .collect()
        })
        .collect();
    for &g in &head {
        let nb = neighbours(g as usize);
        for &a in nb {
            for &b in nb {
                if a != b {
                    adj[at[a as usize] as usize].push(at[b as usize] as Idx);
                }
            }
        }
    }
    let mut xadj2 = Vec::with_capacity(rest.len() + 1);
    let mut adjncy2 = Vec::new();
    xadj2.push(0 as Idx);
    for mut list in adj {
        list.sort_unstable();
        list.dedup();
        adjncy2.extend_from_slice(&list);
        xadj2.push(adjncy2.len() as Idx);
    }
    Some((head, rest, (xadj2, adjncy2)))
}

/// Without per-thread random state, METIS calls from concurrent solves must take turns
/// (see `c_rand`).
static METIS_LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Nested dissection of a compressed graph (new→old), None if METIS fails.
fn ordered_graph(xadj: Vec<Idx>, adjncy: Vec<Idx>, vwgt: Vec<Idx>) -> Option<Vec<Idx>> {
    let levels = parallel_split_levels();
    let _turn =
        (!c_rand::serves_metis()).then(|| METIS_LOCK.lock().unwrap_or_else(|e| e.into_inner()));
    dissect(xadj, adjncy, vwgt, levels)
}

type Idx = metis_sys::idx_t;

/// Vertex graphs below this many nodes are ordered by one METIS call: splitting them
/// saves less than a thread hand-off costs.
const SPLIT_FROM: usize = 4096;

/// Nested dissection of a graph (CSR, 0-based, symmetric, no self loops), new→old.
/// With `levels > 0` the top separator comes from METIS_ComputeVertexSeparator and the
/// two sides are dissected at the same time, each by its own METIS call (about 85 % of
/// METIS_NodeND's time is below the top separator; measured on f_cp and f_bp patches of
/// 100k–1M unknowns, the factor's flops stay within 1 % of one METIS_NodeND call).
/// Separator vertices go last, as in METIS_NodeND. The result depends on the graph
/// alone, not on the thread count or on timing (see `c_rand`).
fn dissect(xadj: Vec<Idx>, adjncy: Vec<Idx>, vwgt: Vec<Idx>, levels: u32) -> Option<Vec<Idx>> {
    let ng = vwgt.len();
    if levels == 0 || ng < SPLIT_FROM {
        return metis_node_nd(xadj, adjncy, vwgt);
    }
    let part = metis_vertex_separator(&xadj, &adjncy, &vwgt)?;
    let (side0, side1) = (
        subgraph(&xadj, &adjncy, &vwgt, &part, 0),
        subgraph(&xadj, &adjncy, &vwgt, &part, 1),
    );
    drop((xadj, adjncy, vwgt));
    let order_side = |(sx, sa, sw, ids): (Vec<Idx>, Vec<Idx>, Vec<Idx>, Vec<Idx>)| {
        dissect(sx, sa, sw, levels - 1)
            .map(|p| p.iter().map(|&k| ids[k as usize]).collect::<Vec<_>>())
    };
    let (p0, p1) = rayon::join(|| order_side(side0), || order_side(side1));
    let mut perm = p0?;
    perm.extend(p1?);
    perm.extend((0..ng as Idx).filter(|&g| part[g as usize] == 2));
    Some(perm)
}

/// How many levels of separators to split in parallel: one more than the threads need
/// (two sides are rarely equal work; four pieces on two threads even out better:
/// measured at 1M f_cp unknowns, −0.2 s of 2.8 s, same flops), and none when concurrent
/// METIS calls would not be reproducible.
fn parallel_split_levels() -> u32 {
    let threads = rayon::current_num_threads();
    if threads < 2 || !c_rand::serves_metis() {
        return 0;
    }
    threads.next_power_of_two().trailing_zeros() + 1
}

/// METIS's default options, 0-based numbering.
fn metis_options() -> [Idx; metis_sys::METIS_NOPTIONS as usize] {
    let mut options = [0 as Idx; metis_sys::METIS_NOPTIONS as usize];
    // SAFETY: options has the METIS_NOPTIONS entries the call fills.
    unsafe { metis_sys::METIS_SetDefaultOptions(options.as_mut_ptr()) };
    options[metis_sys::moptions_et_METIS_OPTION_NUMBERING as usize] = 0;
    options
}

/// METIS_NodeND: new→old.
fn metis_node_nd(mut xadj: Vec<Idx>, mut adjncy: Vec<Idx>, mut vwgt: Vec<Idx>) -> Option<Vec<Idx>> {
    let ng = vwgt.len();
    if ng == 0 {
        return Some(Vec::new());
    }
    let mut nvtxs = ng as Idx;
    let mut options = metis_options();
    let mut perm = vec![0 as Idx; ng];
    let mut iperm = vec![0 as Idx; ng];
    // SAFETY: all arrays have the sizes METIS_NodeND documents (xadj: nvtxs+1, adjncy:
    // xadj[nvtxs], vwgt/perm/iperm: nvtxs, options: METIS_NOPTIONS) and outlive the call;
    // the graph is symmetric without self loops, 0-based (METIS_OPTION_NUMBERING = 0).
    let status = unsafe {
        metis_sys::METIS_NodeND(
            &mut nvtxs,
            xadj.as_mut_ptr(),
            adjncy.as_mut_ptr(),
            vwgt.as_mut_ptr(),
            options.as_mut_ptr(),
            perm.as_mut_ptr(),
            iperm.as_mut_ptr(),
        )
    };
    (status == metis_sys::rstatus_et_METIS_OK as std::os::raw::c_int).then_some(perm)
}

/// METIS_ComputeVertexSeparator: per vertex 0 or 1 (its side) or 2 (the separator).
fn metis_vertex_separator(xadj: &[Idx], adjncy: &[Idx], vwgt: &[Idx]) -> Option<Vec<Idx>> {
    let ng = vwgt.len();
    // METIS may reorder adjacency lists in place; the caller's graph stays as it was.
    let (mut xadj, mut adjncy, mut vwgt) = (xadj.to_vec(), adjncy.to_vec(), vwgt.to_vec());
    let mut nvtxs = ng as Idx;
    let mut options = metis_options();
    let mut sepsize: Idx = 0;
    let mut part = vec![0 as Idx; ng];
    // SAFETY: as in `metis_node_nd`; part has nvtxs entries.
    let status = unsafe {
        metis_sys::METIS_ComputeVertexSeparator(
            &mut nvtxs,
            xadj.as_mut_ptr(),
            adjncy.as_mut_ptr(),
            vwgt.as_mut_ptr(),
            options.as_mut_ptr(),
            &mut sepsize,
            part.as_mut_ptr(),
        )
    };
    let ok = status == metis_sys::rstatus_et_METIS_OK as std::os::raw::c_int;
    // A side left empty would only repeat the same problem one level down.
    (ok && (0..2).all(|side| part.contains(&side))).then_some(part)
}

/// The subgraph induced by the vertices with `part == side`, and their ids in the graph.
fn subgraph(
    xadj: &[Idx],
    adjncy: &[Idx],
    vwgt: &[Idx],
    part: &[Idx],
    side: Idx,
) -> (Vec<Idx>, Vec<Idx>, Vec<Idx>, Vec<Idx>) {
    let ids: Vec<Idx> = (0..part.len() as Idx)
        .filter(|&g| part[g as usize] == side)
        .collect();
    let mut local = vec![-1 as Idx; part.len()];
    for (k, &g) in ids.iter().enumerate() {
        local[g as usize] = k as Idx;
    }
    let mut sx = Vec::with_capacity(ids.len() + 1);
    let mut sa = Vec::new();
    sx.push(0);
    for &g in &ids {
        for &h in &adjncy[xadj[g as usize] as usize..xadj[g as usize + 1] as usize] {
            if local[h as usize] >= 0 {
                sa.push(local[h as usize]);
            }
        }
        sx.push(sa.len() as Idx);
    }
    let sw = ids.iter().map(|&g| vwgt[g as usize]).collect();
    (sx, sa, sw, ids)
}

/// The C library's `rand`/`srand`, replaced for the whole process by a generator with
/// one state per thread.
///
/// METIS (GKlib built without USE_GKRAND, as metis-sys builds it) draws its random
/// numbers from `rand()` after seeding with `srand(seed)` at the start of every call.
/// glibc keeps one state per process, so two METIS calls on two threads would
/// interleave it and the ordering (and so the solution's last bits) would depend on
/// timing. With per-thread state each call sees its own fixed sequence. Nothing else in
/// cpmesh uses `rand`; other C code in the process gets a valid generator (31 bits,
/// RAND_MAX = 2³¹ − 1), only per thread.
///
/// Linking decides whether METIS calls these definitions or the C library's; nested
/// dissection runs METIS calls in parallel only after checking at run time that it
/// does ([`c_rand::serves_metis`]).
///
/// Reach: the replacement exists only with the crate feature `per-thread-c-rand`, off
/// by default so that a program linking this library keeps the C library's `rand`
/// (other C code may depend on its sequence). The `cpmesh` binary crate turns it on:
/// it owns its process and no other C code in it uses `rand`. Without the feature METIS
/// calls take turns behind a lock and nested dissection does not split (every graph
/// gets one METIS call, the ordering a one-thread run makes with the feature).
mod c_rand {
    #[cfg(feature = "per-thread-c-rand")]
    use std::cell::Cell;
    #[cfg(feature = "per-thread-c-rand")]
    use std::os::raw::{c_int, c_uint};
    use std::sync::atomic::{AtomicBool, Ordering};

    #[cfg(feature = "per-thread-c-rand")]
    thread_local! {
        static STATE: Cell<u64> = const { Cell::new(1) };
    }
    static CALLED: AtomicBool = AtomicBool::new(false);

    /// Seeds this thread's generator.
    // SAFETY (of exporting the unmangled symbol): `srand` has exactly the C signature
    // `void srand(unsigned)`, so every C caller's ABI matches. The linker resolves the
    // program's calls to this definition instead of the C library's (executable objects
    // come first; a second Rust definition would be a link error, not a silent pick).
    // It touches only this thread's state and cannot unwind: `try_with` does not
    // panic, even while the thread's locals are being destroyed.
    #[cfg(feature = "per-thread-c-rand")]
    #[unsafe(no_mangle)]
    pub extern "C" fn srand(seed: c_uint) {
        let _ = STATE.try_with(|s| s.set(seed as u64));
    }

    /// The next number of this thread's generator: splitmix64's top 31 bits, so in
    /// `0..=RAND_MAX` (2³¹ − 1) as C requires.
    // SAFETY (of exporting the unmangled symbol): C signature `int rand(void)`; the same
    // linking argument as `srand`; no unwinding (`try_with`; a thread whose locals are
    // gone gets the first number of seed 1, a valid value).
    #[cfg(feature = "per-thread-c-rand")]
    #[unsafe(no_mangle)]
    pub extern "C" fn rand() -> c_int {
        CALLED.store(true, Ordering::Relaxed);
        let next = |state: u64| {
            let mut g = cpmesh_rng::SplitMix64(state);
            let z = g.next_u64();
            (g.0, (z >> 33) as c_int)
        };
        STATE
            .try_with(|s| {
                let (state, value) = next(s.get());
                s.set(state);
                value
            })
            .unwrap_or_else(|_| next(1).1)
    }

    /// Whether METIS draws from these definitions: one small METIS call, once.
    pub fn serves_metis() -> bool {
        if cfg!(not(feature = "per-thread-c-rand")) {
            return false;
        }
        static ANSWER: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
        *ANSWER.get_or_init(|| {
            CALLED.store(false, Ordering::Relaxed);
            // A 12 × 12 grid graph: big enough that METIS matches and bisects.
            let k = 12;
            let mut xadj = vec![0];
            let mut adjncy = Vec::new();
            for v in 0..k * k {
                let (i, j) = (v / k, v % k);
                if i > 0 {
                    adjncy.push(v - k);
                }
                if j > 0 {
                    adjncy.push(v - 1);
                }
                if j + 1 < k {
                    adjncy.push(v + 1);
                }
                if i + 1 < k {
                    adjncy.push(v + k);
                }
                xadj.push(adjncy.len() as super::Idx);
            }
            let adjncy = adjncy.into_iter().map(|v| v as super::Idx).collect();
            super::metis_node_nd(xadj, adjncy, vec![1; k * k]).is_some()
                && CALLED.load(Ordering::Relaxed)
        })
    }
}

/// A zeroed vector for the factor's values, advised to transparent huge pages (see
/// [`crate::memory`]). calloc maps fresh zero pages without touching them, so the advice
/// applies when the first factorization writes.
fn zeroed_huge(len: usize) -> Vec<f64> {
    let v = vec![0.0f64; len];
    // SAFETY: the range is v's own allocation.
    unsafe { crate::memory::advise_huge_pages(v.as_ptr().cast(), std::mem::size_of_val(&v[..])) };
    v
}

/// Upper triangle (= transpose of the lower one), which faer's symbolic analysis reads
/// when no permutation is requested.
fn upper_of(p: &LowerPattern) -> (Vec<u32>, Vec<u32>) {
    let n = p.col_ptr.len() - 1;
    let mut ptr = vec![0u32; n + 1];
    for &i in &p.row_idx {
        ptr[i as usize + 1] += 1;
    }
    for c in 0..n {
        ptr[c + 1] += ptr[c];
    }
    let mut fill = ptr.clone();
    let mut idx = vec![0u32; p.nnz()];
    for j in 0..n {
        for &i in &p.row_idx[p.col_ptr[j] as usize..p.col_ptr[j + 1] as usize] {
            idx[fill[i as usize] as usize] = j as u32;
            fill[i as usize] += 1;
        }
    }
    (ptr, idx)
}

/// A Cholesky factor of a matrix with the structure of `LowerPattern`: the symbolic part
/// is made once; numeric factorizations overwrite `values`.
pub(crate) struct Factor {
    symbolic: SymbolicCholesky<u32>,
    /// The parallel tree schedule, when the factor is supernodal and it was asked for.
    plan: Option<SupernodalPlan>,
    values: Vec<f64>,
    mem: MemBuffer,
    par: Par,
    /// Whether `values` holds a successful factorization.
    pub valid: bool,
}

/// Why a [`Factor`] was not made.
#[derive(Debug)]
pub(crate) enum FactorError {
    Faer(faer::sparse::FaerError),
    /// Values and scratch would take `bytes`, above the cap.
    TooLarge {
        entries: usize,
        bytes: u64,
    },
}

/// The factorization needs positive pivots; carries no detail because the caller's only
/// reaction is to raise the damping.
#[derive(Debug)]
pub(crate) struct NotPositiveDefinite;

impl Factor {
    /// The symbolic factorization of `p`, then (if values and scratch fit in
    /// `max_bytes`) the buffers of the numeric one.
    pub fn new(p: &LowerPattern, tree_parallel: bool, max_bytes: u64) -> Result<Self, FactorError> {
        let par = Par::Seq;
        let n = p.col_ptr.len() - 1;
        let (uptr, uidx) = upper_of(p);
        let upper = SymbolicSparseColMatRef::new_checked(n, n, &uptr, None, &uidx);
        let params = CholeskySymbolicParams {
            // Mesh-like problems are always worth the dense kernels once they are
            // more than tiny; faer's automatic choice is kept for small systems.
            supernodal_flop_ratio_threshold: SupernodalThreshold::AUTO,
            ..Default::default()
        };
        let symbolic =
            factorize_symbolic_cholesky(upper, Side::Upper, SymmetricOrdering::Identity, params)
                .map_err(FactorError::Faer)?;
        drop((uptr, uidx));
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(1, par),
        ]);
        let entries = symbolic.len_val();
        let bytes = (entries as u64)
            .saturating_mul(8)
            .saturating_add(req.unaligned_bytes_required() as u64);
        if bytes > max_bytes {
            return Err(FactorError::TooLarge { entries, bytes });
        }
        let mem = MemBuffer::try_new(req)
            .map_err(|_| FactorError::Faer(faer::sparse::FaerError::OutOfMemory))?;
        let values = zeroed_huge(entries);
        let plan = match symbolic.raw() {
            SymbolicCholeskyRaw::Supernodal(sn) if tree_parallel => Some(SupernodalPlan::new(sn)),
            _ => None,
        };
        Ok(Factor {
            symbolic,
            plan,
            values,
            mem,
            par,
            valid: false,
        })
    }

    /// What a numeric factorization costs in PCG iterations (two triangular solves
    /// and a JᵀJ product each). Factorization time is a flop term plus a per-entry term
    /// (the many small supernodes of mesh problems run far below the dense kernels'
    /// rate), PCG time is per entry. Fitted with the tree-parallel kernel on 2 cores to
    /// f_bp factors of 1.0M, 8.7M and 117M entries (9 ms, 75 ms, 1.5 s per
    /// factorization; ~2.7 ns per entry per PCG iteration): about 3 iterations at 16k
    /// unknowns, 5 at a million. A model rather than a clock keeps the decision (and so
    /// the result's bits) reproducible.
    pub fn refactor_cost_in_pcg_iterations(&self) -> f64 {
        const SECONDS_PER_FLOP: f64 = 9.8e-12;
        const FACTOR_SECONDS_PER_ENTRY: f64 = 7e-9;
        const PCG_SECONDS_PER_ENTRY: f64 = 2.7e-9;
        let nnz = self.nnz().max(1) as f64;
        (self.flops() * SECONDS_PER_FLOP + nnz * FACTOR_SECONDS_PER_ENTRY)
            / (nnz * PCG_SECONDS_PER_ENTRY)
    }

    /// The factor's values in faer's supernodal layout, with the (unused) strict upper
    /// triangle of every diagonal block zeroed (tests compare kernels).
    #[cfg(test)]
    pub fn values(&self) -> Vec<f64> {
        let mut v = self.values.clone();
        if let SymbolicCholeskyRaw::Supernodal(sn) = self.symbolic.raw() {
            for s in 0..sn.n_supernodes() {
                let nc = (sn.supernode_end()[s] - sn.supernode_begin()[s]) as usize;
                let nr = nc + sn.nnz_per_super()[s] as usize;
                let base = sn.col_ptr_for_val()[s] as usize;
                for j in 0..nc {
                    for i in 0..j {
                        v[base + j * nr + i] = 0.0;
                    }
                }
            }
        }
        v
    }

    /// Stored entries of the factor.
    pub fn nnz(&self) -> usize {
        self.symbolic.len_val()
    }

    /// Floating-point operations of one numeric factorization, Σ_j |L_{:,j}|² (the usual
    /// count; multiply-adds counted once each as in CHOLMOD's "flop" estimate / 2).
    pub fn flops(&self) -> f64 {
        match self.symbolic.raw() {
            SymbolicCholeskyRaw::Supernodal(sn) => {
                let (begin, end) = (sn.supernode_begin(), sn.supernode_end());
                let mut f = 0.0;
                for s in 0..sn.n_supernodes() {
                    let c = (end[s] - begin[s]) as f64;
                    let p = sn.nnz_per_super()[s] as f64;
                    // Column k of the supernode has c - k + p entries.
                    for k in 0..c as usize {
                        let cnt = c - k as f64 + p;
                        f += cnt * cnt;
                    }
                }
                f
            }
            SymbolicCholeskyRaw::Simplicial(sp) => {
                let cp = sp.col_ptr();
                (0..sp.nrows())
                    .map(|j| ((cp[j + 1] - cp[j]) as f64).powi(2))
                    .sum()
            }
        }
    }

    /// Factorize the matrix with pattern `p` and lower-triangle values `vals`.
    pub fn factorize(&mut self, p: &LowerPattern, vals: &[f64]) -> Result<(), NotPositiveDefinite> {
        let n = p.col_ptr.len() - 1;
        // SAFETY-free: the pattern was validated (sorted, in range) when the symbolic
        // factorization was built from it.
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &p.col_ptr, None, &p.row_idx);
        self.valid = false;
        if let Some(plan) = &self.plan {
            let a = LowerRef {
                col_ptr: &p.col_ptr,
                row_idx: &p.row_idx,
                values: vals,
            };
            return match plan.factorize(&a, &mut self.values) {
                Ok(()) => {
                    self.valid = true;
                    Ok(())
                }
                Err(_) => Err(NotPositiveDefinite),
            };
        }
        let a = SparseColMatRef::new(sym, vals);
        let r = self.symbolic.factorize_numeric_llt::<f64>(
            &mut self.values,
            a,
            Side::Lower,
            LltRegularization::default(),
            self.par,
            MemStack::new(&mut self.mem),
            Default::default(),
        );
        match r {
            Ok(_) => {
                self.valid = true;
                Ok(())
            }
            Err(_) => Err(NotPositiveDefinite),
        }
    }

    /// Overwrite `rhs` with A⁻¹ rhs for the last factorized A.
    pub fn solve_in_place(&mut self, rhs: &mut [f64]) {
        debug_assert!(self.valid);
        if let Some(plan) = &self.plan {
            plan.solve_in_place(&self.values, rhs);
            return;
        }
        let n = rhs.len();
        let llt = LltRef::new(&self.symbolic, &self.values);
        let m = MatMut::from_column_major_slice_mut(rhs, n, 1);
        llt.solve_in_place_with_conj(Conj::No, m, self.par, MemStack::new(&mut self.mem));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The k × k grid graph (4-neighbour), unit weights.
    #[cfg(feature = "per-thread-c-rand")]
    fn grid(k: usize) -> (Vec<Idx>, Vec<Idx>, Vec<Idx>) {
        let mut xadj = vec![0];
        let mut adjncy = Vec::new();
        for v in 0..k * k {
            let (i, j) = (v / k, v % k);
            for (ok, w) in [
                (i > 0, v.wrapping_sub(k)),
                (j > 0, v.wrapping_sub(1)),
                (j + 1 < k, v + 1),
                (i + 1 < k, v + k),
            ] {
                if ok {
                    adjncy.push(w as Idx);
                }
            }
            xadj.push(adjncy.len() as Idx);
        }
        (xadj, adjncy, vec![1; k * k])
    }

    #[cfg(feature = "per-thread-c-rand")]
    #[test]
    fn metis_draws_from_the_per_thread_generator() {
        // If linking ever resolved METIS's rand() to the C library's, nested dissection
        // would silently stop running in parallel; this test says so instead.
        assert!(c_rand::serves_metis());
    }

    #[cfg(all(
        not(feature = "per-thread-c-rand"),
        target_os = "linux",
        target_env = "gnu"
    ))]
    #[test]
    fn without_the_feature_the_c_library_keeps_its_own_rand() {
        // A program that links this library without the feature must see the C
        // library's generator: glibc's first number after srand(1) is 1804289383
        // (splitmix64's top 31 bits would differ). METIS calls srand/rand too; holding
        // their lock keeps another test's call from coming in between.
        let _turn = METIS_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        // SAFETY: plain C calls without pointers.
        let first = unsafe {
            libc::srand(1);
            libc::rand()
        };
        assert_eq!(first, 1_804_289_383);
        assert!(!c_rand::serves_metis());
    }

    // The parallel split exists only with per-thread random state: without it
    // concurrent METIS calls share glibc's and production code never splits in parallel.
    #[cfg(feature = "per-thread-c-rand")]
    #[test]
    fn split_dissection_is_a_permutation_independent_of_threads_and_timing() {
        let (xadj, adjncy, vwgt) = grid(90);
        let n = vwgt.len();
        assert!(n >= SPLIT_FROM);
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| dissect(xadj.clone(), adjncy.clone(), vwgt.clone(), 1).unwrap())
        };
        let one = run(1);
        let mut seen = vec![false; n];
        for &v in &one {
            assert!(!seen[v as usize], "vertex {v} ordered twice");
            seen[v as usize] = true;
        }
        assert!(seen.iter().all(|&s| s), "every vertex ordered");
        // Two threads run the two sides' METIS calls at the same time: with one random
        // state per process they would interleave it and differ from run to run.
        for _ in 0..4 {
            assert_eq!(run(2), one);
        }
        // Separator last: its vertices split the grid, so the first two blocks of the
        // order never touch each other.
        let pos: Vec<usize> = {
            let mut p = vec![0; n];
            for (k, &v) in one.iter().enumerate() {
                p[v as usize] = k;
            }
            p
        };
        let part = metis_vertex_separator(&xadj, &adjncy, &vwgt).unwrap();
        let n0 = part.iter().filter(|&&p| p == 0).count();
        for v in 0..n {
            for &w in &adjncy[xadj[v] as usize..xadj[v + 1] as usize] {
                let (a, b) = (pos[v], pos[w as usize]);
                assert!(
                    !((a < n0) && (b >= n0) && part[w as usize] != 2),
                    "an edge crosses from the first side to the second past the separator"
                );
            }
        }
    }
}
