//! Solving on Φ: vertices move in the tangent plane of Φ at their foot point (boundary
//! vertices along the tangent of ∂Φ) and are mapped back onto Φ after every step (walked
//! along Φ where Φ is a mesh, else projected; see `on_surface`), so the
//! proximity terms hold exactly and the normal equations have 2 (f_cp) or 3 (f_bp)
//! unknowns per vertex instead of 3 or 4: about 0.3–0.4 of the factorization's flops.
//!
//! Reduced variables per vertex i, at `rs * i` (rs = 2 for f_cp, 3 for f_bp):
//! (u, w, [r]) with the point y = p + u·a + w·b, p on Φ, (a, b) a tangent basis; the
//! evaluated vertex is π(y) (π̃(y) on the boundary), or the point reached by walking
//! y − p on Φ from p (along ∂Φ on the boundary): both have the derivative (a, b) at 0, but
//! the walk goes across a crease of Φ (and round a corner of ∂Φ) where the projection
//! stops. After an accepted step the chart
//! moves to the new points and (u, w) are reset to 0, so the Jacobian, taken with the
//! basis at the chart point, is exact where it is used.

use cpmesh_lsq::ResidualFamily;
use cpmesh_surface::ReferenceSurface;
use glam::DVec3;
use rayon::prelude::*;
use std::sync::{Arc, Mutex, RwLock};

/// How a vertex may move.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Freedom {
    /// In the tangent plane of Φ, then projected onto Φ.
    Surface,
    /// Along the tangent of ∂Φ, then projected onto ∂Φ (its w does nothing and is a
    /// fixed variable).
    Boundary,
    /// Not at all (pinned corner, fixed vertex).
    Fixed,
}

/// Chart points and tangent bases.
#[derive(Debug, Clone)]
pub(crate) struct ChartData {
    pub base: Vec<DVec3>,
    pub a: Vec<DVec3>,
    pub b: Vec<DVec3>,
}

pub(crate) struct Chart {
    pub data: RwLock<Arc<ChartData>>,
    pub freedom: Vec<Freedom>,
    pub surface: Arc<dyn ReferenceSurface>,
    /// Reduced stride: 2 (f_cp) or 3 (f_bp, radius last).
    pub rs: usize,
    pub norm: Mutex<f64>,
    /// The chart and norm before the last `rebase`, for `undo_rebase`.
    previous: Mutex<Option<(Arc<ChartData>, f64)>>,
}

impl Chart {
    /// A chart at `positions`, projected onto Φ / ∂Φ according to `freedom`.
    pub fn new(
        positions: &[DVec3],
        freedom: Vec<Freedom>,
        surface: Arc<dyn ReferenceSurface>,
        rs: usize,
    ) -> Self {
        let chart = Self {
            data: RwLock::new(Arc::new(ChartData {
                base: positions.to_vec(),
                a: vec![DVec3::X; positions.len()],
                b: vec![DVec3::Y; positions.len()],
            })),
            freedom,
            surface,
            rs,
            norm: Mutex::new(0.0),
            previous: Mutex::new(None),
        };
        let zero = vec![0.0; rs * positions.len()];
        chart.rebase(&zero);
        chart
    }

    pub fn snapshot(&self) -> Arc<ChartData> {
        self.data.read().expect("chart lock").clone()
    }

    /// The evaluated vertex positions for chart coordinates `x`.
    pub fn positions(&self, d: &ChartData, x: &[f64]) -> Vec<DVec3> {
        (0..d.base.len())
            .into_par_iter()
            .map(|i| {
                let (u, w) = (x[self.rs * i], x[self.rs * i + 1]);
                // The chart point itself is on Φ (∂Φ): projecting it again would only
                // cost a closest-point query and add round-off.
                if u == 0.0 && w == 0.0 {
                    return d.base[i];
                }
                let y = d.base[i] + d.a[i] * u + d.b[i] * w;
                match self.freedom[i] {
                    Freedom::Fixed => d.base[i],
                    Freedom::Surface => self.on_surface(d, i, y).point,
                    Freedom::Boundary => self
                        .surface
                        .slide_boundary(d.base[i], d.a[i], u)
                        .unwrap_or(y),
                }
            })
            .collect()
    }

    /// Unprojected points p + u·a + w·b (for the step guard); vertices on ∂Φ where
    /// their slide along it takes them (at a corner of ∂Φ the chart direction is the
    /// mean of both sides', and the straight point would hide the faces the slide
    /// along one side turns over). Interior vertices stay in their tangent planes: with
    /// the walked points the guard cut the steps of cylinder_locally_refined's round on
    /// Φ until it stalled (53 iterations through the boundary relaxation against 18).
    pub fn linear_positions(&self, d: &ChartData, x: &[f64]) -> Vec<DVec3> {
        (0..d.base.len())
            .into_par_iter()
            .map(|i| {
                let (u, w) = (x[self.rs * i], x[self.rs * i + 1]);
                let y = d.base[i] + d.a[i] * u + d.b[i] * w;
                match self.freedom[i] {
                    Freedom::Boundary if u != 0.0 => self
                        .surface
                        .slide_boundary(d.base[i], d.a[i], u)
                        .unwrap_or(y),
                    _ => y,
                }
            })
            .collect()
    }

    /// The point of Φ for the tangent point y = p + u·a + w·b of vertex i: reached by
    /// walking on Φ from p along y − p where Φ can say (a mesh: across its faces, so a
    /// vertex crosses a crease of Φ at the speed the tangent plane promises), else the
    /// closest point to y.
    fn on_surface(&self, d: &ChartData, i: usize, y: DVec3) -> cpmesh_surface::SurfaceProjection {
        self.surface
            .walk(d.base[i], y - d.base[i])
            .unwrap_or_else(|| self.surface.project(y))
    }

    /// Move the chart to the points of `x` and reset their tangent coordinates.
    pub fn rebase(&self, x: &[f64]) {
        let d = self.snapshot();
        let rs = self.rs;
        let frames: Vec<(DVec3, DVec3, DVec3)> = (0..d.base.len())
            .into_par_iter()
            .map(|i| {
                let y = d.base[i] + d.a[i] * x[rs * i] + d.b[i] * x[rs * i + 1];
                match self.freedom[i] {
                    // A basis vector is zero where the vertex cannot move that way, so
                    // the chart's positions and Jacobian agree (the w of a boundary vertex
                    // and both coordinates of a fixed one do nothing).
                    Freedom::Fixed => (d.base[i], DVec3::ZERO, DVec3::ZERO),
                    Freedom::Surface => {
                        let pr = self.on_surface(&d, i, y);
                        let (a, b) = pr.normal.any_orthonormal_pair();
                        (pr.point, a, b)
                    }
                    Freedom::Boundary => {
                        let on = self
                            .surface
                            .slide_boundary(d.base[i], d.a[i], x[rs * i])
                            .unwrap_or(y);
                        match self.surface.boundary_chart(on) {
                            Some(bp) => (bp.point, bp.tangent, DVec3::ZERO),
                            None => (y, d.a[i], DVec3::ZERO),
                        }
                    }
                }
            })
            .collect();
        let norm = frames
            .iter()
            .map(|f| f.0.abs().max_element())
            .fold(0.0, f64::max);
        let old_norm = std::mem::replace(&mut *self.norm.lock().expect("norm lock"), norm);
        let new = ChartData {
            base: frames.iter().map(|f| f.0).collect(),
            a: frames.iter().map(|f| f.1).collect(),
            b: frames.iter().map(|f| f.2).collect(),
        };
        let old = std::mem::replace(&mut *self.data.write().expect("chart lock"), Arc::new(new));
        *self.previous.lock().expect("chart lock") = Some((old, old_norm));
    }

    /// Return to the chart before the last `rebase` (whose point was rejected).
    pub fn undo_rebase(&self) {
        if let Some((data, norm)) = self.previous.lock().expect("chart lock").take() {
            *self.data.write().expect("chart lock") = data;
            *self.norm.lock().expect("norm lock") = norm;
        }
    }
}

/// A residual family written for full coordinates (stride 3: x, y, z; stride 4: x, y,
/// z, r) evaluated through the chart: its Jacobian is chained with the tangent bases.
pub(crate) struct OnChart<F: ResidualFamily> {
    pub inner: F,
    /// Full stride of `inner` (3 or 4).
    pub fs: usize,
    pub chart: Arc<Chart>,
    snapshot: Arc<ChartData>,
    full_x: Vec<f64>,
    arity: usize,
    /// Per block, the reduced slot of each full variable (its vertex's u slot, or its
    /// radius slot): fixed by the connectivity, so found once here rather than by a
    /// search in every evaluation.
    slot_of: Vec<u8>,
}

const MAX_ARITY: usize = 16;
const MAX_ROWS: usize = 4;

impl<F: ResidualFamily> OnChart<F> {
    pub fn new(inner: F, fs: usize, chart: Arc<Chart>) -> Self {
        let mut full = [0usize; MAX_ARITY];
        let arity = if inner.is_empty() {
            0
        } else {
            let k = inner.arity();
            inner.variables(0, &mut full[..k]);
            Self::slots(&full[..k], fs, chart.rs, &mut [0usize; MAX_ARITY])
        };
        let snapshot = chart.snapshot();
        let k = inner.arity();
        let mut slot_of = vec![0u8; k * inner.len()];
        let rs = chart.rs;
        slot_of
            .par_chunks_exact_mut(k.max(1))
            .enumerate()
            .for_each(|(b, so)| {
                let mut full = [0usize; MAX_ARITY];
                inner.variables(b, &mut full[..k]);
                let mut out = [0usize; MAX_ARITY];
                let n = Self::slots(&full[..k], fs, rs, &mut out);
                for (j, &fi) in full[..k].iter().enumerate() {
                    let (v, c) = vertex_and_component(fi, fs);
                    let want = if c < 3 { rs * v } else { rs * v + 2 };
                    so[j] = out[..n]
                        .iter()
                        .position(|&s| s == want)
                        .expect("every full variable has a slot") as u8;
                }
            });
        Self {
            inner,
            fs,
            chart,
            snapshot,
            full_x: Vec::new(),
            arity,
            slot_of,
        }
    }

    /// Reduced variables of a block given its full variables: per distinct vertex its
    /// two tangent coordinates (in order of first appearance), radii where they appear.
    fn slots(full: &[usize], fs: usize, rs: usize, out: &mut [usize; MAX_ARITY]) -> usize {
        let mut n = 0;
        for &fi in full {
            let (v, c) = vertex_and_component(fi, fs);
            if c < 3 {
                if !out[..n].contains(&(rs * v)) {
                    out[n] = rs * v;
                    out[n + 1] = rs * v + 1;
                    n += 2;
                }
            } else {
                out[n] = rs * v + 2;
                n += 1;
            }
        }
        n
    }
}

impl<F: ResidualFamily> ResidualFamily for OnChart<F> {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn len(&self) -> usize {
        self.inner.len()
    }
    fn rows(&self) -> usize {
        self.inner.rows()
    }
    fn arity(&self) -> usize {
        self.arity
    }
    fn variables(&self, b: usize, vars: &mut [usize]) {
        let k = self.inner.arity();
        let mut full = [0usize; MAX_ARITY];
        self.inner.variables(b, &mut full[..k]);
        let mut out = [0usize; MAX_ARITY];
        let n = Self::slots(&full[..k], self.fs, self.chart.rs, &mut out);
        vars.copy_from_slice(&out[..n]);
    }
    fn evaluate(&self, b: usize, _x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
        let (k, rows, fs) = (self.inner.arity(), self.inner.rows(), self.fs);
        let Some(jac) = jac else {
            self.inner.evaluate(b, &self.full_x, r, None);
            return;
        };
        let mut full = [0usize; MAX_ARITY];
        self.inner.variables(b, &mut full[..k]);
        let mut jf = [0.0; MAX_ARITY * MAX_ROWS];
        self.inner
            .evaluate(b, &self.full_x, r, Some(&mut jf[..rows * k]));
        let n = self.arity;
        let slot_of = &self.slot_of[b * k..(b + 1) * k];
        jac[..rows * n].fill(0.0);
        let d = &self.snapshot;
        for (j, &fi) in full[..k].iter().enumerate() {
            let (v, c) = vertex_and_component(fi, fs);
            let slot = slot_of[j] as usize;
            if c < 3 {
                let (a, bb) = (d.a[v].to_array()[c], d.b[v].to_array()[c]);
                for row in 0..rows {
                    jac[row * n + slot] += jf[row * k + j] * a;
                    jac[row * n + slot + 1] += jf[row * k + j] * bb;
                }
            } else {
                for row in 0..rows {
                    jac[row * n + slot] += jf[row * k + j];
                }
            }
        }
    }
    fn prepare(&mut self, x: &[f64]) {
        self.snapshot = self.chart.snapshot();
        let positions = self.chart.positions(&self.snapshot, x);
        let (fs, rs) = (self.fs, self.chart.rs);
        let mut full = vec![0.0; fs * positions.len()];
        for (i, p) in positions.iter().enumerate() {
            full[fs * i..fs * i + 3].copy_from_slice(&p.to_array());
            if fs == 4 {
                full[4 * i + 3] = x[rs * i + 2];
            }
        }
        self.full_x = full;
        self.inner.prepare(&self.full_x);
    }
}

/// (vertex, component) of full variable `fi` with `fs` variables per vertex. The
/// strides are 3 or 4: dividing by a constant is a multiply, by a runtime value a
/// hardware division, and these run for every Jacobian entry of every evaluation
/// (they were half of an f_cp evaluation at 16k unknowns).
#[inline]
fn vertex_and_component(fi: usize, fs: usize) -> (usize, usize) {
    match fs {
        3 => (fi / 3, fi % 3),
        4 => (fi / 4, fi % 4),
        _ => (fi / fs, fi % fs),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::residuals::{BpEdgeTerm, CpEdgeTerm};
    use cpmesh_surface::analytic::{Domain, Height, HeightField};

    /// Central differences through `prepare` at every perturbed point (the chart family
    /// evaluates at positions computed in `prepare`, so a frozen-reference check would see
    /// nothing). At chart coordinates 0 the derivative of π(p + u·a + w·b) is exactly
    /// (a, b), so analytic and numeric Jacobians agree to the difference's accuracy
    /// (~1e-8 with h = 1e-6 on O(10) data); a wrong chain rule is off by O(1).
    fn fd_error<F: ResidualFamily>(fam: &mut OnChart<F>, n_vars: usize) -> f64 {
        let x0 = vec![0.0; n_vars];
        let (rows, k) = (fam.rows(), fam.arity());
        let mut worst: f64 = 0.0;
        for b in 0..fam.len() {
            let mut vars = vec![0; k];
            fam.variables(b, &mut vars);
            let mut r = vec![0.0; rows];
            let mut jac = vec![0.0; rows * k];
            fam.prepare(&x0);
            fam.evaluate(b, &x0, &mut r, Some(&mut jac));
            for (j, &v) in vars.iter().enumerate() {
                let h = 1e-6;
                let (mut xp, mut xm) = (x0.clone(), x0.clone());
                xp[v] += h;
                xm[v] -= h;
                let (mut rp, mut rm) = (vec![0.0; rows], vec![0.0; rows]);
                fam.prepare(&xp);
                fam.evaluate(b, &xp, &mut rp, None);
                fam.prepare(&xm);
                fam.evaluate(b, &xm, &mut rm, None);
                for row in 0..rows {
                    let fd = (rp[row] - rm[row]) / (2.0 * h);
                    worst = worst.max((jac[row * k + j] - fd).abs() / fd.abs().max(1.0));
                }
            }
        }
        worst
    }

    #[test]
    fn chart_jacobians_match_finite_differences() {
        let s: Arc<dyn ReferenceSurface> = Arc::new(HeightField::new(
            Height::Bump {
                amplitude: 4.0,
                width: 5.0,
            },
            Domain::Disk { radius: 4.0 },
        ));
        let pts = vec![
            DVec3::new(0.0, 0.0, 3.0),
            DVec3::new(1.5, 0.2, 2.0),
            DVec3::new(0.3, 1.4, 2.2),
            DVec3::new(-1.2, -0.9, 1.0),
            DVec3::new(4.0, 0.1, 0.0),
        ];
        let freedom = vec![
            Freedom::Surface,
            Freedom::Surface,
            Freedom::Surface,
            Freedom::Surface,
            Freedom::Boundary,
        ];
        for rs in [2, 3] {
            let chart = Arc::new(Chart::new(&pts, freedom.clone(), s.clone(), rs));
            if rs == 2 {
                let mut f = OnChart::new(
                    CpEdgeTerm {
                        quads: vec![[0, 1, 2, 3], [1, 4, 2, 0]],
                    },
                    3,
                    chart,
                );
                let e = fd_error(&mut f, rs * pts.len());
                assert!(e < 1e-6, "cp chart Jacobian error {e}");
            } else {
                let mut f = OnChart::new(
                    BpEdgeTerm {
                        edges: vec![[0, 1], [1, 4], [2, 3]],
                    },
                    4,
                    chart,
                );
                let e = fd_error(&mut f, rs * pts.len());
                assert!(e < 1e-6, "bp chart Jacobian error {e}");
            }
        }
    }

    /// A saddle over a disk of radius 3 and a chart of two points near it: one inside
    /// (free on Φ), one outside the rim (on ∂Φ), two tangent unknowns each.
    fn saddle_chart() -> (Arc<dyn ReferenceSurface>, Chart) {
        let s: Arc<dyn ReferenceSurface> = Arc::new(HeightField::new(
            Height::Saddle { curvature: 0.1 },
            Domain::Disk { radius: 3.0 },
        ));
        let pts = vec![DVec3::new(0.5, 0.5, 1.0), DVec3::new(3.2, 0.0, 0.0)];
        let chart = Chart::new(
            &pts,
            vec![Freedom::Surface, Freedom::Boundary],
            s.clone(),
            2,
        );
        (s, chart)
    }

    #[test]
    fn rebase_keeps_points_on_the_surface() {
        let (s, chart) = saddle_chart();
        chart.rebase(&[0.3, -0.2, 0.4, 0.0]);
        let d = chart.snapshot();
        let on = s.project(d.base[0]);
        assert!((on.point - d.base[0]).length() < 1e-12);
        assert!(d.a[0].dot(on.normal).abs() < 1e-12 && d.b[0].dot(on.normal).abs() < 1e-12);
        assert!(((d.base[1].x.powi(2) + d.base[1].y.powi(2)).sqrt() - 3.0).abs() < 1e-12);
    }

    #[test]
    fn undo_rebase_returns_to_the_previous_chart_and_zero_is_the_chart_point() {
        let (_, chart) = saddle_chart();
        let before = chart.snapshot();
        let norm_before = *chart.norm.lock().unwrap();
        chart.rebase(&[0.3, -0.2, 0.4, 0.0]);
        assert_ne!(chart.snapshot().base, before.base);
        chart.undo_rebase();
        let after = chart.snapshot();
        // The very same data, not a recomputation: a rejected trial leaves no trace.
        assert!(Arc::ptr_eq(&before, &after));
        assert_eq!(*chart.norm.lock().unwrap(), norm_before);
        // At zero chart coordinates the evaluated points are the chart points exactly.
        assert_eq!(chart.positions(&after, &[0.0; 4]), after.base);
    }
}
