//! Orchestration of `suspmu design`: the only module that chains the stages
//! (DESIGN.md §1). Numerics never print; this module reports through the [`Console`].

use crate::cli::{AppError, Console};
use crate::config::{DesignMethod, RawConfig, Spec};
use crate::lti::StateSpace;
use crate::plant::{self, GeneralizedPlant, PlantSpec, Structure};
use crate::report::{self, atomic_write, response_table, SystemJson, Table};
use crate::vehicle::{self, FlexibleBody, HalfCar, Uncertainty};
use std::path::PathBuf;

/// Options of a design run resolved from the command line.
#[derive(Debug, Clone)]
pub struct DesignOptions {
    /// Output folder.
    pub out_dir: PathBuf,
    /// Missing the μ target is an error (exit code 3).
    pub strict: bool,
    /// Show progress bars on a terminal.
    pub progress: bool,
}

/// The vehicle of a validated spec.
pub fn half_car(spec: &Spec) -> HalfCar {
    let v = &spec.vehicle;
    HalfCar {
        m_s: v.m_s,
        i_theta: v.i_theta,
        m_uf: v.m_uf,
        m_ur: v.m_ur,
        k_sf: v.k_sf,
        k_sr: v.k_sr,
        k_tf: v.k_tf,
        k_tr: v.k_tr,
        b_sf: v.b_sf,
        b_sr: v.b_sr,
        l_f: v.l_f,
        l_r: v.l_r,
    }
}

/// The parameter ranges of a validated spec.
pub fn uncertainty(spec: &Spec) -> Uncertainty {
    let u = &spec.uncertainty;
    Uncertainty {
        d_ms: u.d_ms,
        d_ksf: u.d_ksf,
        d_ksr: u.d_ksr,
        d_ktf: u.d_ktf,
        d_ktr: u.d_ktr,
    }
}

/// The flexible body of a validated spec.
pub fn flexible_body(spec: &Spec) -> FlexibleBody {
    let f = &spec.flexible;
    FlexibleBody {
        ei: f.ei,
        n_nodes: f.n_nodes,
        front_overhang: f.front_overhang,
        rear_overhang: f.rear_overhang,
        modal_damping: f.modal_damping,
    }
}

/// The generalized-plant data of a validated spec for one structure (W_R¹ for the complex
/// design, W_R² for the mixed one).
pub fn plant_spec(spec: &Spec, structure: Structure) -> PlantSpec {
    let w = &spec.weights;
    PlantSpec {
        vehicle: half_car(spec),
        uncertainty: uncertainty(spec),
        actuator: spec.actuator.clone(),
        w_r: match structure {
            Structure::Complex => w.w_r_complex.clone(),
            Structure::Mixed => w.w_r_mixed.clone(),
        },
        w_p: w.w_p.clone(),
        w_w: w.w_w.clone(),
        w_n: w.w_n.clone(),
        accel_scale: w.accel_scale,
    }
}

/// The structure a design is synthesized on.
pub fn structure_of(method: DesignMethod) -> Structure {
    match method {
        DesignMethod::Complex => Structure::Complex,
        DesignMethod::Mixed => Structure::Mixed,
    }
}

/// Models and plants of one run, built once.
pub struct Models {
    /// Nominal rigid half-car.
    pub rigid: StateSpace,
    /// Flexible half-car.
    pub flexible: StateSpace,
    /// First elastic mode of the flexible body [Hz].
    pub bending_hz: f64,
    /// Generalized plant of the complex design.
    pub plant_complex: GeneralizedPlant,
    /// Generalized plant of the mixed design.
    pub plant_mixed: GeneralizedPlant,
}

fn model_error(stage: &str, e: impl std::fmt::Display) -> AppError {
    AppError::BadInput(format!("{stage}: {e}"))
}

/// Builds the vehicle models and both generalized plants.
///
/// # Errors
/// [`AppError::BadInput`] when the data make a model impossible (e.g. nodal masses that
/// cannot reproduce I_θ with the chosen overhangs).
pub fn build_models(spec: &Spec) -> Result<Models, AppError> {
    let car = half_car(spec);
    let body = flexible_body(spec);
    let rigid = vehicle::rigid(&car).map_err(|e| model_error("vehicle", e))?;
    let flexible = vehicle::flexible(&car, &body).map_err(|e| model_error("flexible", e))?;
    let bending_hz =
        vehicle::first_bending_frequency(&car, &body).map_err(|e| model_error("flexible", e))?;
    let plant_complex = plant::build(&plant_spec(spec, Structure::Complex), Structure::Complex)
        .map_err(|e| model_error("plant", e))?;
    let plant_mixed = plant::build(&plant_spec(spec, Structure::Mixed), Structure::Mixed)
        .map_err(|e| model_error("plant", e))?;
    Ok(Models {
        rigid,
        flexible,
        bending_hz,
        plant_complex,
        plant_mixed,
    })
}

/// The exported JSON of a generalized plant (DESIGN.md §5).
pub fn plant_json(p: &GeneralizedPlant) -> SystemJson {
    let mut j = SystemJson::from_system(&p.sys);
    j.n_meas = Some(p.n_meas);
    j.n_ctrl = Some(p.n_ctrl);
    j.blocks = Some(p.blocks.clone());
    j
}

/// Inputs and outputs of the open-loop responses (Fig. 4).
pub const OPENLOOP_INPUTS: [&str; 4] = ["w_f", "w_r", "f_f", "f_r"];
/// Outputs of the open- and closed-loop responses (Figs. 4 and 6).
pub const RESPONSE_OUTPUTS: [&str; 4] = ["heave_acc", "pitch_acc", "sd_f", "sd_r"];

/// `openloop.csv`: rigid and flexible models from road and actuator forces (Fig. 4), SI.
///
/// # Errors
/// [`AppError::Internal`] if a model lacks a named signal.
pub fn openloop_table(models: &Models, omegas: &[f64]) -> Result<Table, AppError> {
    response_table(
        &[("rigid", &models.rigid), ("flexible", &models.flexible)],
        &OPENLOOP_INPUTS,
        &RESPONSE_OUTPUTS,
        omegas,
    )
    .map_err(|e| AppError::Internal(e.to_string()))
}

/// `weights.csv`: magnitudes of every weighting function (Fig. 5) in dB.
pub fn weights_table(spec: &Spec, omegas: &[f64]) -> Table {
    let w = &spec.weights;
    let named: Vec<(&str, &crate::lti::TransferFunction)> = vec![
        ("w_r_complex", &w.w_r_complex),
        ("w_r_mixed", &w.w_r_mixed),
        ("w_p1", &w.w_p[0]),
        ("w_p2", &w.w_p[1]),
        ("w_p3_f", &w.w_p[2]),
        ("w_p3_r", &w.w_p[3]),
        ("w_p4_f", &w.w_p[4]),
        ("w_p4_r", &w.w_p[5]),
        ("w_p5_f", &w.w_p[6]),
        ("w_p5_r", &w.w_p[7]),
        ("w_w_f", &w.w_w[0]),
        ("w_w_r", &w.w_w[1]),
        ("w_n_f", &w.w_n[0]),
        ("w_n_r", &w.w_n[1]),
        ("actuator", &spec.actuator),
    ];
    let mut header = vec!["omega_rad_s".to_string()];
    header.extend(named.iter().map(|(n, _)| format!("{n}_db")));
    let rows = omegas
        .iter()
        .map(|&om| {
            let s = num_complex::Complex64::new(0.0, om);
            let mut row = vec![om];
            row.extend(named.iter().map(|(_, tf)| report::db(tf.eval(s).norm())));
            row
        })
        .collect();
    Table { header, rows }
}

/// Runs the whole design and writes the outputs.
///
/// # Errors
/// [`AppError::BadInput`] if the output folder cannot be written or the data make a model
/// impossible, [`AppError::Failed`] for a failed design.
pub fn run_design(
    raw: &RawConfig,
    spec: &Spec,
    opts: &DesignOptions,
    console: &Console,
) -> Result<(), AppError> {
    let models = build_models(spec)?;
    let omegas = spec.output_grid.omegas();
    let openloop = openloop_table(&models, &omegas)?;
    let weights = weights_table(spec, &omegas);
    let manifest = raw
        .to_toml()
        .map_err(|e| AppError::Internal(e.to_string()))?;
    console.line(&format!(
        "models: rigid {} states, flexible {} states (first bending mode {:.2} Hz); plants: complex {} states, mixed {} states",
        models.rigid.nstates(),
        models.flexible.nstates(),
        models.bending_hz,
        models.plant_complex.sys.nstates(),
        models.plant_mixed.sys.nstates()
    ));

    let dir = &opts.out_dir;
    report::ensure_dir(dir)?;
    atomic_write(&dir.join("manifest.toml"), manifest.as_bytes())?;
    openloop.write(dir, "openloop.csv")?;
    weights.write(dir, "weights.csv")?;
    report::write_json(
        dir,
        "plant_complex.json",
        &plant_json(&models.plant_complex),
    )?;
    report::write_json(dir, "plant_mixed.json", &plant_json(&models.plant_mixed))?;
    console.line(&format!("wrote {}", dir.display()));
    Ok(())
}
