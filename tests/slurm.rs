//! A `--quick` study submitted to a real Slurm as a job array, with one task cancelled mid-run and
//! the study resumed with `submit --resume`, ends with the same study.json as a local run.
//!
//! Skipped (with a printed reason) when `sbatch` is absent or no Slurm controller answers;
//! `.ci/slurm-up.sh` starts a one-machine Slurm for it.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const STUDY: &str = r#"{
  "name": "slurm-test", "parameter": "friction_deg", "values": [20.9, 30.9], "seeds": [1, 2],
  "base": { "columns": 12, "layers": 5, "settle_max_time_s": 0.1, "samples": 20,
            "active_max_ratio": 0.005, "passive_max_ratio": 0.01 }
}"#;

/// The whole test, from the first submission to the aggregated study.json.
const DEADLINE: Duration = Duration::from_secs(300);

fn rodbox() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rodbox"))
}

/// Runs a command with a time limit; `None` when it cannot start, fails or times out.
fn run_bounded(prog: &str, args: &[&str], limit: Duration) -> Option<String> {
    let mut child =
        Command::new(prog).args(args).stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::null()).spawn().ok()?;
    let t0 = Instant::now();
    loop {
        match child.try_wait().ok()? {
            Some(st) => {
                let mut out = String::new();
                std::io::Read::read_to_string(child.stdout.as_mut()?, &mut out).ok()?;
                return st.success().then_some(out);
            }
            None if t0.elapsed() > limit => {
                let _ = child.kill();
                let _ = child.wait();
                return None;
            }
            None => std::thread::sleep(Duration::from_millis(50)),
        }
    }
}

fn slurm_unavailable() -> Option<String> {
    if run_bounded("sbatch", &["--version"], Duration::from_secs(10)).is_none() {
        return Some("`sbatch` not found (install Slurm, or run .ci/slurm-up.sh)".into());
    }
    match run_bounded("sinfo", &["-h", "-o", "%t"], Duration::from_secs(30)) {
        None => Some("no Slurm controller answers (`sinfo` fails; see .ci/slurm-up.sh)".into()),
        Some(s) if !s.lines().any(|l| ["idle", "mix", "alloc"].iter().any(|p| l.trim().starts_with(p))) => {
            Some(format!("no Slurm node is up (sinfo: {})", s.trim()))
        }
        Some(_) => None,
    }
}

#[derive(serde::Deserialize)]
struct Submission {
    array_job: String,
    aggregate_job: String,
    indices: Vec<usize>,
}

fn submissions(dir: &Path) -> Vec<Submission> {
    std::fs::read_to_string(dir.join("slurm/jobs.jsonl"))
        .unwrap_or_default()
        .lines()
        .map(|l| serde_json::from_str(l).expect("jobs.jsonl line"))
        .collect()
}

/// This study's entries in squeue (`123_4 RUNNING`, `124 PENDING`).
fn queue(dir: &Path) -> Vec<(String, String)> {
    let ours: Vec<String> =
        submissions(dir).iter().flat_map(|s| [s.array_job.clone(), s.aggregate_job.clone()]).collect();
    let text = run_bounded("squeue", &["-h", "-r", "-o", "%i %T"], Duration::from_secs(30)).unwrap_or_default();
    text.lines()
        .filter_map(|l| {
            let (id, st) = l.trim().split_once(' ')?;
            ours.iter().any(|j| id.split('_').next() == Some(j)).then(|| (id.to_string(), st.trim().to_string()))
        })
        .collect()
}

fn key_of_line(dir: &Path, index: usize) -> String {
    let plan = std::fs::read_to_string(dir.join("plan.jsonl")).unwrap();
    let v: serde_json::Value = serde_json::from_str(plan.lines().nth(index).unwrap()).unwrap();
    v["key"].as_str().unwrap().to_string()
}

fn cleanup(dir: &Path) {
    for (id, _) in queue(dir) {
        let _ = run_bounded("scancel", &[&id], Duration::from_secs(30));
    }
}

fn status(dir: &Path) -> String {
    let out = rodbox().args(["study", "status", dir.to_str().unwrap(), "--threads", "1"]).output().unwrap();
    assert!(out.status.success(), "status failed: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn slurm_array_cancel_resume_matches_local_run() {
    if let Some(why) = slurm_unavailable() {
        eprintln!("skipping the Slurm test: {why}");
        return;
    }
    let tmp = std::env::temp_dir().join(format!("rodbox-slurm-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).unwrap();
    let spec = tmp.join("study.json");
    std::fs::write(&spec, STUDY).unwrap();
    let (local, cluster) = (tmp.join("local"), tmp.join("cluster"));
    let t0 = Instant::now();

    // the cluster run: every run as one array task, 1 CPU each, one at a time (so that a task can
    // be caught running)
    let submit = |resume: bool| {
        let mut args = vec!["study", "submit", spec.to_str().unwrap(), "--slurm", "--quick", "--quiet"];
        args.extend(["--out", cluster.to_str().unwrap(), "--cpus-per-task", "1", "--max-parallel", "1"]);
        args.extend(["--threads", "1"]);
        if resume {
            args.push("--resume");
        }
        let out = rodbox().args(&args).output().unwrap();
        let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
        assert!(out.status.success(), "submit failed: {text}");
        eprintln!("{text}");
        text
    };
    submit(false);
    let first = submissions(&cluster);
    assert_eq!(first.len(), 1);
    assert_eq!(first[0].indices, (0..6).collect::<Vec<_>>());
    let plan = std::fs::read_to_string(cluster.join("plan.jsonl")).unwrap();
    assert_eq!(plan.lines().count(), 6);
    let saved = std::fs::read_to_string(cluster.join("study.spec.json")).unwrap();
    assert!(saved.contains("slurm-test-quick"), "--quick must be baked into study.spec.json");

    // cancel one task while it runs
    let mut cancelled: Option<usize> = None;
    while cancelled.is_none() {
        assert!(t0.elapsed() < DEADLINE, "no array task was seen running: {:?}", queue(&cluster));
        let running: Vec<String> = queue(&cluster)
            .into_iter()
            .filter(|(id, st)| st == "RUNNING" && id.starts_with(&format!("{}_", first[0].array_job)))
            .map(|(id, _)| id)
            .collect();
        let Some(task) = running.first() else {
            std::thread::sleep(Duration::from_millis(20));
            continue;
        };
        let index: usize = task.split_once('_').unwrap().1.parse().unwrap();
        // mid-way: the task's script has started rodbox (a quick run takes about a second)
        let log = cluster.join("slurm/logs").join(format!("run-{task}.out"));
        while !std::fs::read_to_string(&log).unwrap_or_default().contains("started") && t0.elapsed() < DEADLINE {
            std::thread::sleep(Duration::from_millis(20));
        }
        run_bounded("scancel", &[task], Duration::from_secs(30)).expect("scancel");
        while queue(&cluster).iter().any(|(id, _)| id == task) {
            assert!(t0.elapsed() < DEADLINE, "cancelled task {task} does not leave the queue");
            std::thread::sleep(Duration::from_millis(100));
        }
        let key = key_of_line(&cluster, index);
        if cluster.join("runs").join(&key).join("result.json").exists() {
            eprintln!("task {task} finished before the cancel landed; cancelling another");
        } else {
            eprintln!("cancelled task {task} (run {index}) mid-way after {:.1} s", t0.elapsed().as_secs_f64());
            cancelled = Some(index);
        }
    }
    let cancelled = cancelled.unwrap();
    let st = status(&cluster);
    eprintln!("{st}");
    assert!(st.contains(&format!("[{cancelled}]")), "status must list the cancelled run {cancelled}:\n{st}");
    assert!(st.contains("CANCELLED"), "status must say the task was cancelled:\n{st}");

    // resume at once (other tasks may still be queued or running: they are not resubmitted)
    submit(true);
    let subs = submissions(&cluster);
    assert_eq!(subs.len(), 2);
    assert!(subs[1].indices.contains(&cancelled), "resume must resubmit run {cancelled}: {:?}", subs[1].indices);
    for &i in &subs[1].indices {
        assert!(
            !cluster.join("runs").join(key_of_line(&cluster, i)).join("result.json").exists(),
            "resume resubmitted the finished run {i}"
        );
    }

    // meanwhile, the same study locally
    let out = rodbox()
        .args([
            "study",
            spec.to_str().unwrap(),
            "--quick",
            "--quiet",
            "--threads",
            "1",
            "--out",
            local.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "local study failed: {}", String::from_utf8_lossy(&out.stderr));

    // wait for every job of this study, the last aggregate included
    while !queue(&cluster).is_empty() {
        if t0.elapsed() > DEADLINE {
            let q = queue(&cluster);
            cleanup(&cluster);
            panic!("Slurm jobs still queued after {} s: {q:?}\n{}", DEADLINE.as_secs(), status(&cluster));
        }
        std::thread::sleep(Duration::from_millis(250));
    }
    let st = status(&cluster);
    eprintln!("{st}");
    assert!(st.contains("6 of 6 runs finished"), "{st}");
    let agg_log = cluster.join("slurm/logs").join(format!("aggregate-{}.out", subs[1].aggregate_job));
    assert!(agg_log.exists(), "the resumed aggregate job left no log at {}", agg_log.display());
    let ja = std::fs::read_to_string(local.join("study.json")).unwrap();
    let jb = std::fs::read_to_string(cluster.join("study.json")).expect("the aggregate job wrote no study.json");
    assert_eq!(ja, jb, "study.json from Slurm differs from the local run's");
    assert!(cluster.join("study.md").exists());
    eprintln!("Slurm study matched the local run in {:.1} s", t0.elapsed().as_secs_f64());
    let _ = std::fs::remove_dir_all(&tmp);
}
