//! The command line's side of a study: the built-in study files, and the terminal progress bar
//! ([`Bars`]) through which [`rodbox_study::runner`] reports. Running, resuming, locking and
//! writing a study folder are the library's ([`rodbox_study::runner`]).

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use rodbox_scenarios::RunControl;
use rodbox_study::runner::{self, Progress};
use rodbox_study::{AnyStudy, Studied, StudySpec};
use std::path::PathBuf;

pub use rodbox_study::runner::{read_result, run_one, write_aggregate, FolderLock};

/// Studies embedded in the binary, so `rodbox study friction` works from any folder.
pub const EMBEDDED: &[(&str, &str)] = &[
    ("friction", include_str!("../studies/friction.json")),
    ("stiffness", include_str!("../studies/stiffness.json")),
    ("diameter", include_str!("../studies/diameter.json")),
    ("packing", include_str!("../studies/packing.json")),
    ("biaxial-friction", include_str!("../studies/biaxial-friction.json")),
];

/// Loads a study of any scenario by embedded name or from a file path.
pub fn load_any(name: &str) -> Result<AnyStudy> {
    let text = match EMBEDDED.iter().find(|(n, _)| *n == name) {
        Some((_, t)) => t.to_string(),
        None => std::fs::read_to_string(name).with_context(|| {
            format!(
                "`{name}` is neither a built-in study (friction, stiffness, diameter, packing, biaxial-friction, all) \
                 nor a readable file"
            )
        })?,
    };
    AnyStudy::from_json_str(&text).with_context(|| format!("in study `{name}`"))
}

/// Loads a retaining-wall study (the paper's, the cluster scripts' and the Python module's).
pub fn load(name: &str) -> Result<StudySpec> {
    match load_any(name)? {
        AnyStudy::Wall(s) => Ok(s),
        other => anyhow::bail!(
            "study `{name}` is a study of the `{}` scenario; only retaining-wall studies are accepted here",
            scenario_of(&other)
        ),
    }
}

/// The scenario tag of a study.
pub fn scenario_of(s: &AnyStudy) -> &'static str {
    fn tag<S: Studied>(_: &StudySpec<S>) -> &'static str {
        S::SCENARIO
    }
    rodbox_study::with_study!(s, s => tag(s))
}

/// Options of a study run.
pub struct Options {
    /// Output folder.
    pub out: PathBuf,
    /// No progress output.
    pub quiet: bool,
}

/// The terminal's progress: a bar of finished runs with each run's line printed above it (or to
/// stderr when there is no terminal), and the closing line on stdout.
pub struct Bars {
    pb: ProgressBar,
}

impl Bars {
    /// A bar (hidden when `quiet`).
    pub fn new(quiet: bool) -> Bars {
        let pb = if quiet { ProgressBar::hidden() } else { ProgressBar::new(0) };
        pb.set_style(
            ProgressStyle::with_template("{prefix} [{bar:40}] {pos}/{len} runs (eta {eta})")
                .expect("template")
                .progress_chars("=> "),
        );
        Bars { pb }
    }

    fn say(&self, line: String) {
        if self.pb.is_hidden() {
            eprintln!("{line}");
        } else {
            self.pb.println(line);
        }
    }
}

impl Progress for Bars {
    fn start(&self, name: &str, total: usize, done: usize) {
        self.pb.set_prefix(name.to_string());
        self.pb.set_length(total as u64);
        self.pb.set_position(done as u64);
    }
    fn note(&self, line: String) {
        self.say(line);
    }
    fn run_done(&self, line: String) {
        self.pb.inc(1);
        self.say(line);
    }
    fn finish(&self, line: String) {
        self.pb.finish_and_clear();
        println!("{line}");
    }
}

/// Runs (or resumes) a study into `opts.out` ([`runner::run_study`]), with a progress bar unless
/// `opts.quiet`.
pub fn run_study<S: Studied>(study: &StudySpec<S>, opts: &Options, ctl: &RunControl) -> Result<S::Output> {
    let out = if opts.quiet {
        runner::run_study(study, &opts.out, ctl, &Quiet)?
    } else {
        runner::run_study(study, &opts.out, ctl, &Bars::new(false))?
    };
    Ok(out)
}

/// With `--quiet`, only warnings (an unreadable result, a stale lock) are told, on stderr.
struct Quiet;
impl Progress for Quiet {
    fn note(&self, line: String) {
        if line.starts_with("warning") || line.starts_with("note: taking over") {
            eprintln!("{line}");
        }
    }
}
