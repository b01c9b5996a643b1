//! The `--quick` versions of the built-in studies run end to end and produce their outputs.

use std::process::Command;

fn run_quick(name: &str) -> serde_json::Value {
    let dir = std::env::temp_dir().join(format!("rodbox-quick-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let st = Command::new(env!("CARGO_BIN_EXE_rodbox"))
        .args(["study", name, "--quick", "--quiet", "--out", dir.to_str().unwrap()])
        .status()
        .unwrap();
    assert!(st.success(), "study {name} --quick failed");
    for f in ["study.json", "study.md", "ka.svg", "kp.svg", "curves.svg"] {
        assert!(dir.join(f).exists(), "{name}: missing {f}");
    }
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("study.json")).unwrap()).unwrap();
    assert_eq!(v["planned"], v["finished"], "{name}: not every run finished");
    let rows = v["rows"].as_array().unwrap();
    for r in rows.iter().filter(|r| r["kind"] == "run") {
        // the physics ordering of a retaining wall: active below passive
        let (ka, kp) = (r["ka"].as_f64().unwrap(), r["kp_peak"].as_f64().unwrap());
        assert!(ka < kp, "{name}: K_a {ka} >= K_p {kp} in {r}");
        assert!(r["inertial_number"].as_f64().unwrap() > 0.0);
    }
    let _ = std::fs::remove_dir_all(&dir);
    v
}

#[test]
fn friction_quick() {
    let v = run_quick("friction");
    assert_eq!(v["planned"], 24);
    assert!(v["conclusions"].as_array().unwrap().len() >= 3);
}

#[test]
fn packing_quick() {
    run_quick("packing");
}

#[test]
fn diameter_quick() {
    run_quick("diameter");
}

/// The stiffness study at 100x kn needs 10x more steps (the slowest of the quick studies, ~2.5 min).
#[test]
fn stiffness_quick() {
    run_quick("stiffness");
}
