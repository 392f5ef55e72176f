//! `suspmu reduce`: a reduced model with its Hankel singular values and error bounds.

use super::*;

/// Result of `suspmu reduce`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReduceReport {
    /// `balanced` or `hankel`.
    pub method: Method,
    /// The order asked for.
    pub requested_order: usize,
    /// The actual order of `reduced` (lower when fewer Hankel singular values are
    /// numerically non-zero, or, Hankel-norm method, when `σ_r = σ_{r+1}`).
    pub order: usize,
    /// Antistable states kept exactly (not reduced).
    pub n_unstable: usize,
    /// Hankel singular values of the stable part, descending.
    pub hankel_singular_values: Vec<f64>,
    /// A-priori bound on `‖G − G_r‖∞`: `2 Σ_{i>r} σ_i` (balanced) or `Σ_{i>r} σ_i`
    /// (Hankel-norm).
    pub error_bound: f64,
    /// Lower bound `σ_{r+1} ≤ ‖G − G_r‖∞`.
    pub error_lower_bound: f64,
    /// `‖G − G_r‖∞`, attained at `hinf_error_peak_omega_rad_s` (within a relative 2e-9).
    pub hinf_error: f64,
    /// Certified upper bound on `‖G − G_r‖∞` (Bruinsma–Steinbuch).
    pub hinf_error_upper: f64,
    /// Frequency of the error peak (rad/s); `null` when attained as `ω → ∞`.
    pub hinf_error_peak_omega_rad_s: Option<f64>,
    /// `hinf_error ≤ error_bound` (to a relative 1e-6), the theory's guarantee.
    pub bound_holds: bool,
    /// The reduced system in the system format.
    pub reduced: SystemJson,
}

/// `‖G − G_r‖∞` where `G` and `G_r` share their antistable part exactly: the norm of the
/// difference of their stable parts.
fn reduction_error(
    g: &StateSpace,
    gr: &StateSpace,
    n_unstable: usize,
) -> Result<crate::lti::norm::HinfNorm, KernelError> {
    let e = if n_unstable == 0 {
        reduce::difference(g, gr)?
    } else {
        let margin = crate::lti::DEFAULT_STABILITY_MARGIN;
        let gs = reduce::stable_antistable_split(g, margin)?.stable;
        let grs = reduce::stable_antistable_split(gr, margin)?.stable;
        reduce::difference(&gs, &grs)?
    };
    Ok(hinf_norm(&e)?)
}

/// Reduces `sys` to order `order`; see [`crate::reduce::reduce`].
///
/// # Errors
/// [`KernelError::Reduce`] (an order below the antistable part, kernel failures),
/// [`KernelError::Norm`], [`KernelError::NonFinite`].
pub fn reduce_report(
    sys: &StateSpace,
    order: usize,
    method: Method,
) -> Result<ReduceReport, KernelError> {
    let red = reduce::reduce(sys, order, method)?;
    let (value, upper, peak) = if red.sys.nstates() == sys.nstates() {
        (0.0, 0.0, None)
    } else {
        let e = reduction_error(sys, &red.sys, red.n_unstable)?;
        (
            e.value,
            e.upper,
            Some(e.peak_omega).filter(|w| w.is_finite()),
        )
    };
    let error_bound = fin("error_bound", red.error_bound)?;
    let hinf_error = fin("hinf_error", value)?;
    Ok(ReduceReport {
        method,
        requested_order: order,
        order: red.order,
        n_unstable: red.n_unstable,
        hankel_singular_values: fin_vec("hankel_singular_values", &red.hsv)?,
        error_bound,
        error_lower_bound: fin("error_lower_bound", red.lower_bound)?,
        hinf_error,
        hinf_error_upper: fin("hinf_error_upper", upper)?,
        hinf_error_peak_omega_rad_s: peak,
        bound_holds: hinf_error <= error_bound * (1.0 + BOUND_SLACK) + f64::EPSILON,
        reduced: system_json("reduced", &red.sys)?,
    })
}

/// `suspmu reduce SYS.json --order R [--method M] [--out FILE]`: the report on stdout, the
/// reduced system in the system format to `out`.
///
/// # Errors
/// As [`read_system`] and [`reduce_report`].
pub fn reduce_command(
    sys_path: &Path,
    order: usize,
    method: Method,
    out: Option<&Path>,
    run: &KernelRun,
) -> Result<KernelOutput, KernelError> {
    check_out(out)?;
    let file = read_system(sys_path)?;
    let bar = run.spinner("reduce");
    let report = reduce_report(&file.sys, order, method);
    bar.finish_and_clear();
    let report = report?;
    let summary = format!(
        "reduce ({method}): order {} -> {}, hinf error {:.6e} (a-priori bound {:.6e})",
        file.sys.nstates(),
        report.order,
        report.hinf_error,
        report.error_bound
    );
    let file = match out {
        Some(p) => Some((
            p.to_path_buf(),
            to_json(&report.reduced, &p.display().to_string())?,
        )),
        None => None,
    };
    Ok(KernelOutput {
        stdout: to_json(&report, "stdout")?,
        file,
        summary,
    })
}
