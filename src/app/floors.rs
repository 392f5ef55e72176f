//! The controller-independent floor of a design and the analysis grid it shares with the
//! final analyses ([`crate::app::verdict`]), and the words of the floor line.

use crate::app::AppError;
use crate::config::{DesignMethod, Spec};
use crate::plant::{GeneralizedPlant, Structure};
use crate::synth::floor::{self, Floor};

/// Longest ray (in units of the parameter ranges) searched by the mixed floor: parameters
/// stay physical (`1 + d t > 0`).
fn floor_ray_cap(spec: &Spec) -> f64 {
    let u = &spec.uncertainty;
    let dmax = [u.d_ms, u.d_ksf, u.d_ksr, u.d_ktf, u.d_ktr]
        .into_iter()
        .fold(0.0f64, f64::max);
    if dmax > 0.0 {
        (0.9 / dmax).min(2.0)
    } else {
        1.0
    }
}

/// The controller-independent floor of a design on its own structure
/// ([`crate::synth::floor`]).
///
/// # Errors
/// [`AppError::Floor`] if the plant does not match its structure.
pub fn design_floor(spec: &Spec, p: &GeneralizedPlant) -> Result<Floor, AppError> {
    let omegas = analysis_grid(spec).omegas;
    let r = match p.structure {
        Structure::Complex => floor::nominal_floor(&p.plant, &omegas),
        Structure::Mixed => floor::mixed_floor(&p.plant, &omegas, floor_ray_cap(spec)),
    };
    r.map_err(AppError::Floor)
}

/// The analysis grid of a design ([`crate::app::verdict::analysis_grid`] of the synthesis
/// grid): the floor, the final analyses and the order search use it.
pub fn analysis_grid(spec: &Spec) -> crate::app::verdict::AnalysisGrid {
    crate::app::verdict::analysis_grid(&spec.synthesis.grid.omegas(), "synthesis.omega_points")
}

/// [`crate::app::verdict::final_analysis_sweeps`] of a half-car design.
pub fn final_analysis_sweeps(spec: &Spec, structures: usize) -> f64 {
    crate::app::verdict::final_analysis_sweeps(
        spec.synthesis.grid.omegas().len(),
        analysis_grid(spec).omegas.len(),
        structures,
    )
}

/// Largest ratio between the floor's frequency and a tyre-hop invariant point for the
/// floor line to attribute the floor to it (a quarter of the way to the next octave).
const INVARIANT_POINT_RATIO: f64 = 1.25;

/// What binds the floor at `omega`, in words. The body acceleration of a quarter car does
/// not depend on the suspension force at the tyre-hop invariant point `ω = √(k_t/m_u)`
/// (moved by the real tyre-stiffness perturbation `k_t(1 ± d_kt)` in the mixed design), so
/// a floor near it is nominal performance there; elsewhere the line names the frequency.
pub(crate) fn floor_cause(spec: &Spec, method: DesignMethod, omega: f64) -> String {
    let v = &spec.vehicle;
    let u = &spec.uncertainty;
    let spread = match method {
        DesignMethod::Complex => (1.0, 1.0),
        DesignMethod::Mixed => {
            let d = u.d_ktf.max(u.d_ktr);
            ((1.0 - d).sqrt(), (1.0 + d).sqrt())
        }
    };
    let points = [(v.k_tf / v.m_uf).sqrt(), (v.k_tr / v.m_ur).sqrt()];
    let near = points.iter().any(|&w| {
        omega >= w * spread.0 / INVARIANT_POINT_RATIO
            && omega <= w * spread.1 * INVARIANT_POINT_RATIO
    });
    match (method, near) {
        (DesignMethod::Complex, true) => "nominal performance at the tyre-hop invariant point".into(),
        (DesignMethod::Mixed, true) => "the invariant point moved by the real parameters".into(),
        (_, false) => format!(
            "the weighted performance channels at {omega:.1} rad/s, away from the tyre-hop invariant points {:.1} and {:.1} rad/s",
            points[0], points[1]
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_floor_line_names_the_invariant_point_only_near_it() {
        let (_, spec) = crate::config::load(None, &[]).unwrap();
        // √(k_t/m_u) = √(190000/40) = 68.92 rad/s on both axles of the paper's car.
        let near = floor_cause(&spec, DesignMethod::Complex, 71.0);
        assert_eq!(near, "nominal performance at the tyre-hop invariant point");
        let moved = floor_cause(&spec, DesignMethod::Mixed, 79.0);
        assert_eq!(moved, "the invariant point moved by the real parameters");
        let away = floor_cause(&spec, DesignMethod::Complex, 9.8);
        assert!(
            away.contains("at 9.8 rad/s, away from the tyre-hop invariant points 68.9 and 68.9"),
            "{away}"
        );
        // The mixed design's band widens with d_kt = 0.25: 68.9·√1.25·1.25 = 96.3 rad/s.
        assert!(floor_cause(&spec, DesignMethod::Mixed, 95.0).contains("moved"));
        assert!(floor_cause(&spec, DesignMethod::Complex, 95.0).contains("away"));
    }
}
