//! Scale-out on a Slurm cluster: `rodbox study submit … --slurm` and `rodbox study status DIR`.
//!
//! rodbox does not grow its own distributed runner; it hands a study's runs to Slurm as one job
//! array and lets a dependent job aggregate them. Everything lives in the study's output folder,
//! which must be on a file system shared by the login and compute nodes:
//!
//! - `study.spec.json`: the study as planned (`--quick` already applied), read by `aggregate`;
//! - `plan.jsonl`: one run per line; array task `i` runs line `i + 1`;
//! - `slurm/array.sbatch`: the array job (the index list is given on the `sbatch` line, so that a
//!   resubmission can pick only the missing runs);
//! - `slurm/aggregate.sbatch`: `rodbox study aggregate DIR`, submitted with
//!   `--dependency=afterany:<array job>`, so it also runs when some tasks failed;
//! - `slurm/jobs.jsonl`: one line per submission (job ids and array indices), used by `status`
//!   and `--resume`;
//! - `slurm/logs/`: the tasks' stdout/stderr (`run-<job>_<index>.out`, `aggregate-<job>.out`).
//!
//! Each task writes `runs/<key>/result.json` atomically, so a task killed at any moment (scancel,
//! time limit, node failure) leaves either a complete result or none; `--resume` resubmits only
//! the runs without a result that are not still queued or running, and nothing finished is redone.

use crate::study_run;
use anyhow::{bail, Context, Result};
use rodbox_study::{RunSpec, Studied, StudyReport, StudySpec};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The command-line flags of `rodbox study submit` (and `status`).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct SlurmArgs {
    /// submit: run on Slurm (the only scheduler supported).
    #[arg(long)]
    pub slurm: bool,
    /// submit: Slurm partition (default: the cluster's default partition).
    #[arg(long)]
    pub partition: Option<String>,
    /// submit: time limit of one run, in any Slurm format (`30`, `2:00:00`, `1-00:00:00`).
    #[arg(long)]
    pub time: Option<String>,
    /// submit: CPUs per run (its rayon threads).
    #[arg(long, default_value_t = 1)]
    pub cpus_per_task: usize,
    /// submit: at most this many runs at once (`--array=…%K`).
    #[arg(long)]
    pub max_parallel: Option<usize>,
    /// submit: write the files and print the scripts and sbatch commands, submit nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// submit: submit only the missing runs (no result and not queued or running).
    #[arg(long)]
    pub resume: bool,
}

/// One submission, as recorded in `slurm/jobs.jsonl`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Submission {
    /// The array job's id (empty when only the aggregate job was submitted).
    pub array_job: String,
    /// The aggregate job's id.
    pub aggregate_job: String,
    /// The array indices (0-based lines of plan.jsonl) submitted.
    pub indices: Vec<usize>,
    /// Submission time, seconds since the Unix epoch.
    pub submitted_unix: u64,
}

/// Files of a Slurm study folder.
struct Layout {
    dir: PathBuf,
}

impl Layout {
    fn spec(&self) -> PathBuf {
        self.dir.join("study.spec.json")
    }
    fn plan(&self) -> PathBuf {
        self.dir.join("plan.jsonl")
    }
    fn slurm(&self) -> PathBuf {
        self.dir.join("slurm")
    }
    fn logs(&self) -> PathBuf {
        self.slurm().join("logs")
    }
    fn array_script(&self) -> PathBuf {
        self.slurm().join("array.sbatch")
    }
    fn aggregate_script(&self) -> PathBuf {
        self.slurm().join("aggregate.sbatch")
    }
    fn jobs(&self) -> PathBuf {
        self.slurm().join("jobs.jsonl")
    }
}

/// Quotes a string for a POSIX shell (single quotes).
pub fn shell_quote(s: &str) -> String {
    if !s.is_empty() && s.bytes().all(|b| b.is_ascii_alphanumeric() || b"/._-+=:,@%".contains(&b)) {
        return s.to_string();
    }
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// Slurm's array index syntax for sorted, distinct indices: `0-3,7,9-10`, plus `%K` when given.
pub fn array_spec(indices: &[usize], max_parallel: Option<usize>) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut i = 0;
    while i < indices.len() {
        let mut j = i;
        while j + 1 < indices.len() && indices[j + 1] == indices[j] + 1 {
            j += 1;
        }
        parts.push(if j == i { indices[i].to_string() } else { format!("{}-{}", indices[i], indices[j]) });
        i = j + 1;
    }
    let mut s = parts.join(",");
    if let Some(k) = max_parallel {
        let _ = write!(s, "%{k}");
    }
    s
}

/// `#SBATCH` header lines shared by both scripts.
fn header(name: &str, output: &Path, a: &SlurmArgs, cpus: usize, time: Option<&str>, dir: &Path) -> String {
    let mut h = String::from("#!/bin/bash\n");
    let _ = writeln!(h, "#SBATCH --job-name={name}");
    let _ = writeln!(h, "#SBATCH --output={}", output.display());
    let _ = writeln!(h, "#SBATCH --chdir={}", dir.display());
    let _ = writeln!(h, "#SBATCH --ntasks=1");
    let _ = writeln!(h, "#SBATCH --cpus-per-task={cpus}");
    if let Some(p) = &a.partition {
        let _ = writeln!(h, "#SBATCH --partition={p}");
    }
    if let Some(t) = time {
        let _ = writeln!(h, "#SBATCH --time={t}");
    }
    h
}

/// The array job script: task `i` runs line `i + 1` of plan.jsonl.
fn array_script<S: Studied>(study: &StudySpec<S>, l: &Layout, exe: &Path, a: &SlurmArgs) -> String {
    let mut s = header(
        &format!("rodbox-{}", study.name),
        &l.logs().join("run-%A_%a.out"),
        a,
        a.cpus_per_task,
        a.time.as_deref(),
        &l.dir,
    );
    let _ = write!(
        s,
        r#"# Written by `rodbox study submit`: one task per line of plan.jsonl (task i runs line i + 1).
# The array indices are given on the sbatch command line (see slurm/jobs.jsonl), so that
# `rodbox study submit … --resume` can resubmit only the missing runs.
set -euo pipefail
dir={dir}
rodbox={exe}
line=$((SLURM_ARRAY_TASK_ID + 1))
spec=$(sed -n "${{line}}p" "$dir/plan.jsonl")
if [ -z "$spec" ]; then
  echo "error: plan.jsonl has no line $line" >&2
  exit 2
fi
key=$(printf '%s\n' "$spec" | grep -o '"key":"[0-9a-f]*"' | head -n 1 | cut -d '"' -f 4)
echo "rodbox: run $SLURM_ARRAY_TASK_ID (key $key) of job ${{SLURM_ARRAY_JOB_ID:-?}} on $(hostname), ${{SLURM_CPUS_PER_TASK:-1}} CPU(s), started $(date -Is)"
printf '%s\n' "$spec" | "$rodbox" study run-one - --out "$dir" --quiet --threads "${{SLURM_CPUS_PER_TASK:-1}}"
if [ ! -s "$dir/runs/$key/result.json" ]; then
  echo "error: run $SLURM_ARRAY_TASK_ID wrote no result ($dir/runs/$key/result.json)" >&2
  exit 3
fi
echo "rodbox: run $SLURM_ARRAY_TASK_ID finished $(date -Is)"
"#,
        dir = shell_quote(&l.dir.to_string_lossy()),
        exe = shell_quote(&exe.to_string_lossy()),
    );
    s
}

/// The aggregate job script.
fn aggregate_script<S: Studied>(study: &StudySpec<S>, l: &Layout, exe: &Path, a: &SlurmArgs) -> String {
    // aggregation takes seconds: ask for little, so that it starts at once
    let time = a.time.as_ref().map(|_| "0:15:00");
    let mut s =
        header(&format!("rodbox-{}-aggregate", study.name), &l.logs().join("aggregate-%j.out"), a, 1, time, &l.dir);
    let _ = write!(
        s,
        r#"# Written by `rodbox study submit`: runs after the array job (afterany: also when tasks failed).
set -euo pipefail
dir={dir}
rodbox={exe}
"$rodbox" study aggregate "$dir" --threads 1
"$rodbox" study status "$dir" --threads 1 || true
"#,
        dir = shell_quote(&l.dir.to_string_lossy()),
        exe = shell_quote(&exe.to_string_lossy()),
    );
    s
}

fn read_submissions(l: &Layout) -> Vec<Submission> {
    let Ok(text) = std::fs::read_to_string(l.jobs()) else { return Vec::new() };
    text.lines().filter(|x| !x.trim().is_empty()).filter_map(|x| serde_json::from_str(x).ok()).collect()
}

fn append_submission(l: &Layout, s: &Submission) -> Result<()> {
    use std::io::Write;
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(l.jobs())
        .with_context(|| format!("opening {}", l.jobs().display()))?;
    writeln!(f, "{}", serde_json::to_string(s)?)?;
    Ok(())
}

/// Runs a Slurm client command, returning its stdout when it succeeds.
fn slurm_cmd(prog: &str, args: &[&str]) -> Result<String> {
    let out =
        Command::new(prog).args(args).output().with_context(|| format!("running `{prog}` (is Slurm installed?)"))?;
    if !out.status.success() {
        bail!("`{prog} {}` failed: {}", args.join(" "), String::from_utf8_lossy(&out.stderr).trim());
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// Jobs of this study still in the queue: `job id or job_index` → state (`PENDING`, `RUNNING`, …).
/// An error when squeue cannot be asked (absent, or no controller answers).
fn queued(subs: &[Submission]) -> Result<BTreeMap<String, String>> {
    let ours: BTreeSet<&str> =
        subs.iter().flat_map(|s| [s.array_job.as_str(), s.aggregate_job.as_str()]).filter(|j| !j.is_empty()).collect();
    if ours.is_empty() {
        return Ok(BTreeMap::new());
    }
    let list = ours.iter().copied().collect::<Vec<_>>().join(",");
    let text = match slurm_cmd("squeue", &["-h", "-r", "-j", &list, "-o", "%i %T"]) {
        Ok(t) => t,
        // every job has left the controller's memory (MinJobAge): none is queued
        Err(e) if format!("{e:#}").contains("Invalid job id") => String::new(),
        Err(e) => return Err(e),
    };
    Ok(text
        .lines()
        .filter_map(|l| {
            let mut it = l.split_whitespace();
            let (id, state) = (it.next()?, it.next()?);
            let job = id.split('_').next()?;
            ours.contains(job).then(|| (id.to_string(), state.to_string()))
        })
        .collect())
}

/// Array indices of this study still queued or running.
fn active_indices(subs: &[Submission], q: &BTreeMap<String, String>) -> BTreeSet<usize> {
    let arrays: BTreeSet<&str> = subs.iter().map(|s| s.array_job.as_str()).filter(|j| !j.is_empty()).collect();
    let mut set = BTreeSet::new();
    for id in q.keys() {
        let Some((job, idx)) = id.split_once('_') else { continue };
        if !arrays.contains(job) {
            continue;
        }
        if let Ok(i) = idx.parse::<usize>() {
            set.insert(i);
        } else if let Some(sub) = subs.iter().find(|s| s.array_job == job) {
            // a pending array not expanded by -r (e.g. `123_[4-9%2]`): count all its indices
            set.extend(sub.indices.iter().copied());
        }
    }
    set
}

fn now_unix() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0)
}

/// The job id in `sbatch --parsable` output (`123` or `123;cluster`).
fn parse_job_id(out: &str) -> Result<String> {
    let id = out.trim().split(';').next().unwrap_or("").trim().to_string();
    if id.is_empty() || !id.bytes().all(|b| b.is_ascii_digit()) {
        bail!("sbatch printed `{}`, not a job id", out.trim());
    }
    Ok(id)
}

fn absolute(p: &Path) -> Result<PathBuf> {
    Ok(if p.is_absolute() { p.to_path_buf() } else { std::env::current_dir()?.join(p) })
}

/// `rodbox study submit STUDY --slurm …`: writes the study folder and submits the array and
/// aggregate jobs (or, with `--dry-run`, prints what it would submit).
pub fn submit<S: Studied>(study: &StudySpec<S>, out: &Path, a: &SlurmArgs) -> Result<()> {
    check_args(a)?;
    let runs = rodbox_study::plan(study)?;
    let l = open_folder(study, out)?;
    let finished: Vec<bool> =
        runs.iter().map(|r| study_run::read_result::<S::Outcome>(&l.dir, &r.key).is_some()).collect();
    let n_done = finished.iter().filter(|&&f| f).count();
    let subs = read_submissions(&l);
    let q = queued(&subs)
        .context("cannot tell which runs of earlier submissions are still queued; retry when squeue answers")?;
    let active = active_indices(&subs, &q);
    if !a.resume && (n_done > 0 || !active.is_empty()) {
        bail!(
            "{} already has {n_done} of {} runs finished and {} queued or running; add --resume to submit only the missing runs",
            l.dir.display(),
            runs.len(),
            active.len()
        );
    }
    let todo: Vec<usize> = (0..runs.len()).filter(|&i| !finished[i] && !active.contains(&i)).collect();

    let exe = std::env::current_exe().context("locating the rodbox executable")?;
    let exe = exe.canonicalize().unwrap_or(exe);
    let (array, aggregate) = write_study_files(study, &l, &runs, &exe, a)?;
    println!(
        "{}: {} runs planned, {n_done} finished, {} queued or running, {} to submit",
        study.name,
        runs.len(),
        active.len(),
        todo.len()
    );
    let active_arrays: Vec<String> = subs
        .iter()
        .filter(|s| !s.array_job.is_empty() && q.keys().any(|k| k.split('_').next() == Some(&s.array_job)))
        .map(|s| s.array_job.clone())
        .collect();
    // aggregate jobs of earlier submissions still waiting are superseded by the new one
    let stale_aggregates: Vec<String> = subs
        .iter()
        .filter(|s| !s.aggregate_job.is_empty() && q.get(&s.aggregate_job).is_some_and(|st| st == "PENDING"))
        .map(|s| s.aggregate_job.clone())
        .collect();
    if todo.is_empty() && active_arrays.is_empty() {
        if a.dry_run {
            println!("nothing to submit; would aggregate: {} study aggregate {}", exe.display(), l.dir.display());
            return Ok(());
        }
        let o = study_run::write_aggregate(study, &runs, &l.dir)?;
        println!("nothing to submit: aggregated {} of {} runs into {}", o.finished(), o.planned(), l.dir.display());
        return Ok(());
    }
    if todo.is_empty() && !stale_aggregates.is_empty() {
        println!(
            "nothing to resubmit: {} run(s) still queued or running; aggregate job(s) {} will run after them",
            active.len(),
            stale_aggregates.join(", ")
        );
        return Ok(());
    }
    let jobs = Jobs { l: &l, todo: &todo, active_arrays: &active_arrays, stale_aggregates: &stale_aggregates };
    if a.dry_run {
        jobs.show(&array, &aggregate, a);
        return Ok(());
    }
    jobs.submit(a)
}

/// Refuses flags that cannot make a submission.
fn check_args(a: &SlurmArgs) -> Result<()> {
    if !a.slurm {
        bail!("`rodbox study submit` needs a scheduler: add --slurm (the only one supported)");
    }
    if a.cpus_per_task == 0 {
        bail!("--cpus-per-task must be at least 1");
    }
    if a.max_parallel == Some(0) {
        bail!("--max-parallel must be at least 1");
    }
    Ok(())
}

/// The study folder (created, absolute), refused when its path has spaces or it holds another
/// study.
fn open_folder<S: Studied>(study: &StudySpec<S>, out: &Path) -> Result<Layout> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let dir = absolute(out)?;
    let dir = dir.canonicalize().unwrap_or(dir);
    if dir.to_string_lossy().chars().any(char::is_whitespace) {
        bail!("{}: #SBATCH lines cannot hold a path with spaces; use another --out", dir.display());
    }
    let l = Layout { dir };
    // the folder may hold only this study
    if let Ok(text) = std::fs::read_to_string(l.spec()) {
        let old: StudySpec<S> = serde_json::from_str(&text)
            .with_context(|| format!("{} is not a study spec; use another --out", l.spec().display()))?;
        if &old != study {
            bail!(
                "{} holds another study (`{}`; --quick differs, or the study file changed); use another --out",
                l.dir.display(),
                old.name
            );
        }
    }
    Ok(l)
}

/// Writes the study spec, the plan and the two job scripts into the folder; returns the scripts.
fn write_study_files<S: Studied>(
    study: &StudySpec<S>,
    l: &Layout,
    runs: &[RunSpec<S>],
    exe: &Path,
    a: &SlurmArgs,
) -> Result<(String, String)> {
    std::fs::create_dir_all(l.logs()).with_context(|| format!("creating {}", l.logs().display()))?;
    crate::output::write_atomic(&l.spec(), &serde_json::to_string_pretty(study)?)?;
    let mut plan = String::new();
    for r in runs {
        plan.push_str(&serde_json::to_string(r)?);
        plan.push('\n');
    }
    crate::output::write_atomic(&l.plan(), &plan)?;
    let array = array_script(study, l, exe, a);
    let aggregate = aggregate_script(study, l, exe, a);
    crate::output::write_atomic(&l.array_script(), &array)?;
    crate::output::write_atomic(&l.aggregate_script(), &aggregate)?;
    Ok((array, aggregate))
}

/// What a submission submits: the missing runs as an array job and an aggregate job after it
/// (and after the array jobs still queued), superseding the waiting aggregate jobs.
struct Jobs<'a> {
    l: &'a Layout,
    todo: &'a [usize],
    active_arrays: &'a [String],
    stale_aggregates: &'a [String],
}

impl Jobs<'_> {
    fn array_cmd(&self, a: &SlurmArgs) -> Vec<String> {
        vec![
            "sbatch".into(),
            "--parsable".into(),
            format!("--array={}", array_spec(self.todo, a.max_parallel)),
            self.l.array_script().to_string_lossy().into_owned(),
        ]
    }

    fn agg_cmd(&self, array_job: Option<&str>) -> Vec<String> {
        let mut ids: Vec<&str> = self.active_arrays.iter().map(String::as_str).collect();
        ids.extend(array_job);
        let dep = format!("--dependency=afterany:{}", ids.join(":"));
        vec!["sbatch".into(), "--parsable".into(), dep, self.l.aggregate_script().to_string_lossy().into_owned()]
    }

    /// `--dry-run`: prints the scripts and the commands it would run.
    fn show(&self, array: &str, aggregate: &str, a: &SlurmArgs) {
        let (l, todo) = (self.l, self.todo);
        let show = |c: &[String]| c.iter().map(|x| shell_quote(x)).collect::<Vec<_>>().join(" ");
        println!("--- {} ---\n{array}", l.array_script().display());
        println!("--- {} ---\n{aggregate}", l.aggregate_script().display());
        println!("dry run: nothing submitted; the files above are written. Would run:");
        for j in self.stale_aggregates {
            println!("  scancel {j}    # superseded aggregate job");
        }
        if !todo.is_empty() {
            println!("  {}    # prints ARRAY_JOB_ID", show(&self.array_cmd(a)));
            println!("  {}", show(&self.agg_cmd(Some("ARRAY_JOB_ID"))));
        } else {
            println!("  {}", show(&self.agg_cmd(None)));
        }
    }

    /// Cancels the superseded aggregate jobs, submits, and records the submission.
    fn submit(&self, a: &SlurmArgs) -> Result<()> {
        let (l, todo, active_arrays) = (self.l, self.todo, self.active_arrays);
        for j in self.stale_aggregates {
            if let Err(e) = slurm_cmd("scancel", &[j]) {
                eprintln!("warning: could not cancel the superseded aggregate job {j}: {e:#}");
            }
        }
        let array_job = if todo.is_empty() {
            None
        } else {
            let array_cmd = self.array_cmd(a);
            let args: Vec<&str> = array_cmd[1..].iter().map(String::as_str).collect();
            Some(parse_job_id(&slurm_cmd("sbatch", &args)?)?)
        };
        let ac = self.agg_cmd(array_job.as_deref());
        let args: Vec<&str> = ac[1..].iter().map(String::as_str).collect();
        let agg = slurm_cmd("sbatch", &args).and_then(|o| parse_job_id(&o));
        let sub = Submission {
            array_job: array_job.clone().unwrap_or_default(),
            aggregate_job: agg.as_ref().cloned().unwrap_or_default(),
            indices: todo.to_vec(),
            submitted_unix: now_unix(),
        };
        append_submission(l, &sub)?;
        let agg = agg.context(
            "the array job is submitted, but not the aggregate job; run `rodbox study aggregate DIR` once it is done",
        )?;
        match &array_job {
            Some(j) => println!(
                "submitted array job {j} ({} run(s), --array={}) and aggregate job {agg}; watch with `rodbox study status {}`",
                todo.len(),
                array_spec(todo, a.max_parallel),
                l.dir.display()
            ),
            None => {
                println!("submitted aggregate job {agg} after the queued array job(s) {}", active_arrays.join(", "))
            }
        }
        Ok(())
    }
}

/// Why a missing run failed, from its Slurm log (and accounting, when there is any).
fn failure_from_logs(l: &Layout, index: usize) -> Option<(String, String)> {
    let suffix = format!("_{index}.out");
    let mut logs: Vec<(u64, PathBuf)> = std::fs::read_dir(l.logs())
        .ok()?
        .filter_map(|e| {
            let p = e.ok()?.path();
            let name = p.file_name()?.to_str()?.to_string();
            let job = name.strip_prefix("run-")?.strip_suffix(&suffix)?;
            Some((job.parse().ok()?, p))
        })
        .collect();
    logs.sort();
    let (job, path) = logs.pop()?;
    let text = std::fs::read_to_string(&path).ok()?;
    let bad = |line: &str| {
        let low = line.to_ascii_lowercase();
        low.contains("error") || low.contains("cancelled") || low.contains("time limit") || low.contains("panicked")
    };
    let reason = text.lines().rev().find(|x| bad(x)).map(str::trim).map(String::from).unwrap_or_else(|| {
        if text.contains("finished") {
            "log says finished, but there is no result".into()
        } else {
            "started, no result and no error in the log (killed?)".into()
        }
    });
    Some((format!("{job}_{index}"), format!("{reason} [{}]", path.display())))
}

/// Job states from accounting (`sacct`), if the cluster has it: `123_4` → `CANCELLED by 0`.
fn accounting(subs: &[Submission]) -> BTreeMap<String, String> {
    let ids: Vec<&str> = subs.iter().map(|s| s.array_job.as_str()).filter(|j| !j.is_empty()).collect();
    if ids.is_empty() {
        return BTreeMap::new();
    }
    let list = ids.join(",");
    let Ok(text) = slurm_cmd("sacct", &["-n", "-P", "-X", "-j", &list, "-o", "JobID,State,ExitCode"]) else {
        return BTreeMap::new();
    };
    text.lines()
        .filter_map(|l| {
            let mut it = l.split('|');
            let (id, state, code) = (it.next()?, it.next()?, it.next().unwrap_or(""));
            Some((id.to_string(), format!("{state} (exit {code})")))
        })
        .collect()
}

fn describe<S: Studied>(r: &RunSpec<S>) -> String {
    if r.packing == "ordered" {
        format!("{} = {} ordered", r.parameter.label(), r.value)
    } else {
        format!("{} = {} random seed {}", r.parameter.label(), r.value, r.seed)
    }
}

/// A planned run as the status tells it.
struct Planned {
    key: String,
    describe: String,
    finished: bool,
}

/// The runs of a study and whether each has a result in `dir`.
fn planned<S: Studied>(study: &StudySpec<S>, dir: &Path) -> Result<Vec<Planned>> {
    Ok(rodbox_study::plan(study)?
        .iter()
        .map(|r| Planned {
            key: r.key.clone(),
            describe: describe(r),
            finished: study_run::read_result::<S::Outcome>(dir, &r.key).is_some(),
        })
        .collect())
}

/// The state of a study folder, as `rodbox study status DIR` prints it.
#[derive(Debug, Clone, Default)]
pub struct Status {
    /// Runs planned.
    pub planned: usize,
    /// Indices (lines of plan.jsonl, 0-based) with a result.
    pub finished: Vec<usize>,
    /// Indices without a result that are queued or running.
    pub active: Vec<usize>,
    /// Indices without a result and not queued: `(index, why)`.
    pub missing: Vec<(usize, String)>,
    /// The report text.
    pub text: String,
}

/// `rodbox study status DIR`: finished, queued/running and missing runs, with the reason a task
/// failed when its Slurm log (or accounting) tells. Works without Slurm.
pub fn status(dir: &Path) -> Result<Status> {
    let l = Layout { dir: dir.to_path_buf() };
    let text = std::fs::read_to_string(l.spec())
        .with_context(|| format!("{} has no study.spec.json (not a study folder)", dir.display()))?;
    let study = rodbox_study::AnyStudy::from_json_str(&text).with_context(|| format!("in {}", l.spec().display()))?;
    let runs: Vec<Planned> = rodbox_study::with_study!(&study, s => planned(s, dir))?;
    let subs = read_submissions(&l);
    let (q, queue_error) = match queued(&subs) {
        Ok(q) => (q, None),
        Err(e) => (BTreeMap::new(), Some(format!("{e:#}"))),
    };
    let active = active_indices(&subs, &q);
    let acct = accounting(&subs);
    let mut st = Status { planned: runs.len(), ..Default::default() };
    for (i, r) in runs.iter().enumerate() {
        if r.finished {
            st.finished.push(i);
        } else if active.contains(&i) {
            st.active.push(i);
        } else {
            let why = match failure_from_logs(&l, i) {
                Some((task, why)) => match acct.get(&task) {
                    Some(state) => format!("task {task}: {state}; {why}"),
                    None => format!("task {task}: {why}"),
                },
                None if subs.iter().any(|s| s.indices.contains(&i)) => {
                    "submitted, no result and no log (never started, or the log folder is not shared)".into()
                }
                None => "not submitted".into(),
            };
            st.missing.push((i, why));
        }
    }
    let t = &mut st.text;
    let _ = writeln!(
        t,
        "study {} in {}: {} of {} runs finished, {} queued or running, {} missing",
        study.name(),
        dir.display(),
        st.finished.len(),
        st.planned,
        st.active.len(),
        st.missing.len()
    );
    if let Some(e) = &queue_error {
        let _ = writeln!(t, "warning: squeue did not answer ({e}); queued runs are listed as missing");
    }
    if !subs.is_empty() {
        let jobs: Vec<String> = subs
            .iter()
            .map(|s| {
                let state = |id: &str| {
                    q.iter()
                        .find(|(k, _)| k.split('_').next() == Some(id))
                        .map_or("ended".to_string(), |(_, st)| st.to_ascii_lowercase())
                };
                if s.array_job.is_empty() {
                    format!("aggregate {} ({})", s.aggregate_job, state(&s.aggregate_job))
                } else {
                    format!(
                        "array {} [{}] ({}), aggregate {} ({})",
                        s.array_job,
                        array_spec(&s.indices, None),
                        state(&s.array_job),
                        s.aggregate_job,
                        state(&s.aggregate_job)
                    )
                }
            })
            .collect();
        let _ = writeln!(t, "submissions: {}", jobs.join("; "));
    }
    if !st.active.is_empty() {
        let _ = writeln!(t, "queued or running: {}", array_spec(&st.active, None));
    }
    if !st.missing.is_empty() {
        let _ = writeln!(t, "missing:");
        for (i, why) in &st.missing {
            let _ = writeln!(t, "  [{i}] {} (key {}): {why}", runs[*i].describe, runs[*i].key);
        }
        let _ = writeln!(
            t,
            "resubmit them with: rodbox study submit STUDY --slurm --resume --out {} (same STUDY and --quick as before)",
            dir.display()
        );
    } else if st.active.is_empty() {
        let agg = dir.join("study.json");
        let _ = writeln!(
            t,
            "all runs finished{}",
            if agg.exists() { format!("; {}", agg.display()) } else { "; run `rodbox study aggregate DIR`".into() }
        );
    }
    Ok(st)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn array_specs() {
        assert_eq!(array_spec(&[0, 1, 2, 3], None), "0-3");
        assert_eq!(array_spec(&[3, 7, 9], Some(4)), "3,7,9%4");
        assert_eq!(array_spec(&[0, 2, 3, 4, 8], Some(2)), "0,2-4,8%2");
        assert_eq!(array_spec(&[5], None), "5");
    }

    #[test]
    fn quoting_and_job_ids() {
        assert_eq!(shell_quote("/a/b-c.d"), "/a/b-c.d");
        assert_eq!(shell_quote("a b"), "'a b'");
        assert_eq!(shell_quote("it's"), r"'it'\''s'");
        assert_eq!(parse_job_id("123\n").unwrap(), "123");
        assert_eq!(parse_job_id("45;cluster\n").unwrap(), "45");
        assert!(parse_job_id("sbatch: error").is_err());
    }
}
