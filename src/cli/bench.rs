//! `rodbox bench`: the LAMMPS peer benchmark case.

use anyhow::Result;

/// Benchmarks.
#[derive(clap::Subcommand)]
pub enum BenchCmd {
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
        /// Threads (default: all cores; more than the machine has are clamped, with a warning).
        #[arg(long)]
        threads: Option<usize>,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
}

impl BenchCmd {
    /// The thread count asked for, for the global pool.
    pub fn threads(&self) -> Option<usize> {
        match self {
            BenchCmd::Bed { threads, .. } => *threads,
        }
    }
}

/// Runs `rodbox bench`.
pub fn run(cmd: BenchCmd) -> Result<()> {
    let BenchCmd::Bed { nx, ny, steps, json, .. } = cmd;
    anyhow::ensure!(nx >= 2 && ny >= 1, "--nx must be >= 2 and --ny >= 1 (got {nx}, {ny})");
    rodbox_scenarios::limits::check_rods(&[("--nx", nx), ("--ny + 1", ny.saturating_add(1))])?;
    anyhow::ensure!((1..=1_000_000_000).contains(&steps), "--steps {steps} is outside the allowed range [1, 1e9]");
    let r = rodbox::bench::run_bed(nx, ny, steps)?;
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
    Ok(())
}
