//! Tests of the diagnosis: reader, features, and a reduced blind proof.

use rodbox_diagnose::diagnose::{perturbed_spec, run_curve, Params, Rig};
use rodbox_diagnose::*;
use rodbox_scenarios::direct_shear::DirectShearSpec;
use rodbox_scenarios::Control;

#[test]
fn csv_units_are_converted() {
    let a = "shear_displacement_mm,shear_stress_kPa,vertical_displacement_mm\n0,0,0\n0.5,10,0.1\n1,20,0.2\n";
    let b = "shear_displacement_m,shear_stress_Pa,platen_vertical_displacement_m\n0,0,0\n0.0005,10000,0.0001\n0.001,20000,0.0002\n";
    let ra = parse_recording(a, "sigma_27240.csv", None, &[]).unwrap();
    let rb = parse_recording(b, "x.csv", Some(27.24), &[]).unwrap();
    assert!((ra.normal_stress_kpa - 27.24).abs() < 1e-12);
    for i in 0..3 {
        assert!((ra.u_mm[i] - rb.u_mm[i]).abs() < 1e-12);
        assert!((ra.tau_kpa[i] - rb.tau_kpa[i]).abs() < 1e-9);
        assert!((ra.v_mm[i] - rb.v_mm[i]).abs() < 1e-12);
    }
    let c = "Disp (mm),Tau [kPa]\n0,0\n1,2\n2,3\n";
    let rc = parse_recording(
        c,
        "s.csv",
        Some(10.0),
        &["shear_displacement=Disp (mm)".into(), "shear_stress=Tau [kPa]".into()],
    )
    .unwrap();
    assert_eq!(rc.tau_kpa, vec![0.0, 2.0, 3.0]);
    assert!(rc.v_mm.is_empty());
}

#[test]
fn csv_errors_name_the_column() {
    let bad_unit = "shear_displacement_mm,shear_stress_psi\n0,0\n1,1\n2,2\n";
    let e = parse_recording(bad_unit, "sigma_1000.csv", None, &[]).unwrap_err();
    assert!(matches!(&e, RecordingError::BadUnit { column, .. } if column == "shear_stress_psi"), "{e}");
    assert!(e.to_string().contains("shear_stress_psi"));
    let missing = "shear_displacement_mm,force_N\n0,0\n1,1\n2,2\n";
    let e = parse_recording(missing, "sigma_1000.csv", None, &[]).unwrap_err();
    assert!(matches!(&e, RecordingError::MissingColumn { quantity, .. } if quantity == "shear_stress"), "{e}");
    let nan = "shear_displacement_mm,shear_stress_kPa\n0,0\n1,abc\n2,2\n";
    let e = parse_recording(nan, "sigma_1000.csv", None, &[]).unwrap_err();
    assert!(matches!(&e, RecordingError::BadNumber { column, line: 3, .. } if column == "shear_stress_kPa"), "{e}");
    let e =
        parse_recording("shear_displacement_mm,shear_stress_kPa\n0,0\n1,1\n2,2\n", "test.csv", None, &[]).unwrap_err();
    assert!(matches!(e, RecordingError::NoNormalStress { .. }));
    let e = parse_recording(nan, "sigma_1000.csv", None, &["shear_stress=nope".into()]).unwrap_err();
    assert!(matches!(e, RecordingError::BadOverride { .. }));
    assert!((normal_stress_from_name("dir/sigma_108960.csv").unwrap() - 108.96).abs() < 1e-9);
}

#[test]
fn features_of_an_analytic_curve() {
    // τ = 100 u for u <= 0.5, then a linear drop to 40 at u = 1.5, then 40; v = 0.3 u to 2, then 0.6.
    let u: Vec<f64> = (0..=600).map(|i| i as f64 * 0.01).collect();
    let tau: Vec<f64> = u
        .iter()
        .map(|&x| {
            if x <= 0.5 {
                100.0 * x
            } else if x <= 1.5 {
                50.0 - 10.0 * (x - 0.5)
            } else {
                40.0
            }
        })
        .collect();
    let v: Vec<f64> = u.iter().map(|&x| 0.3 * x.min(2.0)).collect();
    let f = features(&u, &tau, &v).values;
    assert!((f[0] - 100.0).abs() < 1e-6, "slope {}", f[0]);
    assert!((f[1] - 49.8).abs() < 0.5, "peak {}", f[1]);
    assert!((f[2] - 0.5).abs() < 0.03, "peak u {}", f[2]);
    assert!((f[3] - (f[1] - 40.0)).abs() < 1e-6, "softening {}", f[3]);
    assert!((f[4] - 40.0).abs() < 1e-9, "residual {}", f[4]);
    assert!((f[5] - 0.6).abs() < 1e-9 && (f[6] - 0.6).abs() < 1e-9);
    assert!((f[7] - 100.0).abs() < 1e-6, "early slope {}", f[7]);
    // the early slope sees a stiffness change in the first 0.05 mm that the 0.2 mm slope averages
    // away, and a simulated spacing (0.0100031 mm) and a quantised one (0.01) use the same samples
    // (knee at 0.045 mm: the sample at 0.05 mm lowers the slope from 400 to 384.1; dropping it
    // for u = 0.0500155 would give 400)
    let knee = |x: f64| if x <= 0.045 { 400.0 * x } else { 18.0 + 50.0 * (x - 0.045) };
    for du in [0.01, 0.010_003_1] {
        let u: Vec<f64> = (0..=300).map(|i| i as f64 * du).collect();
        let t: Vec<f64> = u.iter().map(|&x| knee(x)).collect();
        let g = features(&u, &t, &[]).values;
        assert!((g[7] - 384.1).abs() < 1.0, "early slope {} at spacing {du}", g[7]);
        assert!(g[0] < 200.0, "initial slope {}", g[0]);
    }
    // Noise is estimated from the scatter.
    let mut rng = 1u64;
    let noisy: Vec<f64> = tau
        .iter()
        .map(|t| {
            rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let g: f64 = (0..12).map(|k| ((rng >> (k * 5)) & 31) as f64 / 31.0).sum::<f64>() - 6.0;
            t + 0.5 * g / 1.5
        })
        .collect();
    let s = rodbox_diagnose::features::noise_sd(&noisy);
    assert!(s > 0.1 && s < 1.0, "noise {s}");
}

fn small_scenario() -> DirectShearSpec {
    let mut s = DirectShearSpec::default();
    s.gap_m = 1e-3; // no wedging: a rig whose peaks the particles set
    s.consolidation.drag_duration_s = 0.06;
    s.consolidation.settle_duration_s = 0.03;
    s.consolidation.reference_duration_s = 0.008;
    s
}

/// Reduced blind proof: 2 normal stresses, 2 mm of shear, cohesion / rolling / null.
#[test]
fn reduced_prove() {
    let t0 = std::time::Instant::now();
    let cfg = ProveConfig::quick();
    let rep = prove(&cfg, &Control::default()).unwrap();
    println!("{}", rep.to_markdown());
    for d in &rep.diagnoses {
        println!("{}", d.to_markdown().split("## Residuals by region, final").next().unwrap_or(""));
    }
    println!("reduced prove: {:.1} s", t0.elapsed().as_secs_f64());
    assert_eq!(rep.cases[0].named, "cohesion", "cohesion case: {:?}", rep.cases[0]);
    assert_eq!(rep.cases[1].named, "rolling_resistance", "rolling case: {:?}", rep.cases[1]);
    assert_eq!(rep.cases[2].named, "none", "null case: {:?}", rep.cases[2]);
    for c in &rep.cases[..2] {
        assert_eq!(c.within_interval, Some(true), "truth outside the reported interval: {c:?}");
    }
    // the JSON report has no NaN (serde writes null) and round-trips
    let js = serde_json::to_string(&rep).unwrap();
    assert!(!js.contains("NaN"));
}

#[test]
#[ignore = "timing probe"]
fn one_sim_timing() {
    let s = small_scenario();
    let (disks, w, split) = s.geometry().unwrap();
    let p = Params::base(0.38, 0.0);
    let t0 = std::time::Instant::now();
    let spec = perturbed_spec(&s, &disks, Rig { width: w, split, shear_mm: 2.0 }, 27.24, &p, 1, 1e-4, None);
    let c = run_curve(&spec, &Control::default()).unwrap();
    println!(
        "{} rows, {:.2} s, {:?}",
        c.u_mm.len(),
        t0.elapsed().as_secs_f64(),
        features(&c.u_mm, &c.tau_kpa, &c.v_mm)
    );
}

/// Every candidate's magnitude makes a valid direct shear run, and the base model has none of
/// them (where each magnitude lands is checked per candidate in `candidate.rs`'s tests).
#[test]
fn candidates_are_engine_models() {
    use rodbox_contact::NormalSpec;
    let s = small_scenario();
    let (disks, w, split) = s.geometry().unwrap();
    let rig = Rig { width: w, split, shear_mm: 1.0 };
    let base = Params::base(0.38, 0.0);
    for c in Candidate::all() {
        let grid = c.default_grid();
        let p = base.with(c, grid[grid.len() / 2]);
        perturbed_spec(&s, &disks, rig, 54.48, &p, 3, 1e-4, None).validate().unwrap();
    }
    let b = perturbed_spec(&s, &disks, rig, 54.48, &base, 3, 1e-4, None);
    assert!(matches!(b.model.material.contact.normal, NormalSpec::Linear { .. }) && b.end_friction.is_none());
}

/// The direct shear rig's size dispersion δ: its packing realisation draws each diameter in
/// `d·(1 − δ·u)`, so it shrinks only, and by up to δ.
#[test]
fn size_dispersion_draws_the_diameters() {
    let s = small_scenario();
    let (disks, w, split) = s.geometry().unwrap();
    let rig = Rig { width: w, split, shear_mm: 1.0 };
    let m = 0.05;
    let p = Params::base(0.38, 0.0).with(Candidate::SizeDispersion, m);
    let spec = perturbed_spec(&s, &disks, rig, 54.48, &p, 3, 1e-4, None);
    let d = spec.packing_disks.as_ref().unwrap();
    let ratios: Vec<f64> = d.iter().zip(&disks).map(|(a, b)| a.radius / b.radius).collect();
    assert!(ratios.iter().all(|r| *r <= 1.0 && *r >= 1.0 - m), "{ratios:?}");
    let spread = ratios.iter().cloned().fold(1.0, f64::min);
    assert!(spread < 1.0 - 0.5 * m, "dispersion too small: {spread}");
}

/// The magnitude interval: Δχ² = 1 on a well-fitting profile, scaled by the reduced chi-square on
/// a poor one, and never narrower than the search's resolution.
#[test]
fn profile_interval_scales_with_reduced_chi_square_and_resolution() {
    use rodbox_diagnose::diagnose::profile_interval;
    // loss = 10 + 100·(ln x − ln 2)² on a fine grid: Δ = 1 gives ln x ∈ ln 2 ± 0.1
    let fine: Vec<(f64, f64)> = (0..400)
        .map(|k| {
            let x = 1.0 + k as f64 * 0.01;
            (x, 10.0 + 100.0 * (x.ln() - 2f64.ln()).powi(2))
        })
        .collect();
    let (xb, _, iv) = profile_interval(fine.clone(), &[], 20.0, 1.0);
    assert!((xb - 2.0).abs() < 0.006);
    assert!((iv[0].ln() - (2f64.ln() - 0.1)).abs() < 0.01 && (iv[1].ln() - (2f64.ln() + 0.1)).abs() < 0.01, "{iv:?}");
    // the same profile with 10x the loss at its minimum on 10 dof: Δ = 10, ln-width 0.316
    let poor: Vec<(f64, f64)> = fine.iter().map(|(x, l)| (*x, l + 90.0)).collect();
    let (_, _, iv) = profile_interval(poor, &[], 10.0, 1.0);
    assert!((iv[1].ln() - iv[0].ln() - 2.0 * 0.1f64.sqrt() * 1.0).abs() < 0.02 * 2.0, "{iv:?}");
    // a coarse grid: the interval reaches the log-midpoints to the neighbours at least
    let coarse = vec![(1.0, 500.0), (2.5, 3.0), (5.0, 400.0)];
    let (xb, _, iv) = profile_interval(coarse.clone(), &[], 5.0, 1.0);
    assert_eq!(xb, 2.5);
    assert!((iv[0] - (2.5f64).sqrt()).abs() < 1e-9 && (iv[1] - 12.5f64.sqrt()).abs() < 1e-9, "{iv:?}");
    // Δχ² = 4 (2 sd, the default): twice the ln-width of Δχ² = 1
    let (_, _, iv) = profile_interval(fine, &[], 20.0, 4.0);
    assert!((iv[0].ln() - (2f64.ln() - 0.2)).abs() < 0.01 && (iv[1].ln() - (2f64.ln() + 0.2)).abs() < 0.01, "{iv:?}");
}

/// Bounds (points at whatever μ a search visited) only widen the interval: one above the threshold
/// next to the best does not cut it (it did in a full proof's end-friction case), one below it
/// extends it and can be the best; and the interval spans a spike of the rugged loss between two
/// points below the threshold.
#[test]
fn profile_interval_bounds_only_widen_it() {
    use rodbox_diagnose::diagnose::profile_interval;
    let coarse = vec![(1.0, 500.0), (2.5, 3.0), (5.0, 400.0)];
    let (_, _, plain) = profile_interval(coarse.clone(), &[], 5.0, 1.0);
    // a refinement point at a poor μ just above the best: ignored
    let (xb, _, iv) = profile_interval(coarse.clone(), &[(2.6, 90.0), (2.4, 50.0)], 5.0, 1.0);
    assert_eq!((xb, iv), (2.5, plain), "bounds above the threshold moved the interval");
    // had they been profile points, they would have cut it to about [2.44, 2.55]
    let mut cut = coarse.clone();
    cut.extend([(2.6, 90.0), (2.4, 50.0)]);
    let (_, _, narrow) = profile_interval(cut, &[], 5.0, 1.0);
    assert!(narrow[0] > 2.4 && narrow[1] < 2.6, "{narrow:?}");
    // a bound below the threshold far out: the interval reaches it and interpolates beyond
    let (_, _, wide) = profile_interval(coarse.clone(), &[(4.0, 3.5)], 5.0, 1.0);
    assert!(wide[1] > 4.0 && wide[1] < 5.0 && wide[0] == plain[0], "{wide:?}");
    // a better bound becomes the best point
    let (xb, fb, _) = profile_interval(coarse.clone(), &[(3.0, 1.0)], 5.0, 1.0);
    assert_eq!((xb, fb), (3.0, 1.0));
    // a spike between two points below the threshold does not split the interval
    let spiky = vec![(1.0, 500.0), (2.0, 3.0), (2.5, 60.0), (3.0, 3.5), (6.0, 400.0)];
    let (_, _, iv) = profile_interval(spiky, &[], 5.0, 1.0);
    assert!(iv[0] < 2.0 && iv[1] > 3.0, "{iv:?}");
}

/// The realisation part of the interval: refits on other packing seeds that agree leave the
/// profile interval as it is; refits that scatter widen it by t·√2·sd in ln(magnitude), on both
/// sides, so that a truth displaced by that scatter is covered.
#[test]
fn realisation_interval_carries_the_seed_scatter() {
    use rodbox_diagnose::diagnose::realisation_interval;
    let prof = [2.3, 2.7];
    // no refits, or refits that agree with the best: unchanged
    assert_eq!(realisation_interval(2.5, prof, &[]), prof);
    let same = realisation_interval(2.5, prof, &[2.5, 2.5]);
    assert!((same[0] - 2.3).abs() < 1e-12 && (same[1] - 2.7).abs() < 1e-12, "{same:?}");
    // refits at 2.5·e^{±0.1}: sample sd of {ln 2.5 − 0.1, ln 2.5, ln 2.5 + 0.1} is 0.1, t(2) = 4.303
    let est = [2.5 * (-0.1f64).exp(), 2.5 * 0.1f64.exp()];
    let iv = realisation_interval(2.5, prof, &est);
    let w = 4.303 * 2f64.sqrt() * 0.1;
    let dlo = ((2.5f64 / 2.3).ln().powi(2) + w * w).sqrt();
    let dhi = ((2.7f64 / 2.5).ln().powi(2) + w * w).sqrt();
    assert!((iv[0] - 2.5 * (-dlo).exp()).abs() < 1e-3 && (iv[1] - 2.5 * dhi.exp()).abs() < 1e-3, "{iv:?}");
    // the proof's cohesion miss (2.50 for 3.00, profile [2.15, 2.60]) is covered once the seeds
    // scatter by 5 % ... and not when they agree to 0.5 %
    assert!(realisation_interval(2.5, [2.15, 2.6], &[2.5 * 1.05, 2.5 / 1.05])[1] > 3.0);
    assert!(realisation_interval(2.5, [2.15, 2.6], &[2.5 * 1.005, 2.5 / 1.005])[1] < 3.0);
    // never narrower than the profile interval, and it contains the best
    for e in [[1.0, 9.0], [2.4, 2.6], [2.5, 2.51]] {
        let iv = realisation_interval(2.5, prof, &e);
        assert!(iv[0] <= 2.3 + 1e-12 && iv[1] >= 2.7 - 1e-12 && iv[0] < 2.5 && iv[1] > 2.5, "{e:?} {iv:?}");
    }
}

/// μ is profiled at each magnitude by the vertex of a parabola through the losses at the factors.
#[test]
fn parabola_profile_finds_the_vertex_and_refuses_extrapolation() {
    use rodbox_diagnose::diagnose::parabola_min;
    let f = |x: f64| 4.0 + 300.0 * (x - 0.41).powi(2);
    let (x, y) = parabola_min(&[(0.3, f(0.3)), (0.38, f(0.38)), (0.46, f(0.46))]);
    assert!((x - 0.41).abs() < 1e-9 && (y - 4.0).abs() < 1e-9, "{x} {y}");
    // the vertex outside the evaluated range is clamped to its edge
    let (x, _) = parabola_min(&[(0.3, f(0.3) + 0.0), (0.33, f(0.33)), (0.36, f(0.36))]);
    assert!((x - 0.36).abs() < 1e-12);
    // two points or a concave set: the best evaluated point
    assert_eq!(parabola_min(&[(0.3, 5.0), (0.4, 3.0)]), (0.4, 3.0));
    assert_eq!(parabola_min(&[(0.3, 1.0), (0.4, 3.0), (0.5, 1.5)]), (0.3, 1.0));
}

/// Probe (not a check): how much the recovered magnitude of the full proof's cohesion case moves
/// when only the diagnosis's own packing-perturbation seed changes (the realisation scatter that
/// the Δχ² interval does not contain).
/// `cargo test -p rodbox-diagnose --test diagnose -- --ignored --nocapture seed_scatter_probe`
#[test]
#[ignore = "probe, minutes"]
fn seed_scatter_probe() {
    let seeds: Vec<u64> = if std::env::var("RODBOX_PROBE_MD").is_ok() { vec![1] } else { vec![1, 5] };
    for seed in seeds {
        let mut cfg = ProveConfig::default();
        cfg.cases = vec![Hidden::Effect(Candidate::Cohesion)];
        cfg.diagnose.seed = seed;
        cfg.diagnose.rate_check = false;
        let rep = prove(&cfg, &Control::default()).unwrap();
        let c = &rep.cases[0];
        println!(
            "diagnosis seed {seed}: truth {:?}, named {}, recovered {:?}, interval {:?}",
            c.true_value, c.named, c.recovered, c.interval
        );
        if std::env::var("RODBOX_PROBE_MD").is_ok() {
            println!("{}", rep.diagnoses[0].to_markdown());
        }
    }
}

/// Probe (not a check): features of the full proof's rig with cohesion 3 and 5 N at the
/// generator's and the diagnosis's time-step safety factors and packing seeds.
#[test]
#[ignore = "probe"]
fn dt_and_seed_probe() {
    let s = ProveConfig::default().diagnose.scenario;
    let (disks, w, split) = s.geometry().unwrap();
    let rig = Rig { width: w, split, shear_mm: 3.0 };
    for sigma in [27.24, 217.93] {
        for (f0, dt, seed) in [(3.0, 0.4, 1000), (3.0, 0.5, 1000), (3.0, 0.5, 1), (5.0, 0.5, 1), (3.0, 0.4, 1)] {
            let p = Params::base(0.3819, 0.0).with(Candidate::Cohesion, f0);
            let spec = perturbed_spec(&s, &disks, rig, sigma, &p, seed, 1e-4, Some(dt));
            let c = run_curve(&spec, &Control::default()).unwrap();
            let f = features(&c.u_mm, &c.tau_kpa, &c.v_mm);
            let v: Vec<String> = f.values.iter().map(|x| format!("{x:8.3}")).collect();
            println!("sigma {sigma:6.2} f0 {f0} dt_safety {dt} seed {seed:4}: {}", v.join(" "));
        }
    }
}

/// Probe (not a check): the first `RODBOX_PROBE_CASES` cases of the full proof (same draws and
/// noise as the full run), with the current code.
#[test]
#[ignore = "probe, minutes"]
fn first_cases_probe() {
    let n: usize = std::env::var("RODBOX_PROBE_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(4);
    let mut cfg = ProveConfig::default();
    cfg.cases.truncate(n);
    let rep = prove(&cfg, &Control::default()).unwrap();
    println!("{}", rep.to_markdown());
}

/// Probe (not a check): what a Hertz law changes in the full proof's rig. For the linear law and
/// Hertz F_ref = 10, 52, 100 N at the proof's three normal stresses, 3 packing seeds each: the
/// region features of the clean curve and of the curve with the proof's noise (1 %, 0.01 mm,
/// 0.3 kPa), the slope over the first 0.02 / 0.05 mm, and the ratio of the initial slopes at the
/// highest and the lowest stress.
/// `cargo test -p rodbox-diagnose --test diagnose -- --ignored --nocapture hertz_visibility_probe`
#[test]
#[ignore = "probe, a minute"]
fn hertz_visibility_probe() {
    use rand::SeedableRng;
    let cfg = ProveConfig::default();
    let s = cfg.diagnose.scenario.clone();
    let (disks, w, split) = s.geometry().unwrap();
    let rig = Rig { width: w, split, shear_mm: cfg.shear_mm };
    let slope = |u: &[f64], t: &[f64], s0: f64| {
        let (mut sxy, mut sxx) = (0.0, 0.0);
        for i in 0..u.len() {
            if u[i] <= s0 + 1e-9 {
                sxy += u[i] * (t[i] - t[0]);
                sxx += u[i] * u[i];
            }
        }
        sxy / sxx
    };
    let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
    for f_ref in [0.0, 10.0, 52.0, 100.0] {
        let mut ratio = Vec::new();
        let mut ratio_noisy = Vec::new();
        for seed in [1u64, 2, 3] {
            let mut s_lo = (0.0, 0.0);
            for (k, &sigma) in cfg.normal_stresses_kpa.iter().enumerate() {
                let p = Params::base(0.3819, 0.0).with(Candidate::HertzContact, f_ref);
                let p = if f_ref == 0.0 { Params::base(0.3819, 0.0) } else { p };
                let spec = perturbed_spec(&s, &disks, rig, sigma, &p, seed, 1e-4, None);
                let c = run_curve(&spec, &Control::default()).unwrap();
                let f = features(&c.u_mm, &c.tau_kpa, &c.v_mm);
                let nt = rodbox_diagnose::prove::add_noise(&c.tau_kpa, 0.3, &mut rng);
                let mut nu = rodbox_diagnose::prove::add_noise(&c.u_mm, 0.01, &mut rng);
                let mut nv = rodbox_diagnose::prove::add_noise(&c.v_mm, 0.01, &mut rng);
                nu[0] = 0.0;
                nv[0] = 0.0;
                let fnz = features(&nu, &nt, &nv);
                let (s2, s5) = (slope(&c.u_mm, &c.tau_kpa, 0.02), slope(&c.u_mm, &c.tau_kpa, 0.05));
                let (n2, n5) = (slope(&nu, &nt, 0.02), slope(&nu, &nt, 0.05));
                let v: Vec<String> = f.values.iter().map(|x| format!("{x:8.3}")).collect();
                let vn: Vec<String> = fnz.values.iter().map(|x| format!("{x:8.3}")).collect();
                println!(
                    "F_ref {f_ref:5.1} seed {seed} sigma {sigma:6.2}: clean {} | slope0.02 {s2:8.1} 0.05 {s5:8.1} | noisy {} | slope0.02 {n2:8.1} 0.05 {n5:8.1} | tau[0..4] {:?} u[0..4] {:?}",
                    v.join(" "),
                    vn.join(" "),
                    &c.tau_kpa[..4.min(c.tau_kpa.len())],
                    &c.u_mm[..4.min(c.u_mm.len())]
                );
                if k == 0 {
                    s_lo = (f.values[0], fnz.values[0]);
                } else if k + 1 == cfg.normal_stresses_kpa.len() {
                    ratio.push(f.values[0] / s_lo.0);
                    ratio_noisy.push(fnz.values[0] / s_lo.1);
                }
            }
        }
        println!("F_ref {f_ref:5.1}: initial-slope ratio high/low stress clean {ratio:?} noisy {ratio_noisy:?}");
    }
}

/// Probe (not a check): the full proof's Hertz case at the held-out stress (108.96 kPa): features
/// of the base model, of the fitted Hertz candidate and of the truth, at the diagnosis's time step
/// and packing seed and at the generator's.
#[test]
#[ignore = "probe"]
fn hertz_heldout_probe() {
    let s = ProveConfig::default().diagnose.scenario;
    let (disks, w, split) = s.geometry().unwrap();
    let rig = Rig { width: w, split, shear_mm: 3.0 };
    let runs: [(&str, f64, f64, u64, Option<f64>); 5] = [
        ("base (diagnosis)", 0.363, 0.0, 1, None),
        ("hertz 41.5 fitted (diagnosis)", 0.349, 41.5, 1, None),
        ("hertz 52.26 truth mu (diagnosis)", 0.3819, 52.26, 1, None),
        ("hertz 52.26 truth mu (generator dt 0.4)", 0.3819, 52.26, 1, Some(0.4)),
        ("hertz 41.5, mu 0.3819 (diagnosis)", 0.3819, 41.5, 1, None),
    ];
    for (label, mu, f_ref, seed, dt) in runs {
        let p = Params::base(mu, 0.0);
        let p = if f_ref > 0.0 { p.with(Candidate::HertzContact, f_ref) } else { p };
        let spec = perturbed_spec(&s, &disks, rig, 108.96, &p, seed, 1e-4, dt);
        let c = run_curve(&spec, &Control::default()).unwrap();
        let f = features(&c.u_mm, &c.tau_kpa, &c.v_mm);
        let v: Vec<String> = f.values.iter().map(|x| format!("{x:8.3}")).collect();
        println!("{label:42}: {}", v.join(" "));
    }
}

/// Probe (not a check): the full proof's end-friction case 4 (μ_end·λ = 0.179 at μ 0.3819) at the
/// three normal stresses: features of the truth, of the fitted end friction (0.2, μ 0.317) and of
/// the fitted rolling resistance (0.118, μ 0.300) that the diagnosis preferred.
#[test]
#[ignore = "probe"]
fn end_friction_probe() {
    let s = ProveConfig::default().diagnose.scenario;
    let (disks, w, split) = s.geometry().unwrap();
    let rig = Rig { width: w, split, shear_mm: 3.0 };
    type Run<'a> = (&'a str, f64, Option<(Candidate, f64)>, Option<f64>);
    let runs: [Run; 6] = [
        ("base mu 0.3819", 0.3819, None, None),
        ("end 0.179 truth (gen dt 0.4)", 0.3819, Some((Candidate::EndFriction, 0.179)), Some(0.4)),
        ("end 0.179 truth", 0.3819, Some((Candidate::EndFriction, 0.179)), None),
        ("end 0.2 mu 0.317 fitted", 0.3169, Some((Candidate::EndFriction, 0.2)), None),
        ("end 0.2 mu 0.3819", 0.3819, Some((Candidate::EndFriction, 0.2)), None),
        ("rolling 0.118 mu 0.300 fitted", 0.2996, Some((Candidate::RollingResistance, 0.1178)), None),
    ];
    for sigma in [27.24, 108.96, 217.93] {
        for (label, mu, c, dt) in runs {
            let p = Params::base(mu, 0.0);
            let p = if let Some((c, m)) = c { p.with(c, m) } else { p };
            let spec = perturbed_spec(&s, &disks, rig, sigma, &p, 1, 1e-4, dt);
            let c = run_curve(&spec, &Control::default()).unwrap();
            let f = features(&c.u_mm, &c.tau_kpa, &c.v_mm);
            let v: Vec<String> = f.values.iter().map(|x| format!("{x:8.3}")).collect();
            println!("{sigma:7.2} {label:32}: {}", v.join(" "));
        }
    }
}

/// The joint (μ, magnitude) refinement: Nelder–Mead on a narrow, tilted valley (the shape of a
/// compensating μ–magnitude pair) against a brute-force grid oracle, within its budget,
/// deterministic, and not misled by a failed (+∞) region.
#[test]
fn nelder_mead_finds_a_tilted_valley_like_the_grid_oracle() {
    use rodbox_diagnose::diagnose::nelder_mead;
    // minimum at (0.3, 0.38); the valley runs along x − 4 (y − 0.38) = 0.3
    let f = |x: &[f64]| {
        if x[0] > 1.5 {
            return f64::INFINITY;
        }
        let u = x[0] - 0.3 - 4.0 * (x[1] - 0.38);
        let v = x[1] - 0.38 + 0.05 * (x[0] - 0.3);
        5.0 + 50.0 * u * u + 4000.0 * v * v
    };
    // oracle: a 401 × 401 grid
    let mut best = ([0.0, 0.0], f64::INFINITY);
    for i in 0..=400 {
        for j in 0..=400 {
            let x = [-1.0 + 3.0 * i as f64 / 400.0, 0.1 + 0.6 * j as f64 / 400.0];
            let v = f(&x);
            if v < best.1 {
                best = (x, v);
            }
        }
    }
    let start = [0.2f64.ln() + 1.0, 0.317];
    let run = || nelder_mead(&start, &[0.35, 0.0317], 60, |x| Ok(f(x))).unwrap();
    let ev = run();
    assert!(ev.len() <= 60, "budget: {} evaluations", ev.len());
    assert_eq!(ev, run(), "not deterministic");
    let nm = ev.iter().cloned().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
    assert!(nm.1 < best.1 + 0.5, "Nelder-Mead {nm:?} vs grid oracle {best:?}");
    assert!((nm.0[0] - best.0[0]).abs() < 0.1 && (nm.0[1] - best.0[1]).abs() < 0.02, "{nm:?} vs {best:?}");
    // from the start the loss is far above the minimum: the refinement must gain most of it
    assert!(f(&start) - nm.1 > 0.95 * (f(&start) - best.1));
    // with too small a budget it does not get there: the check above can fail
    let short = nelder_mead(&start, &[0.35, 0.0317], 6, |x| Ok(f(x))).unwrap();
    let s6 = short.iter().map(|e| e.1).fold(f64::INFINITY, f64::min);
    assert!(s6 > best.1 + 0.5, "6 evaluations already at {s6}");
    // three coordinates (magnitude, μ, stiffness scale): a separable bowl with one tilted pair
    let g = |x: &[f64]| {
        let u = x[0] - 4.0 * (x[1] - 0.38) - 0.3;
        u * u + 100.0 * (x[1] - 0.38).powi(2) + 30.0 * (x[2] + 0.1).powi(2)
    };
    let ev = nelder_mead(&[0.0, 0.3, 0.2], &[0.35, 0.03, 0.15], 120, |x| Ok(g(x))).unwrap();
    let nm = ev.iter().cloned().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
    assert!(nm.1 < 1e-3, "3-D Nelder-Mead ended at {nm:?}");
    assert!((nm.0[2] + 0.1).abs() < 0.01 && (nm.0[1] - 0.38).abs() < 0.01, "{nm:?}");
}

/// The verdict set: an indistinguishable candidate joins it only if it passes the acceptance rule
/// itself, and only when the best was accepted.
#[test]
fn equally_consistent_candidates_join_the_verdict_only_if_they_pass() {
    use rodbox_diagnose::diagnose::{also_consistent, CandidateResult, Indistinguishable};
    let cand = |name: &str, gain: f64, se: f64, bic: [f64; 2]| CandidateResult {
        name: name.into(),
        parameter: "m".into(),
        unit: "-".into(),
        value: 0.1,
        interval: [0.05, 0.2],
        mu: 0.38,
        stiffness_scale: 1.0,
        at_grid_edge: false,
        fitted_loss: 100.0,
        heldout_loss: 50.0,
        heldout_improvement: gain,
        heldout_se: se,
        bic,
        accepted: false,
        indistinguishable_from: Vec::new(),
        interval_profile: [0.05, 0.2],
        interval_seed_estimates: Vec::new(),
        refined_2d: false,
    };
    let ind = |name: &str| Indistinguishable {
        name: name.into(),
        loss_difference: 3.0,
        se: 10.0,
        separating_test: "another side-plate pressure".into(),
    };
    let mut best = cand("rolling_resistance", 168.0, 27.0, [300.0, 130.0]);
    best.accepted = true;
    best.indistinguishable_from = vec![ind("end_friction"), ind("cohesion")];
    let ranked = vec![
        best.clone(),
        cand("end_friction", 171.0, 26.0, [300.0, 150.0]),
        // indistinguishable in total loss but its held-out gain is within the noise
        cand("cohesion", 30.0, 29.0, [300.0, 190.0]),
        // passes the rule but is distinguishable: not in the set
        cand("hertz_contact", 100.0, 20.0, [300.0, 250.0]),
    ];
    let set = also_consistent(&ranked);
    assert_eq!(set.len(), 1, "{set:?}");
    assert_eq!(set[0].name, "end_friction");
    assert_eq!(set[0].separating_test, "another side-plate pressure");
    // the best not accepted: no verdict, no set
    let mut r2 = ranked.clone();
    r2[0].accepted = false;
    assert!(also_consistent(&r2).is_empty());
}
