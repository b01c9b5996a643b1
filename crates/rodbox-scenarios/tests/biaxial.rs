//! Biaxial element test: consolidation holds σ3 on every wall, the shear is in quasi-static force
//! balance, the mobilised friction angle rises with the inter-particle friction and is small for
//! frictionless rods, bad input is named, a cancelled run is partial, the JSON has no NaN.

use rodbox_contact::ContactLawSpec;
use rodbox_scenarios::biaxial::{self, BiaxialResult, BiaxialSpec};
use rodbox_scenarios::wall::BackfillPacking;
use rodbox_scenarios::{RunControl, Scenario, ScenarioSpec};

/// 12 × 12 rods at σ3 = 10 kPa, sheared at 0.2/s to 6 % (I ≈ 6e-4): a few seconds per run.
fn small(seed: u64) -> BiaxialSpec {
    let mut s = BiaxialSpec::default();
    s.columns = 12;
    s.layers = 12;
    s.packing = BackfillPacking::Random { porosity: 0.207, seed, dispersion: 0.0 };
    s.confining_stress_pa = 10e3;
    s.axial_strain_rate = 0.2;
    s.max_axial_strain = 0.06;
    s.samples = 60;
    s
}

fn with_mu(mut s: BiaxialSpec, mu: f64) -> BiaxialSpec {
    let c = &mut s.model.material.contact;
    c.set_kn_ks_mu(c.kn(), c.ks(), mu);
    s
}

fn column(r: &BiaxialResult, name: &str) -> Vec<f64> {
    r.curve.column(name).unwrap_or_else(|| panic!("column {name}"))
}

#[test]
fn consolidation_holds_sigma3_on_every_wall() {
    let mut s = small(1);
    s.confining_stress_pa = 1250.0;
    s.max_axial_strain = 1e-3;
    let r = biaxial::run(&s, &RunControl::default()).unwrap();
    let c = &r.consolidation;
    assert!(c.converged, "{c:?}");
    for (name, v) in [
        ("left", c.sigma_left_kpa),
        ("right", c.sigma_right_kpa),
        ("bottom", c.sigma_bottom_kpa),
        ("top", c.sigma_top_kpa),
    ] {
        // measured: all four within 0.01 % of 1.25 kPa (16 × 16 rods, seed 1)
        assert!((v / 1.25 - 1.0).abs() < 0.01, "{name} wall {v} kPa");
    }
    assert!(c.unbalanced_ratio < 2e-3, "{c:?}");
    // the generated packing is at the target porosity; consolidation compacts it a little
    assert!((r.packing_porosity - 0.207).abs() < 0.003, "{}", r.packing_porosity);
    assert!(c.porosity > 0.17 && c.porosity < 0.22, "{}", c.porosity);
}

#[test]
fn shear_is_quasi_static_and_keeps_sigma3() {
    let r = biaxial::run(&small(1), &RunControl::default()).unwrap();
    assert!(!r.partial && r.stopped_by.is_none(), "{:?}", r.notes);
    assert!(!r.quasi_static.flagged, "{:?}", r.quasi_static);
    let (eps, s1, s1b, s3) = (
        column(&r, "axial_strain"),
        column(&r, "sigma1_kpa"),
        column(&r, "sigma1_bottom_kpa"),
        column(&r, "sigma3_kpa"),
    );
    assert_eq!(eps.len(), 61, "the consolidated state and 60 records");
    assert!((eps.last().unwrap() - 0.06).abs() < 1e-3, "{:?}", eps.last());
    // force balance: the top and bottom walls carry the same force (mean over the shear),
    // and the side walls hold σ3 at every record
    let (m1, m1b) = (s1[1..].iter().sum::<f64>(), s1b[1..].iter().sum::<f64>());
    assert!((m1 / m1b - 1.0).abs() < 0.03, "top {m1} vs bottom {m1b}");
    let m3 = s3.iter().sum::<f64>() / s3.len() as f64;
    assert!((m3 / 10.0 - 1.0).abs() < 0.01, "mean σ3 = {m3} kPa");
    for (k, v) in s3.iter().enumerate() {
        // slip events of a 12 × 12 specimen move a side wall's force by a few % in one record
        assert!((v / 10.0 - 1.0).abs() < 0.05, "record {k}: σ3 = {v} kPa");
    }
    assert!(r.phi_peak_deg > 5.0 && r.phi_peak_deg < 45.0, "{}", r.phi_peak_deg);
    assert!(r.phi_residual_deg <= r.phi_peak_deg + 1e-9);
    // the implied coefficients follow from φ
    let sp = r.phi_peak_deg.to_radians().sin();
    assert!((r.rankine_ka_peak.unwrap() - (1.0 - sp) / (1.0 + sp)).abs() < 1e-12);
    assert!((r.rankine_kp_peak.unwrap() * r.rankine_ka_peak.unwrap() - 1.0).abs() < 1e-12);
    assert!((r.jaky_k0_peak.unwrap() - (1.0 - sp)).abs() < 1e-12);
    // no NaN anywhere: serde_json writes a non-finite number as null (the echoed spec has
    // optional inputs, e.g. `model.dt`, that are legitimately null)
    let mut v = serde_json::to_value(&r).unwrap();
    v.as_object_mut().unwrap().remove("spec");
    fn no_null(v: &serde_json::Value, path: &str) {
        match v {
            serde_json::Value::Null => panic!("null (NaN?) at {path}"),
            serde_json::Value::Array(a) => a.iter().enumerate().for_each(|(k, x)| no_null(x, &format!("{path}[{k}]"))),
            serde_json::Value::Object(o) => o.iter().for_each(|(k, x)| no_null(x, &format!("{path}.{k}"))),
            _ => {}
        }
    }
    no_null(&v, "result");
}

/// Mean φ_mob (deg) past 1 % axial strain of a 16 × 16 specimen at 10 kPa sheared at 0.2/s to
/// 8 %, averaged over seeds 1 and 2. A specimen this small shears in stick-slip events, so the
/// peak and the last-quarter residual of one run scatter by several degrees; the mean over the
/// shear and two packings is stable enough to rank frictions.
fn mean_phi(mu: f64) -> f64 {
    let mut sum = 0.0;
    for seed in [1, 2] {
        let mut s = with_mu(small(seed), mu);
        s.columns = 16;
        s.layers = 16;
        s.max_axial_strain = 0.08;
        s.samples = 80;
        let r = biaxial::run(&s, &RunControl::default()).unwrap();
        let (eps, phi) = (column(&r, "axial_strain"), column(&r, "phi_mob_deg"));
        let p: Vec<f64> = eps.iter().zip(&phi).filter(|(e, _)| **e > 0.01).map(|(_, p)| *p).collect();
        sum += p.iter().sum::<f64>() / p.len() as f64;
    }
    0.5 * sum
}

#[test]
fn friction_angle_rises_with_interparticle_friction() {
    let (free, lo, hi) = (mean_phi(0.0), mean_phi(0.1), mean_phi(0.6));
    eprintln!("mean phi_mob: mu 0 {free:.2}, mu 0.1 {lo:.2}, mu 0.6 {hi:.2} deg");
    // measured (means of seeds 1 and 2): μ = 0.1 → 9.00°, μ = 0.6 → 14.24°. Single runs are
    // chaotic: lengthening the walls beyond the corners alone (no physical change) moved these
    // means from 8.09° and 13.69°, which is why the bounds leave room.
    assert!(hi > lo + 3.0, "mu 0.6: {hi} vs mu 0.1: {lo}");
    // frictionless disks: the literature gives sin φ ≈ 0.1 (5.7°); measured 5.40° (5.63° before)
    assert!(free < 8.0 && free < lo, "mu 0: {free} (mu 0.1: {lo})");
}

#[test]
fn bad_input_names_the_field() {
    let mut s = small(1);
    s.confining_stress_pa = -5.0;
    let e = s.validate().unwrap_err().to_string();
    assert!(e.contains("confining_stress_pa") && e.contains("-5"), "{e}");
    let mut s = small(1);
    s.max_axial_strain = 0.9;
    let e = s.validate().unwrap_err().to_string();
    assert!(e.contains("max_axial_strain") && e.contains("0.9"), "{e}");
    let mut s = small(1);
    s.columns = 1;
    assert!(s.validate().unwrap_err().to_string().contains("columns"));
    let mut s = small(1);
    s.packing = BackfillPacking::Deposited { seed: 0, dispersion: 0.0 };
    assert!(s.validate().unwrap_err().to_string().contains("packing.type"));
    let mut s = small(1);
    s.packing = BackfillPacking::Random { porosity: 0.9, seed: 0, dispersion: 0.0 };
    assert!(s.validate().unwrap_err().to_string().contains("packing.porosity"));
    let mut s = small(1);
    s.model.material.contact = ContactLawSpec::linear(1e7, 2e6, -0.3);
    assert!(s.validate().unwrap_err().to_string().contains("mu"));
    let e = serde_json::from_str::<ScenarioSpec>(r#"{"scenario":"biaxial","confining_stress":10}"#)
        .unwrap_err()
        .to_string();
    assert!(e.contains("confining_stress"), "{e}");
}

#[test]
fn cancelled_run_is_partial() {
    let ctl = RunControl::default();
    ctl.cancel.store(true, std::sync::atomic::Ordering::SeqCst);
    let r = biaxial::run(&small(1), &ctl).unwrap();
    assert!(r.partial);
    assert_eq!(r.shear_steps, 0);
}

#[test]
fn example_file_parses() {
    let path = format!("{}/../../studies/biaxial.json", env!("CARGO_MANIFEST_DIR"));
    let s: ScenarioSpec = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    s.validate().unwrap();
    assert!(matches!(s, ScenarioSpec::Biaxial(_)));
}
