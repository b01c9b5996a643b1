//! A study killed with SIGKILL mid-way and run again ends with the same study.json as an
//! uninterrupted study, and skips the runs that had finished.

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

const STUDY: &str = r#"{
  "name": "resume-test", "parameter": "friction_deg", "values": [20.9, 30.9], "seeds": [1, 2],
  "base": { "columns": 12, "layers": 5, "settle_max_time_s": 0.1, "samples": 20,
            "active_max_ratio": 0.005, "passive_max_ratio": 0.01 }
}"#;

fn rodbox() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rodbox"))
}

fn finished_runs(dir: &Path) -> usize {
    std::fs::read_dir(dir.join("runs"))
        .map(|d| d.filter(|e| e.as_ref().map(|e| e.path().join("result.json").exists()).unwrap_or(false)).count())
        .unwrap_or(0)
}

#[test]
fn killed_study_resumes_to_identical_study_json() {
    let tmp = std::env::temp_dir().join(format!("rodbox-resume-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).unwrap();
    let spec = tmp.join("study.json");
    std::fs::write(&spec, STUDY).unwrap();
    let (a, b) = (tmp.join("a"), tmp.join("b"));
    // uninterrupted reference (one thread, so the kill below lands between runs deterministically enough)
    let st = rodbox()
        .args(["study", spec.to_str().unwrap(), "--quiet", "--threads", "1", "--out", a.to_str().unwrap()])
        .status()
        .unwrap();
    assert!(st.success());
    assert_eq!(finished_runs(&a), 6);
    // interrupted: kill -9 as soon as the first run has finished
    let mut child = rodbox()
        .args(["study", spec.to_str().unwrap(), "--quiet", "--threads", "1", "--out", b.to_str().unwrap()])
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while finished_runs(&b) < 1 && t0.elapsed() < Duration::from_secs(300) {
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let done = finished_runs(&b);
    assert!((1..6).contains(&done), "kill landed with {done} runs finished");
    assert!(!b.join("study.json").exists(), "a killed study must not have aggregated");
    // resume
    let out = rodbox()
        .args(["study", spec.to_str().unwrap(), "--threads", "2", "--out", b.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success());
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(log.contains(&format!("resuming: {done} of 6 runs already finished")), "{log}");
    let ja = std::fs::read_to_string(a.join("study.json")).unwrap();
    let jb = std::fs::read_to_string(b.join("study.json")).unwrap();
    assert_eq!(ja, jb, "resumed study.json differs from the uninterrupted one");
    let md = std::fs::read_to_string(b.join("study.md")).unwrap();
    assert!(md.contains("## Paper conclusions") && md.contains("ka.svg"));
    let _ = std::fs::remove_dir_all(&tmp);
}
