mod common;

use common::mesh::{EdgeBp, EdgeLength, Lattice, QuadCp, Rng, VertexPlane};
use cpmesh_lsq::{
    IterationRecord, LsqError, Ordering, Problem, ResidualFamily, SolverOptions, StepCheck,
    StopReason, Workspace, check_jacobian, solve, solve_in,
};
use std::sync::atomic::{AtomicUsize, Ordering as AtomicOrdering};

/// Rows of a sparse linear system A x = b, `arity` entries per row.
struct LinearRows {
    vars: Vec<Vec<usize>>,
    coef: Vec<Vec<f64>>,
    rhs: Vec<f64>,
}
impl ResidualFamily for LinearRows {
    fn name(&self) -> &str {
        "linear"
    }
    fn len(&self) -> usize {
        self.rhs.len()
    }
    fn rows(&self) -> usize {
        1
    }
    fn arity(&self) -> usize {
        self.vars[0].len()
    }
    fn variables(&self, b: usize, vars: &mut [usize]) {
        vars.copy_from_slice(&self.vars[b]);
    }
    fn evaluate(&self, b: usize, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
        r[0] = self.vars[b]
            .iter()
            .zip(&self.coef[b])
            .map(|(&v, c)| c * x[v])
            .sum::<f64>()
            - self.rhs[b];
        if let Some(j) = jac {
            j.copy_from_slice(&self.coef[b]);
        }
    }
}

fn random_linear(n: usize, m: usize, arity: usize, seed: u64) -> LinearRows {
    let mut rng = Rng(seed);
    let mut vars = Vec::new();
    let mut coef = Vec::new();
    let mut rhs = Vec::new();
    for b in 0..m {
        // Row b always touches variable b % n so every variable is determined.
        let mut vs = vec![b % n];
        while vs.len() < arity {
            let v = (rng.next_u64() % n as u64) as usize;
            if !vs.contains(&v) {
                vs.push(v);
            }
        }
        coef.push(
            (0..arity)
                .map(|k| if k == 0 { 2.0 } else { 0.5 * rng.symmetric() })
                .collect(),
        );
        vars.push(vs);
        rhs.push(rng.symmetric());
    }
    LinearRows { vars, coef, rhs }
}

/// Dense normal-equations solution of the linear problem (Gaussian elimination).
fn dense_solution(p: &LinearRows, n: usize) -> Vec<f64> {
    let mut a = vec![vec![0.0; n + 1]; n];
    for b in 0..p.rhs.len() {
        for (k, &i) in p.vars[b].iter().enumerate() {
            for (l, &j) in p.vars[b].iter().enumerate() {
                a[i][j] += p.coef[b][k] * p.coef[b][l];
            }
            a[i][n] += p.coef[b][k] * p.rhs[b];
        }
    }
    for c in 0..n {
        let piv = (c..n)
            .max_by(|&x, &y| a[x][c].abs().total_cmp(&a[y][c].abs()))
            .unwrap();
        a.swap(c, piv);
        for r in 0..n {
            if r != c {
                let f = a[r][c] / a[c][c];
                for k in c..=n {
                    a[r][k] -= f * a[c][k];
                }
            }
        }
    }
    (0..n).map(|i| a[i][n] / a[i][i]).collect()
}

fn problem<'a>(n: usize, fams: Vec<(Box<dyn ResidualFamily + 'a>, f64)>) -> Problem<'a> {
    Problem {
        n_variables: n,
        families: fams,
        fixed: vec![],
        step_check: None,
    }
}

#[test]
fn linear_least_squares_is_solved_in_one_step() {
    let n = 30;
    let lin = random_linear(n, 80, 4, 1);
    let exact = dense_solution(&lin, n);
    assert!(check_jacobian(&mut random_linear(n, 80, 4, 1), &vec![0.3; n], 1e-6) < 1e-8);
    let mut p = problem(n, vec![(Box::new(lin), 1.0)]);
    let mut x = vec![0.0; n];
    // No damping: a Gauss-Newton step on a linear problem is the exact minimiser.
    let opt = SolverOptions {
        max_iterations: 1,
        initial_damping: 0.0,
        min_damping: 0.0,
        ..Default::default()
    };
    let s = solve(&mut p, &mut x, &opt).unwrap();
    assert_eq!(s.iterations, 1);
    assert!(s.history[0].accepted);
    // Well-conditioned 30×30 system (diagonally dominant rows): 1e-12 is ~1e4 ulps.
    for (a, b) in x.iter().zip(&exact) {
        assert!((a - b).abs() < 1e-12, "{a} vs {b}");
    }
}

struct Rosenbrock {
    pairs: usize,
}
impl ResidualFamily for Rosenbrock {
    fn name(&self) -> &str {
        "rosenbrock"
    }
    fn len(&self) -> usize {
        self.pairs
    }
    fn rows(&self) -> usize {
        2
    }
    fn arity(&self) -> usize {
        2
    }
    fn variables(&self, b: usize, vars: &mut [usize]) {
        vars.copy_from_slice(&[2 * b, 2 * b + 1]);
    }
    fn evaluate(&self, b: usize, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
        let (u, v) = (x[2 * b], x[2 * b + 1]);
        r[0] = 10.0 * (v - u * u);
        r[1] = 1.0 - u;
        if let Some(j) = jac {
            j.copy_from_slice(&[-20.0 * u, 10.0, -1.0, 0.0]);
        }
    }
}

#[test]
fn extended_rosenbrock_converges() {
    let pairs = 50;
    let mut x: Vec<f64> = (0..pairs).flat_map(|_| [-1.2, 1.0]).collect();
    assert!(check_jacobian(&mut Rosenbrock { pairs }, &x, 1e-6) < 1e-7);
    let mut p = problem(2 * pairs, vec![(Box::new(Rosenbrock { pairs }), 1.0)]);
    let s = solve(&mut p, &mut x, &SolverOptions::default()).unwrap();
    assert!(s.converged, "{:?}", s.stop_reason);
    // Zero-residual problem: Gauss-Newton ends at round-off distance from (1, 1).
    for v in &x {
        assert!((v - 1.0).abs() < 1e-10, "{v}");
    }
    assert!(s.final_cost < 1e-25);
}

/// y = a exp(b t) + c, one block per data point.
struct ExpFit {
    t: Vec<f64>,
    y: Vec<f64>,
}
impl ResidualFamily for ExpFit {
    fn name(&self) -> &str {
        "expfit"
    }
    fn len(&self) -> usize {
        self.t.len()
    }
    fn rows(&self) -> usize {
        1
    }
    fn arity(&self) -> usize {
        3
    }
    fn variables(&self, _b: usize, vars: &mut [usize]) {
        vars.copy_from_slice(&[0, 1, 2]);
    }
    fn evaluate(&self, b: usize, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
        let e = (x[1] * self.t[b]).exp();
        r[0] = x[0] * e + x[2] - self.y[b];
        if let Some(j) = jac {
            j.copy_from_slice(&[e, x[0] * self.t[b] * e, 1.0]);
        }
    }
}

#[test]
fn curve_fit_reaches_a_stationary_point() {
    let mut rng = Rng(7);
    let t: Vec<f64> = (0..200).map(|i| i as f64 / 50.0).collect();
    let y: Vec<f64> = t
        .iter()
        .map(|&t| 2.5 * (-1.3 * t).exp() + 0.7 + 0.01 * rng.symmetric())
        .collect();
    let fit = ExpFit {
        t: t.clone(),
        y: y.clone(),
    };
    let mut x = vec![1.0, -0.5, 0.0];
    assert!(
        check_jacobian(
            &mut ExpFit {
                t: t.clone(),
                y: y.clone()
            },
            &x,
            1e-6
        ) < 1e-7
    );
    let mut p = problem(3, vec![(Box::new(fit), 2.0)]);
    let s = solve(&mut p, &mut x, &SolverOptions::default()).unwrap();
    assert!(s.converged, "{:?}", s.stop_reason);
    // Noise 0.01 on 200 points: parameters recovered to a few noise units.
    assert!(
        (x[0] - 2.5).abs() < 0.02 && (x[1] + 1.3).abs() < 0.02 && (x[2] - 0.7).abs() < 0.01,
        "{x:?}"
    );
    // Stationarity: |Jᵀr| is at round-off level relative to |J||r|.
    let mut g = [0.0; 3];
    let (mut jn, mut rn) = (0.0, 0.0);
    for (ti, yi) in t.iter().zip(&y) {
        let e = (x[1] * ti).exp();
        let r = x[0] * e + x[2] - yi;
        let j = [e, x[0] * ti * e, 1.0];
        for k in 0..3 {
            g[k] += j[k] * r;
            jn += j[k] * j[k];
        }
        rn += r * r;
    }
    let scale = (jn * rn).sqrt();
    assert!(g.iter().all(|v| v.abs() < 1e-9 * scale), "{g:?} vs {scale}");
    // Weight 2 multiplies the squared residual: cost = ½·2·Σr² = Σr².
    assert!((s.final_cost - rn).abs() < 1e-12 * rn);
    assert_eq!(s.family_costs[0].0, "expfit");
}

fn lattice_bp_problem(l: &Lattice) -> Problem<'static> {
    problem(
        4 * l.n_vertices(),
        vec![
            (
                Box::new(EdgeBp {
                    edges: l.edges.clone(),
                }),
                1.0,
            ),
            (
                Box::new(VertexPlane {
                    n: l.n_vertices(),
                    stride: 4,
                }),
                1.0,
            ),
        ],
    )
}

fn lattice_cp_problem(l: &Lattice) -> Problem<'static> {
    problem(
        3 * l.n_vertices(),
        vec![
            (
                Box::new(QuadCp {
                    quads: l.quads.clone(),
                }),
                1.0,
            ),
            (
                Box::new(EdgeLength {
                    edges: l.edges.clone(),
                    length: l.spacing,
                }),
                1.0,
            ),
            (
                Box::new(VertexPlane {
                    n: l.n_vertices(),
                    stride: 3,
                }),
                1.0,
            ),
        ],
    )
}

#[test]
fn mesh_family_jacobians_are_exact() {
    let l = Lattice::new(6, 5);
    let x4 = l.start(4, 0.1, 3);
    let x3 = l.start(3, 0.1, 3);
    // Central differences with step 1e-6 on O(1) data: truncation ~1e-12, round-off
    // ~1e-10, so 1e-7 separates right from wrong Jacobians by orders of magnitude.
    assert!(
        check_jacobian(
            &mut EdgeBp {
                edges: l.edges.clone()
            },
            &x4,
            1e-6
        ) < 1e-7
    );
    assert!(
        check_jacobian(
            &mut VertexPlane {
                n: l.n_vertices(),
                stride: 4
            },
            &x4,
            1e-6
        ) < 1e-7
    );
    assert!(
        check_jacobian(
            &mut QuadCp {
                quads: l.quads.clone()
            },
            &x3,
            1e-6
        ) < 1e-7
    );
    assert!(
        check_jacobian(
            &mut EdgeLength {
                edges: l.edges.clone(),
                length: 1.0
            },
            &x3,
            1e-6
        ) < 1e-7
    );
}

/// Like EdgeBp, but the r_j derivative has the wrong sign.
struct BuggyEdge(EdgeBp);
impl ResidualFamily for BuggyEdge {
    fn name(&self) -> &str {
        "buggy"
    }
    fn len(&self) -> usize {
        self.0.len()
    }
    fn rows(&self) -> usize {
        1
    }
    fn arity(&self) -> usize {
        8
    }
    fn variables(&self, b: usize, vars: &mut [usize]) {
        self.0.variables(b, vars)
    }
    fn evaluate(&self, b: usize, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
        let mut jac = jac;
        self.0.evaluate(b, x, r, jac.as_deref_mut());
        if let Some(j) = jac {
            j[7] = 1.0;
        }
    }
}

#[test]
fn check_jacobian_detects_a_wrong_jacobian() {
    let l = Lattice::new(4, 4);
    let x = l.start(4, 0.1, 5);
    let err = check_jacobian(
        &mut BuggyEdge(EdgeBp {
            edges: l.edges.clone(),
        }),
        &x,
        1e-6,
    );
    // The wrong entry is +1 instead of -1: error 2 / max(1, 1) = 2.
    assert!((err - 2.0).abs() < 1e-6, "{err}");
}

#[test]
fn zero_residual_mesh_problem_converges_quadratically() {
    let l = Lattice::new(20, 20);
    for (mut p, unknowns) in [(lattice_bp_problem(&l), 4), (lattice_cp_problem(&l), 3)] {
        let mut x = l.start(unknowns, 0.05, 11);
        let s = solve(&mut p, &mut x, &SolverOptions::default()).unwrap();
        assert!(s.converged, "{:?}", s.stop_reason);
        // Quadratic convergence from a 5 % perturbation: a handful of iterations.
        assert!(
            s.iterations <= 8,
            "{} iterations: {:?}",
            s.iterations,
            s.history
        );
        let max_r = s.history.last().unwrap().max_residual;
        assert!(
            s.final_cost < 1e-26,
            "cost {} (last max residual {max_r})",
            s.final_cost
        );
    }
}

#[test]
fn fixed_variables_stay_fixed() {
    let l = Lattice::new(8, 8);
    let mut p = lattice_bp_problem(&l);
    let n = p.n_variables;
    let mut fixed = vec![false; n];
    for v in (0..n).step_by(7) {
        fixed[v] = true;
    }
    p.fixed = fixed.clone();
    let x0 = l.start(4, 0.05, 2);
    let mut x = x0.clone();
    let s = solve(&mut p, &mut x, &SolverOptions::default()).unwrap();
    assert_eq!(s.n_free, n - fixed.iter().filter(|&&f| f).count());
    for v in 0..n {
        if fixed[v] {
            assert_eq!(x[v].to_bits(), x0[v].to_bits());
        }
    }
    assert!(x.iter().zip(&x0).any(|(a, b)| a != b));
}

/// Refuses any point with x[0] above a bound; counts calls.
struct Bound {
    max: f64,
    calls: AtomicUsize,
}
impl StepCheck for &Bound {
    fn admissible(&self, _old: &[f64], new: &[f64]) -> bool {
        self.calls.fetch_add(1, AtomicOrdering::Relaxed);
        new[0] <= self.max
    }
    fn start_admissible(&self, x: &[f64]) -> bool {
        x[0] <= self.max
    }
}

#[test]
fn step_check_is_honoured() {
    // Minimum at (1, 1); the guard keeps x[0] <= 0.5.
    let bound = Bound {
        max: 0.5,
        calls: AtomicUsize::new(0),
    };
    let mut p = problem(2, vec![(Box::new(Rosenbrock { pairs: 1 }), 1.0)]);
    p.step_check = Some(Box::new(&bound));
    let mut x = vec![-1.2, 1.0];
    let s = solve(
        &mut p,
        &mut x,
        &SolverOptions {
            max_iterations: 200,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(x[0] <= 0.5, "{x:?}");
    assert!(bound.calls.load(AtomicOrdering::Relaxed) >= s.iterations);
    assert!(s.history.iter().any(|h| !h.accepted));
    // It still made progress inside the admissible region.
    assert!(s.final_cost < s.initial_cost);
}

#[test]
fn an_inadmissible_start_stops_before_the_first_iteration() {
    // The start breaks the bound itself: the engine must return at once, with the
    // point untouched and no trial point offered to the check.
    let bound = Bound {
        max: 0.5,
        calls: AtomicUsize::new(0),
    };
    let far = Bound {
        max: 0.0,
        calls: AtomicUsize::new(0),
    };
    let mut p = problem(2, vec![(Box::new(Rosenbrock { pairs: 1 }), 1.0)]);
    p.step_check = Some(Box::new(&bound));
    let start = vec![0.8, 1.0];
    let mut x = start.clone();
    let s = solve(&mut p, &mut x, &SolverOptions::default()).unwrap();
    assert_eq!(s.stop_reason, StopReason::InadmissibleStart);
    assert!(!s.converged);
    assert_eq!(s.iterations, 0);
    assert_eq!(s.factorizations, 0);
    assert_eq!(x, start);
    assert_eq!(bound.calls.load(AtomicOrdering::Relaxed), 0);
    // A start at the minimum is converged whatever the check says of it.
    p.step_check = Some(Box::new(&far));
    let mut x = vec![1.0, 1.0];
    let s = solve(&mut p, &mut x, &SolverOptions::default()).unwrap();
    assert_eq!(s.stop_reason, StopReason::ResidualTolerance);
}

#[test]
fn singular_normal_equations_still_converge() {
    // One equation x0 + x1 + x2 = 3 and x2 - x3 = 0: JᵀJ has rank 2 of 4.
    let lin = LinearRows {
        vars: vec![vec![0, 1, 2], vec![2, 3, 0]],
        coef: vec![vec![1.0, 1.0, 1.0], vec![1.0, -1.0, 0.0]],
        rhs: vec![3.0, 0.0],
    };
    let mut p = problem(4, vec![(Box::new(lin), 1.0)]);
    let mut x = vec![0.0; 4];
    let s = solve(&mut p, &mut x, &SolverOptions::default()).unwrap();
    assert!(s.converged, "{:?}", s.stop_reason);
    assert!(
        (x[0] + x[1] + x[2] - 3.0).abs() < 1e-12 && (x[2] - x[3]).abs() < 1e-12,
        "{x:?}"
    );
    // The lattice in the plane has a 3-dimensional rigid-motion null space.
    let l = Lattice::new(10, 10);
    let mut p = lattice_bp_problem(&l);
    let mut x = l.start(4, 0.05, 9);
    let s = solve(&mut p, &mut x, &SolverOptions::default()).unwrap();
    assert!(
        s.converged && s.final_cost < 1e-26,
        "{:?} {}",
        s.stop_reason,
        s.final_cost
    );
}

fn solve_with_threads(threads: usize, opt: &SolverOptions) -> Vec<f64> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        // Large enough for several parallel chunks (4096 columns each).
        let l = Lattice::new(60, 60);
        let mut p = lattice_cp_problem(&l);
        let mut x = l.start(3, 0.05, 21);
        solve(&mut p, &mut x, opt).unwrap();
        x
    })
}

#[test]
fn deterministic_for_any_thread_count() {
    let opt = SolverOptions {
        max_iterations: 3,
        ..Default::default()
    };
    let a = solve_with_threads(1, &opt);
    let b = solve_with_threads(2, &opt);
    let c = solve_with_threads(3, &opt);
    assert!(a.iter().zip(&b).all(|(u, v)| u.to_bits() == v.to_bits()));
    assert!(a.iter().zip(&c).all(|(u, v)| u.to_bits() == v.to_bits()));
}

#[test]
fn amd_and_nested_dissection_agree() {
    let l = Lattice::new(30, 30);
    let mut sol = Vec::new();
    for ordering in [Ordering::Amd, Ordering::NestedDissection] {
        // The cp problem is rigid up to motions in the plane; pinning x, y of vertex 0
        // and y of vertex 1 makes the solution unique (the bp one is a whole family of
        // CP meshes, where two orderings may legitimately land at different members).
        let mut p = lattice_cp_problem(&l);
        let mut fixed = vec![false; p.n_variables];
        for v in [0, 1, 4] {
            fixed[v] = true;
        }
        p.fixed = fixed;
        let mut x = l.start(3, 0.05, 4);
        let s = solve(
            &mut p,
            &mut x,
            &SolverOptions {
                ordering,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(s.converged);
        sol.push(x);
    }
    let d = sol[0]
        .iter()
        .zip(&sol[1])
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(d < 1e-12, "{d}");
}

#[test]
fn factor_reuse_gives_the_same_solution() {
    let l = Lattice::new(30, 30);
    let mut sol = Vec::new();
    let mut reused = 0;
    for reuse in [false, true] {
        let mut p = lattice_cp_problem(&l);
        let mut fixed = vec![false; p.n_variables];
        // x, y of vertex 0 and y of vertex 1: no rigid motion left (see above).
        for v in [0, 1, 4] {
            fixed[v] = true;
        }
        p.fixed = fixed;
        let mut x = l.start(3, 0.02, 8);
        let s = solve(
            &mut p,
            &mut x,
            &SolverOptions {
                reuse_factorization: reuse,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(
            s.converged && s.final_cost < 1e-26,
            "{:?} {}",
            s.stop_reason,
            s.final_cost
        );
        if reuse {
            reused = s.history.iter().filter(|h| !h.refactorized).count();
            assert!(s.factorizations < s.linearizations);
        } else {
            assert!(s.history.iter().all(|h| h.refactorized));
        }
        sol.push(x);
    }
    assert!(reused > 0, "the PCG path was never taken");
    let d = sol[0]
        .iter()
        .zip(&sol[1])
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    // Both are converged to round-off of a zero-residual problem with a unique solution.
    assert!(d < 1e-12, "{d}");
}

#[test]
fn bad_input_is_reported() {
    let l = Lattice::new(3, 3);
    let mut x = l.start(4, 0.0, 1);
    let opt = SolverOptions::default();

    let mut p = lattice_bp_problem(&l);
    p.n_variables -= 1;
    // The first block (in block order, whatever the thread schedule) that touches the
    // variable that no longer exists.
    let first_bad = {
        let (f, _) = &p.families[0];
        let mut vars = vec![0usize; f.arity()];
        (0..f.len())
            .find(|&b| {
                f.variables(b, &mut vars);
                vars.contains(&35)
            })
            .unwrap()
    };
    match solve(&mut p, &mut x[..35].to_vec(), &opt) {
        Err(LsqError::VariableOutOfRange {
            block, index, n, ..
        }) => assert_eq!((block, index, n), (first_bad, 35, 35)),
        other => panic!("expected VariableOutOfRange, got {:?}", other.map(|_| ())),
    }

    let mut p = lattice_bp_problem(&l);
    let e = solve(&mut p, &mut x[..10].to_vec(), &opt).unwrap_err();
    assert!(
        matches!(
            e,
            LsqError::BadStartLength {
                got: 10,
                expected: 36
            }
        ),
        "{e}"
    );

    let mut p = lattice_bp_problem(&l);
    p.fixed = vec![false; 5];
    let e = solve(&mut p, &mut x, &opt).unwrap_err();
    assert_eq!(
        e.to_string(),
        "fixed-variable mask has length 5, expected 36"
    );

    let mut p = lattice_bp_problem(&l);
    p.families[1].1 = f64::NAN;
    let e = solve(&mut p, &mut x, &opt).unwrap_err();
    assert!(e.to_string().contains("'vertex_plane'"), "{e}");

    let mut p = lattice_bp_problem(&l);
    p.families[0].1 = -1.0;
    assert!(matches!(
        solve(&mut p, &mut x, &opt),
        Err(LsqError::BadWeight { .. })
    ));

    let mut p = lattice_bp_problem(&l);
    x[7] = f64::INFINITY;
    let e = solve(&mut p, &mut x, &opt).unwrap_err();
    assert!(matches!(e, LsqError::NonFiniteStart { index: 7 }), "{e}");
}

#[test]
fn stop_reasons() {
    // Already at the solution: the residual rule stops before any step.
    let l = Lattice::new(5, 5);
    let mut p = lattice_bp_problem(&l);
    let mut x = l.start(4, 0.0, 1);
    let s = solve(
        &mut p,
        &mut x,
        &SolverOptions {
            residual_tolerance: 1e-12,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(s.stop_reason, StopReason::ResidualTolerance);
    assert_eq!(s.iterations, 0);
    // Iteration cap.
    let mut x = vec![-1.2, 1.0];
    let mut p = problem(2, vec![(Box::new(Rosenbrock { pairs: 1 }), 1.0)]);
    let s = solve(
        &mut p,
        &mut x,
        &SolverOptions {
            max_iterations: 2,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(s.stop_reason, StopReason::MaxIterations);
    assert!(!s.converged);
    assert_eq!(s.history.len(), 2);
}

#[test]
fn min_progress_hands_on_a_slow_solve_and_keeps_a_fast_one() {
    let rosenbrock = |min_progress, min_window_progress| {
        let mut x = vec![-1.2, 1.0];
        let mut p = problem(2, vec![(Box::new(Rosenbrock { pairs: 1 }), 1.0)]);
        let opt = SolverOptions {
            min_progress,
            min_window_progress,
            ..Default::default()
        };
        solve(&mut p, &mut x, &opt).unwrap()
    };
    let free = rosenbrock(Vec::new(), None);
    assert!(free.converged, "{:?}", free.stop_reason);
    assert!(free.iterations > 4, "{}", free.iterations);
    // No solve gains 1e300 in two steps from a cost of order 1, nor in one step over
    // the last: it is handed on at the first accepted step from iteration 2 on.
    for slow in [
        rosenbrock(vec![(2, 1e300)], None),
        rosenbrock(Vec::new(), Some((1, 1e300))),
    ] {
        assert_eq!(slow.stop_reason, StopReason::SlowProgress);
        assert!(!slow.converged);
        let k = slow.history.len();
        assert!(k >= 2, "{k}");
        assert!(slow.history[k - 1].accepted);
        assert!(slow.history[1..k - 1].iter().all(|r| !r.accepted));
        let free_k = free
            .history
            .iter()
            .skip(1)
            .position(|r| r.accepted)
            .unwrap()
            + 2;
        assert_eq!(
            k, free_k,
            "the same iterations as the free solve up to there"
        );
    }
    // Asking only for some decrease changes nothing on a solve that makes it.
    let kept = rosenbrock(vec![(1, 1.0), (2, 1.0)], Some((2, 1.0)));
    assert!(kept.converged);
    assert_eq!(kept.iterations, free.iterations);
    assert_eq!(kept.final_cost, free.final_cost);
}

#[test]
fn a_workspace_reuses_the_structure_of_the_last_solve() {
    let l = Lattice::new(30, 30);
    let with_weight = |w: f64| {
        let mut p = lattice_cp_problem(&l);
        p.families[1].1 = w;
        p
    };
    // Without PCG reuse the kept factor is never read, so a solve that reuses the
    // ordering and symbolic factorization must give the bits of a fresh solve.
    let exact = SolverOptions {
        reuse_factorization: false,
        ..SolverOptions::default()
    };
    let mut ws = Workspace::new();
    let mut x_ws = l.start(3, 0.05, 5);
    let mut x_fresh = x_ws.clone();
    for (round, w) in [1.0, 1e-2, 1e-4].into_iter().enumerate() {
        let s = solve_in(&mut ws, &mut with_weight(w), &mut x_ws, &exact, None).unwrap();
        let f = solve(&mut with_weight(w), &mut x_fresh, &exact).unwrap();
        assert!(s.converged && f.converged);
        assert_eq!(ws.reuses(), round);
        assert!(
            x_ws.iter()
                .zip(&x_fresh)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
        assert_eq!(s.factor_nnz, f.factor_nnz);
    }
    // Another structure (other blocks) is not taken for the kept one.
    let mut x = l.start(4, 0.05, 5);
    let s = solve_in(&mut ws, &mut lattice_bp_problem(&l), &mut x, &exact, None).unwrap();
    assert!(s.converged);
    assert_eq!(ws.reuses(), 2);
    // Nor is the same families' structure with other variables fixed.
    let mut p = lattice_bp_problem(&l);
    p.fixed = (0..p.n_variables).map(|v| v % 11 == 0).collect();
    let x0 = l.start(4, 0.05, 6);
    let mut x = x0.clone();
    solve_in(&mut ws, &mut p, &mut x, &exact, None).unwrap();
    assert_eq!(ws.reuses(), 2);
    // Nothing of the kept structure was used: the bits of a fresh solve.
    let mut q = lattice_bp_problem(&l);
    q.fixed = p.fixed.clone();
    let mut y = x0.clone();
    solve(&mut q, &mut y, &exact).unwrap();
    assert!(x.iter().zip(&y).all(|(a, b)| a.to_bits() == b.to_bits()));
    assert!((0..x.len()).step_by(11).all(|v| x[v] == x0[v]));
    // With PCG reuse on (the default), the kept factor may precondition the first
    // step: the same solution, to the solver's tolerance.
    let mut ws = Workspace::new();
    let (mut a, mut b) = (l.start(3, 0.05, 7), l.start(3, 0.05, 7));
    for w in [1.0, 0.5] {
        let opt = SolverOptions::default();
        solve_in(&mut ws, &mut with_weight(w), &mut a, &opt, None).unwrap();
        solve(&mut with_weight(w), &mut b, &opt).unwrap();
    }
    let diff = a
        .iter()
        .zip(&b)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max);
    // Both converge to the zero-residual solution near the same start; 1e-9 of
    // coordinates of size ~30 is far above round-off and far below any real difference.
    assert!(diff < 1e-9, "{diff:e}");
}

/// Points on the edges of a k × k grid of hubs, each tied to both its hubs and pulled
/// to a target (a point–plane problem in one dimension): points are variables
/// 0..points, hubs after them; no two points share a row.
fn points_and_hubs(k: usize, seed: u64) -> (LinearRows, usize, usize) {
    let mut rng = Rng(seed);
    let hub = |i: usize, j: usize| i * k + j;
    let mut edges = Vec::new();
    for i in 0..k {
        for j in 0..k {
            if i + 1 < k {
                edges.push((hub(i, j), hub(i + 1, j)));
            }
            if j + 1 < k {
                edges.push((hub(i, j), hub(i, j + 1)));
            }
        }
    }
    let points = edges.len();
    let (mut vars, mut coef, mut rhs) = (Vec::new(), Vec::new(), Vec::new());
    let mut noise = || (rng.next_u64() % 1000) as f64 / 1000.0;
    for (p, &(a, b)) in edges.iter().enumerate() {
        for (h, c) in [(a, -1.0), (b, -1.0), (a, 0.0)] {
            vars.push(vec![p, points + h]);
            coef.push(vec![1.0, c]);
            rhs.push(noise());
        }
    }
    (LinearRows { vars, coef, rhs }, points, points + k * k)
}

#[test]
fn eliminating_uncoupled_points_first_gives_the_same_solution_with_a_smaller_factor() {
    let (_, points, n) = points_and_hubs(40, 11);
    let solve_with = |ordering: Ordering| {
        let (rows, ..) = points_and_hubs(40, 11);
        let mut p = Problem {
            n_variables: n,
            families: vec![(Box::new(rows) as Box<dyn ResidualFamily>, 1.0)],
            fixed: vec![],
            step_check: None,
        };
        let mut x = vec![0.0; n];
        let opts = SolverOptions {
            ordering,
            ..Default::default()
        };
        let s = solve(&mut p, &mut x, &opts).unwrap();
        assert!(s.converged);
        (x, s.factor_nnz, s.factor_flops)
    };
    let (x_nd, nnz_nd, flops_nd) = solve_with(Ordering::NestedDissection);
    let (x_ef, nnz_ef, flops_ef) = solve_with(Ordering::EliminateFirst { variables: points });
    // A linear least-squares problem with one minimizer: orderings differ only by
    // round-off (values O(1), condition number of a grid Laplacian ~1e3).
    let diff = x_nd
        .iter()
        .zip(&x_ef)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(diff < 1e-9, "solutions differ by {diff:e}");
    // The point of the ordering: METIS on the whole graph puts points into separators.
    assert!(
        flops_ef < flops_nd && nnz_ef <= nnz_nd,
        "eliminate-first {nnz_ef} entries / {flops_ef:e} flops, nested dissection {nnz_nd} / {flops_nd:e}"
    );
    // Asking to eliminate coupled variables first (points and hubs) falls back to plain
    // nested dissection.
    let (x_all, nnz_all, _) = solve_with(Ordering::EliminateFirst { variables: n });
    assert_eq!(nnz_all, nnz_nd);
    assert!(x_all.iter().zip(&x_nd).all(|(a, b)| (a - b).abs() < 1e-9));
}

#[test]
fn a_search_damped_step_need_not_count_as_a_stall() {
    // Rosenbrock from (-1.2, 1): the first Gauss-Newton steps are rejected, and the
    // step that ends the run is damped by the search. A cost tolerance just above its
    // gain stops the solve there by default; without judging such steps it goes on,
    // and stops by the tolerance only at a step that came right after an accepted one.
    let run = |cost_tolerance, cost_tolerance_after_rejection| {
        let mut x = vec![-1.2, 1.0];
        let mut p = problem(2, vec![(Box::new(Rosenbrock { pairs: 1 }), 1.0)]);
        let opt = SolverOptions {
            cost_tolerance,
            cost_tolerance_after_rejection,
            ..Default::default()
        };
        (solve(&mut p, &mut x, &opt).unwrap(), x)
    };
    let (free, _) = run(SolverOptions::default().cost_tolerance, true);
    let h = &free.history;
    let j = (1..h.len())
        .find(|&k| h[k].accepted && !h[k - 1].accepted)
        .expect("a rejected run ended by an accepted step");
    let gain = (h[j].cost - h[j + 1].cost) / h[j].cost;
    assert!(gain > 0.0 && gain < 0.9, "{gain}");
    let tolerance = gain * 1.01;
    let (judged, _) = run(tolerance, true);
    assert_eq!(judged.stop_reason, StopReason::CostTolerance);
    assert_eq!(judged.history.len(), j + 1);
    let (spared, _) = run(tolerance, false);
    let k = spared.history.len();
    assert!(k > j + 1, "{k}");
    assert!(spared.final_cost < judged.final_cost);
    if spared.stop_reason == StopReason::CostTolerance {
        assert!(spared.history[k - 1].accepted && spared.history[k - 2].accepted);
    }
}

#[test]
fn the_damping_falls_no_faster_than_its_floor() {
    // λ = μ / scale with scale = min(1, sqrt(cost / cost₀)) (the damping follows the
    // residual); after an accepted step λ falls by at most min_damping_decrease.
    let lambdas = |floor: f64| {
        let mut x = vec![-1.2, 1.0];
        let mut p = problem(2, vec![(Box::new(Rosenbrock { pairs: 1 }), 1.0)]);
        let opt = SolverOptions {
            min_damping_decrease: floor,
            initial_damping: 1.0,
            ..Default::default()
        };
        let s = solve(&mut p, &mut x, &opt).unwrap();
        assert!(s.converged, "{:?}", s.stop_reason);
        assert!(
            (x[0] - 1.0).abs() < 1e-9 && (x[1] - 1.0).abs() < 1e-9,
            "{x:?}"
        );
        let c0 = s.history[0].cost;
        let ratios: Vec<f64> = s
            .history
            .windows(2)
            .filter(|w| w[0].accepted && w[1].damping > 2.0 * opt.min_damping)
            .map(|w| {
                let lambda = |r: &IterationRecord| r.damping / (r.cost / c0).sqrt().min(1.0);
                lambda(&w[1]) / lambda(&w[0])
            })
            .collect();
        assert!(!ratios.is_empty());
        ratios
    };
    let nielsen = lambdas(1.0 / 3.0);
    assert!(
        nielsen.iter().all(|&q| q >= 1.0 / 3.0 - 1e-9),
        "{nielsen:?}"
    );
    let faster = lambdas(0.1);
    assert!(faster.iter().all(|&q| q >= 0.1 - 1e-9), "{faster:?}");
    assert!(faster.iter().any(|&q| q < 1.0 / 3.0 - 1e-3), "{faster:?}");
}

#[test]
fn a_run_of_rejections_after_progress_hands_on() {
    // Rosenbrock from (-1.2, 1): its first step is accepted, then a run of rejected
    // ones searches for the damping. Asked to stop after that many rejections in a
    // row, the solve stops right there; asked for one more than its longest such run,
    // it runs as if free.
    let run = |max_rejections_after_progress| {
        let mut x = vec![-1.2, 1.0];
        let mut p = problem(2, vec![(Box::new(Rosenbrock { pairs: 1 }), 1.0)]);
        let opt = SolverOptions {
            max_rejections_after_progress,
            ..Default::default()
        };
        solve(&mut p, &mut x, &opt).unwrap()
    };
    let free = run(None);
    assert!(free.converged);
    let h = &free.history;
    let first = h.iter().position(|r| r.accepted).unwrap();
    let start = first + 1;
    let len = h[start..].iter().take_while(|r| !r.accepted).count();
    assert!(
        len >= 2,
        "a rejection run after the first accepted step: {len}"
    );
    let stopped = run(Some(len));
    assert_eq!(stopped.stop_reason, StopReason::SlowProgress);
    assert_eq!(stopped.history.len(), start + len);
    assert!(!stopped.converged);
    let longest = h[start..]
        .split(|r| r.accepted)
        .map(<[_]>::len)
        .max()
        .unwrap();
    let kept = run(Some(longest + 1));
    assert_eq!(kept.iterations, free.iterations);
    assert_eq!(kept.final_cost, free.final_cost);
}

#[test]
fn rejections_before_any_progress_do_not_hand_on() {
    // From a tiny damping a Gauss-Newton step on this start is rejected before any is
    // accepted (the search for the damping); the rule must not count those.
    let run = |max_rejections_after_progress| {
        let mut x = vec![-1.2, 1.0];
        let mut p = problem(2, vec![(Box::new(Rosenbrock { pairs: 1 }), 1.0)]);
        let opt = SolverOptions {
            max_rejections_after_progress,
            initial_damping: 1e-12,
            ..Default::default()
        };
        solve(&mut p, &mut x, &opt).unwrap()
    };
    let free = run(None);
    let leading = free.history.iter().take_while(|r| !r.accepted).count();
    assert!(leading >= 2, "{leading}");
    let ruled = run(Some(leading));
    assert_eq!(ruled.iterations, free.iterations);
    assert_eq!(ruled.final_cost, free.final_cost);
}
