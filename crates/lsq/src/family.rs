/// A family of residual blocks of identical shape: `rows()` residual rows depending on
/// `arity()` variables each. Blocks are evaluated in parallel, so evaluation takes `&self`.
pub trait ResidualFamily: Send + Sync {
    /// Name used in summaries and error messages.
    fn name(&self) -> &str;
    /// Number of blocks.
    fn len(&self) -> usize;
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Residual rows per block.
    fn rows(&self) -> usize;
    /// Variables per block.
    fn arity(&self) -> usize;
    /// Write the global indices of the variables block `b` touches into `vars`
    /// (length `arity()`). Must not depend on `x` (the sparsity pattern is fixed).
    fn variables(&self, b: usize, vars: &mut [usize]);
    /// Evaluate block `b` at `x` (the full variable vector): residuals into `r`
    /// (length `rows()`), and if `jac` is given the Jacobian, row-major
    /// `rows() × arity()`, columns in the order of `variables`.
    fn evaluate(&self, b: usize, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>);
    /// Called by the engine whenever it is about to evaluate at a new point `x` (trial or
    /// accepted), before any `evaluate`. Families that linearise around a moving
    /// reference (closest-point projections, tangent planes) update that reference here.
    fn prepare(&mut self, x: &[f64]) {
        let _ = x;
    }
}

/// A guard on trial points: a step the guard refuses is treated like a step that did
/// not reduce the cost (damping goes up, the step is shortened).
pub trait StepCheck: Send + Sync {
    fn admissible(&self, x_old: &[f64], x_new: &[f64]) -> bool;
    /// The largest factor α ∈ (0, 1] by which the proposed step x_new − x_old may be
    /// taken (a trust region in the problem's own terms, such as "no vertex moves more
    /// than half its shortest edge"). The engine shortens the step to α before testing
    /// `admissible`; the default takes the whole step.
    fn max_step_scale(&self, x_old: &[f64], x_new: &[f64]) -> f64 {
        let _ = (x_old, x_new);
        1.0
    }
    /// Whether the starting point `x` satisfies what `admissible` asks of every trial
    /// point. When it does not (a face already turned past what the check allows),
    /// every step would be cut to nothing and the damping searched up to its bound for
    /// one factorization after another; the engine stops at once instead
    /// ([`crate::StopReason::InadmissibleStart`], no iteration). Default: true.
    fn start_admissible(&self, x: &[f64]) -> bool {
        let _ = x;
        true
    }
    /// Whether the variables are coordinates in a moving chart (tangent-plane offsets
    /// of points kept on a surface): then the engine calls `retract` on every admissible
    /// trial point before evaluating it, judges the step by the residuals at the
    /// retracted point (where the solver would go) and evaluates the Jacobian there
    /// once; a rejected step is followed by `undo_retract`. Default: false.
    fn retracts(&self) -> bool {
        false
    }
    /// Move the chart to the point `x` and rewrite `x` in it (typically to zeros). The
    /// chart lives behind interior mutability shared with the residual families.
    /// Called only when `retracts()`; default: nothing.
    fn retract(&self, x: &mut [f64]) {
        let _ = x;
    }
    /// Whether the point the last `retract` moved to is still admissible: the retraction
    /// (a projection) can undo what `admissible` checked on the unprojected point, for
    /// instance by merging two points projected onto the same corner of a boundary.
    /// A `false` rejects the step like an inadmissible one (`undo_retract` follows).
    /// Default: true.
    fn retracted_admissible(&self) -> bool {
        true
    }
    /// Return the chart to where it was before the last `retract` (its trial point was
    /// rejected). Default: nothing.
    fn undo_retract(&self) {}
    /// Size of the current point (its largest component) for the relative step test,
    /// when `x` are chart coordinates (near zero) rather than the point itself.
    /// Default: max|x_j|.
    fn norm_hint(&self) -> Option<f64> {
        None
    }
}
