//! The residual family every regularized problem needs: variables pulled to targets.

use crate::ResidualFamily;

/// Pulls runs of `dim` consecutive variables to their targets: block b is
/// r = (x[first + dim·b + k] − targets[dim·b + k]) / scale, k < dim; one block per
/// `dim` targets. For closeness to a start (points: dim 3) or a fading regularizer
/// (targets 0), divided by a length scale so that weights are dimensionless.
pub struct Targets<'a> {
    pub name: &'static str,
    /// Index of the first variable of block 0.
    pub first: usize,
    /// Variables per block.
    pub dim: usize,
    pub targets: &'a [f64],
    pub scale: f64,
}

impl ResidualFamily for Targets<'_> {
    fn name(&self) -> &str {
        self.name
    }
    fn len(&self) -> usize {
        self.targets.len() / self.dim.max(1)
    }
    fn rows(&self) -> usize {
        self.dim
    }
    fn arity(&self) -> usize {
        self.dim
    }
    fn variables(&self, b: usize, vars: &mut [usize]) {
        for (k, v) in vars.iter_mut().enumerate() {
            *v = self.first + self.dim * b + k;
        }
    }
    fn evaluate(&self, b: usize, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
        let s = 1.0 / self.scale;
        let (d, at) = (self.dim, self.first + self.dim * b);
        for k in 0..d {
            r[k] = (x[at + k] - self.targets[d * b + k]) * s;
        }
        if let Some(j) = jac {
            j.fill(0.0);
            for k in 0..d {
                j[k * d + k] = s;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check_jacobian;

    #[test]
    fn jacobian_and_residual() {
        let targets = [1.0, 2.0, 3.0, -1.0, 0.5, 4.0];
        let mut t = Targets {
            name: "closeness",
            first: 2,
            dim: 3,
            targets: &targets,
            scale: 2.0,
        };
        let x = [9.0, 9.0, 1.0, 2.0, 5.0, 0.0, 0.0, 0.0];
        assert_eq!(t.len(), 2);
        // Central differences of a linear function are exact up to rounding.
        assert!(check_jacobian(&mut t, &x, 1e-6) < 1e-9);
        let mut r = [0.0; 3];
        t.evaluate(0, &x, &mut r, None);
        assert_eq!(r, [0.0, 0.0, 1.0]);
    }
}
