//! Analytic checks of the engine: each test can fail if the physics is wrong.

use rodbox_contact::{ContactLawSpec, DampingSpec};
use rodbox_core::{Disk, Real, Vec2};
use rodbox_sim::{SimSpec, Simulation};
use rodbox_walls::{WallContact, WallSpec};

fn quiet_spec(law: ContactLawSpec) -> SimSpec {
    let mut s = SimSpec::default();
    s.material.contact = law;
    s.gravity = Vec2::ZERO;
    s.local_damping = 0.0;
    s
}

/// Head-on collision of two equal disks against the damped linear oscillator:
/// `e = exp(-βπ/sqrt(1-β²))`, contact duration `π/(ω0·sqrt(1-β²))`, `ω0 = sqrt(kn/m_eff)`.
#[test]
fn two_disk_head_on_collision_matches_spring_dashpot() {
    for beta in [0.0, 0.1, 0.3] {
        let law = ContactLawSpec::default().with_damping(DampingSpec::CriticalRatio { normal: beta, tangential: 0.0 });
        let r = 0.003;
        let v0 = 0.2;
        let disks = [
            Disk { pos: Vec2::new(0.0, 0.0), radius: r, vel: Vec2::new(v0, 0.0), omega: 0.0 },
            Disk { pos: Vec2::new(2.0 * r + 1e-6, 0.0), radius: r, vel: Vec2::new(-v0, 0.0), omega: 0.0 },
        ];
        let mut spec = quiet_spec(law);
        let m = 2702.0 * std::f64::consts::PI * r * r * 0.06;
        let meff = m / 2.0;
        let w0 = (10.35e6 / meff).sqrt();
        let tc = std::f64::consts::PI / (w0 * (1.0 - beta * beta).sqrt());
        spec.dt = Some(tc / 1000.0);
        let mut w = Simulation::new(spec, &disks, &[]).unwrap();
        let (mut t_start, mut t_end) = (None, None);
        for _ in 0..4000 {
            w.step().unwrap();
            let gap = w.p.x[1] - w.p.x[0] - 2.0 * r;
            if gap < 0.0 && t_start.is_none() {
                t_start = Some(w.time);
            }
            if gap >= 0.0 && t_start.is_some() && t_end.is_none() {
                t_end = Some(w.time);
            }
        }
        let e = (w.p.vx[1] - w.p.vx[0]) / (2.0 * v0);
        let e_exact = (-beta * std::f64::consts::PI / (1.0 - beta * beta).sqrt()).exp();
        assert!((e - e_exact).abs() < 2e-3, "beta {beta}: e = {e}, analytic {e_exact}");
        let dur = t_end.unwrap() - t_start.unwrap();
        assert!((dur - tc).abs() < 3e-3 * tc, "beta {beta}: duration {dur}, analytic {tc}");
        // momentum conserved exactly (up to rounding)
        assert!((w.p.vx[0] + w.p.vx[1]).abs() < 1e-12);
    }
}

/// No damping, no friction: total energy (kinetic + elastic) drifts less than 1e-4 over 1e5 steps
/// in a box of colliding disks.
#[test]
fn energy_is_conserved_without_damping_or_friction() {
    let law = ContactLawSpec::linear(1e6, 1e5, 0.0);
    let mut spec = quiet_spec(law);
    let r = 0.003;
    let mut disks = Vec::new();
    let mut seed: u64 = 12345;
    let mut rnd = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((seed >> 11) as Real / (1u64 << 53) as Real) - 0.5
    };
    for j in 0..6 {
        for i in 0..6 {
            let pos = Vec2::new(0.004 + i as Real * 0.008, 0.004 + j as Real * 0.008);
            disks.push(Disk { pos, radius: r, vel: Vec2::new(rnd(), rnd()), omega: 0.0 });
        }
    }
    let (w_, h_) = (0.048, 0.048);
    let walls = rodbox_packing_free_box(w_, h_);
    spec.dt = None;
    spec.dt_safety = 0.02;
    let mut w = Simulation::new(spec, &disks, &walls).unwrap();
    let e0 = w.kinetic_energy() + w.elastic_energy();
    let mut max_dev: Real = 0.0;
    for _ in 0..100 {
        w.run(1000).unwrap();
        let e = w.kinetic_energy() + w.elastic_energy();
        max_dev = max_dev.max(((e - e0) / e0).abs());
    }
    assert_eq!(w.steps, 100_000);
    assert!(max_dev < 1e-4, "relative energy deviation {max_dev}");
}

fn rodbox_packing_free_box(w: Real, h: Real) -> Vec<WallSpec> {
    vec![
        WallSpec::fixed("floor", Vec2::new(0.0, 0.0), Vec2::new(w, 0.0)),
        WallSpec::fixed("left", Vec2::new(0.0, 0.0), Vec2::new(0.0, h)),
        WallSpec::fixed("right", Vec2::new(w, 0.0), Vec2::new(w, h)),
        WallSpec::fixed("top", Vec2::new(0.0, h), Vec2::new(w, h)),
    ]
}

/// A disk with frozen rotation on an incline (gravity tilted by θ) slides iff tan θ > μ, and
/// then accelerates at g·(sin θ - μ cos θ).
#[test]
fn disk_on_incline_slides_iff_tan_theta_exceeds_mu() {
    let mu = 0.4; // tan θ = μ at θ = 21.8°
    for (theta_deg, should_slide) in [(15.0, false), (21.0, false), (22.5, true), (30.0, true)] {
        let theta: Real = Real::to_radians(theta_deg);
        let law = ContactLawSpec::linear(1e6, 1e6, 0.5)
            .with_damping(DampingSpec::CriticalRatio { normal: 0.5, tangential: 0.5 });
        let mut spec = quiet_spec(law);
        spec.gravity = 9.81 * Vec2::new(theta.sin(), -theta.cos());
        let r = 0.003;
        let mut floor = WallSpec::fixed("floor", Vec2::new(-1.0, 0.0), Vec2::new(1.0, 0.0));
        floor.contact = WallContact { kn: None, ks: None, mu };
        let mut w = Simulation::new(spec, &[Disk::at_rest(Vec2::new(0.0, r - 1e-7), r)], &[floor]).unwrap();
        w.freeze_rotation(0);
        let t_end = 0.2;
        w.run((t_end / w.dt) as u64).unwrap();
        let (dx, v) = (w.p.x[0], w.p.vx[0]);
        let a = 9.81 * (theta.sin() - mu * theta.cos());
        if should_slide {
            assert!((v - a * t_end).abs() < 0.02 * a * t_end, "θ = {theta_deg}: v = {v}, analytic {}", a * t_end);
        } else {
            // elastic creep of the shear spring only: F/ks ~ 1e-7 m
            assert!(dx.abs() < 1e-6 && v.abs() < 1e-5, "θ = {theta_deg}: expected stick, moved {dx} m, v = {v}");
        }
        assert_eq!(w.p.omega[0], 0.0);
    }
}

/// A settled column: the floor carries the total weight within 0.5 %.
#[test]
fn settled_column_floor_force_equals_weight() {
    let r = 0.003;
    let spec = SimSpec::default();
    let mut disks = Vec::new();
    for j in 0..8 {
        for i in 0..5 {
            let off = if j % 2 == 1 { r } else { 0.0 };
            disks.push(Disk::at_rest(
                Vec2::new(r + 0.0001 + i as Real * 2.0 * r + off, r + j as Real * 2.0 * r * 0.9),
                r,
            ));
        }
    }
    // drop them from non-touching positions: spread vertically
    for (k, d) in disks.iter_mut().enumerate() {
        d.pos.y = r + 0.0001 + (k / 5) as Real * 2.2 * r;
    }
    let width = 11.0 * r + 0.0002;
    let walls = vec![
        WallSpec::fixed("floor", Vec2::new(0.0, 0.0), Vec2::new(width, 0.0)),
        WallSpec::fixed("left", Vec2::new(0.0, 0.0), Vec2::new(0.0, 0.2)),
        WallSpec::fixed("right", Vec2::new(width, 0.0), Vec2::new(width, 0.2)),
    ];
    let mut w = Simulation::new(spec, &disks, &walls).unwrap();
    w.run(60_000).unwrap();
    let weight: Real = w.p.mass.iter().sum::<Real>() * 9.81;
    let floor = w.walls[0].force.y;
    // side walls are frictionless, so they carry no vertical force
    assert!(w.unbalanced_force_ratio() < 1e-3, "not settled: {}", w.unbalanced_force_ratio());
    assert!(((-floor) - weight).abs() < 0.005 * weight, "floor {} vs weight {weight}", -floor);
}

#[test]
fn bad_input_is_refused_with_field_value_and_range() {
    let disks = [Disk::at_rest(Vec2::ZERO, 0.003), Disk::at_rest(Vec2::new(0.005, 0.0), 0.003)];
    let e = Simulation::new(SimSpec::default(), &disks, &[]).unwrap_err().to_string();
    assert!(e.contains("rods 1 and 2 (1-based"), "{e}");
    let mut s = SimSpec::default();
    s.material.density = -1.0;
    let e = Simulation::new(s, &disks[..1], &[]).unwrap_err().to_string();
    assert!(e.contains("material.density") && e.contains("-1"), "{e}");
    let mut s = SimSpec::default();
    s.dt = Some(1.0);
    let e = Simulation::new(s, &disks[..1], &[]).unwrap_err().to_string();
    assert!(e.contains("exceeds the stable limit"), "{e}");
    let mut s = SimSpec::default();
    s.material.contact.set_kn_ks_mu(1e6, 1e6, Real::NAN);
    assert!(Simulation::new(s, &disks[..1], &[]).unwrap_err().to_string().contains("material.contact.tangential.mu"));
    let wall = WallSpec::fixed("floor", Vec2::new(-1.0, 0.0), Vec2::new(1.0, 0.0));
    let e = Simulation::new(SimSpec::default(), &disks[..1], &[wall]).unwrap_err().to_string();
    assert!(e.contains("overlaps wall `floor`"), "{e}");
    let json = r#"{"material":{"density":2702,"thicknes":0.06}}"#;
    let e = serde_json::from_str::<SimSpec>(json).unwrap_err().to_string();
    assert!(e.contains("thicknes"), "{e}");
}

#[test]
fn nan_stops_the_run_with_step_and_particle() {
    let mut disks = vec![Disk::at_rest(Vec2::ZERO, 0.003), Disk::at_rest(Vec2::new(0.01, 0.0), 0.003)];
    disks[1].vel = Vec2::new(0.0, 1.0);
    let mut w = Simulation::new(SimSpec::default(), &disks, &[]).unwrap();
    w.run(10).unwrap();
    w.p.vx[1] = Real::NAN;
    match w.step() {
        Err(rodbox_sim::SimError::NonFinite { particle, step, .. }) => {
            assert_eq!(particle, 1);
            assert_eq!(step, 11);
        }
        other => panic!("expected NonFinite, got {other:?}"),
    }
}

/// End friction (rod ends on side plates): a sliding disk decelerates at exactly F/m and stops
/// at v0²/(2F/m); a disk pulled by a force below the cap stays exactly where it is; above the cap
/// it accelerates at (G - F)/m; a spinning disk stops its spin at the torque cap (2/3)·F·r.
#[test]
fn end_friction_is_coulomb_with_exact_stick() {
    let r = 0.003;
    let mut spec = quiet_spec(ContactLawSpec::default());
    spec.end_friction = rodbox_sim::EndFriction { mu: 0.3, pressure_pa: 50e3 };
    spec.dt = Some(1e-5);
    let m = 2702.0 * std::f64::consts::PI * r * r * 0.06;
    let f = spec.end_friction.force_cap(r);
    assert!((f - 0.3 * 50e3 * 2.0 * std::f64::consts::PI * r * r).abs() < 1e-15);
    let a = f / m;
    // sliding to rest
    let v0 = 0.05;
    let d = [Disk { pos: Vec2::ZERO, radius: r, vel: Vec2::new(v0 * 0.6, v0 * 0.8), omega: 0.0 }];
    let mut w = Simulation::new(spec, &d, &[]).unwrap();
    let t_stop = v0 / a;
    w.run((0.5 * t_stop / 1e-5) as u64).unwrap();
    let v_half = (w.p.vx[0].powi(2) + w.p.vy[0].powi(2)).sqrt();
    assert!((v_half - (v0 - a * w.time)).abs() < 1e-9, "v {v_half} vs {}", v0 - a * w.time);
    w.run((t_stop / 1e-5) as u64).unwrap();
    let dist = (w.p.x[0].powi(2) + w.p.y[0].powi(2)).sqrt();
    let exact = v0 * v0 / (2.0 * a);
    assert!((dist - exact).abs() < 1e-3 * exact, "stop distance {dist} vs {exact}");
    assert_eq!(w.p.vx[0], 0.0);
    assert!((w.p.y[0] / w.p.x[0] - 0.8 / 0.6).abs() < 1e-9, "slides along its velocity");
    // pulled (gravity as the pulling force) below and above the cap; with local damping α the
    // damping sees the net force including the friction, so a rod pulled by G > F slides at
    // (1 - α)(G - F)/m (α = 0: exact; α = 0.7: its first half step is undamped, sign(0) = 0)
    for (alpha, tol) in [(0.0, 1e-6), (0.7, 5e-3)] {
        for (g, moves) in [(0.9 * a, false), (1.5 * a, true)] {
            let mut s = spec;
            s.local_damping = alpha;
            s.gravity = Vec2::new(g, 0.0);
            let d = [Disk { pos: Vec2::ZERO, radius: r, vel: Vec2::ZERO, omega: 0.0 }];
            let mut w = Simulation::new(s, &d, &[]).unwrap();
            w.run(500).unwrap();
            if moves {
                let t = w.time;
                let exact = 0.5 * (1.0 - alpha) * (g - a) * t * t;
                assert!((w.p.x[0] - exact).abs() < tol * exact, "alpha {alpha}: x {} vs {exact}", w.p.x[0]);
            } else {
                assert_eq!(w.p.x[0], 0.0, "alpha {alpha}: a pull below the cap must not move the rod at all");
            }
        }
    }
    // spin: decelerates at (2/3)·F·r / I with I = m r²/2
    let d = [Disk { pos: Vec2::ZERO, radius: r, vel: Vec2::ZERO, omega: 300.0 }];
    let mut w = Simulation::new(spec, &d, &[]).unwrap();
    w.run(100).unwrap();
    let alpha = (2.0 / 3.0) * f * r / (0.5 * m * r * r);
    assert!((w.p.omega[0] - (300.0 - alpha * w.time)).abs() < 1e-9, "omega {}", w.p.omega[0]);
}
