//! Candidate fits on wall recordings made by the simulator itself: a backfill behind a wall with a
//! concealed wall friction (μ_wall = 0.25; the scenario's wall is smooth) recorded on both
//! branches on another packing realisation (jitter seed 1000 against the diagnosis's 1–3) with
//! 1 % noise on the force must be diagnosed `wall_friction`, the truth inside the reported interval
//! and the held-out passive branch improved; the same rig with nothing hidden must give `none`.
//!
//! The rig is the small hexagonal wall of `wall_diagnose.rs` (30 × 8 rods, 100 samples): active to
//! dH/H = 0.006, passive to 0.03. A wall friction of 0.25 lowers the active plateau by ≈ 10 % and
//! the passive peak by ≈ 40 % there (probe `wall_probe` with `WF`), against a realisation scatter
//! of ≈ 1 %: a test the fit can fail (naming cohesion, or `none`) but should not.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use rodbox_diagnose::wall_diagnose::{diagnose_wall, WallDiagnoseConfig};
use rodbox_diagnose::wall_fit::wall_spec_with;
use rodbox_diagnose::wall_recording::{parse_wall_recording, WallNorm, WallRecording};
use rodbox_diagnose::{Candidate, Params};
use rodbox_scenarios::wall::{self, BackfillPacking, WallMode, WallTestSpec};
use rodbox_scenarios::Control;

fn small_wall() -> WallTestSpec {
    let mut s = WallTestSpec::default();
    s.columns = 30;
    s.layers = 8;
    s.packing = BackfillPacking::Hexagonal;
    s.samples = 100;
    s.active_max_ratio = 0.006;
    s.passive_max_ratio = 0.03;
    s
}

/// One recording of `mode` with wall friction `mu_wall` on jitter seed 1000, 1 % noise on the
/// wall force, read back through the reader with the run's own γ, H, t.
fn record(mode: WallMode, mu_wall: f64, noise_seed: u64) -> WallRecording {
    let mu = small_wall().model.material.contact.mu();
    record_with(mode, &Params::base(mu, mu_wall), noise_seed)
}

/// The same with any hidden parameters `p`.
fn record_with(mode: WallMode, p: &Params, noise_seed: u64) -> WallRecording {
    let mut spec = wall_spec_with(&small_wall(), p).expect("spec");
    spec.mode = mode;
    spec.initial_jitter_m = 1e-4 * spec.diameter;
    spec.jitter_seed = 1000;
    let r = wall::run(&spec, &Control::default()).expect("recording run");
    let b = &r.branches[0];
    let ratio = b.curve.column("displacement_ratio").unwrap();
    let force = b.curve.column("wall_force_n").unwrap();
    let mut rng = Pcg64::seed_from_u64(noise_seed);
    let sign = if mode == WallMode::Active { 1.0 } else { -1.0 };
    let mut text = String::from("wall_displacement_mm,wall_force_N\n");
    for (x, f) in ratio.iter().zip(&force) {
        let (a, c): (f64, f64) = (rng.gen::<f64>().max(1e-300), rng.gen());
        let g = (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * c).cos();
        // the reader's convention: + away from the backfill (active)
        text += &format!("{:.5},{:.6}\n", sign * (x * r.height_m * 1e3).abs(), f + 0.01 * f.abs() * g);
    }
    let norm = WallNorm {
        unit_weight_n_per_m3: r.unit_weight_n_per_m3,
        height_m: r.height_m,
        thickness_m: spec.model.material.thickness,
    };
    let name = format!("{}_{noise_seed}.csv", if mode == WallMode::Active { "active" } else { "passive" });
    parse_wall_recording(&text, &name, Some(&norm), &[]).expect("read back")
}

fn config() -> WallDiagnoseConfig {
    WallDiagnoseConfig {
        scenario: small_wall(),
        candidates: vec![Candidate::WallFriction, Candidate::Cohesion],
        refine_iters: 3,
        ..Default::default()
    }
}

#[test]
fn concealed_wall_friction_is_named_and_validated_on_the_other_branch() {
    let t0 = std::time::Instant::now();
    let recs = [record(WallMode::Active, 0.25, 1), record(WallMode::Passive, 0.25, 2)];
    let d = diagnose_wall(&config(), &recs, &Control::default()).expect("diagnosis");
    eprintln!("{:.1} s\n{}", t0.elapsed().as_secs_f64(), d.to_markdown());
    assert_eq!(d.heldout, vec![recs[1].name.clone()], "the passive branch is held out");
    assert_eq!(d.missing_physics, "wall_friction", "{:?}", d.candidates);
    let c = d.candidates.iter().find(|c| c.accepted).expect("an accepted candidate");
    assert!(c.interval[0] <= 0.25 && 0.25 <= c.interval[1], "truth 0.25 outside {:?} (fit {})", c.interval, c.value);
    let e = d.errors.expect("errors");
    assert!(e.heldout_after < e.heldout_before && e.fitted_after < e.fitted_before, "{e:?}");
    assert!(c.heldout_improvement > 2.0 * c.heldout_se, "{c:?}");
    // the final model's residuals and overlay are reported
    assert!(!d.residuals_after.is_empty() && d.curves.iter().all(|c| c.final_model.is_some()));
    let md = d.to_markdown();
    assert!(md.contains("Residuals by region, final model") && md.contains("wall_friction (mu_wall, -)"), "{md}");
}

#[test]
fn nothing_hidden_gives_none() {
    let t0 = std::time::Instant::now();
    let recs = [record(WallMode::Active, 0.0, 3), record(WallMode::Passive, 0.0, 4)];
    let d = diagnose_wall(&config(), &recs, &Control::default()).expect("diagnosis");
    eprintln!("{:.1} s\n{}", t0.elapsed().as_secs_f64(), d.to_markdown());
    assert_eq!(d.missing_physics, "none", "{:?}", d.candidates);
    assert_eq!(d.candidates.len(), 2);
    assert!(d.candidates.iter().all(|c| !c.accepted));
    // the fit evaluates the base model on the mean of all its realisations here, so its fitted
    // loss is the residual table's Σ z² over the fitted (active) recording
    assert_eq!(d.fit_realisations, d.scatter_seeds);
    let table: f64 = d.residuals.iter().filter(|r| r.mode == "active" && r.z.is_finite()).map(|r| r.z * r.z).sum();
    let e = d.errors.expect("errors");
    assert!((e.fitted_before - table).abs() <= 1e-9 * table.max(1.0), "fit {} vs table {table}", e.fitted_before);
}

#[test]
fn one_branch_only_is_not_diagnosed_and_says_why() {
    // no simulation needed for the refusal beyond the base realisations: a tiny travel
    let mut cfg = config();
    cfg.scatter_seeds = 2;
    let rec = record(WallMode::Active, 0.0, 5);
    let d = diagnose_wall(&cfg, &[rec], &Control::default()).expect("diagnosis");
    assert_eq!(d.missing_physics, "not_diagnosed");
    assert!(d.candidates.is_empty() && d.errors.is_none());
    assert!(
        d.not_modelled.iter().any(|n| n.contains("active branch") && n.contains("passive branch too")),
        "{:?}",
        d.not_modelled
    );
}

/// Probe (not a check; `cargo test --release -p rodbox-diagnose --test wall_fit -- --ignored`):
/// a concealed contact cohesion f0 = 5 N on the same wall, diagnosed with wall friction, cohesion
/// and rolling resistance as candidates.
#[test]
#[ignore = "probe"]
fn concealed_cohesion_probe() {
    let t0 = std::time::Instant::now();
    let mu = small_wall().model.material.contact.mu();
    let p = Params::base(mu, 0.0).with(Candidate::Cohesion, 5.0);
    let recs = [record_with(WallMode::Active, &p, 11), record_with(WallMode::Passive, &p, 12)];
    let mut cfg = config();
    cfg.candidates.push(Candidate::RollingResistance);
    let d = diagnose_wall(&cfg, &recs, &Control::default()).expect("diagnosis");
    println!("{:.1} s\n{}", t0.elapsed().as_secs_f64(), d.to_markdown());
}
