//! Running a study into its results folder: in parallel, resumably, with one writer at a time.
//!
//! Each run's result is written atomically to `DIR/runs/<key>/result.json` (key = hash of the
//! run's full spec; [`write_atomic`]: a temporary file renamed over the target). A rerun skips
//! every run whose result exists, so an interrupted study (Ctrl-C or kill -9 at any moment)
//! resumes where it stopped and ends with the same study.json as an uninterrupted one (study.json
//! holds no wall-clock times). [`FolderLock`] keeps a second process out of a folder in use.
//!
//! This is the only module of the crate that touches files, and it touches nothing outside the
//! study's folder. Progress goes through the [`Progress`] trait, so the library draws no progress
//! bar of its own: the command line implements it with a terminal bar, the Python module and the
//! tests with nothing ([`Silent`]).

use crate::{plan, RunSpec, Studied, StudyError, StudyReport, StudySpec};
use rayon::prelude::*;
use rodbox_scenarios::{Outcome, RunControl, ScenarioError};
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;

/// Errors of running a study.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunnerError {
    /// The study itself is wrong.
    #[error(transparent)]
    Study(#[from] StudyError),
    /// A file or folder could not be read or written.
    #[error("{what} {}: {source}", path.display())]
    Io {
        /// What was being done (`writing`, `creating`, ...).
        what: &'static str,
        /// The path.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Another live process holds the folder.
    #[error(
        "{} is in use by another rodbox (pid {pid}, lock file {}): wait for it to finish, or choose another --out",
        dir.display(),
        lock.display()
    )]
    Locked {
        /// The study folder.
        dir: PathBuf,
        /// The holder's process id.
        pid: u32,
        /// The lock file.
        lock: PathBuf,
    },
    /// A run failed.
    #[error("run {run}: {source}")]
    Run {
        /// The run: its key, parameter value, packing and seed.
        run: String,
        /// The scenario's error.
        source: Box<ScenarioError>,
    },
    /// Some runs of a study failed (the others are kept).
    #[error("{} run(s) failed:\n{}", .0.len(), .0.join("\n"))]
    RunsFailed(Vec<String>),
    /// A result could not be written as JSON.
    #[error("serialising {what}: {source}")]
    Json {
        /// What.
        what: &'static str,
        /// The cause.
        source: serde_json::Error,
    },
}

fn io<'a>(what: &'static str, path: &'a Path) -> impl FnOnce(std::io::Error) -> RunnerError + 'a {
    move |source| RunnerError::Io { what, path: path.to_path_buf(), source }
}

fn json(what: &'static str) -> impl FnOnce(serde_json::Error) -> RunnerError {
    move |source| RunnerError::Json { what, source }
}

/// Writes `text` to `path` through a temporary file beside it and a rename, so a reader (or a
/// resumed study) sees the old file or the new one, never half of one.
pub fn write_atomic(path: &Path, text: &str) -> Result<(), RunnerError> {
    let tmp = path.with_extension(format!("{}.tmp", path.extension().and_then(|e| e.to_str()).unwrap_or("")));
    std::fs::write(&tmp, text).map_err(io("writing", &tmp))?;
    std::fs::rename(&tmp, path).map_err(io("renaming into place", path))
}

/// What a study run tells its caller as it goes.
pub trait Progress: Sync {
    /// The study starts: `total` runs, `done` of them already finished.
    fn start(&self, _name: &str, _total: usize, _done: usize) {}
    /// A line for the user (resuming, a stale lock taken over, an unreadable result).
    fn note(&self, _line: String) {}
    /// One run finished (`line`: its summary).
    fn run_done(&self, _line: String) {}
    /// The study ends (`line`: how many runs finished, in how long).
    fn finish(&self, _line: String) {}
}

/// No progress output.
pub struct Silent;
impl Progress for Silent {}

fn result_path(dir: &Path, key: &str) -> PathBuf {
    dir.join("runs").join(key).join("result.json")
}

/// A finished run's result, `Ok(None)` when there is none (or only a partial one), `Err` with the
/// reason when the file is there but unreadable (the run will be redone).
pub fn check_result<O: Outcome>(dir: &Path, key: &str) -> Result<Option<O>, String> {
    let path = result_path(dir, key);
    let Ok(text) = std::fs::read_to_string(&path) else { return Ok(None) };
    match serde_json::from_str::<O>(&text) {
        Ok(r) => Ok((!r.partial()).then_some(r)),
        Err(e) => Err(format!("warning: {} is unreadable ({e}); the run will be redone", path.display())),
    }
}

/// A finished run's result, if any (a partial or unreadable file counts as not finished).
pub fn read_result<O: Outcome>(dir: &Path, key: &str) -> Option<O> {
    check_result(dir, key).ok().flatten()
}

/// Runs one planned run and, unless it was interrupted, writes its result atomically.
pub fn run_one<S: Studied>(dir: &Path, run: &RunSpec<S>, ctl: &RunControl) -> Result<S::Outcome, RunnerError> {
    let r = run.spec.run(ctl).map_err(|source| RunnerError::Run {
        run: format!("{} ({} = {}, {} seed {})", run.key, run.parameter.label(), run.value, run.packing, run.seed),
        source: Box::new(source),
    })?;
    if !r.partial() {
        let p = result_path(dir, &run.key);
        let parent = p.parent().expect("a result has a folder");
        std::fs::create_dir_all(parent).map_err(io("creating", parent))?;
        write_atomic(&p, &serde_json::to_string_pretty(&r).map_err(json("a result"))?)?;
    }
    Ok(r)
}

/// An exclusive claim on a study folder: `DIR/.rodbox.lock` holds the owner's pid and is removed
/// when the guard drops. A lock whose process is gone (killed with `kill -9`) is taken over, so
/// resuming after a hard kill needs nothing by hand.
pub struct FolderLock {
    path: PathBuf,
}

/// Whether process `pid` is alive (Linux: `/proc/<pid>`; elsewhere assumed alive).
fn process_alive(pid: u32) -> bool {
    if cfg!(target_os = "linux") {
        Path::new("/proc").join(pid.to_string()).exists()
    } else {
        true
    }
}

impl FolderLock {
    /// Claims `dir` (created if needed) or refuses, naming the process that holds it; a stale
    /// lock taken over is told to `progress`.
    pub fn acquire(dir: &Path, progress: &dyn Progress) -> Result<FolderLock, RunnerError> {
        use std::io::Write;
        std::fs::create_dir_all(dir).map_err(io("creating", dir))?;
        let path = dir.join(".rodbox.lock");
        loop {
            match std::fs::OpenOptions::new().write(true).create_new(true).open(&path) {
                Ok(mut f) => {
                    write!(f, "{}", std::process::id()).map_err(io("writing", &path))?;
                    return Ok(FolderLock { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let holder = std::fs::read_to_string(&path).unwrap_or_default();
                    match holder.trim().parse::<u32>() {
                        Ok(pid) if pid != std::process::id() && process_alive(pid) => {
                            return Err(RunnerError::Locked { dir: dir.to_path_buf(), pid, lock: path })
                        }
                        _ => {
                            progress.note(format!(
                                "note: taking over the stale lock {} (holder `{}` is gone)",
                                path.display(),
                                holder.trim()
                            ));
                            std::fs::remove_file(&path).map_err(io("removing", &path))?;
                        }
                    }
                }
                Err(e) => return Err(io("cannot write into", dir)(e)),
            }
        }
    }
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// The runs of `runs` without a finished result in `dir` (an unreadable result is told to
/// `progress` and redone).
fn unfinished<'a, S: Studied>(dir: &Path, runs: &'a [RunSpec<S>], progress: &dyn Progress) -> Vec<&'a RunSpec<S>> {
    runs.iter()
        .filter(|r| match check_result::<S::Outcome>(dir, &r.key) {
            Ok(found) => found.is_none(),
            Err(warning) => {
                progress.note(warning);
                true
            }
        })
        .collect()
}

/// Runs `todo` in parallel on the current rayon pool; the error text of each failed run.
fn run_all<S: Studied>(dir: &Path, todo: &[&RunSpec<S>], ctl: &RunControl, progress: &dyn Progress) -> Vec<String> {
    todo.par_iter()
        .filter_map(|run| {
            if ctl.cancel.load(Ordering::Relaxed) {
                return None;
            }
            let t = std::time::Instant::now();
            match run_one(dir, run, ctl) {
                Ok(r) if r.partial() => None,
                Ok(r) => {
                    progress.run_done(S::run_line(run, &r, t.elapsed().as_secs_f64()));
                    None
                }
                Err(e) => Some(e.to_string()),
            }
        })
        .collect()
}

/// Runs (or resumes) a study in `dir` and writes its outputs ([`write_aggregate`]). Refuses a
/// folder another process is running a study in ([`FolderLock`]).
pub fn run_study<S: Studied>(
    study: &StudySpec<S>,
    dir: &Path,
    ctl: &RunControl,
    progress: &dyn Progress,
) -> Result<S::Output, RunnerError> {
    let runs = plan(study)?;
    let _lock = FolderLock::acquire(dir, progress)?;
    write_atomic(&dir.join("study.spec.json"), &serde_json::to_string_pretty(study).map_err(json("the study"))?)?;
    let todo = unfinished(dir, &runs, progress);
    let t0 = std::time::Instant::now();
    progress.start(&study.name, runs.len(), runs.len() - todo.len());
    if todo.len() < runs.len() {
        progress.note(format!("resuming: {} of {} runs already finished", runs.len() - todo.len(), runs.len()));
    }
    let errors = run_all(dir, &todo, ctl, progress);
    let out = write_aggregate(study, &runs, dir)?;
    progress.finish(format!(
        "{}: {} of {} runs finished in {:.1} s (this invocation)",
        study.name,
        out.finished(),
        out.planned(),
        t0.elapsed().as_secs_f64()
    ));
    if !errors.is_empty() {
        return Err(RunnerError::RunsFailed(errors));
    }
    Ok(out)
}

/// Aggregates the finished runs of `runs` found in `dir` into study.json, the figures and study.md.
pub fn write_aggregate<S: Studied>(
    study: &StudySpec<S>,
    runs: &[RunSpec<S>],
    dir: &Path,
) -> Result<S::Output, RunnerError> {
    let results: Vec<Option<S::Outcome>> = runs.iter().map(|r| read_result(dir, &r.key)).collect();
    let out = S::summarise(study, runs, &results);
    write_atomic(&dir.join("study.json"), &serde_json::to_string_pretty(&out).map_err(json("study.json"))?)?;
    for f in S::figures(study, runs, &results, &out) {
        write_atomic(&dir.join(&f.name), &f.text)?;
    }
    write_atomic(&dir.join("study.md"), &S::markdown(&out))?;
    Ok(out)
}
