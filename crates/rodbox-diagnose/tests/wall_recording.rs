//! Wall-test recordings: units and columns as the direct shear reader, K from a force, and the
//! region features on analytic curves.

use rodbox_diagnose::wall_recording::{friction_ratio, parse_wall_recording, wall_features, WallNorm};

/// Active branch: K = Ka + (K0 − Ka)·exp(−u/u0); passive: K rises to a peak, then softens.
fn active(u: f64) -> f64 {
    0.2 + (0.5 - 0.2) * (-u / 0.5).exp()
}
fn passive(u: f64) -> f64 {
    let a = u.abs();
    0.5 + 3.0 * (a / 2.0) * (1.0 - a / 4.0).max(0.0) * 2.0 / (1.0 + (a / 2.0).powi(2))
}

#[test]
fn units_force_to_k_and_errors_name_the_column() {
    let norm = WallNorm { unit_weight_n_per_m3: 24_000.0, height_m: 0.3, thickness_m: 0.06 };
    // K = 2F/(γ H² t): F = K·γ·H²·t/2
    let mut text = String::from("wall_displacement_m,wall_force_kN\n");
    for i in 0..50 {
        let u = i as f64 * 1e-4;
        let f = active(u * 1e3) * 24_000.0 * 0.09 * 0.06 / 2.0;
        text += &format!("{u},{}\n", f * 1e-3);
    }
    let r = parse_wall_recording(&text, "w.csv", Some(&norm), &[]).unwrap();
    assert!((r.u_mm[10] - 1.0).abs() < 1e-12);
    assert!((r.k[10] - active(1.0)).abs() < 1e-9, "{}", r.k[10]);
    // a K column needs no norm; names in brackets; overrides
    let t2 = "disp [mm],K [-]\n0,0.5\n1,0.3\n2,0.25\n";
    let r2 = parse_wall_recording(t2, "w2.csv", None, &[]).unwrap();
    assert_eq!(r2.k, vec![0.5, 0.3, 0.25]);
    let t3 = "x_mm,Kh\n0,0.5\n1,0.3\n2,0.25\n";
    let r3 = parse_wall_recording(t3, "w3.csv", None, &["wall_displacement=x_mm".into(), "k=Kh".into()]).unwrap();
    assert_eq!(r3.u_mm, vec![0.0, 1.0, 2.0]);
    // errors name the column
    let e =
        parse_wall_recording("wall_displacement_ft,k\n0,1\n1,1\n2,1\n", "a.csv", None, &[]).unwrap_err().to_string();
    assert!(e.contains("wall_displacement_ft") && e.contains("ft"), "{e}");
    let e = parse_wall_recording("wall_displacement_mm,wall_force_N\n0,1\n1,1\n2,1\n", "b.csv", None, &[]).unwrap_err();
    assert!(e.to_string().contains("wall_force_N"), "{e}");
    let e = parse_wall_recording("wall_displacement_mm,wall_force_lbf\n0,1\n1,1\n2,1\n", "c.csv", Some(&norm), &[])
        .unwrap_err()
        .to_string();
    assert!(e.contains("wall_force_lbf") && e.contains("N, kN, MN"), "{e}");
    let e = parse_wall_recording("wall_displacement_mm,pressure\n0,1\n1,1\n2,1\n", "d.csv", None, &[]).unwrap_err();
    assert!(e.to_string().contains("wall_force or k"), "{e}");
    let e = parse_wall_recording("wall_displacement_mm,k\n0,1\n1,x\n2,1\n", "e.csv", None, &[]).unwrap_err();
    assert!(e.to_string().contains("line 3") && e.to_string().contains("`k`"), "{e}");
}

#[test]
fn wall_features_of_analytic_curves() {
    let u: Vec<f64> = (0..=300).map(|i| i as f64 * 0.01).collect();
    let k: Vec<f64> = u.iter().map(|&x| active(x)).collect();
    let f = wall_features(&u, &k, &[]);
    assert!(f.active);
    let [k0, mob, plateau, peak, residual, ratio] = f.values;
    assert!(ratio.is_nan(), "no vertical force recorded: no wall friction ratio");
    assert!((k0 - 0.5).abs() < 0.02, "k0 {k0}");
    assert!((plateau - active(3.0)).abs() < 1e-3, "plateau {plateau}");
    assert!(peak.is_nan());
    assert!((residual - 0.2).abs() < 0.01, "residual {residual}");
    // 90 % of the way from K0 to the plateau: u ≈ u0·ln(10·(1 − e^-6)/(1 − 10 e^-6)) ≈ 1.15 mm
    assert!((mob - 0.5 * 10f64.ln()).abs() < 0.05, "mobilisation {mob}");
    // passive branch: negative displacements, peak then softening
    let up: Vec<f64> = u.iter().map(|x| -x).collect();
    let kp: Vec<f64> = up.iter().map(|&x| passive(x)).collect();
    let g = wall_features(&up, &kp, &[]);
    assert!(!g.active);
    let kmax = kp.iter().cloned().fold(f64::MIN, f64::max);
    assert!((g.values[3] - kmax).abs() < 0.01 * kmax, "peak {} vs {kmax}", g.values[3]);
    assert!(g.values[2].is_nan() && g.values[4] < g.values[3]);
    assert!(g.values[1] > 0.5 && g.values[1] < 2.0, "mobilisation {}", g.values[1]);
}

/// A two-axis load cell's vertical force is read (as a force with the norm, or as `k_v`), and the
/// wall friction ratio is |Σ F_v| / Σ F_h over the moving records: the at-rest record left out,
/// the sign of F_v immaterial; without the column the ratio is NaN.
#[test]
fn the_vertical_wall_force_gives_the_mobilised_wall_friction() {
    let norm = WallNorm { unit_weight_n_per_m3: 2.0, height_m: 1.0, thickness_m: 1.0 };
    // K = F here (2F/(γH²t) with γH²t = 2); F_v = -0.25 F_h while moving, 0.9 F_h at rest
    let mut text = String::from("wall_displacement_mm,wall_force_N,wall_vertical_force_N\n0,1.0,0.9\n");
    for i in 1..=30 {
        let f = 1.0 - 0.01 * i as f64;
        text.push_str(&format!("{},{f},{}\n", 0.1 * i as f64, -0.25 * f));
    }
    let r = parse_wall_recording(&text, "w.csv", Some(&norm), &[]).unwrap();
    assert_eq!(r.kv.len(), r.k.len());
    assert!((r.kv[1] + 0.25 * r.k[1]).abs() < 1e-12, "k_v in K's normalisation");
    let ratio = wall_features(&r.u_mm, &r.k, &r.kv).values[5];
    assert!((ratio - 0.25).abs() < 1e-12, "ratio {ratio}");
    assert!((friction_ratio(&r.u_mm, &r.k, &r.kv) - 0.25).abs() < 1e-12);
    // as k_v, under another name mapped by an override, the same ratio
    let kv_text = text.replace("wall_force_N,wall_vertical_force_N", "k,tauw");
    let r2 = parse_wall_recording(&kv_text, "w2.csv", None, &["k_v=tauw".into()]).unwrap();
    assert!((wall_features(&r2.u_mm, &r2.k, &r2.kv).values[5] - 0.25).abs() < 1e-12);
    // a force column without the norm is refused, naming the column
    let e = parse_wall_recording(&text.replace("wall_force_N", "k"), "w3.csv", None, &[]).unwrap_err().to_string();
    assert!(e.contains("wall_vertical_force_N"), "{e}");
    // no column: no ratio
    let plain = parse_wall_recording("wall_displacement_mm,k\n0,1\n1,0.9\n2,0.8\n", "w4.csv", None, &[]).unwrap();
    assert!(plain.kv.is_empty() && wall_features(&plain.u_mm, &plain.k, &plain.kv).values[5].is_nan());
}
