//! `suspmu hinfsyn`: H∞ synthesis on a plant file, with the controller and its
//! certificates.

use super::*;
use crate::lti::Partitioned;

/// One γ test of the iteration, as reported.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GammaTestJson {
    /// The γ tested.
    pub gamma: f64,
    /// Whether the Riccati test accepted it.
    pub feasible: bool,
    /// A rejection that proves nothing: a Riccati solve that failed numerically even after
    /// its retries, or `ρ(X Y) ≥ γ²` only within its error bound from the error estimates
    /// of the solutions (it narrows the search, never the proven `gamma_low`).
    pub inconclusive: bool,
    /// `ρ(X Y)` when both Riccati solutions exist, else `null`.
    pub rho_xy: Option<f64>,
}

/// Result of `suspmu hinfsyn`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HinfsynReport {
    /// Smallest γ the Riccati test accepted (`γ_high`): an upper bound on the optimum
    /// `γ_opt`.
    pub gamma: f64,
    /// Largest γ proven infeasible (`γ_low`): a lower bound on `γ_opt`, never above
    /// `closed_loop_hinf_norm`.
    pub gamma_low: f64,
    /// γ at which the controller was built: `(1 + backoff) gamma`.
    pub gamma_controller: f64,
    /// The back-off used (the requested `--backoff`, default 10⁻³, unless enlarged because
    /// the controller at it failed its check).
    pub backoff: f64,
    /// `‖F_l(P, K)‖∞`, computed independently of the synthesis:
    /// `gamma_low ≤ γ_opt ≤ closed_loop_hinf_norm ≤ gamma_controller`, so
    /// `closed_loop_hinf_norm ≤ (1 + backoff)(1 + tol) γ_opt`.
    pub closed_loop_hinf_norm: f64,
    /// An upper bound on `closed_loop_hinf_norm` proven by an imaginary-axis-free
    /// Hamiltonian: the norm computation's own last level (at most `2·10⁻⁹` above the
    /// value), or
    /// else the verification level `gamma_controller (1 + verify_slack) +
    /// hidden_response_error` if one Hamiltonian test there proves it; `null` when
    /// neither does (eigenvalues near the axis that raise no singular value — clusters
    /// of nearly hidden plant modes in the closed loops of near-optimal controllers). The
    /// value itself is then the Bruinsma–Steinbuch estimate, a lower bound.
    pub closed_loop_hinf_norm_upper: Option<f64>,
    /// Frequency of the closed-loop peak (rad/s); `null` when attained as `ω → ∞`.
    pub closed_loop_peak_omega_rad_s: Option<f64>,
    /// Largest real part of the closed-loop poles (negative).
    pub closed_loop_spectral_abscissa: f64,
    /// Relative residual of the X Riccati equation at `gamma_controller`.
    pub x_riccati_residual: f64,
    /// Relative residual of the Y Riccati equation at `gamma_controller`.
    pub y_riccati_residual: f64,
    /// `ρ(X Y) / γ²` at `gamma_controller` (below 1).
    pub coupling: f64,
    /// `converged`, `max_iterations` or `inconclusive` (the bracket closed only through
    /// inconclusive tests: `gamma` is an upper bound, `gamma_low` the proven lower one).
    pub status: HinfStatus,
    /// Stable modes of the plant uncontrollable from every input or unobservable from
    /// every output to working precision, removed before the Riccati equations (the
    /// bracket is that of the plant without them; `closed_loop_hinf_norm` is measured with
    /// the plant as given).
    pub hidden_modes: usize,
    /// The largest change of the plant's frequency response by that removal (absolute,
    /// on its check frequencies); `closed_loop_hinf_norm` may exceed `gamma_controller` by
    /// at most this.
    pub hidden_response_error: f64,
    /// Number of γ tests.
    pub iterations: usize,
    /// The γ tests in order.
    pub gamma_tests: Vec<GammaTestJson>,
    /// The controller `K` (inputs `y`, outputs `u`, `u = K y`) in the system format.
    pub controller: SystemJson,
}

/// H∞ synthesis on a plant; see [`crate::synth::hinf::hinfsyn`].
///
/// # Errors
/// [`KernelError::Hinf`] (assumptions, infeasibility, verification; bad options),
/// [`KernelError::NonFinite`].
pub fn hinfsyn_report(
    plant: &StateSpace,
    n_meas: usize,
    n_ctrl: usize,
    opts: &HinfOptions,
) -> Result<HinfsynReport, KernelError> {
    let plant = Partitioned::new(plant.clone(), n_meas, n_ctrl)?;
    let sol = hinfsyn(&plant, opts)?;
    let upper = sol.proven_closed_loop_upper(&plant, opts.verify_slack)?;
    let gamma_tests = sol
        .history
        .iter()
        .map(|t| {
            Ok(GammaTestJson {
                gamma: fin("gamma_tests.gamma", t.gamma)?,
                feasible: t.rejection.is_none(),
                inconclusive: t
                    .rejection
                    .as_ref()
                    .is_some_and(|r| !r.proves_infeasibility()),
                rho_xy: t.rho_xy.filter(|r| r.is_finite()),
            })
        })
        .collect::<Result<Vec<_>, KernelError>>()?;
    Ok(HinfsynReport {
        gamma: fin("gamma", sol.gamma)?,
        gamma_low: fin("gamma_low", sol.gamma_low)?,
        gamma_controller: fin("gamma_controller", sol.gamma_controller)?,
        backoff: fin("backoff", sol.backoff)?,
        closed_loop_hinf_norm: fin("closed_loop_hinf_norm", sol.closed_loop_norm)?,
        closed_loop_hinf_norm_upper: upper
            .map(|u| fin("closed_loop_hinf_norm_upper", u))
            .transpose()?,
        closed_loop_peak_omega_rad_s: Some(sol.closed_loop_peak_omega).filter(|w| w.is_finite()),
        closed_loop_spectral_abscissa: fin(
            "closed_loop_spectral_abscissa",
            sol.closed_loop_abscissa,
        )?,
        x_riccati_residual: fin("x_riccati_residual", sol.x_residual)?,
        y_riccati_residual: fin("y_riccati_residual", sol.y_residual)?,
        coupling: fin("coupling", sol.coupling)?,
        status: sol.status,
        hidden_modes: sol.hidden_modes,
        hidden_response_error: fin("hidden_response_error", sol.hidden_response_error)?,
        iterations: sol.iterations,
        gamma_tests,
        controller: system_json("controller", &sol.controller)?,
    })
}

/// `suspmu hinfsyn PLANT.json [--tol T] [--backoff F] [--out FILE]`: the report on stdout,
/// the controller in the system format to `out`.
///
/// # Errors
/// As [`read_system`] (plus a missing or inconsistent `n_meas`/`n_ctrl`) and
/// [`hinfsyn_report`].
pub fn hinfsyn_command(
    plant_path: &Path,
    tol: Option<f64>,
    backoff: Option<f64>,
    out: Option<&Path>,
    run: &KernelRun,
) -> Result<KernelOutput, KernelError> {
    let mut opts = HinfOptions {
        deadline: run.deadline,
        ..HinfOptions::default()
    };
    if let Some(t) = tol {
        opts.tol = t;
        opts.validate()
            .map_err(|e| KernelError::Input(format!("--tol {t}: {e}")))?;
    }
    if let Some(f) = backoff {
        opts.backoff = f;
        opts.validate()
            .map_err(|e| KernelError::Input(format!("--backoff {f}: {e}")))?;
    }
    check_out(out)?;
    let src = plant_path.display().to_string();
    let file = read_system(plant_path)?;
    let (n_meas, n_ctrl) = file.json.plant_partition(&file.sys, &src)?;
    if file.sys.nstates() == 0 {
        // `synth::hinf` assumes at least one state (its LU solves panic on 0×0 blocks).
        return Err(field_err(
            &src,
            "a",
            "the plant has no states; hinfsyn needs a dynamic plant (for a static plant the optimum is a Parrott matrix-dilation problem, which this command does not solve)",
        )
        .into());
    }
    let bar = run.spinner("hinfsyn: gamma bisection");
    let report = hinfsyn_report(&file.sys, n_meas, n_ctrl, &opts);
    bar.finish_and_clear();
    let report = report?;
    let proof = match report.closed_loop_hinf_norm_upper {
        Some(u) => format!("proven below {u:.6e}"),
        None => "no axis-free Hamiltonian proves an upper bound".to_string(),
    };
    let summary = format!(
        "hinfsyn: gamma = {:.6e} (bracket [{:.6e}, {:.6e}], {} tests), controller order {}, closed-loop norm {:.6e} ({proof})",
        report.gamma,
        report.gamma_low,
        report.gamma,
        report.iterations,
        report.controller.a.len(),
        report.closed_loop_hinf_norm
    );
    let file = match out {
        Some(p) => Some((
            p.to_path_buf(),
            to_json(&report.controller, &p.display().to_string())?,
        )),
        None => None,
    };
    Ok(KernelOutput {
        stdout: to_json(&report, "stdout")?,
        file,
        summary,
    })
}

/// Refuses an output path whose folder does not exist or that is a folder, before any
/// computation.
pub(crate) fn check_out(out: Option<&Path>) -> Result<(), KernelError> {
    let Some(p) = out else { return Ok(()) };
    if p.is_dir() {
        return Err(KernelError::Input(format!(
            "--out '{}' is a directory; give a file name",
            p.display()
        )));
    }
    let dir = p
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return Err(KernelError::Input(format!(
            "--out '{}': folder '{}' does not exist",
            p.display(),
            dir.display()
        )));
    }
    Ok(())
}
