//! The `hertz_contact` candidate runs through the engine's generic pair path: a head-on collision
//! of two rods in `rodbox_sim::Simulation` with the Hertz law matches the closed-form Hertz
//! contact time (∝ v^(-1/5)) and restitution 1, and the default time step (from the law's
//! stiffness bound) is stable.

use rodbox_contact::{ContactLawSpec, NormalSpec};
use rodbox_core::{Disk, Vec2};
use rodbox_sim::{SimSpec, Simulation};

fn collide(v: f64, dt: Option<f64>) -> (f64, f64, f64) {
    let r = 0.003;
    let mut spec = SimSpec::default();
    spec.material.contact = ContactLawSpec { normal: NormalSpec::hertz(10.35e6, 5e-6), ..ContactLawSpec::default() };
    spec.gravity = Vec2::ZERO;
    spec.local_damping = 0.0;
    spec.dt = dt;
    let disks = [
        Disk { pos: Vec2::new(0.0, 0.0), radius: r, vel: Vec2::new(0.5 * v, 0.0), omega: 0.0 },
        Disk { pos: Vec2::new(2.0 * r + 1e-7, 0.0), radius: r, vel: Vec2::new(-0.5 * v, 0.0), omega: 0.0 },
    ];
    let mut w = Simulation::new(spec, &disks, &[]).unwrap();
    let (mut t0, mut t1) = (None, None);
    for _ in 0..200_000 {
        w.step().unwrap();
        let gap = w.p.x[1] - w.p.x[0] - 2.0 * r;
        if gap < 0.0 && t0.is_none() {
            t0 = Some(w.time);
        }
        if gap >= 0.0 && t0.is_some() {
            t1 = Some(w.time);
            break;
        }
    }
    ((t1.unwrap() - t0.unwrap()), (w.p.vx[1] - w.p.vx[0]) / v, w.dt)
}

#[test]
fn hertz_collision_in_the_engine() {
    let m_eff = 0.5 * 2702.0 * std::f64::consts::PI * 9e-6 * 0.06;
    let kh = 10.35e6 / 5e-6f64.sqrt();
    let tc = |v: f64| 2.94325 * (1.25 * m_eff * v * v / kh).powf(0.4) / v;
    let mut times = Vec::new();
    for v in [0.05, 0.8] {
        let (t, e, _) = collide(v, Some(tc(v) / 2000.0));
        assert!((t / tc(v) - 1.0).abs() < 2e-3, "v {v}: {t:.4e} vs {:.4e}", tc(v));
        assert!((e - 1.0).abs() < 1e-3, "restitution {e}");
        times.push(t);
    }
    let slope = (times[1] / times[0]).ln() / 16f64.ln();
    assert!((slope + 0.2).abs() < 3e-3, "exponent {slope}");
    // default step from the law's bound (3·kn for U_max = 4·U_ref): stable, a coarse but right collision
    let (t, e, dt) = collide(0.4, None);
    assert!(dt < 0.5 * tc(0.4), "dt {dt:.3e}");
    assert!((e - 1.0).abs() < 0.02 && (t / tc(0.4) - 1.0).abs() < 0.1, "default dt {dt:.2e}: e {e}, t {t:.3e}");
}
