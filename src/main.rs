//! The `rodbox` command line: runs scenarios, studies, diagnoses and benchmarks. Each subcommand
//! lives in its own module under `cli/`; this file only parses and dispatches.
use clap::{Parser, Subcommand};
use std::process::ExitCode;

mod cli;

#[derive(Parser)]
#[command(name = "rodbox", version, about = "A fast, trustworthy 2D DEM lab for rod (Schneebeli) analog soils")]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Runs one scenario file (direct shear, retaining wall or biaxial) and writes its results into --out.
    Run(cli::run::RunArgs),
    /// Parameter studies: `study friction|stiffness|diameter|packing|all|FILE`, and
    /// `study plan|run-one|aggregate|submit|status`.
    Study(cli::study::StudyArgs),
    /// The paper, figure by figure: its direct shear, Figs. 5 to 8, the five conclusions with
    /// verdicts, and the sensitivity to its protocol (paper.md, paper.json, figures).
    Paper(cli::paper::PaperArgs),
    /// Diagnoses recordings against the model: locates the mismatch, names the missing physics,
    /// refits, validates on a held-out recording (direct shear; retaining wall: docs/diagnosis-wall.md).
    Diagnose(cli::diagnose::DiagnoseArgs),
    /// Blind proof of the diagnosis on concealed synthetic recordings (confusion matrix).
    Prove(cli::diagnose::ProveArgs),
    /// Benchmarks.
    Bench {
        #[command(subcommand)]
        which: cli::bench::BenchCmd,
    },
}

fn dispatch(cmd: Cmd) -> anyhow::Result<()> {
    let threads = match &cmd {
        Cmd::Study(a) => cli::study::threads(a),
        Cmd::Paper(a) => a.threads,
        Cmd::Bench { which } => which.threads(),
        _ => None,
    };
    let pool = cli::common::thread_pool(threads)?;
    cli::common::cancel_flag();
    pool.install(|| match cmd {
        Cmd::Run(a) => cli::run::run(a),
        Cmd::Study(a) => cli::study::run(a),
        Cmd::Paper(a) => cli::paper::run(a),
        Cmd::Diagnose(a) => cli::diagnose::diagnose(a),
        Cmd::Prove(a) => cli::diagnose::prove(a),
        Cmd::Bench { which } => cli::bench::run(which),
    })
}

fn main() -> ExitCode {
    let result = dispatch(Cli::parse().cmd);
    if let Err(e) = &result {
        eprintln!("error: {e:#}");
    }
    match (cli::common::interrupted_exit_code(), result) {
        (Some(code), _) => ExitCode::from(code),
        (None, Ok(())) => ExitCode::SUCCESS,
        (None, Err(_)) => ExitCode::FAILURE,
    }
}
