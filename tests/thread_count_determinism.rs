//! Results must be bitwise identical for 1 and 2 rayon threads (and any other count): every
//! pass writes each output slot from exactly one chunk and sums in a fixed order, so how rayon
//! splits the work cannot change a single bit. The 2-thread runs assert that the parallel code
//! paths are really taken (chunk lengths below the item counts). `World::run(n)` fuses the
//! end of each step with the start of the next; it must give the same bits as `n` single steps.
use rodbox::bench::{bed_spec, bed_walls, bed_world};
use rodbox_contact::RollingSpec;
use rodbox_core::Vec2;
use rodbox_sim::{EndFriction, Simulation};
use rodbox_walls::Control;

/// Everything that evolves, as bits.
fn state_bits(w: &Simulation) -> Vec<u64> {
    let p = &w.p;
    let mut v = Vec::new();
    for f in [&p.x, &p.y, &p.vx, &p.vy, &p.omega, &p.theta, &p.fx, &p.fy, &p.torque] {
        v.extend(f.iter().map(|x| x.to_bits()));
    }
    for wall in &w.walls {
        v.extend([wall.force.x, wall.force.y, wall.moment, wall.center.x, wall.center.y].map(f64::to_bits));
    }
    v.push(w.kinetic_energy().to_bits());
    v.push(w.rebuilds);
    v
}

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool").install(f)
}

fn check_parallel(w: &Simulation, threads: usize) {
    let (pc, kc) = w.chunk_lengths();
    if threads > 1 {
        assert!(pc < w.len(), "particle passes must run in parallel ({pc} >= {})", w.len());
        assert!(kc < w.candidate_pairs(), "pair pass must run in parallel ({kc} >= {})", w.candidate_pairs());
    } else {
        assert!(pc >= w.len() && kc >= w.candidate_pairs());
    }
}

/// The reduced peer bed settling (fast kernel), 3000 steps.
fn settle(threads: usize) -> Vec<u64> {
    in_pool(threads, || {
        let mut w = bed_world(30, 8).expect("bed");
        assert!(w.uses_fast_kernel());
        for _ in 0..3 {
            w.run(1000).expect("run");
            check_parallel(&w, threads);
        }
        state_bits(&w)
    })
}

/// Moving wall, local damping, rolling resistance (generic kernel), 3000 steps.
fn squeeze(threads: usize) -> Vec<u64> {
    in_pool(threads, || {
        let mut spec = bed_spec();
        spec.material.contact.rolling = RollingSpec::Linear { mu_r: 0.1 };
        spec.local_damping = 0.3;
        let disks = rodbox_packing::lammps_bed(30, 8, 0.006, 0.00598);
        let mut w = Simulation::new(spec, &disks, &bed_walls(30.0 * 0.006)).expect("world");
        assert!(!w.uses_fast_kernel());
        w.run(500).expect("settle");
        let right = w.wall_index("right").expect("right wall");
        w.set_wall_control(right, Control::Velocity { velocity: Vec2::new(-0.2, 0.0), omega: 0.0 });
        for _ in 0..5 {
            w.run(500).expect("squeeze");
            check_parallel(&w, threads);
        }
        state_bits(&w)
    })
}

fn assert_same(a: &[u64], b: &[u64], what: &str) {
    assert_eq!(a.len(), b.len());
    let diff = a.iter().zip(b).filter(|(x, y)| x != y).count();
    assert_eq!(diff, 0, "{what}: {diff} of {} values differ between 1 and 2 threads", a.len());
}

#[test]
fn bed_is_bitwise_identical_for_1_and_2_threads() {
    let one = settle(1);
    let two = settle(2);
    assert_same(&one, &two, "bed");
    assert_same(&one, &settle(3), "bed, 3 threads");
}

#[test]
fn moving_wall_with_damping_and_rolling_is_bitwise_identical_for_1_and_2_threads() {
    let one = squeeze(1);
    let two = squeeze(2);
    assert_same(&one, &two, "moving wall");
}

/// `run(n)` (the end of a step fused with the start of the next) against `n` calls of `step()`,
/// with end friction and local damping on (every branch of the fused particle pass).
#[test]
fn fused_run_is_bitwise_identical_to_single_steps() {
    let make = || {
        let mut spec = bed_spec();
        spec.local_damping = 0.1;
        spec.end_friction = EndFriction { mu: 0.3, pressure_pa: 2000.0 };
        let disks = rodbox_packing::lammps_bed(30, 8, 0.006, 0.00598);
        Simulation::new(spec, &disks, &bed_walls(30.0 * 0.006)).expect("world")
    };
    for threads in [1, 2] {
        let (fused, single) = in_pool(threads, || {
            let mut a = make();
            a.run(3000).expect("run");
            let mut b = make();
            for _ in 0..3000 {
                b.step().expect("step");
            }
            assert_eq!(a.steps, b.steps);
            assert!(a.rebuilds > 1, "the run must cross a neighbour-list rebuild");
            (state_bits(&a), state_bits(&b))
        });
        assert_same(&fused, &single, "run(n) vs n x step()");
    }
}
