//! `rodbox prove --foreign yade --wall --quick`: a retaining-wall null made by a second foreign
//! code, YADE (`benches/peer/yade/wall.py`, the LAMMPS `wall.in` test rewritten for YADE's
//! `ViscElMat` law), recorded by the same instrument (positive displacement magnitudes,
//! averaging, noise, quantisation, its branches declared) and diagnosed blind: it must not be
//! named, and K0 of both branches must lie within the realisations' scatter. Skipped, with a
//! printed reason, when `yade` is absent; about 3 minutes on 2 cores.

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
