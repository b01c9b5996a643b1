//! `rodbox paper --quick` end to end: every figure (SVG + PNG) and table is written, and every
//! verdict in paper.json follows from the numbers beside it, recomputed here with an independent
//! least-squares fit and Student's t (not the library's code). When `lmp` is installed (CI
//! installs it), the LAMMPS run of the LAMMPS-style rig is beside rodbox's and their peaks agree
//! within 1 %.

use serde_json::Value;
use std::path::Path;
use std::process::Command;

const FIGURES: [&str; 7] = [
    "fig3_direct_shear",
    "fig5_kh_curves",
    "fig6_friction",
    "fig7_stiffness",
    "fig8_diameter",
    "wedge_active",
    "wedge_passive",
];

/// Two-sided 95 % Student t quantile (tables to 30 degrees of freedom, then the normal limit
/// with its first correction).
fn t975(dof: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145, 2.131,
        2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042,
    ];
    if dof == 0 {
        f64::INFINITY
    } else if dof <= 30 {
        T[dof - 1]
    } else {
        1.960 + 2.4 / dof as f64
    }
}

/// Ordinary least squares: (slope, intercept, 95 % half-width of the slope).
fn ols(x: &[f64], y: &[f64]) -> (f64, f64, f64) {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxx: f64 = x.iter().map(|v| (v - mx).powi(2)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let slope = sxy / sxx;
    let icpt = my - slope * mx;
    let sse: f64 = x.iter().zip(y).map(|(a, b)| (b - icpt - slope * a).powi(2)).sum();
    let dof = x.len().saturating_sub(2);
    let se = if dof > 0 { (sse / dof as f64 / sxx).sqrt() } else { f64::INFINITY };
    (slope, icpt, t975(dof) * se)
}

/// Mean and 95 % half-width.
fn mean_ci(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    if v.len() < 2 {
        return (m, 0.0);
    }
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, t975(v.len() - 1) * (var / n).sqrt())
}

fn read_json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))).unwrap()
}

fn runs<'a>(study: &'a Value, packing: &'a str) -> impl Iterator<Item = &'a Value> + 'a {
    study["rows"].as_array().unwrap().iter().filter(move |r| r["kind"] == "run" && r["packing"] == packing)
}

/// The verdict of one trend: the slope's sign when its interval excludes zero.
fn trend_verdict(study: &Value, key: &str, log_x: bool, expect_up: bool) -> &'static str {
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for r in runs(study, "random") {
        if let Some(k) = r[key].as_f64() {
            let v = r["value"].as_f64().unwrap();
            x.push(if log_x { v.log10() } else { v });
            y.push(k);
        }
    }
    let (slope, _, half) = ols(&x, &y);
    if slope.abs() <= half {
        "inconclusive"
    } else if (slope > 0.0) == expect_up {
        "reproduced"
    } else {
        "not_reproduced"
    }
}

fn all(parts: &[&'static str]) -> &'static str {
    if parts.contains(&"not_reproduced") {
        "not_reproduced"
    } else if parts.iter().all(|p| *p == "reproduced") {
        "reproduced"
    } else {
        "inconclusive"
    }
}

/// Closeness to Coulomb: the interval of the relative difference inside ±25 %.
fn close(study: &Value, key: &str, coulomb: &str) -> &'static str {
    let rel: Vec<f64> = runs(study, "random")
        .filter_map(|r| Some((r[key].as_f64()? - r[coulomb].as_f64()?) / r[coulomb].as_f64()?))
        .collect();
    let (m, h) = mean_ci(&rel);
    if m - h >= -0.25 && m + h <= 0.25 {
        "reproduced"
    } else if m + h < -0.25 || m - h > 0.25 {
        "not_reproduced"
    } else {
        "inconclusive"
    }
}

fn check_files(dir: &Path) {
    for stem in FIGURES {
        let svg = std::fs::read_to_string(dir.join(format!("{stem}.svg"))).unwrap();
        assert!(svg.contains("<svg") && svg.trim_end().ends_with("</svg>"), "{stem}.svg is not an SVG document");
        let marks: usize = ["<polyline", "<path", "<circle"].iter().map(|m| svg.matches(m).count()).sum();
        assert!(marks > 0, "{stem}.svg draws no data");
        let png = std::fs::read(dir.join(format!("{stem}.png"))).unwrap();
        assert!(png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() > 10_000, "{stem}.png is not a drawn PNG");
    }
    let md = std::fs::read_to_string(dir.join("paper.md")).unwrap();
    for s in
        ["## The five conclusions", "## Fig. 3", "## Fig. 5", "## Fig. 6", "## Fig. 7", "## Fig. 8", "## Sensitivity"]
    {
        assert!(md.contains(s), "paper.md lacks {s}");
    }
    for n in 1..=5 {
        assert!(md.contains(&format!("\n| {n} | ")), "paper.md's conclusion table lacks row {n}");
    }
    for stem in FIGURES {
        assert!(md.contains(&format!("({stem}.svg)")), "paper.md does not show {stem}");
    }
}

fn check_shear(p: &Value) {
    let shear = p["shear"].as_array().unwrap();
    let rig = shear.iter().find(|s| s["name"] == "paper-rig").expect("the paper rig ran");
    let peaks = rig["peaks"].as_array().unwrap();
    let x: Vec<f64> = peaks.iter().map(|k| k["normal_stress_kpa"].as_f64().unwrap()).collect();
    let y: Vec<f64> = peaks.iter().map(|k| k["peak_kpa"].as_f64().unwrap()).collect();
    let (slope, icpt, _) = ols(&x, &y);
    let phi = slope.atan().to_degrees();
    assert!((phi - rig["phi_free_deg"].as_f64().unwrap()).abs() < 1e-6, "free-fit φ does not follow from the peaks");
    assert!((icpt - rig["c_free_kpa"].as_f64().unwrap()).abs() < 1e-6, "free-fit c does not follow from the peaks");
    let expect = if (phi - 45.9).abs() <= 2.0 && icpt.abs() <= 5.0 { "reproduced" } else { "not_reproduced" };
    assert_eq!(p["shear_verdict"]["verdict"], expect, "eq. (4) verdict");
    let lammps = Command::new("lmp").arg("-h").output().is_ok_and(|o| o.status.success());
    let l_rig = shear.iter().find(|s| s["name"] == "lammps-rig").expect("the LAMMPS rig ran");
    for k in l_rig["peaks"].as_array().unwrap() {
        match k["lammps_peak_kpa"].as_f64() {
            Some(l) => {
                let d = 100.0 * (k["peak_kpa"].as_f64().unwrap() - l) / l;
                assert!((d - k["lammps_difference_pct"].as_f64().unwrap()).abs() < 1e-9);
                assert!(d.abs() < 1.0, "rodbox and LAMMPS peaks differ by {d:.2} % at {k}");
            }
            None => assert!(!lammps, "lmp is installed but the LAMMPS rig has no LAMMPS peak"),
        }
    }
}

fn check_conclusions(dir: &Path, p: &Value) {
    let study = |n: &str| read_json(&dir.join(n).join("study.json"));
    let c = p["conclusions"].as_array().unwrap();
    assert_eq!(c.len(), 5);
    let (fr, st, di, pk) = (study("friction"), study("stiffness"), study("diameter"), study("packing"));
    let expect = [
        all(&[trend_verdict(&fr, "ka", false, false), trend_verdict(&fr, "kp_peak", false, true)]),
        all(&[trend_verdict(&st, "ka", true, false), trend_verdict(&st, "kp_peak", true, true)]),
        all(&[trend_verdict(&di, "ka", false, true), trend_verdict(&di, "kp_peak", false, false)]),
    ];
    for (i, e) in expect.iter().enumerate() {
        assert_eq!(c[i]["verdict"], *e, "conclusion {}: {}", i + 1, c[i]);
    }
    // (3): the lattice's passive peak above the random packing's 95 % interval
    let rnd: Vec<f64> = runs(&pk, "random").filter_map(|r| r["kp_peak"].as_f64()).collect();
    let (m, h) = mean_ci(&rnd);
    let ord = runs(&pk, "ordered").find_map(|r| r["kp_peak"].as_f64()).unwrap();
    let four = if ord > m + h {
        "reproduced"
    } else if ord < m - h {
        "not_reproduced"
    } else {
        "inconclusive"
    };
    assert_eq!(c[3]["verdict"], four, "conclusion 4: {}", c[3]);
    // Coulomb: random K_p (large displacement) and K_a close to it, the lattice's K_p above it
    let ordered_above =
        runs(&pk, "ordered").find_map(|r| Some(r["kp_peak"].as_f64()? > 1.25 * r["coulomb_kp"].as_f64()?)).unwrap();
    let five = all(&[
        close(&pk, "kp_residual", "coulomb_kp"),
        close(&pk, "ka", "coulomb_ka"),
        if ordered_above { "reproduced" } else { "not_reproduced" },
    ]);
    assert_eq!(c[4]["verdict"], five, "conclusion 5: {}", c[4]);
    if five != "reproduced" {
        assert!(!c[4]["reason"].as_str().unwrap().is_empty(), "a verdict other than reproduced carries its reason");
    }
}

fn check_sensitivity(p: &Value) {
    let rows = p["sensitivity"].as_array().unwrap();
    for protocol in ["paper speed", "PFC damping"] {
        for packing in ["ordered", "random"] {
            assert!(
                rows.iter().any(|r| r["protocol"] == protocol && r["packing"] == packing),
                "no {protocol} row for the {packing} packing"
            );
        }
    }
    for r in rows {
        for (k, change) in [("ka", "ka_change_pct"), ("kp", "kp_change_pct")] {
            let (Some(b), Some(v)) = (r[k][0].as_f64(), r[k][1].as_f64()) else { continue };
            if let Some(c) = r[change].as_f64() {
                assert!((c - 100.0 * (v - b) / b).abs() < 1e-9, "{change} of {r}");
            }
        }
        assert!(r["max_inertial_number"].as_f64().unwrap() > 0.0);
    }
    let speed = rows.iter().find(|r| r["protocol"] == "paper speed").unwrap();
    let s = &speed["speeds_mm_per_s"];
    assert!(s[1][0].as_f64().unwrap() < s[0][0].as_f64().unwrap(), "the paper-speed variant moves the wall slower");
    let damp = rows.iter().find(|r| r["protocol"] == "PFC damping").unwrap();
    assert_eq!(damp["loading_local_damping"][1].as_f64(), Some(0.7));
}

/// The failure surfaces: a pictured backfill per branch, and an inclination only where the
/// crossings make a planar band (four or more, R² ≥ 0.6), equal to the angle of their line fit.
fn check_wedges(dir: &Path, p: &Value) {
    let w = p["wedges"].as_array().unwrap();
    assert_eq!(w.len(), 2, "one wedge per branch");
    for b in w {
        let dirn = b["direction"].as_str().unwrap();
        let svg = std::fs::read_to_string(dir.join(format!("wedge_{dirn}.svg"))).unwrap();
        assert!(svg.matches("<circle").count() > 50, "wedge_{dirn}.svg draws no rods");
        let phi: f64 = 45.9;
        let coulomb = if dirn == "active" { 45.0 + phi / 2.0 } else { 45.0 - phi / 2.0 };
        assert!((b["coulomb_deg"].as_f64().unwrap() - coulomb).abs() < 1e-9);
        let c: Vec<(f64, f64)> = b["crossings"]
            .as_array()
            .unwrap()
            .iter()
            .map(|q| (q[0].as_f64().unwrap(), q[1].as_f64().unwrap()))
            .collect();
        match b["inclination_deg"].as_f64() {
            Some(t) => {
                assert!(c.len() >= 4 && b["r2"].as_f64().unwrap() >= 0.6, "{b}");
                let (x, y): (Vec<f64>, Vec<f64>) = c.iter().copied().unzip();
                let (slope, _, _) = ols(&x, &y);
                assert!((slope.atan().to_degrees() - t).abs() < 1e-6, "inclination does not follow from the crossings");
            }
            None => {
                let planar = c.len() >= 4 && b["r2"].as_f64().is_some_and(|r| r >= 0.6) && {
                    let (x, y): (Vec<f64>, Vec<f64>) = c.iter().copied().unzip();
                    ols(&x, &y).0 > 0.0
                };
                assert!(!planar, "a planar band was not reported: {b}");
            }
        }
    }
}

#[test]
fn paper_quick_writes_every_figure_and_its_verdicts_follow_from_the_numbers() {
    let dir = std::env::temp_dir().join(format!("rodbox-paper-quick-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let st = Command::new(env!("CARGO_BIN_EXE_rodbox"))
        .args(["paper", "--quick", "--quiet", "--out", dir.to_str().unwrap()])
        .status()
        .unwrap();
    assert!(st.success(), "rodbox paper --quick failed");
    check_files(&dir);
    let p = read_json(&dir.join("paper.json"));
    assert_eq!(p["complete"], true);
    check_shear(&p);
    check_conclusions(&dir, &p);
    check_sensitivity(&p);
    check_wedges(&dir, &p);
    let _ = std::fs::remove_dir_all(&dir);
}
