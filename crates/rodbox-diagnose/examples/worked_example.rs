//! Diagnoses a folder of direct shear recordings `sigma_<Pa>.csv` (with optional
//! `settled_positions_sigma_<Pa>.csv` packings) in a LAMMPS-like rig (no platen tilt, no local
//! damping, mass-velocity dashpot γ_n = 6720 1/s, total Coulomb cap, μ = 0.3819), writing into OUT.
//!
//! `cargo run --release -p rodbox-diagnose --example worked_example -- DIR OUT`

use rodbox_contact::{CoulombCap, DampingSpec};
use rodbox_diagnose::{diagnose, DiagnoseConfig};
use std::path::PathBuf;

mod common;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let dir = PathBuf::from(args.get(1).expect("DIR"));
    let out = PathBuf::from(args.get(2).map(String::as_str).unwrap_or("diagnosis-out"));
    let mut cfg = DiagnoseConfig::default();
    let s = &mut cfg.scenario;
    s.platen_rotate = false;
    s.model.local_damping = 0.0;
    let c = &mut s.model.material.contact;
    c.damping = DampingSpec::MassVelocity { gamma_n: 6720.0, gamma_t: 0.0 };
    c.coulomb_cap = CoulombCap::Total;
    let (kn, ks) = (c.kn(), c.ks());
    c.set_kn_ks_mu(kn, ks, 0.3819);
    // foreign data from another program: calibrate kn/ks with μ (opt-in; see docs/diagnosis.md,
    // "Base calibration", for why it is off by default)
    cfg.stiffness_evals = 16;
    let ctl = rodbox_scenarios::Control::default();
    let d = diagnose(&cfg, &common::read_folder(&dir), &ctl).expect("diagnosis");
    common::write(&out, &d);
    println!("{}", d.to_markdown());
}
