//! The peer benchmark: the LAMMPS reference bed (`shared/peers/lammps/bed.in`) rebuilt exactly.
//!
//! Disks of diameter 5.98 mm on a 6 mm hexagonal lattice (`nx` per odd row, `nx - 1` per even row,
//! `ny + 1` rows), density 2702 kg/m³ with thickness 1 m (LAMMPS `density/disc` is per unit
//! thickness), LAMMPS `gran/hooke/history` with kn = 10.35e6 N/m, kt = 1.95e6 N/m,
//! γ_n = 200 1/s, γ_t = γ_n/2 (its `NULL`), μ = 0.382 capped on the total normal force, the same law
//! on the walls x = 0, x = nx·6 mm and y = 0, gravity 9.81 m/s², Δt = 5e-6 s, skin 0.6 mm, and no
//! local damping.

use rodbox_contact::{ContactLawSpec, CoulombCap, DampingSpec};
use rodbox_core::Vec2;
use rodbox_sim::{SimError, SimSpec, Simulation};
use rodbox_walls::{WallContact, WallSpec};
use serde::Serialize;

/// The model of the peer bed.
pub fn bed_spec() -> SimSpec {
    let mut law = ContactLawSpec::linear(10.35e6, 1.95e6, 0.382)
        .with_damping(DampingSpec::MassVelocity { gamma_n: 200.0, gamma_t: 100.0 });
    law.coulomb_cap = CoulombCap::Total;
    let mut s = SimSpec::default();
    s.material.density = 2702.0;
    s.material.thickness = 1.0;
    s.material.contact = law;
    s.gravity = Vec2::new(0.0, -9.81);
    s.local_damping = 0.0;
    s.dt = Some(5e-6);
    s.skin = Some(0.0006);
    s
}

/// The walls of the peer bed: planes x = 0, x = width and y = 0 (long segments).
pub fn bed_walls(width: f64) -> Vec<WallSpec> {
    let c = WallContact { kn: None, ks: None, mu: 0.382 };
    let mut w = vec![
        WallSpec::fixed("floor", Vec2::new(-1.0, 0.0), Vec2::new(width + 1.0, 0.0)),
        WallSpec::fixed("left", Vec2::new(0.0, -1.0), Vec2::new(0.0, 2.0)),
        WallSpec::fixed("right", Vec2::new(width, -1.0), Vec2::new(width, 2.0)),
    ];
    for x in &mut w {
        x.contact = c;
    }
    w
}

/// The peer bed as a ready world.
pub fn bed_world(nx: usize, ny: usize) -> Result<Simulation, SimError> {
    let disks = rodbox_packing::lammps_bed(nx, ny, 0.006, 0.00598);
    Simulation::new(bed_spec(), &disks, &bed_walls(nx as f64 * 0.006))
}

/// What `rodbox bench bed` prints.
#[derive(Debug, Clone, Serialize)]
pub struct BedBench {
    /// Particles.
    pub particles: usize,
    /// Steps run.
    pub steps: u64,
    /// rayon threads.
    pub threads: usize,
    /// Wall-clock seconds of the time loop (set-up excluded, as LAMMPS' `Loop time`).
    pub wall_s: f64,
    /// Particles × steps / wall_s.
    pub particle_steps_per_s: f64,
    /// Kinetic energy at the end (J).
    pub kinetic_energy_j: f64,
    /// Floor force at the end (N, upward positive).
    pub floor_force_n: f64,
    /// Neighbour-list builds.
    pub rebuilds: u64,
    /// Candidate pairs of the Verlet list at the end (pairs the kernel evaluates each step).
    pub candidate_pairs: usize,
    /// Touching particle-particle and particle-wall contacts at the end.
    pub touching_contacts: (usize, usize),
    /// Peak resident set size of the process (KiB), if known.
    pub peak_rss_kib: Option<u64>,
}

/// Peak resident set of this process (KiB) from /proc, where available.
pub fn peak_rss_kib() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    s.lines().find(|l| l.starts_with("VmHWM:"))?.split_whitespace().nth(1)?.parse().ok()
}

/// Runs the bed for `steps` steps on the current rayon pool.
pub fn run_bed(nx: usize, ny: usize, steps: u64) -> Result<BedBench, SimError> {
    let mut w = bed_world(nx, ny)?;
    let t0 = std::time::Instant::now();
    w.run(steps)?;
    let wall_s = t0.elapsed().as_secs_f64();
    Ok(BedBench {
        particles: w.len(),
        steps,
        threads: rayon::current_num_threads(),
        wall_s,
        particle_steps_per_s: w.len() as f64 * steps as f64 / wall_s,
        kinetic_energy_j: w.kinetic_energy(),
        floor_force_n: -w.walls[0].force.y,
        rebuilds: w.rebuilds,
        candidate_pairs: w.candidate_pairs(),
        touching_contacts: w.contact_counts(),
        peak_rss_kib: peak_rss_kib(),
    })
}
