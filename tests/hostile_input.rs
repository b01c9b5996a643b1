//! Hostile, malformed and unusual input to the `rodbox` binary: every bad input is refused within
//! seconds, before any simulation, with a message naming the field and the value; interruptions
//! exit 130 / 143 with every printed number marked partial.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn rodbox() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_rodbox"));
    c.stdin(Stdio::null());
    c
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rodbox-hostile-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs the command, which must fail within `limit` by an error exit (not a signal), and returns
/// its stderr.
fn refused(cmd: &mut Command, limit: Duration) -> String {
    let t = Instant::now();
    let o: Output = cmd.output().unwrap();
    let dt = t.elapsed();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(1), "expected a refusal (exit 1), got {:?}; stderr:\n{err}", o.status);
    assert!(dt < limit, "refused only after {dt:?} (limit {limit:?}): {err}");
    err
}

const TWO_S: Duration = Duration::from_secs(2);

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn a_huge_product_of_counts_is_refused_with_the_estimate() {
    let d = tmp("huge");
    let s = write(&d, "s.json", r#"{"scenario": "retaining_wall", "columns": 100000, "layers": 100000}"#);
    let err = refused(rodbox().arg("run").arg(&s).arg("--out").arg(d.join("o")), TWO_S);
    assert!(err.contains("columns × layers") && err.contains("100000 × 100000") && err.contains("TiB"), "{err}");
    let s = write(
        &d,
        "ds.json",
        r#"{"scenario": "direct_shear", "packing": {"type": "hexagonal", "diameter_m": 0.006, "rods_per_layer": 1000000, "layers": 6}}"#,
    );
    let err = refused(rodbox().arg("run").arg(&s).arg("--out").arg(d.join("o")), TWO_S);
    assert!(err.contains("packing.rods_per_layer × packing.layers"), "{err}");
    let s = write(&d, "rec.json", r#"{"scenario": "direct_shear", "record_interval_m": 1e-9}"#);
    let err = refused(rodbox().arg("run").arg(&s).arg("--out").arg(d.join("o")), TWO_S);
    assert!(err.contains("shear_displacement_m / record_interval_m") && err.contains("records per stress"), "{err}");
    let s = write(&d, "slow.json", r#"{"scenario": "retaining_wall", "passive_speed_m_per_s": 1e-12}"#);
    let err = refused(rodbox().arg("run").arg(&s).arg("--out").arg(d.join("o")), TWO_S);
    assert!(err.contains("`passive_speed_m_per_s`") && err.contains("s of simulated time"), "{err}");
    let err = refused(rodbox().args(["bench", "bed", "--nx", "1000000", "--ny", "1000000"]), TWO_S);
    assert!(err.contains("--nx") && err.contains("rods would need"), "{err}");
}

#[test]
fn too_many_threads_are_clamped_with_a_warning() {
    let o = rodbox()
        .args(["bench", "bed", "--nx", "4", "--ny", "2", "--steps", "10", "--json", "--threads", "100000"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("--threads 100000 is more than"), "{err}");
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let cores = std::thread::available_parallelism().unwrap().get() as u64;
    assert!(v["threads"].as_u64().unwrap() <= cores, "{v}");
}

#[test]
fn an_unwritable_out_is_refused_before_any_simulation() {
    let d = tmp("out");
    let file = write(&d, "a-file", "x");
    let err = refused(rodbox().args(["run", "studies/wall-passive.json", "--out"]).arg(&file), TWO_S);
    assert!(err.contains("is an existing file"), "{err}");
    let ds = write(&d, "s.json", r#"{"scenario": "direct_shear"}"#);
    let rec = write(&d, "sigma_27240.csv", "shear_displacement [mm],shear_stress [kPa]\n0,0\n1,10\n");
    let err = refused(
        rodbox().arg("diagnose").arg("--scenario").arg(&ds).arg("--recording").arg(&rec).arg("--out").arg(&file),
        TWO_S,
    );
    assert!(err.contains("is an existing file"), "{err}");
    let err = refused(rodbox().args(["prove", "--quick", "--out"]).arg(file.join("sub")), TWO_S);
    assert!(err.contains("cannot create the folder"), "{err}");
}

#[test]
fn a_rod_outside_the_wall_box_is_refused() {
    let d = tmp("outside");
    write(&d, "rods.csv", "x_m,y_m,radius_m\n0.003,0.003,0.003\n0.5,0.003,0.003\n");
    let s = write(
        &d,
        "s.json",
        r#"{"scenario": "retaining_wall", "columns": 8, "layers": 4, "packing": {"type": "csv", "path": "rods.csv"}}"#,
    );
    let err = refused(rodbox().arg("run").arg(&s).arg("--out").arg(d.join("o")), TWO_S);
    assert!(err.contains("packing.disks[1] (rod 2") && err.contains("outside the box") && err.contains("0.5"), "{err}");
}

#[test]
fn wrong_types_name_their_field_and_a_bom_is_accepted() {
    let d = tmp("json");
    let s = write(&d, "s.json", r#"{"scenario": "retaining_wall", "layers": "many"}"#);
    let err = refused(rodbox().arg("run").arg(&s).arg("--out").arg(d.join("o")), TWO_S);
    assert!(err.contains("`layers`") && err.contains("\"many\""), "{err}");
    // a study file saved with a byte-order mark plans like the same file without it
    let text = std::fs::read_to_string("studies/friction.json").unwrap();
    let bom = write(&d, "bom.json", &format!("\u{feff}{}", text.replace('\n', "\r\n")));
    let plain = rodbox().args(["study", "plan", "studies/friction.json"]).output().unwrap();
    let with_bom = rodbox().args(["study", "plan"]).arg(&bom).output().unwrap();
    assert!(with_bom.status.success(), "{}", String::from_utf8_lossy(&with_bom.stderr));
    assert_eq!(plain.stdout, with_bom.stdout);
}

#[test]
fn repeated_study_values_are_refused() {
    let d = tmp("dup");
    let s = write(&d, "s.json", r#"{"name": "d", "parameter": "friction_deg", "values": [20.9, 20.9]}"#);
    let err = refused(rodbox().args(["study", "plan"]).arg(&s), TWO_S);
    assert!(err.contains("values[1]") && err.contains("repeats values[0]"), "{err}");
}

#[test]
fn a_negative_stress_is_read_as_a_value_and_refused() {
    let d = tmp("neg");
    let ds = write(&d, "s.json", r#"{"scenario": "direct_shear"}"#);
    let rec = write(&d, "rec.csv", "shear_displacement [mm],shear_stress [kPa]\n0,0\n1,10\n");
    let err = refused(
        rodbox()
            .arg("diagnose")
            .arg("--scenario")
            .arg(&ds)
            .arg("--recording")
            .arg(&rec)
            .args(["--normal-stress-kpa", "-5", "--out"])
            .arg(d.join("o")),
        TWO_S,
    );
    assert!(err.contains("--normal-stress-kpa") && err.contains("-5") && err.contains("> 0 kPa"), "{err}");
}

#[test]
fn a_study_folder_in_use_is_refused_naming_the_holder() {
    let d = tmp("lock");
    let out = d.join("study");
    std::fs::create_dir_all(&out).unwrap();
    // this test process is alive: its pid in the lock file stands for a running study
    std::fs::write(out.join(".rodbox.lock"), std::process::id().to_string()).unwrap();
    let err = refused(rodbox().args(["study", "friction", "--quick", "--quiet", "--out"]).arg(&out), TWO_S);
    assert!(err.contains(&format!("pid {}", std::process::id())), "{err}");
}

/// Starts a passive wall run, signals it after `after`, and returns (exit code, stdout, out dir).
fn interrupted(sig: &str, after: Duration, name: &str) -> (Option<i32>, String, PathBuf) {
    let d = tmp(name);
    let s = write(
        &d,
        "s.json",
        r#"{"scenario": "retaining_wall", "mode": "passive", "packing": {"type": "hexagonal"}, "columns": 30,
           "layers": 8, "samples": 400, "passive_max_ratio": 0.2, "passive_speed_m_per_s": 0.001}"#,
    );
    let out = d.join("o");
    let child =
        rodbox().arg("run").arg(&s).arg("--quiet").arg("--out").arg(&out).stdout(Stdio::piped()).spawn().unwrap();
    std::thread::sleep(after);
    let st = Command::new("kill").args([sig, &child.id().to_string()]).status().unwrap();
    assert!(st.success());
    let o = child.wait_with_output().unwrap();
    (o.status.code(), String::from_utf8_lossy(&o.stdout).into_owned(), out)
}

#[cfg(unix)]
#[test]
fn ctrl_c_exits_130_with_partial_marks_and_sigterm_143() {
    let (code, stdout, out) = interrupted("-INT", Duration::from_secs(3), "int");
    assert_eq!(code, Some(130), "{stdout}");
    assert!(stdout.starts_with("PARTIAL"), "{stdout}");
    let json = std::fs::read_to_string(out.join("result.json")).unwrap();
    // one top-level `partial` and `wall_s` each (pretty-printed: two spaces of indent)
    assert_eq!(json.matches("\n  \"partial\":").count(), 1, "{json:.300}");
    assert_eq!(json.matches("\n  \"wall_s\":").count(), 1, "{json:.300}");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["partial"], true);
    let (code, stdout, _) = interrupted("-TERM", Duration::from_secs(3), "term");
    assert_eq!(code, Some(143), "{stdout}");
    assert!(stdout.starts_with("PARTIAL"), "{stdout}");
}

#[test]
fn a_foreign_proof_on_a_test_or_code_there_is_no_input_for_is_refused() {
    let d = tmp("foreign");
    let err = refused(rodbox().args(["prove", "--wall", "--out"]).arg(d.join("w")), TWO_S);
    assert!(err.contains("--wall needs --foreign lammps or --foreign yade"), "{err}");
    // an unknown code is refused by the argument parser (exit 2), naming it and the known ones
    let o = rodbox().args(["prove", "--foreign", "abaqus", "--out"]).arg(d.join("a")).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("'abaqus'") && err.contains("lammps, yade"), "{err}");
    // a case the YADE proof does not have is refused before YADE is looked for (installed or not)
    let err = refused(
        rodbox()
            .args(["prove", "--foreign", "yade", "--case", "7", "--yade", "/nonexistent/yade", "--out"])
            .arg(d.join("y")),
        TWO_S,
    );
    assert!(err.contains("case 7 does not exist (allowed 1..=6)"), "{err}");
    assert!(!d.join("y").exists() && !d.join("a").exists(), "a refused proof wrote its folder");
}
