//! Is the settled random backfill at rest, and how much of the passive wall force is dynamic?
//!
//! Settles the paper-size random backfill (seed 1), holds the wall, then pushes it 0.5 mm into the
//! soil at v, v/2, v, v/2 with holds in between, printing K_h, kinetic energy and the
//! unbalanced-force ratio every 50 ms. A force that appears while the wall moves and vanishes
//! within 50 ms of stopping is a rate effect, not soil strength.
//!
//! `cargo run --release --example relax -- COLUMNS LAYERS ALPHA_LOADING V_M_PER_S CONTACT_RATIO`
//! (the numbers in docs/validation.md: `100 20 0.2 0.005 0` and `100 20 0 0.005 0.2`).
use rodbox_core::{Real, Vec2};
use rodbox_scenarios::wall::{self, BackfillPacking, WallMode, WallTestSpec};
use rodbox_scenarios::Control;
use rodbox_sim::Simulation;
use rodbox_walls::Control as WallControl;
use std::sync::{Arc, Mutex};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let cols: usize = args.get(1).map_or(100, |s| s.parse().unwrap());
    let layers: usize = args.get(2).map_or(20, |s| s.parse().unwrap());
    let alpha: Real = args.get(3).map_or(0.2, |s| s.parse().unwrap());
    let v: Real = args.get(4).map_or(0.005, |s| s.parse().unwrap());
    let mut s = WallTestSpec::default();
    s.columns = cols;
    s.layers = layers;
    s.packing = BackfillPacking::Random { porosity: 0.207, seed: 1, dispersion: 0.0 };
    s.mode = WallMode::AtRest;
    s.contact_damping_ratio = args.get(5).map_or(0.2, |s| s.parse().unwrap());
    let keep: Arc<Mutex<Option<Simulation>>> = Arc::default();
    let k2 = keep.clone();
    let ctl = Control {
        observer: Some(Arc::new(move |w, ph, _, _| {
            if ph == "at_rest" {
                *k2.lock().unwrap() = Some(w.clone());
            }
        })),
        ..Control::default()
    };
    let r = wall::run(&s, &ctl).unwrap();
    let mut w = keep.lock().unwrap().take().unwrap();
    let wall = w.wall_index("retaining_wall").unwrap();
    let h = r.height_m;
    let t = w.spec.material.thickness;
    let gamma = r.unit_weight_n_per_m3;
    let k_of = |f: Real| 2.0 * f / (gamma * h * h * t);
    println!("# K0 {:.4} H {:.4} ubr {:.2e}", r.k0, h, r.settle_unbalanced_ratio);
    w.set_local_damping(alpha);
    let win = (0.05 / w.dt) as u64;
    let report = |w: &mut Simulation, label: &str, n: usize| {
        for _ in 0..n {
            let mut f = 0.0;
            for _ in 0..win {
                w.step().unwrap();
                f += w.walls[wall].force.x;
            }
            println!(
                "{label} t {:.3} K {:.4} KE {:.3e} ubr {:.2e} x {:.5}",
                w.time,
                k_of(f / win as Real),
                w.kinetic_energy(),
                w.unbalanced_force_ratio(),
                w.walls[wall].center.x
            );
        }
    };
    report(&mut w, "hold", 6);
    for vv in [v, 0.5 * v, v, 0.5 * v] {
        w.set_wall_control(wall, WallControl::Velocity { velocity: Vec2::new(-vv, 0.0), omega: 0.0 });
        report(&mut w, &format!("push{vv}"), (0.5 / vv * 0.001 / 0.05).ceil() as usize);
        w.set_wall_control(wall, WallControl::Velocity { velocity: Vec2::ZERO, omega: 0.0 });
        report(&mut w, "hold", 6);
    }
}
