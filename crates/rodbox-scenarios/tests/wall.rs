//! Retaining-wall test: the ordering K_a < K0 < K_p for a random packing, theory beside it,
//! bad input named, cancellation gives a partial result.

use rodbox_scenarios::wall::{self, BackfillPacking, WallTestSpec};
use rodbox_scenarios::{certify, RunControl, Scenario, ScenarioSpec};

fn small(seed: u64) -> WallTestSpec {
    let mut s = WallTestSpec::default();
    s.columns = 20;
    s.layers = 6;
    s.packing = BackfillPacking::Random { porosity: 0.207, seed, dispersion: 0.0 };
    s.settle_max_time_s = 0.15;
    s.active_max_ratio = 0.01;
    s.passive_max_ratio = 0.03;
    s.samples = 40;
    // a 36 mm backfill needs a slower active wall than the paper-size default to stay below I = 1e-3
    s.active_speed_m_per_s = 0.0005;
    s.passive_speed_m_per_s = 0.0025;
    s
}

#[test]
fn random_backfill_orders_ka_k0_kp() {
    let r = wall::run(&small(1), &RunControl::default()).unwrap();
    let (ka, kp) = (r.ka.unwrap(), r.kp_peak.unwrap());
    assert!(ka < r.k0 && r.k0 < kp, "K_a {ka}, K0 {}, K_p {kp}", r.k0);
    assert!(!r.partial);
    assert_eq!(r.branches.len(), 2);
    // Rankine for the paper's 45.9 deg and a smooth wall
    assert!((r.coulomb_ka.unwrap() - 0.1641).abs() < 1e-3 && (r.coulomb_kp.unwrap() - 6.095).abs() < 1e-2);
    // porosity of the generated packing is the target, within 0.3 % absolute
    assert!((r.packing_porosity - 0.207).abs() < 0.003, "{}", r.packing_porosity);
    // every branch reports its inertial number, and these speeds are quasi-static
    for b in &r.branches {
        assert!(b.quasi_static.inertial_number > 0.0 && !b.quasi_static.flagged, "{:?}", b.quasi_static);
    }
    // the passive branch moved into the soil, the active one away
    assert!(r.branches[0].curve.rows.last().unwrap()[0] > 0.0);
    assert!(r.branches[1].curve.rows.last().unwrap()[0] < 0.0);
}

#[test]
fn same_seed_same_result() {
    let mut s = small(2);
    s.mode = wall::WallMode::AtRest;
    let a = wall::run(&s, &RunControl::default()).unwrap();
    let b = wall::run(&s, &RunControl::default()).unwrap();
    assert_eq!(a.k0.to_bits(), b.k0.to_bits());
}

#[test]
fn bad_input_names_the_field() {
    let mut s = small(1);
    s.active_speed_m_per_s = -1.0;
    let e = s.validate().unwrap_err().to_string();
    assert!(e.contains("active_speed_m_per_s") && e.contains("-1"), "{e}");
    let e =
        serde_json::from_str::<ScenarioSpec>(r#"{"scenario":"retaining_wall","colums":10}"#).unwrap_err().to_string();
    assert!(e.contains("colums"), "{e}");
    let mut s = small(1);
    s.packing = BackfillPacking::Random { porosity: 0.9, seed: 0, dispersion: 0.0 };
    assert!(s.validate().unwrap_err().to_string().contains("packing.porosity"));
}

#[test]
fn cancelled_run_is_partial() {
    let ctl = RunControl::default();
    ctl.cancel.store(true, std::sync::atomic::Ordering::SeqCst);
    let r = wall::run(&small(1), &ctl).unwrap();
    assert!(r.partial);
}

#[test]
fn example_wall_files_parse() {
    for f in ["wall-active", "wall-passive", "wall-active-ordered", "wall-passive-ordered"] {
        let path = format!("{}/../../studies/{f}.json", env!("CARGO_MANIFEST_DIR"));
        let s: ScenarioSpec = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        s.validate().unwrap();
    }
}

/// The paper's conclusion 3: the ordered packing gives a larger passive pressure than the random
/// one. (With an exact square lattice the difference is orders of magnitude: see docs/validation.md.)
#[test]
fn ordered_packing_passive_exceeds_random() {
    let mut ordered = small(1);
    ordered.packing = BackfillPacking::Square { diameter_spread_m: 0.0, seed: 0 };
    ordered.mode = wall::WallMode::Passive;
    let mut random = small(1);
    random.mode = wall::WallMode::Passive;
    let o = wall::run(&ordered, &RunControl::default()).unwrap();
    let r = wall::run(&random, &RunControl::default()).unwrap();
    assert!(o.kp_peak.unwrap() > 2.0 * r.kp_peak.unwrap(), "ordered {:?} vs random {:?}", o.kp_peak, r.kp_peak);
    // the exact lattice carries no horizontal stress at rest: K0 = 0 up to rounding
    assert!(o.k0.abs() < 1e-6, "square-lattice K0 = {}", o.k0);
}

/// An imperfect square lattice (the paper's rods: 6 mm "with a precision of 0.1 mm"): no two rods
/// overlap, the porosity follows from the drawn diameters, the same seed gives the same packing,
/// and unlike the exact crystal its columns lean on each other, so the wall carries stress at rest.
#[test]
fn imperfect_square_lattice_carries_lateral_stress() {
    let mut s = small(1);
    s.packing = BackfillPacking::Square { diameter_spread_m: 1e-4, seed: 3 };
    s.mode = wall::WallMode::AtRest;
    let a = wall::run(&s, &RunControl::default()).unwrap();
    let b = wall::run(&s, &RunControl::default()).unwrap();
    assert_eq!(a.k0.to_bits(), b.k0.to_bits());
    // diameters uniform in [d - 0.1 mm, d] at spacing d: E[d_i²] = d² - d·s + s²/3
    let (d, sp) = (0.006_f64, 1e-4_f64);
    let expect = 1.0 - std::f64::consts::PI / 4.0 * (d * d - d * sp + sp * sp / 3.0) / (d * d);
    assert!((a.packing_porosity - expect).abs() < 0.002, "porosity {} vs {expect}", a.packing_porosity);
    // (the exact lattice gives |K0| < 1e-6, see ordered_packing_passive_exceeds_random)
    assert!(a.k0 > 1e-3, "imperfect lattice K0 = {}", a.k0);
    let mut bad = s.clone();
    bad.packing = BackfillPacking::Square { diameter_spread_m: 0.01, seed: 0 };
    assert!(bad.validate().unwrap_err().to_string().contains("packing.diameter_spread_m"));
}

/// The observer sees the world at rest once and at every sample of each branch.
#[test]
fn observer_sees_every_sample() {
    use std::sync::{Arc, Mutex};
    let seen: Arc<Mutex<Vec<(String, usize, usize)>>> = Arc::default();
    let s2 = seen.clone();
    let ctl = RunControl {
        observer: Some(Arc::new(move |w, phase, k, n| {
            assert!(!w.is_empty());
            s2.lock().unwrap().push((phase.to_string(), k, n));
        })),
        ..RunControl::default()
    };
    let r = wall::run(&small(1), &ctl).unwrap();
    let seen = seen.lock().unwrap();
    assert_eq!(seen.iter().filter(|s| s.0 == "at_rest").count(), 1);
    for b in &r.branches {
        let v: Vec<_> = seen.iter().filter(|s| s.0 == b.direction).collect();
        assert_eq!(v.len(), b.curve.rows.len(), "{}", b.direction);
        assert!(v.iter().enumerate().all(|(i, s)| s.1 == i && s.2 == v.len()), "{} indices", b.direction);
    }
}

/// `certify` reruns at half speed and as a jittered twin, and its verdicts follow from the numbers.
#[test]
fn certify_compares_half_speed_with_the_runs_own_scatter() {
    let mut s = small(1);
    s.mode = wall::WallMode::Passive;
    let full = wall::run(&s, &RunControl::default()).unwrap();
    let c = certify(&s, &full, 1, &RunControl::default()).unwrap();
    assert_eq!(c.half_speed.branches[0].speed_m_per_s, 0.5 * s.passive_speed_m_per_s);
    let twin = c.twin.as_ref().unwrap();
    assert_eq!(twin.spec.initial_jitter_m, 1e-6 * s.diameter);
    assert_eq!(twin.branches[0].speed_m_per_s, s.passive_speed_m_per_s);
    // the jitter is tiny but settling is already chaotic: the settled heights agree to 2 %, not to
    // the jitter, and the twin's results differ (that difference is the scatter being measured)
    assert!((twin.height_m - full.height_m).abs() < 2e-2 * full.height_m, "{} vs {}", twin.height_m, full.height_m);
    assert_ne!(twin.k0.to_bits(), full.k0.to_bits());
    let names: Vec<&str> = c.changes.iter().map(|x| x.name.as_str()).collect();
    assert_eq!(names, ["ka", "kp_peak", "kp_residual"]);
    assert!(c.changes[0].change.is_none(), "no active branch was run");
    let (peak, residual) = (&c.changes[1], &c.changes[2]);
    let (ch, sc) = (peak.change.unwrap(), peak.scatter.unwrap());
    let expect = (c.half_speed.kp_peak.unwrap() - full.kp_peak.unwrap()).abs() / full.kp_peak.unwrap();
    assert!((ch - expect).abs() < 1e-12);
    assert_eq!(c.passed, ch <= 0.03 && residual.change.unwrap() <= 0.03);
    let ok = ch <= 0.03f64.max(2.0 * sc) && residual.change.unwrap() <= 0.03f64.max(2.0 * residual.scatter.unwrap());
    assert_eq!(c.within_scatter, Some(ok));
}

/// The ensemble certification: pairs (full, half speed) of jittered twins, run in parallel; pair 0
/// is the run and the plain half-speed run, pair 1's full run is the twin; the interval and the
/// verdicts follow from the members' numbers, and the members do not depend on the thread count.
#[test]
fn ensemble_certification_pairs_jittered_twins() {
    let mut s = small(1);
    s.mode = wall::WallMode::Passive;
    let full = wall::run(&s, &RunControl::default()).unwrap();
    let pool = |t: usize| rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap();
    let c = pool(2).install(|| certify(&s, &full, 3, &RunControl::default())).unwrap();
    let e = c.ensemble.as_ref().expect("ensemble");
    assert_eq!(e.members, 3);
    let named = |name: &str| e.changes.iter().find(|x| x.name == name).unwrap().change.clone();
    let kp = named("kp_peak").expect("passive K_p");
    assert!(named("ka").is_none(), "no active branch was run");
    assert_eq!(kp.full[0].to_bits(), full.kp_peak.unwrap().to_bits());
    assert_eq!(kp.half[0].to_bits(), c.half_speed.kp_peak.unwrap().to_bits());
    assert_eq!(kp.full[1].to_bits(), c.twin.as_ref().unwrap().kp_peak.unwrap().to_bits());
    // member 2 is a different twin from member 1, and both are different from the run
    assert!(kp.full[2] != kp.full[1] && kp.full[2] != kp.full[0], "{:?}", kp.full);
    let m0 = kp.full.iter().sum::<f64>() / 3.0;
    let d: Vec<f64> = (0..3).map(|k| (kp.half[k] - kp.full[k]) / m0).collect();
    let md = d.iter().sum::<f64>() / 3.0;
    assert!((kp.change - md).abs() < 1e-12, "{} vs {md}", kp.change);
    let sd = (d.iter().map(|x| (x - md).powi(2)).sum::<f64>() / 2.0).sqrt();
    let hw = 4.302652729911275 * sd / 3f64.sqrt(); // t(0.975, 2)
    assert!((kp.ci95[1] - kp.ci95[0] - 2.0 * hw).abs() < 1e-9 * (1.0 + hw), "{:?} vs ±{hw}", kp.ci95);
    let all = [kp.clone(), named("kp_residual").unwrap()];
    assert_eq!(e.passed, all.iter().all(|x| x.ci95[0] >= -0.03 && x.ci95[1] <= 0.03));
    assert_eq!(e.rate_effect_detected, all.iter().any(|x| x.ci95[0] > 0.0 || x.ci95[1] < 0.0));
    // the same members on one thread
    let c1 = pool(1).install(|| certify(&s, &full, 3, &RunControl::default())).unwrap();
    let k1 = c1.ensemble.unwrap().changes[1].change.clone().unwrap();
    assert_eq!(
        k1.full.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        kp.full.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
    assert_eq!(
        k1.half.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        kp.half.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
    assert!(serde_json::to_string(&c).unwrap().find("NaN").is_none());
}

/// A scenario without a jitter option (direct shear) has no twin and refuses an ensemble.
#[test]
fn a_scenario_without_jitter_certifies_against_half_speed_only() {
    use rodbox_scenarios::direct_shear::DirectShearSpec;
    let s = DirectShearSpec::default();
    let e = certify(&s, &Default::default(), 2, &RunControl::default()).unwrap_err().to_string();
    assert!(e.contains("certify members") && e.contains("jitter"), "{e}");
    let e = certify(&small(1), &wall::run(&small(1), &cancelled()).unwrap(), 1001, &RunControl::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("1 ..= 1000"), "{e}");
}

fn cancelled() -> RunControl {
    let c = RunControl::default();
    c.cancel.store(true, std::sync::atomic::Ordering::Relaxed);
    c
}

/// Gravity deposition: rods poured from a loose grid settle into a packing whose porosity is that
/// of the deposition (paper size gives 20.7 %, docs/validation.md); same seed, same bits.
#[test]
fn deposited_backfill_settles_reproducibly() {
    let mut s = small(1);
    s.packing = BackfillPacking::Deposited { seed: 4, dispersion: 0.0 };
    s.mode = wall::WallMode::AtRest;
    s.settle_max_time_s = 0.4;
    let a = wall::run(&s, &RunControl::default()).unwrap();
    let b = wall::run(&s, &RunControl::default()).unwrap();
    assert_eq!(a.k0.to_bits(), b.k0.to_bits());
    // the loose grid (spacing 1.25 d) is far looser than the settled backfill
    assert!(a.packing_porosity > 0.4, "{}", a.packing_porosity);
    assert!(a.settled_porosity > 0.1 && a.settled_porosity < 0.3, "settled porosity {}", a.settled_porosity);
    // the backfill is 6 layers of rods high, give or take the packing
    assert!(a.height_m > 4.0 * s.diameter && a.height_m < 8.0 * s.diameter, "H = {}", a.height_m);
    assert!(a.k0 > 0.0);
}

/// The fixed settling protocol runs exactly its steps before the window at rest, the default
/// protocol and window stay out of the JSON (so older specs and study run keys keep their text),
/// and an empty protocol is refused by name.
#[test]
fn fixed_settling_runs_its_steps_and_defaults_stay_out_of_the_json() {
    let text = serde_json::to_string(&WallTestSpec::default()).unwrap();
    assert!(!text.contains("settle\"") && !text.contains("rest_window_steps"), "{text}");
    let mut s = small(1);
    s.mode = wall::WallMode::AtRest;
    s.settle = wall::SettleProtocol::FixedSteps { drag_n_s_per_m: 0.5, drag_steps: 3000, free_steps: 1000 };
    s.rest_window_steps = 200;
    let dt = 2e-6;
    s.model.dt = Some(dt);
    let r = wall::run(&s, &RunControl::default()).unwrap();
    // settle_time_s is the time when settling ended: exactly 4000 steps
    assert!((r.settle_time_s - 4000.0 * dt).abs() < 1e-12, "{}", r.settle_time_s);
    assert!(r.notes.is_empty(), "{:?}", r.notes);
    let back: WallTestSpec = serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
    assert_eq!(back, s);
    s.settle = wall::SettleProtocol::FixedSteps { drag_n_s_per_m: 0.5, drag_steps: 0, free_steps: 0 };
    let e = s.validate().unwrap_err().to_string();
    assert!(e.contains("settle.drag_steps + settle.free_steps"), "{e}");
    s.settle = wall::SettleProtocol::FixedSteps { drag_n_s_per_m: -1.0, drag_steps: 10, free_steps: 0 };
    assert!(s.validate().unwrap_err().to_string().contains("settle.drag_n_s_per_m"));
}

/// The vertical wall force obeys the wall's Coulomb law: each wall contact carries
/// |F_t| ≤ μ_w·F_n, so every averaged record has |F_v| ≤ μ_w·F_h (up to the floor's and left
/// wall's share, which touch no retaining-wall contact); a frictionless wall carries none. And a
/// rough wall mobilises part of that bound on the active branch (the backfill settles along it).
/// (A frictionless wall's normal is horizontal up to rounding: its ratio is 0 within 1e-12.)
#[test]
fn the_vertical_wall_force_is_bounded_by_the_walls_friction() {
    for mu_w in [0.0, 0.3] {
        let mut s = small(3);
        s.mode = wall::WallMode::Active;
        s.wall_friction = mu_w;
        let r = wall::run(&s, &RunControl::default()).unwrap();
        let c = &r.branches[0].curve;
        let (fh, fv) = (c.column("wall_force_n").unwrap(), c.column("wall_vertical_force_n").unwrap());
        assert_eq!(fh.len(), fv.len());
        for (h, v) in fh.iter().zip(&fv) {
            assert!(v.abs() <= mu_w * h.abs() * (1.0 + 1e-9) + 1e-12, "mu_w {mu_w}: |F_v| {v} > mu_w F_h {h}");
        }
        let ratio = fv.iter().sum::<f64>().abs() / fh.iter().sum::<f64>();
        if mu_w > 0.0 {
            assert!(ratio > 0.05 * mu_w, "a rough wall mobilised only tan δ = {ratio}");
        } else {
            assert!(ratio < 1e-12, "a frictionless wall carried tan δ = {ratio}");
        }
    }
}

/// The skin only picks the candidate pairs: the wall test's default (0.05 d) and the engine's
/// (0.1 d), or a thinner one, give the same bits in every curve and coefficient.
#[test]
fn the_skin_does_not_change_the_result() {
    let run = |skin: Option<f64>| {
        let mut s = small(3);
        s.model.skin = skin;
        let mut r = wall::run(&s, &RunControl::default()).unwrap();
        (r.wall_s, r.spec.model.skin) = (0.0, None);
        for b in &mut r.branches {
            b.wall_s = 0.0;
        }
        serde_json::to_string(&r).unwrap()
    };
    let d = WallTestSpec::default().diameter;
    let base = run(None);
    assert!(base.contains("\"kp_peak\":") && !base.contains("\"kp_peak\":null"), "{base}");
    for skin in [0.1 * d, 0.02 * d] {
        assert!(run(Some(skin)) == base, "skin {skin} m changed the result");
    }
}
