//! Diagnoses a folder of direct shear recordings made by another code (`sigma_<Pa>.csv`, with
//! `settled_positions_sigma_<Pa>.csv` packings) in the LAMMPS-style rig of
//! `shared/peers/lammps/direct-shear.in` (zero gap, sharp split edges, 0.5 kg platen moving
//! vertically only, no local damping, mass-velocity dashpot 6720 1/s, total Coulomb cap,
//! μ = 0.3819: the scenario written from the test description, as `rodbox diagnose` reads it),
//! and prints the base calibration's μ, how far it moved, the verdict and the base model's
//! χ²/dof at the scenario's μ.
//!
//! `cargo run -p rodbox-diagnose --example foreign_null -- DIR OUT [MODE]`
//!
//! MODE: `truth` (the base model at the scenario's μ only: χ²/dof of the recording against the
//! model that made it), `base` (the base calibration only), `full` (every candidate; default).
//! Environment: `SCATTER_SEEDS` (default 3), `SCATTER_JITTER_D` (default: the jitter of the
//! evaluations, 1e-4), `SCATTER_DT` (comma-separated time-step safety factors of extra
//! realisations), `FIT_STIFFNESS=1` (kn/ks with μ, 16 evaluations), `CANDIDATES` (comma-separated
//! names, default all), `EXCLUDE` (comma-separated features left out of the losses),
//! `MODEL_FORM=0` (no model-form term: the 2 % tolerance alone, the rule before it),
//! `CALIBRATE=1` (no model-form term and no tolerance: the sd of `diagnosis.json` is then every
//! other part of it, the `sd_other` of the model-form calibration rows; with mode `truth`, what
//! `benches/peer/foreign/model_form_rows.py` reads).

use rodbox_diagnose::{diagnose, lammps_rig, Candidate, DiagnoseConfig};
use std::path::PathBuf;

mod common;

fn env<T: std::str::FromStr>(k: &str) -> Option<T> {
    std::env::var(k).ok().and_then(|v| v.parse().ok())
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let dir = PathBuf::from(args.get(1).expect("DIR"));
    let out = PathBuf::from(args.get(2).map(String::as_str).unwrap_or("foreign-null-out"));
    let mode = args.get(3).map(String::as_str).unwrap_or("full");
    let mut cfg = DiagnoseConfig::default();
    lammps_rig(&mut cfg);
    cfg.model_form = rodbox_diagnose::model_form::MODEL_FORM;
    let mu = cfg.scenario.model.material.contact.mu();
    if let Some(n) = env("SCATTER_SEEDS") {
        cfg.scatter_seeds = n;
    }
    cfg.scatter_jitter_d = env("SCATTER_JITTER_D");
    if let Ok(v) = std::env::var("SCATTER_DT") {
        cfg.scatter_dt_safety = v.split(',').filter_map(|x| x.trim().parse().ok()).collect();
    }
    if env::<u32>("FIT_STIFFNESS") == Some(1) {
        cfg.stiffness_evals = 16;
    }
    if let Ok(v) = std::env::var("EXCLUDE") {
        cfg.excluded_features = v.split(',').map(|x| x.trim().to_string()).filter(|x| !x.is_empty()).collect();
    }
    if env::<u32>("MODEL_FORM") == Some(0) {
        cfg.model_form = [0.0; rodbox_diagnose::NF];
    }
    if env::<u32>("CALIBRATE") == Some(1) {
        cfg.model_tolerance = 0.0;
        cfg.model_form = [0.0; rodbox_diagnose::NF];
    }
    if let Ok(v) = std::env::var("CANDIDATES") {
        cfg.candidates = Candidate::all().into_iter().filter(|c| v.split(',').any(|n| n.trim() == c.name())).collect();
    }
    match mode {
        "truth" => {
            cfg.mu_range = [mu, mu];
            cfg.golden_iters = 0;
            cfg.stiffness_evals = 0;
            cfg.candidates.clear();
            cfg.rate_check = false;
        }
        "base" => {
            cfg.candidates.clear();
            cfg.rate_check = false;
        }
        _ => {}
    }
    let ctl = rodbox_scenarios::Control::default();
    let d = diagnose(&cfg, &common::read_folder(&dir), &ctl).expect("diagnosis");
    common::write(&out, &d);
    let e = &d.errors;
    let n = (e.n_fitted + e.n_heldout).max(1) as f64;
    println!(
        "{}: mode {mode}, scatter {} seeds at {:?} d + dt {:?}: μ {:.4} [{:.4}, {:.4}] (scenario {mu}), verdict {}, \
         base χ²/n fitted {:.2} held out {:.2} all {:.2}, {} simulations, {:.0} s",
        dir.display(),
        cfg.scatter_seeds,
        cfg.scatter_jitter_d.unwrap_or(cfg.jitter_d),
        cfg.scatter_dt_safety,
        d.base_mu.value,
        d.base_mu.interval[0],
        d.base_mu.interval[1],
        d.missing_physics,
        e.fitted_before / e.n_fitted.max(1) as f64,
        e.heldout_before / e.n_heldout.max(1) as f64,
        (e.fitted_before + e.heldout_before) / n,
        d.simulations,
        d.wall_s
    );
    for r in d.residuals_before.iter().filter(|r| r.z.abs() > 3.0) {
        println!(
            "  {} {}: recording {:.3}, simulation {:.3}, sd {:.3}, z {:+.1}",
            r.curve, r.region, r.recording, r.simulation, r.sd, r.z
        );
    }
}
