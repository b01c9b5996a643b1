//! `rodbox paper`: everything the paper reports, at paper size or `--quick`, resumable; with
//! `--slurm` the studies go to a Slurm cluster as array jobs and a later `rodbox paper` (same
//! `--out`) finds their runs finished and writes the report.

use super::common::{prepare_out, progress_control};
use anyhow::Result;
use rodbox_paper::{PaperPlan, Provenance};
use std::path::PathBuf;

/// Arguments of `rodbox paper`.
#[derive(clap::Args)]
pub struct PaperArgs {
    /// The reduced version (small backfills, two values and two seeds per study; a few minutes).
    #[arg(long)]
    quick: bool,
    /// Output folder (default results/paper, or results/paper-quick).
    #[arg(long)]
    out: Option<PathBuf>,
    /// No progress bars or per-run lines.
    #[arg(long)]
    quiet: bool,
    /// Threads (default: all cores; more than the machine has are clamped, with a warning).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Do not run LAMMPS beside the LAMMPS rig even when `lmp` is on PATH.
    #[arg(long)]
    no_lammps: bool,
    /// Slurm flags (with --slurm: submit the studies, do not run them here).
    #[command(flatten)]
    slurm: rodbox::slurm::SlurmArgs,
}

fn machine() -> String {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    format!("{cores} core(s), {cpu}, {} thread(s)", rayon::current_num_threads())
}

fn commit() -> String {
    std::process::Command::new("git")
        .args(["describe", "--always", "--dirty"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| format!("rodbox {}", env!("CARGO_PKG_VERSION")))
}

/// Runs `rodbox paper`.
pub fn run(a: PaperArgs) -> Result<()> {
    let t0 = std::time::Instant::now();
    let plan = PaperPlan::new(&rodbox::paper::inputs()?, a.quick);
    let out =
        a.out.clone().unwrap_or_else(|| PathBuf::from("results").join(if a.quick { "paper-quick" } else { "paper" }));
    prepare_out(&out)?;
    if a.slurm.slurm {
        for s in &plan.studies {
            rodbox::slurm::submit(&s.spec, &out.join(&s.spec.name), &a.slurm)?;
        }
        if a.slurm.dry_run {
            println!("dry run: the {} studies' scripts are written, nothing was submitted", plan.studies.len());
            return Ok(());
        }
        println!(
            "submitted the {} studies; when their jobs are done, run `rodbox paper{} --out {}` here: it finds their runs finished, runs the direct shear and element tests (minutes) and writes paper.md",
            plan.studies.len(),
            if a.quick { " --quick" } else { "" },
            out.display()
        );
        return Ok(());
    }
    let lammps = !a.no_lammps && rodbox::paper::have_lmp();
    if !lammps && !a.no_lammps {
        println!("note: `lmp` (LAMMPS) is not on PATH: the LAMMPS rig runs in rodbox only (apt-get install lammps)");
    }
    let (ctl, _) = progress_control(true, "");
    let opts = rodbox::paper::Options { out: out.clone(), quiet: a.quiet, lammps };
    let prov = Provenance {
        command: std::env::args().collect::<Vec<_>>().join(" "),
        commit: commit(),
        wall_s: 0.0,
        machine: machine(),
    };
    let paper = rodbox::paper::run_paper(&plan, &opts, &ctl, &prov, t0)?;
    for c in &paper.conclusions {
        println!("  {}. {} -> {}", c.number, c.claim, c.verdict.word());
    }
    println!("wrote {} ({:.0} s)", out.join("paper.md").display(), t0.elapsed().as_secs_f64());
    if ctl.cancelled() {
        anyhow::bail!("interrupted: finished runs are kept; run the same command again to resume");
    }
    Ok(())
}
