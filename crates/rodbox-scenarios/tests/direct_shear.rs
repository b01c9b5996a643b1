//! Direct shear driver: validation, a reduced physical run, cancellation, and (release only) the
//! paper's full test.
//!
//! Full-size check: `CARGO_TARGET_DIR=/tmp/target-ds cargo test --release -p rodbox-scenarios
//! --test direct_shear -- --nocapture paper`. Exploration of any spec:
//! `RODBOX_DS_SPEC='{"gap_m":0.001}' cargo test --release -p rodbox-scenarios --test direct_shear
//! -- --ignored --nocapture explore`.

use rodbox_scenarios::direct_shear::{run, DirectShearResult, DirectShearSpec, DsPacking};
use rodbox_scenarios::{RunControl, Scenario, ScenarioSpec};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

fn summary(r: &DirectShearResult) -> String {
    let mut s = String::new();
    for t in &r.tests {
        s += &format!(
            "sigma {:7.2} kPa: peak {:7.2} kPa at {:5.2} mm (tau/sigma {:.3}), residual {:6.2}, max dil {:.3} mm, final dil {:.3} mm, tilt {:.2} deg, platen {:.2} kPa, I {:.2e}, complete {}\n",
            t.normal_stress_kpa,
            t.peak_stress_kpa,
            t.peak_displacement_mm,
            t.peak_stress_kpa / t.normal_stress_kpa,
            t.residual_stress_kpa,
            t.max_dilation_mm,
            t.final_dilation_mm,
            t.max_tilt_deg,
            t.mean_platen_stress_kpa,
            t.quasi_static.inertial_number,
            t.complete
        );
    }
    s += &format!(
        "MC {:?}\nphi_origin {:?}\nresidual MC {:?}\nwall {:.2} s, partial {}\n",
        r.mohr_coulomb, r.phi_origin_deg, r.mohr_coulomb_residual, r.wall_s, r.partial
    );
    s
}

/// Two stresses, 3 mm, twice the default speed (still I < 1e-3 at these stresses), with a 1 mm
/// gap so that the split-corner wedging of the zero-gap rig (docs/validation-direct-shear.md)
/// does not mask the lattice's own peak.
fn reduced() -> DirectShearSpec {
    DirectShearSpec {
        normal_stresses_kpa: vec![108.96, 217.93],
        shear_displacement_m: 0.003,
        shear_speed_m_per_s: 0.01,
        gap_m: 0.001,
        ..Default::default()
    }
}

#[test]
fn defaults_are_the_paper_rig() {
    let s: DirectShearSpec = serde_json::from_str("{}").unwrap();
    assert_eq!(s, DirectShearSpec::default());
    assert_eq!(s.normal_stresses_kpa, vec![27.24, 54.48, 108.96, 217.93]);
    assert_eq!(s.gap_m, 0.0);
    assert_eq!(s.model.gravity.y, 0.0);
    assert_eq!(s.model.local_damping, 0.7);
    let (disks, w, split) = s.geometry().unwrap();
    assert_eq!(disks.len(), 57);
    assert!((w - 0.06).abs() < 1e-12);
    assert!((split - (0.003 + 2.5 * 0.006 * 3f64.sqrt() / 2.0)).abs() < 1e-12, "{split}");
    s.validate().unwrap();
}

#[test]
fn validation_names_fields() {
    let s = DirectShearSpec { normal_stresses_kpa: vec![10.0, -5.0], ..Default::default() };
    let e = s.validate().unwrap_err().to_string();
    assert!(e.contains("normal_stresses_kpa[1]"), "{e}");
    let s = DirectShearSpec { shear_speed_m_per_s: 0.0, ..Default::default() };
    assert!(s.validate().unwrap_err().to_string().contains("shear_speed_m_per_s"));
    let mut s = DirectShearSpec::default();
    s.model.local_damping = 1.5;
    assert!(s.validate().unwrap_err().to_string().contains("model.local_damping"));
    let e = serde_json::from_str::<DirectShearSpec>(r#"{"normal_stress_kpa":[1.0]}"#).unwrap_err().to_string();
    assert!(e.contains("normal_stress_kpa"), "{e}");
    let e = serde_json::from_str::<ScenarioSpec>(r#"{"scenario":"direct_shear","gap":0.001}"#).unwrap_err().to_string();
    assert!(e.contains("gap"), "{e}");
    let e = serde_json::from_str::<DirectShearSpec>(r#"{"packing":{"type":"hexagonal","rows":3}}"#)
        .unwrap_err()
        .to_string();
    assert!(e.contains("rows"), "{e}");
    // a CSV packing without parsed disks is refused with a pointer to packing_disks
    let s = DirectShearSpec { packing: DsPacking::Csv { path: "x.csv".into() }, ..Default::default() };
    let e = run(&s, &RunControl::default()).unwrap_err().to_string();
    assert!(e.contains("packing_disks"), "{e}");
    // the CLI's form of a CSV packing: the parsed disks in the packing itself
    let csv = "id,x_m,y_m,radius_m\n0,0.003,0.003,0.003\n1,0.009,0.003,0.003\n2,0.006,0.0082,0.003\n";
    let disks = rodbox_packing::parse_csv(csv).unwrap();
    let json = serde_json::json!({"scenario": "direct_shear", "packing": {"type": "disks", "disks": disks}});
    let ScenarioSpec::DirectShear(s) = serde_json::from_value::<ScenarioSpec>(json).unwrap() else { panic!() };
    let (d, w, split) = s.geometry().unwrap();
    assert_eq!(d.len(), 3);
    assert!((w - 0.012).abs() < 1e-12 && (split - 0.5 * 0.0112).abs() < 1e-12, "{w} {split}");
    let s = DirectShearSpec { packing_disks: Some(vec![]), ..Default::default() };
    assert!(s.validate().unwrap_err().to_string().contains("packing_disks"));
    // a split above the specimen
    let s = DirectShearSpec { split_height_m: Some(0.05), ..Default::default() };
    assert!(s.geometry().unwrap_err().to_string().contains("split_height_m"));
}

#[test]
fn study_file_parses() {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../studies/direct-shear.json")).unwrap();
    let s: ScenarioSpec = serde_json::from_str(&text).unwrap();
    s.validate().unwrap();
    let ScenarioSpec::DirectShear(ds) = s else { panic!("not a direct shear spec") };
    assert_eq!(ds.normal_stresses_kpa.len(), 4);
    // and it round-trips
    let back: DirectShearSpec = serde_json::from_str(&serde_json::to_string(&ds).unwrap()).unwrap();
    assert_eq!(back, ds);
}

#[test]
fn reduced_run_peaks_softens_and_dilates() {
    let r = run(&reduced(), &RunControl::default()).unwrap();
    eprintln!("{}", summary(&r));
    assert!(!r.partial);
    assert_eq!(r.tests.len(), 2);
    for t in &r.tests {
        assert!(t.complete);
        let tau = t.curve.column("shear_stress_kpa").unwrap();
        let u = t.curve.column("shear_displacement_mm").unwrap();
        assert!((u.last().unwrap() - 3.0).abs() < 0.02, "{:?}", u.last());
        // at rest after consolidation: no shear stress
        assert!(tau[0].abs() < 0.02 * t.normal_stress_kpa, "tau(0) = {}", tau[0]);
        // the load is carried
        assert!((t.consolidation.platen_stress_kpa / t.normal_stress_kpa - 1.0).abs() < 0.02);
        assert!(t.peak_stress_kpa > 0.5 * t.normal_stress_kpa, "peak {}", t.peak_stress_kpa);
        assert!(
            t.peak_stress_kpa > 1.2 * t.residual_stress_kpa,
            "peak {} residual {}",
            t.peak_stress_kpa,
            t.residual_stress_kpa
        );
        assert!(t.max_dilation_mm > 0.1, "dilation {}", t.max_dilation_mm);
        assert!(!t.quasi_static.flagged);
    }
    let mc = r.mohr_coulomb.unwrap();
    assert!(mc.phi_deg > 33.0 && mc.phi_deg < 45.0, "{mc:?}");
    assert!(mc.c_kpa.abs() < 0.1 * 108.96 * mc.phi_deg.to_radians().tan(), "{mc:?}");
}

/// One stress, short consolidation and 0.6 mm of shear (well under a second in the test profile).
fn short() -> DirectShearSpec {
    let mut s = DirectShearSpec {
        normal_stresses_kpa: vec![108.96],
        shear_displacement_m: 0.0006,
        shear_speed_m_per_s: 0.01,
        gap_m: 0.001,
        ..Default::default()
    };
    s.consolidation.drag_duration_s = 0.03;
    s.consolidation.settle_duration_s = 0.01;
    s.consolidation.reference_duration_s = 0.004;
    s
}

/// Mean over the shearing rows of (force on the lower half − force on the upper half)/(W·t):
/// what the side plates carry when the rod ends rub on them (kPa).
fn plate_share_kpa(r: &DirectShearResult) -> f64 {
    let t = &r.tests[0];
    let up = t.curve.column("shear_stress_kpa").unwrap();
    let lo = t.curve.column("shear_stress_lower_kpa").unwrap();
    let d: Vec<f64> = lo.iter().zip(&up).skip(1).map(|(l, u)| l - u).collect();
    d.iter().sum::<f64>() / d.len() as f64
}

/// End friction on the side plates: off by default; when on, the plates carry part of the shear
/// force (the lower half pushes harder than the upper half receives), never more than the sum of
/// the rods' caps `mu·lateral_ratio·σ_n·2πr²` over W·t, and the pressure follows σ_n. The bound
/// holds with PFC local damping α = 0.7 too: local damping sees the plates' pull on a sliding rod,
/// so the lower half pushes no harder than the end friction (before that engine fix it pushed
/// 1/(1 − α) times harder).
#[test]
fn end_friction_is_carried_by_the_plates_and_bounded_by_the_cap() {
    use rodbox_scenarios::direct_shear::DsEndFriction;
    let s: DirectShearSpec = serde_json::from_str("{}").unwrap();
    assert_eq!(s.end_friction, None);
    let e = DsEndFriction { mu: 0.5, lateral_ratio: 0.5 };
    assert_eq!(e.at(108.96).pressure_pa, 0.5 * 108.96e3);
    let (disks, w, _) = short().geometry().unwrap();
    let cap: f64 = disks.iter().map(|d| e.at(108.96).force_cap(d.radius)).sum::<f64>() / (w * 0.06) * 1e-3;
    let off = plate_share_kpa(&run(&short(), &RunControl::default()).unwrap());
    assert!(off.abs() < 0.02 * cap, "without end friction the halves balance: {off}");
    for alpha in [0.0, 0.7] {
        let mut s = DirectShearSpec { end_friction: Some(e), ..short() };
        s.model.local_damping = alpha;
        let on = plate_share_kpa(&run(&s, &RunControl::default()).unwrap());
        eprintln!("alpha {alpha}: plate share off {off:.3} kPa, on {on:.3} kPa, cap {cap:.2} kPa");
        assert!(
            // local damping sees the end friction too, so the plates never carry more than the cap
            on > 0.1 * cap && on <= 1.05 * cap,
            "alpha {alpha}: plate share {on} kPa, cap {cap} kPa"
        );
    }
    let e = DirectShearSpec { end_friction: Some(DsEndFriction { mu: -0.1, lateral_ratio: 0.5 }), ..short() }
        .validate()
        .unwrap_err()
        .to_string();
    assert!(e.contains("end_friction.mu") && e.contains("-0.1"), "{e}");
}

#[test]
fn cancel_returns_partial() {
    let calls = Arc::new(AtomicUsize::new(0));
    let ctl = RunControl::default();
    let (c2, cancel) = (calls.clone(), ctl.cancel.clone());
    let ctl = RunControl {
        progress: Some(Arc::new(move |f, phase: &str| {
            c2.fetch_add(1, Ordering::Relaxed);
            assert!((0.0..=1.0).contains(&f), "{f} {phase}");
            if phase.starts_with("shearing") {
                cancel.store(true, Ordering::Relaxed);
            }
        })),
        ..ctl
    };
    let r = run(&reduced(), &ctl).unwrap();
    assert!(r.partial);
    assert_eq!(r.tests.len(), 1);
    assert!(!r.tests[0].complete);
    assert!(r.tests[0].curve.rows.len() >= 2);
    assert!(r.mohr_coulomb.is_none());
    assert!(calls.load(Ordering::Relaxed) > 3);
}

/// The paper's test with Table 1 (4 stresses, 6 mm), in the paper's zero-gap rig and with a 1 mm
/// gap. Release builds only (about 20 s there). Pins the findings of
/// docs/validation-direct-shear.md: rodbox does NOT reach the paper's 45.9 deg with Table 1;
/// the zero-gap rig wedges rods at the split corner (peak near 2 mm at low stress, large
/// intercept), and without that artefact the envelope is cohesionless at about 38.7 deg.
#[test]
#[cfg_attr(debug_assertions, ignore)]
fn paper_full_test() {
    let r = run(&DirectShearSpec::default(), &RunControl::default()).unwrap();
    eprintln!("zero gap (paper rig):\n{}", summary(&r));
    let mc = r.mohr_coulomb.unwrap();
    for t in &r.tests {
        assert!(t.peak_stress_kpa > 2.0 * t.residual_stress_kpa);
        assert!(t.max_dilation_mm > 0.5);
        assert!(!t.quasi_static.flagged);
    }
    // wedging at the corner: the low-stress peaks come when the row-2 end rod meets the corner
    assert!(r.tests[0].peak_displacement_mm > 1.4 && r.tests[0].peak_displacement_mm < 2.6);
    assert!(mc.c_kpa > 15.0, "{mc:?}");
    let gap = DirectShearSpec { gap_m: 0.001, ..Default::default() };
    let r = run(&gap, &RunControl::default()).unwrap();
    eprintln!("gap 1 mm:\n{}", summary(&r));
    let mc = r.mohr_coulomb.unwrap();
    assert!((mc.phi_deg - 38.7).abs() < 2.0, "{mc:?}");
    assert!(mc.c_kpa.abs() < 0.1 * 27.24 * mc.phi_deg.to_radians().tan(), "{mc:?}");
    for t in &r.tests {
        assert!(t.peak_displacement_mm < 0.5);
        assert!(t.peak_stress_kpa > 2.0 * t.residual_stress_kpa);
        assert!(t.max_dilation_mm > 0.5);
    }
}
