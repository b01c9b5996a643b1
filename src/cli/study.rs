//! `rodbox study`: run, plan, run one line of a plan, aggregate, submit to Slurm, status.

use super::common::{prepare_out, progress_control};
use anyhow::{Context, Result};
use rodbox::study_run;
use rodbox_scenarios::biaxial::BiaxialSpec;
use rodbox_scenarios::wall::WallTestSpec;
use rodbox_scenarios::{Outcome, RunControl};
use rodbox_study::{with_study, AnyStudy, RunSpec, Studied, StudyReport, StudySpec};
use std::path::PathBuf;

/// Arguments of `rodbox study`.
#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct StudyArgs {
    #[command(subcommand)]
    action: Option<StudyCmd>,
    /// A built-in study (friction, stiffness, diameter, packing, biaxial-friction, all) or a study file.
    #[arg(required = true)]
    study: Option<String>,
    #[command(flatten)]
    common: Common,
}

/// Flags every study action takes.
#[derive(clap::Args)]
struct Common {
    /// Output folder (default results/<study>/).
    #[arg(long, global = true)]
    out: Option<PathBuf>,
    /// Small sizes for a smoke run (under a minute).
    #[arg(long, global = true)]
    quick: bool,
    /// No progress bar or per-run lines.
    #[arg(long, global = true)]
    quiet: bool,
    /// Threads (default: all cores; more than the machine has are clamped, with a warning).
    #[arg(long, global = true)]
    threads: Option<usize>,
}

#[derive(clap::Subcommand)]
enum StudyCmd {
    /// The run list as JSON lines (for a scheduler).
    Plan {
        /// Study name or file.
        study: String,
    },
    /// Runs one line of `plan` (a file, or - for standard input) into --out.
    RunOne {
        /// The run spec.
        spec: String,
    },
    /// Writes study.json / study.md from whatever runs in DIR are finished.
    Aggregate {
        /// The study folder.
        dir: PathBuf,
    },
    /// Submits the study as a Slurm array job (docs/cluster.md).
    Submit {
        /// Study name or file.
        study: String,
        /// Slurm flags.
        #[command(flatten)]
        slurm: rodbox::slurm::SlurmArgs,
    },
    /// Finished / queued / missing runs of a study folder.
    Status {
        /// The study folder.
        dir: PathBuf,
    },
}

/// The thread count asked for, for the global pool.
pub fn threads(a: &StudyArgs) -> Option<usize> {
    a.common.threads
}

/// Runs `rodbox study`.
pub fn run(a: StudyArgs) -> Result<()> {
    let c = &a.common;
    match a.action {
        Some(StudyCmd::Plan { study }) => plan(&load(&study, c.quick)?),
        Some(StudyCmd::RunOne { spec }) => run_one(&spec, c),
        Some(StudyCmd::Aggregate { dir }) => aggregate(dir),
        Some(StudyCmd::Submit { study, slurm }) => {
            let s = load(&study, c.quick)?;
            let out = c.out.clone().unwrap_or_else(|| PathBuf::from("results").join(s.name()));
            with_study!(&s, s => rodbox::slurm::submit(s, &out, &slurm))
        }
        Some(StudyCmd::Status { dir }) => {
            print!("{}", rodbox::slurm::status(&dir)?.text);
            Ok(())
        }
        None => run_named(a.study.as_deref().context("give a study name or file")?, c),
    }
}

fn load(name: &str, quick: bool) -> Result<AnyStudy> {
    let s = study_run::load_any(name)?;
    Ok(if quick { s.quick() } else { s })
}

fn plan(s: &AnyStudy) -> Result<()> {
    fn lines<S: Studied>(s: &StudySpec<S>) -> Result<()> {
        for r in rodbox_study::plan(s)? {
            println!("{}", serde_json::to_string(&r)?);
        }
        Ok(())
    }
    with_study!(s, s => lines(s))
}

fn run_one(spec: &str, c: &Common) -> Result<()> {
    let text = if spec == "-" {
        std::io::read_to_string(std::io::stdin())?
    } else {
        std::fs::read_to_string(spec).with_context(|| format!("reading {spec}"))?
    };
    let v: serde_json::Value = serde_json::from_str(rodbox_scenarios::input::strip_bom(text.trim()))
        .context("run spec is not a line of `rodbox study plan`")?;
    if v.get(BiaxialSpec::RUN_FIELD).is_some() {
        run_one_of::<BiaxialSpec>(v, c)
    } else {
        run_one_of::<WallTestSpec>(v, c)
    }
}

fn run_one_of<S: Studied>(v: serde_json::Value, c: &Common) -> Result<()> {
    let run: RunSpec<S> = serde_json::from_value(v).context("run spec is not a line of `rodbox study plan`")?;
    rodbox_scenarios::Scenario::validate(&run.spec).with_context(|| format!("run {}", run.key))?;
    let dir = c.out.clone().context("--out DIR is required for run-one")?;
    prepare_out(&dir)?;
    let (ctl, pb) = progress_control(c.quiet, &run.key);
    let r = study_run::run_one(&dir, &run, &ctl)?;
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    println!(
        "{}{}: {}{}",
        super::common::partial_mark(r.partial()),
        run.key,
        S::summary(&r),
        if r.partial() { " (not saved)" } else { "" }
    );
    Ok(())
}

fn aggregate(dir: PathBuf) -> Result<()> {
    fn write<S: Studied>(s: &StudySpec<S>, dir: &std::path::Path) -> Result<(usize, usize)> {
        let o = study_run::write_aggregate(s, &rodbox_study::plan(s)?, dir)?;
        Ok((o.finished(), o.planned()))
    }
    let text = std::fs::read_to_string(dir.join("study.spec.json"))
        .with_context(|| format!("{} has no study.spec.json", dir.display()))?;
    let study =
        AnyStudy::from_json_str(&text).with_context(|| format!("in {}", dir.join("study.spec.json").display()))?;
    let (finished, planned) = with_study!(&study, s => write(s, &dir))?;
    println!("aggregated {finished} of {planned} runs into {}", dir.join("study.json").display());
    Ok(())
}

fn run_named(name: &str, c: &Common) -> Result<()> {
    let names: Vec<&str> =
        if name == "all" { vec!["friction", "stiffness", "diameter", "packing"] } else { vec![name] };
    // every study is read and its folder checked before the first one runs
    let mut todo = Vec::new();
    for n in names {
        let s = load(n, c.quick)?;
        let out = match &c.out {
            Some(o) if name == "all" => o.join(s.name()),
            Some(o) => o.clone(),
            None => PathBuf::from("results").join(s.name()),
        };
        prepare_out(&out)?;
        todo.push((s, out));
    }
    let (ctl, _) = progress_control(true, "");
    for (s, out) in todo {
        let opts = study_run::Options { out: out.clone(), quiet: c.quiet };
        with_study!(&s, s => run_and_tell(s, &opts, &ctl))?;
        if ctl.cancelled() {
            anyhow::bail!("interrupted: finished runs are kept; run the same command again to resume");
        }
    }
    Ok(())
}

/// Runs one study and tells what it wrote and concluded.
fn run_and_tell<S: Studied>(s: &StudySpec<S>, opts: &study_run::Options, ctl: &RunControl) -> Result<()> {
    let o = study_run::run_study(s, opts, ctl)?;
    let partial = o.finished() < o.planned();
    if !opts.quiet {
        let out = &opts.out;
        println!("wrote {} and {}", out.join("study.json").display(), out.join("study.md").display());
        if partial {
            println!(
                "PARTIAL: {} of {} runs finished; the conclusions below are from those only",
                o.finished(),
                o.planned()
            );
        }
        for k in o.conclusions() {
            println!("  {}{} -> {} ({})", if partial { "PARTIAL " } else { "" }, k.claim, k.reproduced, k.evidence);
        }
    }
    Ok(())
}
