//! What the foreign proof tests share: a reduced proof run into a fresh folder, the direct-shear
//! diagnosis's μ check and the wall diagnosis's at-rest check.

use std::path::{Path, PathBuf};
use std::process::Command;

/// Runs `rodbox prove --foreign CODE --quick --quiet ARGS` into a fresh temporary folder; returns
/// the folder, `prove.json` and stdout.
pub fn quick_proof(code: &str, args: &[&str], tag: &str) -> (PathBuf, serde_json::Value, String) {
    let out: PathBuf = std::env::temp_dir().join(format!("rodbox-foreign-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = Command::new(env!("CARGO_BIN_EXE_rodbox"))
        .args(["prove", "--foreign", code, "--quick", "--quiet", "--out"])
        .arg(&out)
        .args(args)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
    let js = serde_json::from_str(&std::fs::read_to_string(out.join("prove.json")).unwrap()).unwrap();
    (out, js, stdout)
}

/// The at-rest state is compared like with like: the wall diagnosis in `out/case_1` has K0 on
/// both branches, each within 2 sd of the recording.
pub fn assert_wall_k0_within_2sd(out: &Path) {
    let d: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("case_1/diagnosis.json")).unwrap()).unwrap();
    let k0: Vec<&serde_json::Value> =
        d["residuals"].as_array().unwrap().iter().filter(|r| r["region"] == "k0").collect();
    assert_eq!(k0.len(), 2, "{}", d["residuals"]);
    for r in k0 {
        assert!(r["z"].as_f64().unwrap().abs() < 2.0, "K0 off: {r}");
    }
}

/// The base calibration of the direct-shear diagnosis in `out/case_1` keeps the scenario's μ
/// (0.3819) inside its interval.
pub fn assert_mu_within(out: &Path) {
    let d: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("case_1/diagnosis.json")).unwrap()).unwrap();
    let shift = &d["base_shift"][0];
    assert_eq!((&shift["name"], shift["scenario"].as_f64()), (&serde_json::json!("mu"), Some(0.3819)), "{shift}");
    let (lo, hi) = (shift["interval"][0].as_f64().unwrap(), shift["interval"][1].as_f64().unwrap());
    assert!(lo <= 0.3819 && 0.3819 <= hi, "μ's interval [{lo}, {hi}] left the truth out: {shift}");
    assert_eq!(shift["scenario_within"], true, "{shift}");
}
