//! The order search of a design: the admissibility test of a reduced controller on the
//! sampled flexible vehicles and the `reduction_<design>.csv` table.

use crate::config::Spec;
use crate::io;
use crate::lti::StateSpace;
use crate::reduce::order_search::ReductionOutcome;
use std::fmt::Write as _;

/// The admissibility test of a reduced controller: closed-loop stability (every pole
/// `Re λ < −`[`crate::sim::bump::DEFAULT_STABILITY_MARGIN`]) on every sampled flexible
/// vehicle of `suspmu simulate` (`[simulation] samples` random draws and the 32 vertices
/// of the uncertainty box, [`crate::app::simulate::sampled_vehicles`]): the order search
/// certifies robust stability on the rigid plant only.
pub(crate) fn sampled_flexible_check(
    spec: &Spec,
    k: &StateSpace,
    deadline: Option<std::time::Instant>,
) -> Result<(), String> {
    let r = crate::app::plants::sampled_vehicles(
        spec,
        &[("candidate".to_string(), k.clone())],
        deadline,
        &|| {},
    )
    .map_err(|e| format!("sampled flexible vehicles: {e}"))?;
    let d = r
        .designs
        .get("candidate")
        .ok_or_else(|| "sampled flexible vehicles: no result".to_string())?;
    if d.stable == r.samples && r.samples > 0 {
        return Ok(());
    }
    let worst = d.worst.map_or(f64::NAN, |w| w.max_real_part);
    Err(format!(
        "{} of {} sampled flexible vehicles not stable with margin {:e} 1/s (worst pole Re = {worst:.3e} 1/s)",
        r.samples - d.stable,
        r.samples,
        crate::sim::bump::DEFAULT_STABILITY_MARGIN
    ))
}

/// `reduction_<design>.csv` of an order search: header `order,method,reduced_order,error_bound,
/// hinf_error,stable,max_real_part,mu_rp,mu_rp_complete,mu_np,mu_rs,verdict`, one line
/// per row. Values not computed are empty fields (never NaN); `stable` and
/// `mu_rp_complete` are `true`/`false`, `method` and `verdict` words.
pub fn reduction_csv(outcome: &ReductionOutcome) -> String {
    let mut out = String::from(
        "order,method,reduced_order,error_bound,hinf_error,stable,max_real_part,mu_rp,\
         mu_rp_complete,mu_np,mu_rs,verdict\n",
    );
    let num = |v: Option<f64>| match v {
        Some(x) if x.is_finite() => io::format_number(x),
        _ => String::new(),
    };
    for r in &outcome.rows {
        let method = r.method;
        // Writing to a String cannot fail.
        let _ = writeln!(
            out,
            "{},{method},{},{},{},{},{},{},{},{},{},{}",
            r.order,
            r.reduced_order,
            num(Some(r.error_bound)),
            num(r.hinf_error),
            r.stable,
            num(Some(r.max_real_part)),
            num(r.mu_rp),
            r.mu_rp_complete,
            num(r.mu_np),
            num(r.mu_rs),
            r.verdict
        );
    }
    out
}
