//! Like with like: a direct shear recording made by another instrument — coarse, irregular
//! records, each the mean of the signal since the previous record, quantised — of the simulator's
//! own output must match the base model on every feature (|z| < 2), because the diagnosis turns
//! the simulated curve into what that instrument would have recorded before computing any feature.
//! The same comparison on the simulated curve as it is (dense, instantaneous records) is computed
//! beside it and must show the mismatch the instrument makes (some |z| > 2): otherwise the test
//! would not show anything. Measured (dev profile): as recorded every |z| ≤ 1.2; the dense
//! curve as it is misses the early slope by z +44 at 27.24 kPa (482 against the recording's 162
//! kPa/mm: three records 0.03–0.09 mm apart, each a mean since the previous one, are a softer
//! secant than the first 0.05 mm of instantaneous samples) and +14.6 at 108.96 kPa, the
//! softening by +3.3 and +6.7, the peak by +3.4.
//!
//! Rig: the reduced proof's (1 mm gap, short consolidation), 27.24 and 108.96 kPa, 2 mm of shear.
//! The recording is made on packing seed 4242 (the diagnosis uses its own seeds), resampled at
//! abscissae 0.03–0.09 mm apart (drawn at random) by averaging the dense samples in each interval,
//! with the proof's noise (1 % of the running amplitude, quantised 0.01 mm and 0.3 kPa).

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use rodbox_diagnose::diagnose::{perturbed_spec, run_curve, Rig, SimCurve};
use rodbox_diagnose::prove::add_noise;
use rodbox_diagnose::{diagnose, features, CaseInput, Params, ProveConfig, Recording, FEATURE_NAMES, NF};
use rodbox_scenarios::Control;

/// The dense curve resampled at `at` (mm): each record the mean of the samples in (previous, at].
fn coarse(c: &SimCurve, at: &[f64]) -> SimCurve {
    let mut out = SimCurve { u_mm: vec![0.0], tau_kpa: vec![c.tau_kpa[0]], v_mm: vec![c.v_mm[0]], failed: false };
    for w in at.windows(2) {
        let idx: Vec<usize> = (0..c.u_mm.len()).filter(|&i| c.u_mm[i] > w[0] && c.u_mm[i] <= w[1]).collect();
        let mean = |x: &[f64]| idx.iter().map(|&i| x[i]).sum::<f64>() / idx.len() as f64;
        out.u_mm.push(w[1]);
        out.tau_kpa.push(mean(&c.tau_kpa));
        out.v_mm.push(mean(&c.v_mm));
    }
    out
}

#[test]
fn coarse_irregular_box_averaged_recording_matches_on_every_feature() {
    let t0 = std::time::Instant::now();
    let mut cfg = ProveConfig::default().diagnose;
    let scen = cfg.scenario.clone();
    let (disks, width, split) = scen.geometry().expect("geometry");
    let rig = Rig { width, split, shear_mm: 2.0 };
    let mu = scen.model.material.contact.mu();
    let p = Params::base(mu, scen.wall_friction);
    let mut rng = Pcg64::seed_from_u64(5);
    let mut at = vec![0.0];
    while *at.last().unwrap() < 2.0 - 0.09 {
        let x = at.last().unwrap() + rng.gen_range(0.03..0.09);
        at.push((x * 1e4_f64).round() / 1e4);
    }
    let mut inputs = Vec::new();
    for (i, sigma) in [27.24, 108.96].into_iter().enumerate() {
        let spec = perturbed_spec(&scen, &disks, rig, sigma, &p, 4242 + i as u64, cfg.jitter_d, None);
        let dense = run_curve(&spec, &Control::default()).expect("run");
        let mut r = coarse(&dense, &at);
        r.u_mm = add_noise(&r.u_mm, 0.01, &mut rng);
        r.tau_kpa = add_noise(&r.tau_kpa, 0.3, &mut rng);
        r.v_mm = add_noise(&r.v_mm, 0.01, &mut rng);
        r.u_mm[0] = 0.0;
        r.v_mm[0] = 0.0;
        let recording = Recording {
            name: format!("sigma_{:.0}.csv", sigma * 1e3),
            normal_stress_kpa: sigma,
            u_mm: r.u_mm,
            tau_kpa: r.tau_kpa,
            v_mm: r.v_mm,
        };
        inputs.push(CaseInput { recording, packing: None });
    }
    // the base model at the scenario's μ, nothing fitted: the comparison alone
    cfg.mu_range = [mu, mu];
    cfg.golden_iters = 0;
    cfg.candidates = vec![];
    cfg.rate_check = false;
    cfg.interval_seeds = 0;
    let d = diagnose(&cfg, &inputs, &Control::default()).expect("diagnosis");
    eprintln!("{:.1} s, {} simulations", t0.elapsed().as_secs_f64(), d.simulations);
    let mut worst_old = 0.0f64;
    for (c, set) in d.curves.iter().enumerate() {
        let old = features(&set.base.u_mm, &set.base.tau_kpa, &set.base.v_mm);
        for j in 0..NF {
            let row = &d.residuals_before[c * NF + j];
            assert_eq!(row.region, FEATURE_NAMES[j]);
            let z_old = (old.values[j] - row.recording) / row.sd;
            eprintln!(
                "{} {:>18}: recording {:9.3}  as recorded {:9.3} (z {:+6.2})  dense {:9.3} (z {:+6.2})",
                row.curve, row.region, row.recording, row.simulation, row.z, old.values[j], z_old
            );
            if z_old.is_finite() {
                worst_old = worst_old.max(z_old.abs());
            }
        }
    }
    let bad: Vec<String> = d
        .residuals_before
        .iter()
        .filter(|r| r.z.is_nan() || r.z.abs() >= 2.0)
        .map(|r| format!("{} {} z {:+.2}", r.curve, r.region, r.z))
        .collect();
    assert!(bad.is_empty(), "features beyond |z| 2 on the instrument's own view: {bad:?}");
    assert!(
        worst_old > 2.0,
        "the dense curve as it is should miss the coarse recording somewhere (worst |z| {worst_old})"
    );
}
