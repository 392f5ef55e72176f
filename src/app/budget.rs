//! The ride budget of a μ design (`[ride] budget`, `budget_speeds`): an admissibility test
//! that holds every controller the design accepts to the passive car's ride.
//!
//! μ_RP ≤ 1 bounds the weighted worst frequency of the performance channels; how much
//! suspension travel or dynamic tyre load a controller spends on comfort over a road's
//! band is not part of it, and the largest certified level `α` on the comfort weights
//! spends as much as μ allows. The budget makes that a design constraint. With `b` the
//! budget and, for each budget speed `v` on the config's ISO 8608 road, `m_i(K)` the RMS
//! metrics (`W_k` heave acceleration, pitch acceleration, front and rear suspension
//! travel, front and rear dynamic tyre load; exact spectral integration,
//! [`crate::ride::spectral_metrics`]) of a controller `K` (passive: `u = 0`):
//!
//! ```text
//!   m_i(K; nominal) ≤ b · m_i(passive; nominal),
//!   max_v m_i(K; vertex v) ≤ b · max_v m_i(passive; vertex v),
//! ```
//!
//! the second over the 32 vertices of the uncertainty box (flexible vehicles, as in the
//! worst-sampled ratios of `suspmu simulate`). The force metrics are not budgeted (the
//! passive car uses none). A controller that destabilises one of these vehicles fails.
//!
//! It joins the sampled-stability test ([`crate::app::reduction::sampled_flexible_check`])
//! wherever that applies: the D–K / D,G–K iterates that reach the target, the α trials of
//! the max-performance objective and the order search's reduced controllers.

use crate::config::Spec;
pub use crate::io::summary::RideBudgetRecord;
use crate::lti::StateSpace;
use crate::ride::spectral::spectral_metrics_roads;
use crate::ride::{ride_model, RideError, RideModel, RoadSpec, SpectralSettings};
use crate::sim::sampled::sample_deltas;
use rayon::prelude::*;

/// Relative tolerance of the budget's spectral integrals (each mean square): a ratio is
/// then known to ~10⁻⁵, far inside any budget's meaning.
pub const BUDGET_RTOL: f64 = 1e-5;

/// The budgeted metrics, in [`crate::ride::RideMetrics::as_array`] order.
pub const BUDGETED: [&str; 6] = [
    "W_k heave",
    "pitch",
    "travel f",
    "travel r",
    "DLC f",
    "DLC r",
];

/// Per road: the budgeted metrics on the nominal vehicle and their largest values over the
/// vertices.
type PerRoad = ([f64; 6], [f64; 6]);

/// The budget test of a design: its record and the passive car's metrics it compares to.
pub struct RideBudget {
    /// What is tested.
    pub record: RideBudgetRecord,
    /// The nominal flexible vehicle first, then the vertices.
    models: Vec<RideModel>,
    /// One road per budget speed.
    roads: Vec<RoadSpec>,
    /// Per road: the passive car's metrics on the nominal vehicle and the largest over
    /// the vertices.
    passive: Vec<PerRoad>,
}

fn budgeted(m: &crate::ride::RideMetrics) -> [f64; 6] {
    let a = m.as_array();
    std::array::from_fn(|i| a[i])
}

fn max_over(rows: &[[f64; 6]]) -> [f64; 6] {
    std::array::from_fn(|i| rows.iter().map(|r| r[i]).fold(f64::NEG_INFINITY, f64::max))
}

impl RideBudget {
    /// The budget of `spec`, or `None` when `[ride] budget` is not set.
    ///
    /// # Errors
    /// A message when a vehicle model cannot be built or the passive car is not stable on
    /// one of the budget's vehicles.
    pub fn of(spec: &Spec) -> Result<Option<Self>, String> {
        let (Some(b), Some(level)) = (&spec.ride.budget, spec.ride.level) else {
            return Ok(None);
        };
        let what = |stage: &str, e: &dyn std::fmt::Display| format!("ride budget, {stage}: {e}");
        // The nominal car first, then the vertices ([`sample_deltas`] without random draws).
        let car = spec.vehicle;
        let cars = std::iter::once(car).chain(
            sample_deltas(0, 0)
                .into_iter()
                .map(|delta| car.perturbed(&spec.uncertainty, &delta)),
        );
        let models = cars
            .enumerate()
            .map(|(i, c)| {
                let g = crate::vehicle::flexible(&c, &spec.flexible)
                    .map_err(|e| what(&format!("model of vehicle {i}"), &e))?;
                ride_model(&c, &g, &spec.actuator)
                    .map_err(|e| what(&format!("model of vehicle {i}"), &e))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let roads = b
            .speeds
            .iter()
            .map(|&v| spec.ride.road_at(level, v))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| what("road", &e))?;
        let gd_n0_m3 = roads[0].gd_n0;
        let mut this = Self {
            record: RideBudgetRecord {
                budget: b.ratio,
                speeds_m_s: b.speeds.clone(),
                gd_n0_m3,
                vehicles: "the nominal flexible vehicle and the 32 vertices of the uncertainty box"
                    .into(),
                count: models.len(),
                metrics: BUDGETED.iter().map(|s| (*s).to_string()).collect(),
            },
            models,
            roads,
            passive: Vec::new(),
        };
        this.passive = this
            .metrics(None)
            .map_err(|e| what("passive car", &e))?
            .map_err(|why| what("passive car", &why))?;
        Ok(Some(this))
    }

    /// Per road, the metrics of `k` on the nominal vehicle and the largest over the
    /// vertices; the inner `Err` says why there are none: a closed loop is unstable, or a
    /// quadrature did not reach its tolerance (a verdict on an unconverged integral would
    /// be a guess).
    fn metrics(&self, k: Option<&StateSpace>) -> Result<Result<Vec<PerRoad>, String>, RideError> {
        let settings = SpectralSettings {
            rtol: BUDGET_RTOL,
            ..SpectralSettings::default()
        };
        let name = |i: usize| {
            if i == 0 {
                "the nominal flexible vehicle".to_string()
            } else {
                format!("vertex {i} of the uncertainty box")
            }
        };
        // Per vehicle, one closed loop for every road.
        let per_vehicle: Vec<Result<Vec<[f64; 6]>, String>> = self
            .models
            .par_iter()
            .enumerate()
            .map(
                |(i, m)| match spectral_metrics_roads(m, k, &self.roads, &settings) {
                    Ok(r) => match r.iter().position(|s| !s.converged) {
                        Some(j) => Ok(Err(format!(
                            "the spectral integral on {} at {} m/s did not converge",
                            name(i),
                            self.roads[j].speed
                        ))),
                        None => Ok(Ok(r.iter().map(|s| budgeted(&s.metrics)).collect())),
                    },
                    Err(RideError::Unstable { abscissa }) => Ok(Err(format!(
                        "{} is not stable (closed-loop abscissa {abscissa:.3e} 1/s)",
                        name(i)
                    ))),
                    Err(e) => Err(e),
                },
            )
            .collect::<Result<_, _>>()?;
        let per_vehicle = match per_vehicle.into_iter().collect::<Result<Vec<_>, _>>() {
            Ok(v) => v,
            Err(why) => return Ok(Err(why)),
        };
        Ok(Ok((0..self.roads.len())
            .map(|r| {
                let rows: Vec<[f64; 6]> = per_vehicle.iter().map(|v| v[r]).collect();
                (rows[0], max_over(&rows[1..]))
            })
            .collect()))
    }

    /// `Ok` if `k` keeps the budget (module docs), else the first metric that breaks it.
    ///
    /// # Errors
    /// The message naming the speed, the vehicles and the metric.
    pub fn test(&self, k: &StateSpace) -> Result<(), String> {
        let b = self.record.budget;
        let m = self
            .metrics(Some(k))
            .map_err(|e| format!("ride budget: {e}"))?
            .map_err(|why| format!("ride budget: {why}"))?;
        for ((road, (nom, ver)), (p_nom, p_ver)) in self.roads.iter().zip(&m).zip(&self.passive) {
            for (i, name) in BUDGETED.iter().enumerate() {
                for (case, r) in [
                    ("nominal flexible vehicle", nom[i] / p_nom[i]),
                    ("worst vertex", ver[i] / p_ver[i]),
                ] {
                    if r.is_nan() || r > b {
                        return Err(format!(
                            "ride budget at {} m/s: {name} {r:.4} x passive on the {case} (budget {b})",
                            road.speed
                        ));
                    }
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::load;
    use crate::ride::spectral_metrics;
    use nalgebra::DMatrix;

    fn spec(budget: &str) -> Spec {
        let sets = [
            "ride.class=\"C\"".to_string(),
            format!("ride.budget={budget}"),
            "ride.budget_speeds=[15.0, 25.0]".to_string(),
        ];
        load(None, &sets).unwrap().1
    }

    /// The budget's ratios recomputed directly: per speed and metric, the nominal ratio
    /// and max over the vertices / max of the passive car over them, at a tighter
    /// tolerance than the budget's.
    fn direct_worst_ratio(spec: &Spec, k: &StateSpace) -> (f64, usize) {
        let level = spec.ride.level.unwrap();
        let car = spec.vehicle;
        let mut cars = vec![car];
        cars.extend(
            sample_deltas(0, 0)
                .iter()
                .map(|d| car.perturbed(&spec.uncertainty, d)),
        );
        let models: Vec<RideModel> = cars
            .iter()
            .map(|c| {
                let g = crate::vehicle::flexible(c, &spec.flexible).unwrap();
                ride_model(c, &g, &spec.actuator).unwrap()
            })
            .collect();
        let s = SpectralSettings::default();
        let mut worst = (0.0_f64, 0);
        for &v in &spec.ride.budget.as_ref().unwrap().speeds {
            let road = spec.ride.road_at(level, v).unwrap();
            let m = |kk: Option<&StateSpace>| -> Vec<[f64; 8]> {
                models
                    .iter()
                    .map(|g| {
                        spectral_metrics(g, kk, &road, &s)
                            .unwrap()
                            .metrics
                            .as_array()
                    })
                    .collect()
            };
            let (p, c) = (m(None), m(Some(k)));
            for i in 0..6 {
                let vmax = |rows: &[[f64; 8]]| rows[1..].iter().map(|r| r[i]).fold(0.0, f64::max);
                for r in [c[0][i] / p[0][i], vmax(&c) / vmax(&p)] {
                    if r > worst.0 {
                        worst = (r, i);
                    }
                }
            }
        }
        worst
    }

    #[test]
    fn a_zero_controller_keeps_the_tightest_budget() {
        let spec = spec("1.0");
        let b = RideBudget::of(&spec).unwrap().unwrap();
        assert_eq!(b.record.count, 33);
        assert_eq!(b.record.speeds_m_s, vec![15.0, 25.0]);
        let k = StateSpace::gain(DMatrix::zeros(2, 2));
        assert_eq!(b.test(&k), Ok(()));
    }

    /// A low-passed acceleration feedback `u = −30·5/(s + 5)·y` per axle (it pushes the
    /// body along with its own acceleration: every metric worse than passive, travel by
    /// about 5 %): the budget holds just above the directly computed worst ratio, breaks
    /// just below it, and names the metric that breaks it.
    #[test]
    fn the_budget_breaks_where_the_direct_ratios_say() {
        let k = StateSpace::new(
            DMatrix::from_diagonal_element(2, 2, -5.0),
            DMatrix::from_diagonal_element(2, 2, 5.0),
            DMatrix::from_diagonal_element(2, 2, -30.0),
            DMatrix::zeros(2, 2),
        )
        .unwrap();
        let (r, i) = direct_worst_ratio(&spec("1.0"), &k);
        assert!(
            r > 1.02,
            "the test controller must move the ride: worst ratio {r}"
        );
        let above = spec(&format!("{}", r * 1.001));
        assert_eq!(RideBudget::of(&above).unwrap().unwrap().test(&k), Ok(()));
        let below = spec(&format!("{}", r * 0.999));
        let e = RideBudget::of(&below)
            .unwrap()
            .unwrap()
            .test(&k)
            .unwrap_err();
        assert!(e.contains(BUDGETED[i]), "{e} (expected {})", BUDGETED[i]);
    }

    /// A static acceleration feedback `u = 60·y` destabilises the flexible car: the
    /// budget says so and names the vehicle.
    #[test]
    fn a_destabilising_controller_is_rejected_with_the_vehicle_named() {
        let b = RideBudget::of(&spec("1.1")).unwrap().unwrap();
        let k = StateSpace::gain(DMatrix::from_diagonal_element(2, 2, 60.0));
        let e = b.test(&k).unwrap_err();
        assert!(e.contains("is not stable"), "{e}");
        assert!(
            e.contains("the nominal flexible vehicle") || e.contains("vertex"),
            "{e}"
        );
    }

    #[test]
    fn no_budget_without_the_key() {
        let spec = load(None, &["ride.class=\"C\"".to_string()]).unwrap().1;
        assert!(RideBudget::of(&spec).unwrap().is_none());
    }
}
