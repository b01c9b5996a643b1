//! Same physics as the peer: rodbox against LAMMPS (GRANULAR `gran/hooke/history`,
//! `fix wall/gran`) on the inputs of `benches/peer/`. Skipped, with a printed reason, when `lmp`
//! is not on PATH. Conventions and measured differences: docs/performance.md, "Peer comparison".
//!
//! * two-disk oblique collision: velocities after contact within 1e-6 relative (of the largest
//!   velocity component, i.e. `|v - v_lammps| <= 1e-6 · max|v_lammps|`, and the same for ω·r);
//! * a disk on a frictional wall under tilted gravity (sliding, sticking, rolling);
//! * the reduced peer bed (30 x 8, 266 disks) after settling: floor force averaged over a window
//!   within 1 %, side walls within the tolerance documented below, kinetic-energy history alike.
use std::process::Command;

use rodbox::bench::bed_world;
use rodbox_contact::{ContactLawSpec, CoulombCap, DampingSpec};
use rodbox_core::{Disk, Vec2};
use rodbox_sim::{SimSpec, Simulation};
use rodbox_walls::{WallContact, WallSpec};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn have_lmp() -> bool {
    let ok = Command::new("lmp").arg("-h").output().map(|o| o.status.success()).unwrap_or(false);
    if !ok {
        println!("SKIPPED: `lmp` (LAMMPS) is not on PATH; install it with `apt-get install -y lammps`");
    }
    ok
}

/// Runs `lmp -in benches/peer/<input> -log none -var K V ...` and returns its stdout.
fn lmp(input: &str, vars: &[(&str, String)]) -> String {
    let mut c = Command::new("lmp");
    c.current_dir(ROOT).env("OMP_NUM_THREADS", "1").args(["-in", &format!("benches/peer/{input}"), "-log", "none"]);
    for (k, v) in vars {
        c.args(["-var", k, v]);
    }
    let out = c.output().expect("running lmp");
    let s = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(out.status.success(), "lmp {input} failed:\n{s}\n{}", String::from_utf8_lossy(&out.stderr));
    s
}

/// The numbers after `RESULT <key>` (the first line starting so).
fn result(out: &str, key: &str) -> Vec<f64> {
    let pre = format!("RESULT {key} ");
    let line = out.lines().find(|l| l.starts_with(&pre)).unwrap_or_else(|| panic!("no `{pre}` in:\n{out}"));
    line[pre.len()..].split_whitespace().filter_map(|t| t.parse().ok()).collect()
}

fn rel_ok(name: &str, ours: &[f64], theirs: &[f64], scale: f64, tol: f64) {
    println!("{name}: rodbox {ours:?}\n{name}: lammps {theirs:?}");
    for (k, (a, b)) in ours.iter().zip(theirs).enumerate() {
        let e = (a - b).abs() / scale;
        println!("  [{k}] relative difference {e:.3e}");
        assert!(e <= tol, "{name}[{k}]: rodbox {a} vs lammps {b}: {e:.3e} > {tol:.1e}");
    }
}

fn law(mu: f64, gamma_n: f64, gamma_t: f64) -> ContactLawSpec {
    let mut l =
        ContactLawSpec::linear(10.35e6, 1.95e6, mu).with_damping(DampingSpec::MassVelocity { gamma_n, gamma_t });
    l.coulomb_cap = CoulombCap::Total;
    l
}

fn spec(l: ContactLawSpec, g: Vec2, dt: f64) -> SimSpec {
    let mut s = SimSpec::default();
    s.material.density = 2702.0;
    s.material.thickness = 1.0;
    s.material.contact = l;
    s.gravity = g;
    s.local_damping = 0.0;
    s.dt = Some(dt);
    s
}

/// `collision.in`: disk 1 at the origin moving at 0.5 m/s, disk 2 at (6.1, 2.5) mm at rest.
fn collision(mu: f64, gn: f64) {
    let out = lmp("collision.in", &[("MU", mu.to_string()), ("GN", gn.to_string())]);
    let theirs = result(&out, "v1x v1y w1 v2x v2y w2");
    let disks = [
        Disk { pos: Vec2::ZERO, radius: 0.003, vel: Vec2::new(0.5, 0.0), omega: 0.0 },
        Disk::at_rest(Vec2::new(0.0061, 0.0025), 0.003),
    ];
    let mut w = Simulation::new(spec(law(mu, gn, 0.0), Vec2::ZERO, 1e-7), &disks, &[]).expect("world");
    w.run(25_000).expect("run");
    let p = &w.p;
    // ω·r so that all six numbers are velocities
    let r = 0.003;
    let ours = [p.vx[0], p.vy[0], p.omega[0] * r, p.vx[1], p.vy[1], p.omega[1] * r];
    let th = [theirs[0], theirs[1], theirs[2] * r, theirs[3], theirs[4], theirs[5] * r];
    rel_ok(&format!("collision mu={mu} gamma_n={gn}"), &ours, &th, 0.5, 1e-6);
}

#[test]
fn oblique_collision_matches_lammps() {
    if !have_lmp() {
        return;
    }
    for (mu, gn) in [(0.382, 0.0), (10.0, 0.0), (0.382, 200.0), (10.0, 200.0)] {
        collision(mu, gn);
    }
}

/// `slide.in`: one disk on the wall y = 0 under gravity tilted by `theta` degrees.
fn slide(theta: f64, rot: bool) {
    let out = lmp("slide.in", &[("THETA", theta.to_string()), ("ROT", (rot as u8).to_string())]);
    let theirs = result(&out, "x_displacement_m");
    let g = Vec2::new(theta.to_radians().sin(), -theta.to_radians().cos()) * 9.81;
    let mut floor = WallSpec::fixed("floor", Vec2::new(-1.0, 0.0), Vec2::new(1.0, 0.0));
    floor.contact = WallContact { kn: None, ks: None, mu: 0.382 };
    let disks = [Disk::at_rest(Vec2::new(0.0, 0.003), 0.003)];
    let mut w = Simulation::new(spec(law(0.382, 1000.0, 0.0), g, 5e-6), &disks, &[floor]).expect("world");
    if !rot {
        w.freeze_rotation(0);
    }
    w.run(40_000).expect("run");
    let p = &w.p;
    let ours = [p.x[0], p.vx[0], p.omega[0]];
    // displacement scale: the larger of the displacement and 1 mm; velocities: 1 m/s; ω: via ω·r
    let name = format!("slide theta={theta} rot={rot}");
    println!("{name}: rodbox x, vx, omega = {ours:?}; lammps {theirs:?}");
    let tol = 1e-6;
    let ex = (ours[0] - theirs[0]).abs() / theirs[0].abs().max(1e-3);
    let ev = (ours[1] - theirs[1]).abs() / theirs[1].abs().max(1e-2);
    let ew = (ours[2] - theirs[2]).abs() * 0.003 / (theirs[2].abs() * 0.003).max(1e-2);
    println!("  relative differences: x {ex:.3e}, vx {ev:.3e}, omega {ew:.3e}");
    assert!(ex <= tol && ev <= tol && ew <= tol, "{name}: beyond {tol:e}");
}

#[test]
fn disk_on_frictional_wall_matches_lammps() {
    if !have_lmp() {
        return;
    }
    slide(25.0, false); // slides
    slide(15.0, false); // sticks
    slide(15.0, true); // rolls
}

/// Mean of the last `window` steps' wall forces (by the walls on the particles, LAMMPS' sign):
/// (floor y, left x, right x).
fn rodbox_bed(nx: usize, ny: usize, steps: u64, window: u64, ke_every: u64) -> ([f64; 3], Vec<f64>) {
    let mut w = bed_world(nx, ny).expect("bed");
    let mut ke = vec![w.kinetic_energy()];
    let mut acc = [0.0; 3];
    for s in 1..=steps {
        w.step().expect("step");
        if s > steps - window {
            acc[0] += -w.walls[0].force.y;
            acc[1] += -w.walls[1].force.x;
            acc[2] += -w.walls[2].force.x;
        }
        if s % ke_every == 0 {
            ke.push(w.kinetic_energy());
        }
    }
    (acc.map(|a| a / window as f64), ke)
}

#[test]
fn settled_bed_matches_lammps() {
    if !have_lmp() {
        return;
    }
    let (nx, ny, steps, window) = (30usize, 8usize, 30_000u64, 10_000u64);
    let out = lmp(
        "bed.in",
        &[
            ("NX", nx.to_string()),
            ("NY", ny.to_string()),
            ("STEPS", steps.to_string()),
            ("KEEVERY", window.to_string()),
            ("WALLF", "1".into()),
        ],
    );
    let ke_every = 2000;
    let out_ke = lmp(
        "bed.in",
        &[
            ("NX", nx.to_string()),
            ("NY", ny.to_string()),
            ("STEPS", "20000".into()),
            ("KEEVERY", ke_every.to_string()),
            ("WALLF", "0".into()),
        ],
    );
    let theirs = [
        result(&out, "floor_force_avg_N")[0],
        result(&out, "left_force_avg_N")[0],
        result(&out, "right_force_avg_N")[0],
    ];
    let weight = result(&out, "weight_N")[0];
    let (ours, ke) = rodbox_bed(nx, ny, steps, window, ke_every);
    println!("bed {nx}x{ny}, {steps} steps, mean of the last {window}: weight {weight:.6} N");
    let names = ["floor", "left", "right"];
    let mut errs = [0.0; 3];
    for k in 0..3 {
        errs[k] = (ours[k] - theirs[k]).abs() / theirs[k].abs();
        println!(
            "  {}: rodbox {:.6} N, lammps {:.6} N, relative difference {:.3e}",
            names[k], ours[k], theirs[k], errs[k]
        );
    }
    let lke: Vec<(u64, f64)> = out_ke
        .lines()
        .filter_map(|l| l.strip_prefix("KE "))
        .filter_map(|l| {
            let mut it = l.split_whitespace();
            Some((it.next()?.parse().ok()?, it.next()?.parse().ok()?))
        })
        .collect();
    println!("  KE history (step, rodbox J, lammps J):");
    for (k, e) in ke.iter().enumerate() {
        let l = lke.get(k).map(|x| x.1).unwrap_or(f64::NAN);
        println!("    {:6} {e:.6e} {l:.6e}", k as u64 * ke_every);
    }
    assert!(errs[0] <= 0.01, "floor force differs by {:.3e} > 1 %", errs[0]);
    // Side walls carry ~3 % of the weight through a chaotic contact network; their window mean
    // still drifts by a few % between windows in either code (docs/performance.md).
    assert!(errs[1] <= 0.10 && errs[2] <= 0.10, "side-wall forces differ by {:.3e}, {:.3e} > 10 %", errs[1], errs[2]);
    // KE history alike: the fall and the impact are deterministic (within 2 %); the ringing after
    // it is chaotic and differs in detail, but both codes decay by three orders of magnitude from
    // the impact peak by step 20000 and are within a factor 5 of each other there.
    let impact = lke.iter().position(|&(s, _)| s == 4000).expect("KE at step 4000");
    for k in 1..=impact {
        let e = (ke[k] - lke[k].1).abs() / lke[k].1;
        assert!(e < 0.02, "KE at step {} differs by {e:.3e}", lke[k].0);
    }
    let k20 = lke.iter().position(|&(s, _)| s == 20_000).expect("KE at step 20000");
    let (a, b) = (ke[k20], lke[k20].1);
    assert!(a < 1e-3 * ke[impact] && b < 1e-3 * lke[impact].1, "no decay: {a:e}, {b:e}");
    assert!(a / b < 5.0 && b / a < 5.0, "KE at step 20000: rodbox {a:e} vs lammps {b:e}");
}

/// `wall.in` (the LAMMPS retaining-wall test, shortened: records every 700 steps, so 7 000 drag
/// steps, 5 600 free and a 1 400-step average at rest; its records average every 100 steps, so
/// NREC must be a multiple of 100) against `benches/peer/wall-active.json`
/// with the same protocol: the backfill's weight, height and K0 at rest. The full-length case
/// and its timing are `benches/peer/wall.py`.
#[test]
fn wall_at_rest_matches_lammps() {
    if !have_lmp() {
        return;
    }
    let dir = std::env::temp_dir().join(format!("rodbox-peer-wall-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.display().to_string();
    lmp("wall.in", &[("MODE", "active".into()), ("OUT", out), ("NREC", "700".into()), ("NRECS", "1".into())]);
    let rest = std::fs::read_to_string(dir.join("rest_active.csv")).unwrap();
    let v: Vec<f64> = rest.lines().nth(1).unwrap().split(',').map(|t| t.parse().unwrap()).collect();
    let (f_h, weight, height) = (v[0], v[3], v[5]);
    let k0_lammps = 2.0 * f_h * 0.6 / (weight * height);
    let text = std::fs::read_to_string(format!("{ROOT}/benches/peer/wall-active.json")).unwrap();
    let mut spec = match serde_json::from_str::<rodbox_scenarios::ScenarioSpec>(&text).unwrap() {
        rodbox_scenarios::ScenarioSpec::RetainingWall(s) => s,
        other => panic!("wall-active.json is not a wall test: {other:?}"),
    };
    spec.mode = rodbox_scenarios::wall::WallMode::AtRest;
    spec.settle =
        rodbox_scenarios::wall::SettleProtocol::FixedSteps { drag_n_s_per_m: 10.0, drag_steps: 7000, free_steps: 5600 };
    spec.rest_window_steps = 1400;
    let r = rodbox_scenarios::wall::run(&spec, &rodbox_scenarios::RunControl::default()).unwrap();
    let our_weight = r.unit_weight_n_per_m3 * r.width_m * r.height_m * spec.model.material.thickness;
    rel_ok("wall weight (N)", &[our_weight], &[weight], weight, 1e-6);
    rel_ok("wall height (m)", &[r.height_m], &[height], height, 1e-6);
    // measured: 4e-8 at full length (benches/peer/wall.py); chaos would show as far more
    rel_ok("wall K0", &[r.k0], &[k0_lammps], k0_lammps, 1e-4);
    let _ = std::fs::remove_dir_all(&dir);
}
