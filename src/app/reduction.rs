//! The order search of a design: the admissibility tests of a reduced controller (the
//! nominal ride and the sampled flexible vehicles) and the `reduction_<design>.csv` table.

use crate::config::Spec;
use crate::io;
use crate::lti::StateSpace;
use crate::reduce::order_search::{NominalRideCheck, ReductionOutcome};
use std::fmt::Write as _;

/// The admissibility test of a reduced controller: closed-loop stability (every pole
/// `Re λ < −`[`crate::sim::bump::DEFAULT_STABILITY_MARGIN`]) on every sampled flexible
/// vehicle of `suspmu simulate` (`[simulation] samples` random draws and the 32 vertices
/// of the uncertainty box, [`crate::app::simulate::sampled_vehicles`]): the order search
/// certifies robust stability on the rigid plant only. It stops at the first vehicle that
/// fails ([`crate::sim::sampled::first_unstable`]), which it names.
pub(crate) fn sampled_flexible_check(
    spec: &Spec,
    k: &StateSpace,
    deadline: Option<std::time::Instant>,
) -> Result<(), String> {
    use crate::sim::sampled::{first_unstable, SampledVerdict, VERTICES};
    let model = crate::app::plants::sampled_model(spec, deadline, &|| {});
    let total = spec.simulation.samples + VERTICES;
    match first_unstable(model, spec.simulation.samples, spec.simulation.seed, k)
        .map_err(|e| format!("sampled flexible vehicles: {e}"))?
    {
        SampledVerdict::Stable(n) if n > 0 => Ok(()),
        SampledVerdict::Stable(_) => {
            Err("sampled flexible vehicles: no vehicle model could be built".to_string())
        }
        SampledVerdict::Unstable(u) => Err(format!(
            "sampled flexible vehicle {} of {total} ({}) not stable with margin {:e} 1/s (pole Re = {:.3e} 1/s; the check stops at the first)",
            u.index + 1,
            if u.index < spec.simulation.samples {
                "a random draw"
            } else {
                "a vertex of the uncertainty box"
            },
            crate::sim::bump::DEFAULT_STABILITY_MARGIN,
            u.max_real_part
        )),
    }
}

/// The comfort and road-holding metrics the ride-keeping test compares, those the ride
/// budget holds (the actuator forces are not: a reduced controller may use a little more
/// or less force).
const RIDE_KEPT: [&str; 6] = crate::app::budget::BUDGETED;

/// The order search's nominal-ride test ([`ride_keep_check`]): its record for
/// `summary.json` and the test of a candidate `K_r`.
pub(crate) struct RideKeep {
    /// What is tested.
    pub record: NominalRideCheck,
    /// `Ok` if `K_r` keeps the ride, else the metric it loses.
    pub test: Box<CandidateTest>,
}

/// An admissibility test of a reduced controller: `Ok` or why it is rejected.
pub(crate) type CandidateTest = dyn Fn(&StateSpace) -> Result<(), String>;

/// The ride-keeping test of a reduced controller, when the config names a road
/// (`[ride] class` or `gd_n0`): on the nominal flexible vehicle at `[ride] speed`, every
/// comfort and road-holding RMS metric `m` ([`crate::ride::spectral_metrics`], exact
/// spectral integration) of `K_r` must satisfy
/// `(m(K_r) − m(K)) / m(passive) ≤ ride_keep` (`[reduction] ride_keep`, default
/// [`crate::config::DEFAULT_RIDE_KEEP`]), `K` the full controller.
/// μ_RP certifies the worst frequency only; the ride integrates over the band, so a
/// truncation that keeps μ can still give back much of the full controller's comfort
/// (measured on `gaspar2003-ride.toml` at 20 m/s: the order-6 Hankel truncation of the
/// complex controller kept μ at 0.988 but rode at 0.912 × passive against the full
/// controller's 0.897). Returns `None` without a road or with an infinite `ride_keep`,
/// otherwise the test's record for `summary.json` and the test.
///
/// # Errors
/// A message when the ride model cannot be built or the full controller's (or the passive
/// car's) nominal loop cannot be evaluated.
pub(crate) fn ride_keep_check(spec: &Spec, full: &StateSpace) -> Result<Option<RideKeep>, String> {
    use crate::ride::{ride_model, spectral_metrics, SpectralSettings};
    let Some(level) = spec.ride.level.filter(|_| spec.ride_keep.is_finite()) else {
        return Ok(None);
    };
    let keep = spec.ride_keep;
    let what = |stage: &str, e: &dyn std::fmt::Display| format!("nominal ride, {stage}: {e}");
    let road = spec.ride.road(level).map_err(|e| what("road", &e))?;
    let record = NominalRideCheck {
        speed_m_s: road.speed,
        gd_n0_m3: road.gd_n0,
        budget: keep,
    };
    let car = spec.vehicle;
    let g = crate::vehicle::flexible(&car, &spec.flexible).map_err(|e| what("model", &e))?;
    let model = ride_model(&car, &g, &spec.actuator).map_err(|e| what("model", &e))?;
    let settings = SpectralSettings::default();
    let metrics = move |k: Option<&StateSpace>| {
        spectral_metrics(&model, k, &road, &settings).map(|r| r.metrics.as_array())
    };
    let passive = metrics(None).map_err(|e| what("passive car", &e))?;
    let kept = metrics(Some(full)).map_err(|e| what("full controller", &e))?;
    let speed = record.speed_m_s;
    let test = move |k: &StateSpace| -> Result<(), String> {
        let reduced = metrics(Some(k)).map_err(|e| what("reduced controller", &e))?;
        for (i, name) in RIDE_KEPT.iter().enumerate() {
            let (r, f) = (reduced[i] / passive[i], kept[i] / passive[i]);
            if r - f > keep {
                return Err(format!(
                    "nominal ride at {speed} m/s: {name} {r:.4} x passive against the full controller's {f:.4} (more than {keep} x passive lost)"
                ));
            }
        }
        Ok(())
    };
    Ok(Some(RideKeep {
        record,
        test: Box::new(test),
    }))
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
