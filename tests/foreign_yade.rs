//! The foreign proofs on recordings made by a second foreign code, YADE, recorded by the same
//! instruments as LAMMPS's and diagnosed blind. Skipped, with a printed reason, when `yade` is
//! absent.
//!
//! * `rodbox prove --foreign yade --quick`: a direct-shear null (`benches/peer/yade/direct-shear.py`,
//!   the LAMMPS rig's lattice, walls and dashpot in YADE, a packing jitter of YADE's own seed) must
//!   not be named, and the base calibration must keep μ = 0.3819 inside its interval.
//! * `rodbox prove --foreign yade --wall --quick`: a retaining-wall null (`benches/peer/yade/wall.py`,
//!   the LAMMPS `wall.in` test rewritten for YADE's `ViscElMat` law, positive displacement
//!   magnitudes, averaging, noise, quantisation, its branches declared) must not be named, and K0
//!   of both branches must lie within the realisations' scatter; about 3 minutes on 2 cores.

mod foreign_common;

use std::process::Command;

fn have_yade() -> bool {
    let ok = Command::new("yade").arg("--version").output().map(|o| o.status.success()).unwrap_or(false);
    if !ok {
        println!("SKIPPED: `yade` is not on PATH; install it with `apt-get install -y yade`");
    }
    ok
}

#[test]
fn a_yade_wall_null_is_not_named() {
    if !have_yade() {
        return;
    }
    let (out, js, stdout) = foreign_common::quick_proof("yade", &["--wall"], "yade");
    let cases = js["cases"].as_array().expect("cases");
    assert_eq!((cases.len(), &cases[0]["truth"]), (1, &serde_json::json!("none")), "{js}");
    assert_eq!(cases[0]["named"], "none", "a YADE wall null was named: {stdout}");
    let dir = out.join("yade/case_1");
    for f in ["active.csv", "passive.csv", "yade/wall.py", "yade/rec_passive.csv", "yade/done_active.txt"] {
        assert!(dir.join(f).exists(), "{} missing", dir.join(f).display());
    }
    foreign_common::assert_wall_k0_within_2sd(&out);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_yade_direct_shear_null_is_not_named_and_mu_stays_near_the_truth() {
    if !have_yade() {
        return;
    }
    let (out, js, stdout) = foreign_common::quick_proof("yade", &[], "yade-ds");
    let cases = js["cases"].as_array().expect("cases");
    assert_eq!((cases.len(), &cases[0]["truth"]), (1, &serde_json::json!("none")), "{js}");
    assert_eq!(cases[0]["named"], "none", "a YADE direct-shear null was named: {stdout}");
    // the recordings the diagnosis read are kept, made by YADE, with their packings and its output
    let dir = out.join("yade/case_1");
    for f in ["sigma_27240.csv", "settled_positions_sigma_108960.csv", "yade/direct-shear.py", "yade/log_27240.txt"] {
        assert!(dir.join(f).exists(), "{} missing", dir.join(f).display());
    }
    foreign_common::assert_mu_within(&out);
    let _ = std::fs::remove_dir_all(&out);
}
