//! `rodbox prove --foreign lammps --quick`: a null recording made by LAMMPS (the shared
//! direct-shear rig, a random packing jitter, instrument-like sampling and noise) is diagnosed
//! blind and must not be named. This is the failure issue 19 reported (a LAMMPS null named
//! `cohesion` after the base calibration moved μ from 0.382 to 0.532). Skipped, with a printed
//! reason, when `lmp` is absent; about 2 minutes on 2 cores.

mod foreign_common;

use std::path::PathBuf;
use std::process::Command;

fn have_lmp() -> bool {
    let ok = Command::new("lmp").arg("-h").output().map(|o| o.status.success()).unwrap_or(false);
    if !ok {
        println!("SKIPPED: `lmp` (LAMMPS) is not on PATH; install it with `apt-get install -y lammps`");
    }
    ok
}

/// Runs `rodbox prove --foreign lammps ARGS --quick` ([`foreign_common::quick_proof`]), or
/// None (with the reason printed) when `lmp` is absent.
fn quick_proof(args: &[&str], tag: &str) -> Option<(PathBuf, serde_json::Value, String)> {
    have_lmp().then(|| foreign_common::quick_proof("lammps", args, tag))
}

#[test]
fn a_lammps_null_is_not_named_and_mu_stays_near_the_truth() {
    let Some((out, js, stdout)) = quick_proof(&[], "lammps") else { return };
    let cases = js["cases"].as_array().expect("cases");
    assert_eq!(cases.len(), 1, "{js}");
    assert_eq!(cases[0]["truth"], "none");
    assert_eq!(cases[0]["named"], "none", "a LAMMPS null was named: {stdout}");
    // the recordings the diagnosis read are kept, made by LAMMPS, with their packings
    let dir = out.join("lammps/case_1");
    for f in ["sigma_27240.csv", "settled_positions_sigma_27240.csv", "lammps/log_27240.txt"] {
        assert!(dir.join(f).exists(), "{} missing", dir.join(f).display());
    }
    // the base calibration keeps the scenario's μ (0.3819) inside its interval
    foreign_common::assert_mu_within(&out);
    let _ = std::fs::remove_dir_all(&out);
}

/// `rodbox prove --foreign lammps --wall --quick`: both branches of a LAMMPS wall null (the
/// shared `wall.in`, its lattice jittered), written as positive displacement magnitudes with an
/// averaging, quantising instrument, with their branches declared: `none`, K0 inside the
/// realisations' scatter, and the recordings kept.
#[test]
fn a_lammps_wall_null_is_not_named() {
    let Some((out, js, stdout)) = quick_proof(&["--wall"], "wall") else { return };
    let cases = js["cases"].as_array().expect("cases");
    assert_eq!((cases.len(), &cases[0]["truth"]), (1, &serde_json::json!("none")), "{js}");
    assert_eq!(cases[0]["named"], "none", "a LAMMPS wall null was named: {stdout}");
    let dir = out.join("lammps/case_1");
    for f in ["active.csv", "passive.csv", "lammps/rec_passive.csv", "lammps/done_active.txt"] {
        assert!(dir.join(f).exists(), "{} missing", dir.join(f).display());
    }
    foreign_common::assert_wall_k0_within_2sd(&out);
    let _ = std::fs::remove_dir_all(&out);
}
