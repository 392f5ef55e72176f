//! `suspmu mu`: bounds of one matrix, or a frequency sweep of a stable system.

use super::*;
use std::time::Instant;

/// μ bounds of one matrix; see [`crate::analysis::mu::mu_bounds`].
///
/// # Errors
/// [`KernelError::Mu`] (structure mismatch, eigenvalue failures),
/// [`KernelError::Failed`] if no upper bound could be certified,
/// [`KernelError::NonFinite`].
pub fn mu_report(m: &CMatrix, blocks: &BlockStructure) -> Result<MuReport, KernelError> {
    mu_report_until(m, blocks, None)
}

/// [`mu_report`] that stops improving the bounds at `deadline` (see
/// [`MuOptions::deadline`]; `time_limit_reached` says so).
///
/// # Errors
/// As [`mu_report`].
pub fn mu_report_until(
    m: &CMatrix,
    blocks: &BlockStructure,
    deadline: Option<Instant>,
) -> Result<MuReport, KernelError> {
    let opts = MuOptions {
        deadline,
        ..MuOptions::default()
    };
    let b = mu_bounds(m, blocks, &opts)?;
    let time_limit_reached = deadline.is_some_and(|d| Instant::now() >= d);
    if b.upper.status == UpperStatus::NotCertified {
        return Err(KernelError::Failed(format!(
            "mu: no upper bound passed its certificate check (sigma_max(M) = {:.6e}); the matrix entries may be too badly scaled",
            b.upper.sigma_max
        )));
    }
    let cert = &b.upper.certificate;
    Ok(MuReport {
        upper: fin("upper", b.upper.value)?,
        lower: fin("lower", b.lower.value)?,
        status: b.upper.status,
        certified: b.upper.certified,
        sigma_max: fin("sigma_max", b.upper.sigma_max)?,
        certificate_max_eig: fin("certificate_max_eig", b.upper.check.max_eig)?,
        certificate_tol: fin("certificate_tol", b.upper.check.tol)?,
        d: DScalingsJson {
            d_rows: complex_json("d.d_rows", &cert.d_rows)?,
            d_cols: complex_json("d.d_cols", &cert.d_cols)?,
        },
        g: complex_json("g", &cert.g)?,
        block_d: fin_vec("block_d", &b.upper.block_d)?,
        block_g: fin_vec("block_g", &b.upper.block_g)?,
        delta: complex_json("delta", &b.lower.delta)?,
        lower_checked: b.lower.checked,
        lower_residual: fin("lower_residual", b.lower.residual)?,
        real_params: fin_vec("real_params", &b.lower.real_params)?,
        time_limit_reached,
    })
}

/// `suspmu mu MATRIX.json [--blocks B] [--out FILE]`: the report on stdout, or in `out`.
///
/// # Errors
/// As [`parse_mu_matrix`], [`parse_blocks_arg`] and [`mu_report`]; [`KernelError::Input`]
/// if no structure is given or it does not fit the matrix.
pub fn mu_matrix_command(
    matrix_path: &Path,
    blocks_arg: Option<&str>,
    out: Option<&Path>,
    run: &KernelRun,
) -> Result<KernelOutput, KernelError> {
    check_out(out)?;
    let src = matrix_path.display().to_string();
    let mm = parse_mu_matrix(&read_text(matrix_path)?, &src)?;
    let blocks = match blocks_arg {
        Some(a) => parse_blocks_arg(a)?,
        None => mm
            .blocks
            .ok_or_else(|| field_err(&src, "blocks", "missing (or give --blocks)"))?,
    };
    blocks
        .check_matrix(mm.m.nrows(), mm.m.ncols())
        .map_err(|e| blocks_err(&src, "blocks", e))?;
    let bar = run.spinner("mu bounds");
    let report = mu_report_until(&mm.m, &blocks, run.deadline);
    bar.finish_and_clear();
    let report = report?;
    let summary = format!(
        "mu: {:.9} <= mu <= {:.9} ({}), sigma_max {:.6}{}",
        report.lower,
        report.upper,
        report.status,
        report.sigma_max,
        if report.time_limit_reached {
            " (time limit reached: the bounds are proven but may be loose)"
        } else {
            ""
        }
    );
    let text = to_json(&report, "stdout")?;
    Ok(KernelOutput::to(out, text, summary))
}

/// A log-spaced frequency grid for a μ sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepGrid {
    /// Lowest frequency (rad/s), positive.
    pub omega_min: f64,
    /// Highest frequency (rad/s), above `omega_min`.
    pub omega_max: f64,
    /// Number of points, `2..=MAX_SWEEP_POINTS`.
    pub points: usize,
}

impl Default for SweepGrid {
    fn default() -> Self {
        Self {
            omega_min: DEFAULT_OMEGA_MIN,
            omega_max: DEFAULT_OMEGA_MAX,
            points: DEFAULT_SWEEP_POINTS,
        }
    }
}

impl SweepGrid {
    /// The grid frequencies.
    ///
    /// # Errors
    /// [`KernelError::Input`] naming the offending option.
    pub fn omegas(&self) -> Result<Vec<f64>, KernelError> {
        if !(self.omega_min.is_finite() && self.omega_min > 0.0) {
            return Err(KernelError::Input(format!(
                "--omega-min must be positive and finite, found {}",
                self.omega_min
            )));
        }
        if !(self.omega_max.is_finite() && self.omega_max > self.omega_min) {
            return Err(KernelError::Input(format!(
                "--omega-max must be finite and above --omega-min = {}, found {}",
                self.omega_min, self.omega_max
            )));
        }
        if !(2..=MAX_SWEEP_POINTS).contains(&self.points) {
            return Err(KernelError::Input(format!(
                "--points must lie in 2..={MAX_SWEEP_POINTS}, found {}",
                self.points
            )));
        }
        Ok(crate::lti::logspace(
            self.omega_min,
            self.omega_max,
            self.points,
        ))
    }
}

/// The system to sweep: `sys` itself, or `F_l(P, K)` when a controller is given (then
/// `sys` must be a plant with `n_meas`, `n_ctrl` matching the controller's size).
///
/// # Errors
/// [`KernelError::Input`] for a plant without controller, a controller of the wrong
/// size or a system without `n_meas`/`n_ctrl`; [`KernelError::Lti`] if the loop is
/// ill-posed.
pub fn sweep_system(
    sys: &SystemFile,
    sys_src: &str,
    controller: Option<(&StateSpace, &str)>,
) -> Result<StateSpace, KernelError> {
    let is_plant = sys.json.n_meas.is_some() || sys.json.n_ctrl.is_some();
    match controller {
        None if is_plant => Err(KernelError::Input(format!(
            "{sys_src} is a plant (it has n_meas/n_ctrl): give --controller K.json to sweep the closed loop F_l(P, K)"
        ))),
        None => Ok(sys.sys.clone()),
        Some((k, k_src)) => {
            let (n_meas, n_ctrl) = sys.json.plant_partition(&sys.sys, sys_src)?;
            if k.ninputs() != n_meas || k.noutputs() != n_ctrl {
                return Err(KernelError::Input(format!(
                    "{k_src}: the controller has {} inputs and {} outputs, but the plant {sys_src} needs {n_meas} inputs (n_meas) and {n_ctrl} outputs (n_ctrl), u = K y",
                    k.ninputs(),
                    k.noutputs()
                )));
            }
            Ok(sys.sys.lft_lower(k)?)
        }
    }
}

/// Block structure of a sweep: `--blocks` if given, else the system file's `blocks`,
/// checked against the swept system's outputs × inputs.
fn sweep_blocks(
    blocks_arg: Option<&str>,
    file: &SystemFile,
    src: &str,
    sys: &StateSpace,
) -> Result<BlockStructure, KernelError> {
    let (blocks, from) = match blocks_arg {
        Some(a) => (parse_blocks_arg(a)?, "--blocks".to_string()),
        None => (
            file.json.blocks.clone().ok_or_else(|| {
                KernelError::Input(format!(
                    "no block structure: give --blocks or a 'blocks' field in {src}"
                ))
            })?,
            format!("{src}: field 'blocks'"),
        ),
    };
    blocks
        .check_matrix(sys.noutputs(), sys.ninputs())
        .map_err(|e| {
            KernelError::Input(format!(
                "{from}: {e} (the swept system has {} outputs and {} inputs)",
                sys.noutputs(),
                sys.ninputs()
            ))
        })?;
    Ok(blocks)
}

/// μ bounds of a stable system on a grid (refined at the peak and at sharp features), as
/// the CSV table `omega_rad_s,mu_upper,mu_lower`; see [`crate::analysis::mu::mu_sweep`].
///
/// # Errors
/// [`KernelError::Input`] for a bad grid, [`KernelError::Mu`] (e.g. an unstable system),
/// [`KernelError::Failed`] if an upper bound could not be certified.
pub fn mu_sweep_table(
    sys: &StateSpace,
    blocks: &BlockStructure,
    grid: &SweepGrid,
) -> Result<(Table, f64, f64), KernelError> {
    mu_sweep_table_run(sys, blocks, grid, &KernelRun::default())
}

/// [`mu_sweep_table`] with a progress bar over the grid and a time limit
/// ([`MuError::TimeLimit`], exit code 3).
///
/// # Errors
/// As [`mu_sweep_table`].
pub fn mu_sweep_table_run(
    sys: &StateSpace,
    blocks: &BlockStructure,
    grid: &SweepGrid,
    run: &KernelRun,
) -> Result<(Table, f64, f64), KernelError> {
    let omegas = grid.omegas()?;
    let mut opts = SweepOptions::default();
    opts.mu.deadline = run.deadline;
    let bar = crate::app::console::progress_bar(run.progress, omegas.len() as u64);
    bar.set_message("mu sweep");
    let sw = mu_sweep_observed(sys, blocks, &omegas, &opts, &|| bar.inc(1));
    bar.finish_and_clear();
    let sw = sw?;
    if let Some(k) = sw.certified.iter().position(|c| !c) {
        return Err(KernelError::Failed(format!(
            "mu sweep: the upper bound at omega = {:.6e} rad/s could not be certified",
            sw.omega[k]
        )));
    }
    let mut table = Table::new(&["omega_rad_s", "mu_upper", "mu_lower"]);
    for k in 0..sw.omega.len() {
        table.rows.push(vec![sw.omega[k], sw.upper[k], sw.lower[k]]);
    }
    let (w, peak) = sw.peak_upper();
    Ok((table, w, peak))
}

/// `suspmu mu --system SYS.json [--controller K.json] [--blocks B] [grid] [--out FILE]`:
/// the CSV on stdout, or in `out`.
///
/// # Errors
/// As [`read_system`], [`sweep_system`], [`parse_blocks_arg`] and [`mu_sweep_table`].
pub fn mu_sweep_command(
    system_path: &Path,
    controller_path: Option<&Path>,
    blocks_arg: Option<&str>,
    grid: &SweepGrid,
    out: Option<&Path>,
    run: &KernelRun,
) -> Result<KernelOutput, KernelError> {
    check_out(out)?;
    grid.omegas()?;
    let src = system_path.display().to_string();
    let file = read_system(system_path)?;
    let controller = match controller_path {
        Some(p) => Some((read_system(p)?.sys, p.display().to_string())),
        None => None,
    };
    let sys = sweep_system(
        &file,
        &src,
        controller.as_ref().map(|(k, s)| (k, s.as_str())),
    )?;
    let blocks = sweep_blocks(blocks_arg, &file, &src, &sys)?;
    let (table, w, peak) = mu_sweep_table_run(&sys, &blocks, grid, run)?;
    let text = table.to_csv("stdout").map_err(|e| match e {
        OutputError::NonFinite { column, .. } => KernelError::NonFinite { field: column },
        other => KernelError::Output(other),
    })?;
    let summary = format!(
        "mu sweep: {} points, peak upper bound {peak:.6} at {w:.6e} rad/s",
        table.rows.len()
    );
    Ok(KernelOutput::to(out, text, summary))
}
