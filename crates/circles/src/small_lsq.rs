//! A dense Levenberg–Marquardt solver for the tiny fits of the circle stages (6
//! unknowns, a few dozen residuals per circle, one independent problem per vertex).
//!
//! The sparse engine (crates/lsq) is built for one large coupled problem; here there are
//! tens of thousands of 6-unknown problems run in parallel, where a 6×6 Cholesky per
//! step is the whole cost. The Jacobian is taken by central differences with steps of
//! 1e-6 of the problem's length scale: its error, O(h²) ≈ 1e-12 relative, moves the
//! minimizer far less than the fits' own residuals (≈ 1e-3 of the radius) and the
//! residual functions stay readable.

/// Result of [`minimize`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmallFit<const N: usize> {
    pub x: [f64; N],
    /// Sum of squared residuals at `x`.
    pub cost: f64,
    pub iterations: usize,
}

/// Minimizes Σ r(x)² from `x0`. `residuals(x, out)` clears and fills `out`; `scale` is
/// the length scale of the unknowns (finite-difference steps and damping start).
pub fn minimize<const N: usize>(
    x0: [f64; N],
    scale: f64,
    max_iterations: usize,
    residuals: impl Fn(&[f64; N], &mut Vec<f64>),
) -> SmallFit<N> {
    let mut x = x0;
    let mut r = Vec::new();
    residuals(&x, &mut r);
    let mut cost: f64 = r.iter().map(|v| v * v).sum();
    let m = r.len();
    let h = 1e-6 * scale.max(f64::MIN_POSITIVE);
    let mut jac = vec![[0.0; N]; m];
    let (mut rp, mut rm) = (Vec::with_capacity(m), Vec::with_capacity(m));
    let mut mu = 1e-3;
    let mut iterations = 0;
    for _ in 0..max_iterations {
        iterations += 1;
        for k in 0..N {
            let (mut xp, mut xm) = (x, x);
            xp[k] += h;
            xm[k] -= h;
            residuals(&xp, &mut rp);
            residuals(&xm, &mut rm);
            for i in 0..m {
                jac[i][k] = (rp[i] - rm[i]) / (2.0 * h);
            }
        }
        let mut a = [[0.0; N]; N];
        let mut g = [0.0; N];
        for i in 0..m {
            for p in 0..N {
                g[p] += jac[i][p] * r[i];
                for q in 0..=p {
                    a[p][q] += jac[i][p] * jac[i][q];
                }
            }
        }
        let gmax = g.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        if gmax == 0.0 {
            break;
        }
        let mut improved = false;
        for _ in 0..20 {
            let mut d = a;
            for p in 0..N {
                d[p][p] += mu * a[p][p].max(1e-12);
            }
            let Some(step) = cholesky_solve(d, g) else {
                mu *= 10.0;
                continue;
            };
            let mut xn = x;
            for p in 0..N {
                xn[p] -= step[p];
            }
            residuals(&xn, &mut r);
            let cn: f64 = r.iter().map(|v| v * v).sum();
            if cn.is_finite() && cn <= cost {
                let small = step.iter().fold(0.0f64, |s, v| s.max(v.abs())) <= 1e-14 * scale;
                x = xn;
                let rel = (cost - cn) / cost.max(f64::MIN_POSITIVE);
                cost = cn;
                mu = (mu / 3.0).max(1e-12);
                // Below 1e-12 relative the circle moves by ~1e-6 of its radius: far below
                // the fits' own error, not worth more iterations.
                improved = !small && rel > 1e-12;
                break;
            }
            mu *= 10.0;
        }
        if !improved {
            break;
        }
    }
    residuals(&x, &mut r);
    SmallFit {
        x,
        cost: r.iter().map(|v| v * v).sum(),
        iterations,
    }
}

/// Solves A s = b for symmetric positive definite A given by its lower triangle.
fn cholesky_solve<const N: usize>(a: [[f64; N]; N], b: [f64; N]) -> Option<[f64; N]> {
    let mut l = [[0.0; N]; N];
    for i in 0..N {
        for j in 0..=i {
            let mut s = a[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            if i == j {
                if !(s > 0.0) {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    let mut y = b;
    for i in 0..N {
        for k in 0..i {
            y[i] -= l[i][k] * y[k];
        }
        y[i] /= l[i][i];
    }
    for i in (0..N).rev() {
        for k in i + 1..N {
            y[i] -= l[k][i] * y[k];
        }
        y[i] /= l[i][i];
    }
    Some(y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fits_a_line_exactly_and_a_rosenbrock_valley() {
        // y = 2x + 1 through 5 exact points: the minimum has zero cost.
        let f = minimize([0.0, 0.0], 1.0, 50, |p, out| {
            out.clear();
            for k in 0..5 {
                let x = k as f64;
                out.push(p[0] * x + p[1] - (2.0 * x + 1.0));
            }
        });
        assert!(
            (f.x[0] - 2.0).abs() < 1e-10 && (f.x[1] - 1.0).abs() < 1e-10,
            "{f:?}"
        );
        let f = minimize([-1.2, 1.0], 1.0, 200, |p, out| {
            out.clear();
            out.push(10.0 * (p[1] - p[0] * p[0]));
            out.push(1.0 - p[0]);
        });
        assert!(
            (f.x[0] - 1.0).abs() < 1e-8 && (f.x[1] - 1.0).abs() < 1e-8,
            "{f:?}"
        );
    }
}
