//! Wall recordings as another code or a lab writes them: both branches given as positive
//! magnitudes, sparse records (one every 52 µm, each the mean over its interval), an at-rest
//! record first. The diagnosis must simulate each on its own branch (read from K's shape when the
//! displacement carries no sign) and compare K0 as the at-rest state on both sides: the
//! simulator's own recording of that kind must give K0 within its sd.
//!
//! The rig is the small hexagonal wall of `wall_diagnose.rs` (30 × 8 rods, the realisations
//! 100 samples), active to dH/H = 0.01 and passive to 0.02; the recording is made on jitter seed
//! 1000 with 400 samples per branch and resampled to 52 µm by averaging the samples in each
//! interval, 1 % Gaussian noise on K.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use rodbox_diagnose::wall_diagnose::{diagnose_wall, infer_branch, WallBranch, WallDiagnoseConfig, WallDiagnosis};
use rodbox_diagnose::wall_recording::{parse_wall_recording, WallRecording};
use rodbox_scenarios::wall::{self, BackfillPacking, WallMode, WallTestSpec};
use rodbox_scenarios::Control;
use std::sync::OnceLock;

fn small_wall() -> WallTestSpec {
    let mut s = WallTestSpec::default();
    s.columns = 30;
    s.layers = 8;
    s.packing = BackfillPacking::Hexagonal;
    s.samples = 100;
    s.active_max_ratio = 0.01;
    s.passive_max_ratio = 0.02;
    s
}

/// Record spacing of the sparse recordings (mm), as in the pair.
const SPACING_MM: f64 = 0.052;

struct Fixture {
    active: WallRecording,
    passive: WallRecording,
    diagnosis: WallDiagnosis,
}

/// A K recording of one branch as a magnitude |u|: the at-rest K first, then one record every
/// 52 µm, each the mean of the dense samples in (u − 52 µm, u], with 1 % noise on K.
fn sparse(name: &str, u_mm: &[f64], k: &[f64], k0: f64, seed: u64) -> WallRecording {
    let mut rng = Pcg64::seed_from_u64(seed);
    let mut gauss = || {
        let (a, b): (f64, f64) = (rng.gen::<f64>().max(1e-300), rng.gen());
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    };
    let mut text = format!("# {name}: displacement as a magnitude for both branches\nwall_displacement_mm,k\n");
    text += &format!("0,{:.6}\n", k0 * (1.0 + 0.01 * gauss()));
    let umax = u_mm.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let mut j = 1;
    while j as f64 * SPACING_MM <= umax {
        let (lo, hi) = ((j - 1) as f64 * SPACING_MM, j as f64 * SPACING_MM);
        let sel: Vec<f64> =
            u_mm.iter().zip(k).filter(|(u, _)| u.abs() > lo && u.abs() <= hi).map(|(_, &v)| v).collect();
        let m = sel.iter().sum::<f64>() / sel.len() as f64;
        text += &format!("{hi:.4},{:.6}\n", m * (1.0 + 0.01 * gauss()));
        j += 1;
    }
    parse_wall_recording(&text, name, None, &[]).expect("read back")
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let t0 = std::time::Instant::now();
        let mut spec = small_wall();
        spec.mode = WallMode::Both;
        spec.samples = 400;
        spec.initial_jitter_m = 1e-4 * spec.diameter;
        spec.jitter_seed = 1000;
        let r = wall::run(&spec, &Control::default()).expect("recording run");
        let branch = |dir: &str| {
            let b = r.branches.iter().find(|b| b.direction == dir).expect("branch");
            let u: Vec<f64> =
                b.curve.column("displacement_ratio").unwrap().iter().map(|x| x * r.height_m * 1e3).collect();
            (u, b.curve.column("k_h").unwrap())
        };
        let (ua, ka) = branch("active");
        let (up, kp) = branch("passive");
        let active = sparse("active.csv", &ua, &ka, r.k0, 1);
        let passive = sparse("passive.csv", &up, &kp, r.k0, 2);
        let cfg = WallDiagnoseConfig { scenario: small_wall(), candidates: vec![], ..Default::default() };
        let diagnosis =
            diagnose_wall(&cfg, &[active.clone(), passive.clone()], &Control::default()).expect("diagnosis");
        eprintln!("{:.1} s\n{}", t0.elapsed().as_secs_f64(), diagnosis.to_markdown());
        Fixture { active, passive, diagnosis }
    })
}

#[test]
fn passive_magnitudes_are_diagnosed_passive() {
    let f = fixture();
    assert!(f.passive.u_mm.iter().all(|&u| u >= 0.0), "the fixture writes magnitudes");
    let (a, how) = infer_branch(&f.passive.u_mm, &f.passive.k).expect("readable");
    assert!(!a, "passive magnitudes read as active: {how}");
    assert!(how.contains("K's shape"), "{how}");
    let (a, how) = infer_branch(&f.active.u_mm, &f.active.k).expect("readable");
    assert!(a, "active magnitudes read as passive: {how}");
    for (rec, mode) in [(&f.active, "active"), (&f.passive, "passive")] {
        let rows: Vec<_> = f.diagnosis.residuals.iter().filter(|w| w.curve == rec.name).collect();
        assert!(!rows.is_empty() && rows.iter().all(|w| w.mode == mode), "{} simulated as {:?}", rec.name, rows);
    }
    // a declared branch wins over the reading, and a wrong count is refused naming the field
    let cfg = WallDiagnoseConfig {
        scenario: small_wall(),
        candidates: vec![],
        branches: vec![WallBranch::Active],
        ..Default::default()
    };
    let e = diagnose_wall(&cfg, &[f.active.clone(), f.passive.clone()], &Control::default()).unwrap_err().to_string();
    assert!(e.contains("branches") && e.contains("1 given for 2"), "{e}");
    // K that neither falls nor rises beyond its noise cannot be read: refused, asking for --branch
    let u: Vec<f64> = (0..40).map(|i| i as f64 * 0.05).collect();
    let k: Vec<f64> = (0..40).map(|i| 0.5 + 0.01 * (0.3 * i as f64).sin()).collect();
    let e = infer_branch(&u, &k).unwrap_err();
    assert!(e.contains("--branch") && e.contains("wall_displacement"), "{e}");
}

#[test]
fn sparse_own_recording_gives_k0_within_its_sd() {
    let f = fixture();
    for rec in [&f.active, &f.passive] {
        let row = f.diagnosis.residuals.iter().find(|w| w.curve == rec.name && w.region == "k0").expect("k0 row");
        assert!(
            row.z.abs() <= 1.0,
            "{}: K0 recording {} simulation {} ± {} (z {})",
            rec.name,
            row.recording,
            row.simulation,
            row.sd,
            row.z
        );
        // the at-rest record itself, not a window of moved records
        assert!((row.recording - rec.k[0]).abs() < 1e-12, "{row:?}");
        // what a window of |u| <= 2 % of the largest |u| holds of the dense realisations (the rule
        // the issue measured 0.31 against 0.84 with): moved samples, not the at-rest state
        let set = f.diagnosis.curves.iter().find(|c| c.name == rec.name).expect("curves");
        let umax = rec.u_mm.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let old: Vec<f64> = set
            .realisations
            .iter()
            .map(|c| {
                let v: Vec<f64> =
                    c.u_mm.iter().zip(&c.k).skip(1).filter(|(u, _)| u.abs() <= 0.02 * umax).map(|(_, &k)| k).collect();
                if v.is_empty() {
                    c.k[1]
                } else {
                    v.iter().sum::<f64>() / v.len() as f64
                }
            })
            .collect();
        let old_mean = old.iter().sum::<f64>() / old.len() as f64;
        eprintln!(
            "{}: K0 {:.4} (z {:+.2}); the 2 % window of the dense realisations {old_mean:.4}",
            rec.name, row.recording, row.z
        );
        assert!(
            (old_mean - row.recording).abs() > 3.0 * row.sd,
            "the window rule should miss here: {old_mean} vs {row:?}"
        );
    }
}
