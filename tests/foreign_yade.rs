//! `rodbox prove --foreign yade --wall --quick`: a retaining-wall null made by a second foreign
//! code, YADE (`benches/peer/yade/wall.py`, the LAMMPS `wall.in` test rewritten for YADE's
//! `ViscElMat` law), recorded by the same instrument (positive displacement magnitudes,
//! averaging, noise, quantisation, its branches declared) and diagnosed blind: it must not be
//! named, and K0 of both branches must lie within the realisations' scatter. Skipped, with a
//! printed reason, when `yade` is absent; about 3 minutes on 2 cores.

use std::path::PathBuf;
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
    let out: PathBuf = std::env::temp_dir().join(format!("rodbox-foreign-yade-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = Command::new(env!("CARGO_BIN_EXE_rodbox"))
        .args(["prove", "--foreign", "yade", "--wall", "--quick", "--quiet", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
    let js: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("prove.json")).unwrap()).unwrap();
    let cases = js["cases"].as_array().expect("cases");
    assert_eq!((cases.len(), &cases[0]["truth"]), (1, &serde_json::json!("none")), "{js}");
    assert_eq!(cases[0]["named"], "none", "a YADE wall null was named: {stdout}");
    let dir = out.join("yade/case_1");
    for f in ["active.csv", "passive.csv", "yade/wall.py", "yade/rec_passive.csv", "yade/done_active.txt"] {
        assert!(dir.join(f).exists(), "{} missing", dir.join(f).display());
    }
    let d: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("case_1/diagnosis.json")).unwrap()).unwrap();
    let k0: Vec<&serde_json::Value> =
        d["residuals"].as_array().unwrap().iter().filter(|r| r["region"] == "k0").collect();
    assert_eq!(k0.len(), 2, "{}", d["residuals"]);
    for r in k0 {
        assert!(r["z"].as_f64().unwrap().abs() < 2.0, "K0 off: {r}");
    }
    let _ = std::fs::remove_dir_all(&out);
}
