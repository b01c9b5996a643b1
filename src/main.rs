//! The `rodbox` command line: runs scenarios, studies and benchmarks.
use anyhow::{Context, Result};
use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "rodbox", version, about = "A fast, trustworthy 2D DEM lab for rod (Schneebeli) analog soils")]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Benchmarks.
    Bench {
        #[command(subcommand)]
        which: BenchCmd,
    },
}

#[derive(Subcommand)]
enum BenchCmd {
    /// The LAMMPS peer bed (shared/peers/lammps/bed.in), settling under gravity.
    Bed {
        /// Disks per (odd) row.
        #[arg(long, default_value_t = 100)]
        nx: usize,
        /// Layers (the bed has ny + 1 rows).
        #[arg(long, default_value_t = 20)]
        ny: usize,
        /// Time steps.
        #[arg(long, default_value_t = 20000)]
        steps: u64,
        /// rayon threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
}

fn pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        anyhow::ensure!(n >= 1, "--threads must be at least 1 (got {n})");
        b = b.num_threads(n);
    }
    b.build().context("building the thread pool")
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    match cli.cmd {
        Cmd::Bench { which: BenchCmd::Bed { nx, ny, steps, threads, json } } => {
            anyhow::ensure!(nx >= 2 && ny >= 1, "--nx must be >= 2 and --ny >= 1 (got {nx}, {ny})");
            let r = pool(threads)?.install(|| rodbox::bench::run_bed(nx, ny, steps))?;
            if json {
                println!("{}", serde_json::to_string(&r)?);
            } else {
                println!(
                    "bed: {} particles, {} steps, {} thread(s): {:.3} s, {:.2} M particle-steps/s (KE {:.3e} J, floor {:.2} N, {} rebuilds)",
                    r.particles,
                    r.steps,
                    r.threads,
                    r.wall_s,
                    r.particle_steps_per_s / 1e6,
                    r.kinetic_energy_j,
                    r.floor_force_n,
                    r.rebuilds
                );
            }
        }
    }
    Ok(())
}
