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

/// A study of another scenario: the biaxial test's mobilised friction angle against the inter-rod
/// friction (5 to 40.9 deg, 3 seeds, 16 × 16 rods). A rod assembly with more friction between its
/// rods is stronger: the fitted slope of φ_peak against φ_interior is positive, each seed's packing
/// has a larger φ_residual at 40.9° than at 5°, and every φ is a finite, positive angle below 90°.
/// The seed (the packing) moves φ_peak more than the friction does at this size (and φ_peak
/// saturates above about 20°), so the fit's interval is not asked to exclude zero.
#[test]
fn biaxial_friction_quick() {
    let dir = std::env::temp_dir().join(format!("rodbox-quick-biaxial-friction-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let st = Command::new(env!("CARGO_BIN_EXE_rodbox"))
        .args(["study", "biaxial-friction", "--quick", "--quiet", "--out", dir.to_str().unwrap()])
        .status()
        .unwrap();
    assert!(st.success(), "study biaxial-friction --quick failed");
    for f in ["study.json", "study.md", "trends.svg"] {
        assert!(dir.join(f).exists(), "missing {f}");
    }
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("study.json")).unwrap()).unwrap();
    assert_eq!(v["planned"], 9);
    assert_eq!(v["planned"], v["finished"], "not every run finished");
    let phi = |r: &serde_json::Value, name: &str| {
        r["numbers"].as_array().unwrap().iter().find(|n| n["name"] == name).and_then(|n| n["value"].as_f64())
    };
    let runs: Vec<&serde_json::Value> = v["rows"].as_array().unwrap().iter().filter(|r| r["kind"] == "run").collect();
    assert_eq!(runs.len(), 9);
    for r in &runs {
        for name in ["phi_peak_deg", "phi_residual_deg"] {
            let p = phi(r, name).unwrap_or_else(|| panic!("{name} missing in {r}"));
            assert!(p.is_finite() && p > 0.0 && p < 90.0, "{name} = {p} in {r}");
        }
    }
    // paired by packing: every seed's assembly keeps more strength at large strain with more friction
    for seed in 1..=3 {
        let at = |value: f64| {
            let r = runs.iter().find(|r| r["seed"] == seed && r["value"].as_f64() == Some(value)).unwrap();
            phi(r, "phi_residual_deg").unwrap()
        };
        assert!(at(40.9) > at(5.0), "seed {seed}: φ_residual {} at 40.9° <= {} at 5°", at(40.9), at(5.0));
    }
    let trend = v["trends"].as_array().unwrap().iter().find(|t| t["number"] == "phi_peak_deg").unwrap();
    let slope = trend["slope"].as_f64().unwrap();
    assert!(slope > 0.0, "φ_peak falls with inter-rod friction: {trend}");
    let md = std::fs::read_to_string(dir.join("study.md")).unwrap();
    assert!(md.contains("| phi_peak_deg |"), "{md}");
    let _ = std::fs::remove_dir_all(&dir);
}
