//! `rodbox diagnose` from the command line: a wall recording (K column) on a small wall scenario
//! is read, diagnosed and reported; unreadable recordings fail with the column named.

use std::path::PathBuf;
use std::process::Command;

fn rodbox() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rodbox"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rodbox-diagnose-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const WALL: &str = r#"{ "scenario": "retaining_wall", "mode": "active", "packing": { "type": "hexagonal" },
  "columns": 30, "layers": 8, "samples": 60, "active_max_ratio": 0.006 }"#;

#[test]
fn wall_recording_is_located_and_reported() {
    let d = tmp("wall");
    std::fs::write(d.join("wall.json"), WALL).unwrap();
    // an active curve (K from 0.9 at rest to a 0.45 plateau), + away from the backfill
    let mut csv = String::from("wall_displacement [mm],K [-]\n");
    for i in 0..60 {
        let u = 0.3 * i as f64 / 59.0;
        csv += &format!("{u:.4},{:.4}\n", 0.45 + 0.45 * (-u / 0.03).exp());
    }
    std::fs::write(d.join("wall.csv"), &csv).unwrap();
    let out = d.join("out");
    let o = rodbox()
        .args(["diagnose", "--quiet", "--scenario"])
        .arg(d.join("wall.json"))
        .arg("--recording")
        .arg(d.join("wall.csv"))
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("wall test") && stdout.contains("not_diagnosed"), "{stdout}");
    let js: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("diagnosis.json")).unwrap()).unwrap();
    assert_eq!(js["missing_physics"], "not_diagnosed");
    let rows = js["residuals"].as_array().expect("residual rows");
    for region in ["k0", "residual"] {
        assert!(
            rows.iter().any(|r| r["region"].as_str().map(|s| s.contains(region)).unwrap_or(false)),
            "no {region} row in {rows:?}"
        );
    }
    assert!(rows.iter().all(|r| r["z"].is_number()), "a residual without z: {rows:?}");
    assert!(std::fs::read_to_string(out.join("diagnosis.md")).unwrap().contains("k0 (-)"));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn unreadable_recordings_name_the_column() {
    let d = tmp("bad");
    std::fs::write(d.join("wall.json"), WALL).unwrap();
    std::fs::write(d.join("wall.csv"), "wall_displacement_furlong,K [-]\n0,0.9\n1,0.5\n2,0.4\n").unwrap();
    let o = rodbox()
        .args(["diagnose", "--quiet", "--scenario"])
        .arg(d.join("wall.json"))
        .arg("--recording")
        .arg(d.join("wall.csv"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("wall_displacement_furlong") && err.contains("furlong"), "{err}");
    // a direct shear scenario with a recording whose stress column has an unknown unit
    std::fs::write(d.join("ds.json"), r#"{ "scenario": "direct_shear" }"#).unwrap();
    std::fs::write(d.join("sigma_27240.csv"), "shear_displacement_mm,shear_stress_psf\n0,0\n1,2\n2,3\n").unwrap();
    let o = rodbox()
        .args(["diagnose", "--quiet", "--scenario"])
        .arg(d.join("ds.json"))
        .arg("--recording")
        .arg(d.join("sigma_27240.csv"))
        .arg("--recording")
        .arg(d.join("sigma_27240.csv"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("shear_stress_psf"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}
