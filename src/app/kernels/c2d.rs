//! `suspmu c2d`: the Tustin discretization of a continuous system.

use super::*;

/// `suspmu c2d SYS.json --ts T [--prewarp W] [--out FILE]`: the Tustin discretization of a
/// continuous system ([`crate::lti::tustin`]) as [`DiscreteSystemJson`] on stdout, or in
/// `out` (then stdout stays empty). A plant's `n_meas`, `n_ctrl` and `blocks` are kept.
///
/// # Errors
/// [`KernelError::Input`] for `T` not positive and finite or `W` outside `[0, π/T)`; as
/// [`read_system`]; [`KernelError::Discrete`] if `A` has an eigenvalue at the transform
/// constant (bad input) or the transform overflows (exit code 3).
pub fn c2d_command(
    sys_path: &Path,
    ts: f64,
    prewarp: Option<f64>,
    out: Option<&Path>,
) -> Result<KernelOutput, KernelError> {
    crate::lti::discrete::tustin_constant(ts, prewarp).map_err(|e| {
        let arg = match e {
            DiscreteError::InvalidPrewarp { omega, .. } => format!("--prewarp {omega}"),
            _ => format!("--ts {ts}"),
        };
        KernelError::Input(format!("{arg}: {e}"))
    })?;
    check_out(out)?;
    let file = read_system(sys_path)?;
    let kd = crate::lti::tustin(&file.sys, ts, prewarp)?;
    let mut json = discrete_system_json(&kd, prewarp);
    json.system.n_meas = file.json.n_meas;
    json.system.n_ctrl = file.json.n_ctrl;
    json.system.blocks = file.json.blocks.clone();
    let radius = kd
        .spectral_radius()
        .map_or_else(|_| "not computed".to_string(), |r| format!("{r:.6}"));
    let summary = format!(
        "c2d (tustin): order {}, ts {ts} s{}, spectral radius of A_d {radius}",
        kd.nstates(),
        json.prewarp_rad_s
            .map_or_else(String::new, |w| format!(", prewarped at {w} rad/s")),
    );
    let text = to_json(
        &json,
        &out.map_or_else(|| "stdout".to_string(), |p| p.display().to_string()),
    )?;
    Ok(KernelOutput::to(out, text, summary))
}
