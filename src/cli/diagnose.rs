//! `rodbox diagnose` and `rodbox prove`.

use super::common::{prepare_out, progress_control};
use anyhow::{Context, Result};
use rodbox_scenarios::ScenarioSpec;
use std::path::{Path, PathBuf};

/// Arguments of `rodbox diagnose`.
#[derive(clap::Args)]
pub struct DiagnoseArgs {
    /// The test the recordings come from (a direct_shear or retaining_wall scenario file).
    #[arg(long)]
    scenario: PathBuf,
    /// Recording CSV (one per normal stress; `sigma_<Pa>.csv` names give the stress).
    #[arg(long, required = true)]
    recording: Vec<PathBuf>,
    /// Packing CSV per recording (e.g. settled positions), in the same order.
    #[arg(long)]
    packing: Vec<PathBuf>,
    /// Normal stress (kPa) when the file name does not give it.
    #[arg(long, allow_hyphen_values = true)]
    normal_stress_kpa: Option<f64>,
    /// Column mapping `quantity=HEADER` (direct shear: shear_displacement, shear_stress,
    /// vertical_displacement; wall: wall_displacement, wall_force, k).
    #[arg(long)]
    column: Vec<String>,
    /// Also calibrate kn and ks (one common scale, ratio kept) with μ in the base calibration
    /// (off by default: see docs/diagnosis.md, "Base calibration").
    #[arg(long)]
    fit_stiffness: bool,
    /// Wall test: the branch of each --recording, in order (active|passive; none: inferred).
    #[arg(long)]
    branch: Vec<rodbox_diagnose::WallBranch>,
    /// The recordings were made by another code (or a rig model other than rodbox's): add the
    /// per-feature model-form sd calibrated on other codes' null recordings (direct shear; see
    /// docs/diagnosis.md, "Model-form spread").
    #[arg(long)]
    other_code: bool,
    /// Averaging window of every record (mm of displacement; default: each record's spacing).
    #[arg(long)]
    window_mm: Option<f64>,
    /// Output folder.
    #[arg(long, default_value = "results/diagnosis")]
    out: PathBuf,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

/// Runs `rodbox diagnose`.
pub fn diagnose(a: DiagnoseArgs) -> Result<()> {
    if let Some(s) = a.normal_stress_kpa {
        rodbox_core::check_positive("--normal-stress-kpa", s, "kPa")?;
    }
    if let Some(w) = a.window_mm {
        rodbox_core::check_positive("--window-mm", w, "mm")?;
    }
    for p in a.recording.iter().chain(&a.packing) {
        anyhow::ensure!(p.is_file(), "{}: no such file (given as --recording or --packing)", p.display());
    }
    match rodbox::input::read_scenario(&a.scenario)? {
        ScenarioSpec::DirectShear(ds) => {
            prepare_out(&a.out)?;
            direct_shear(ds, a)
        }
        ScenarioSpec::RetainingWall(ws) => {
            anyhow::ensure!(
                a.packing.is_empty() && a.normal_stress_kpa.is_none() && !a.fit_stiffness && !a.other_code,
                "--packing, --normal-stress-kpa, --fit-stiffness and --other-code apply to direct shear recordings, not to the wall test"
            );
            prepare_out(&a.out)?;
            wall(ws, a)
        }
        // The diagnosis knows the two tests the paper records; any other scenario is refused by name.
        other => anyhow::bail!(
            "{}: diagnose needs a direct_shear or retaining_wall scenario (not {})",
            a.scenario.display(),
            other.name()
        ),
    }
}

fn direct_shear(ds: rodbox_scenarios::direct_shear::DirectShearSpec, a: DiagnoseArgs) -> Result<()> {
    anyhow::ensure!(
        a.packing.is_empty() || a.packing.len() == a.recording.len(),
        "give one --packing per --recording ({} packings for {} recordings)",
        a.packing.len(),
        a.recording.len()
    );
    let cfg = rodbox_diagnose::DiagnoseConfig {
        scenario: ds,
        stiffness_evals: if a.fit_stiffness { 16 } else { 0 },
        window_mm: a.window_mm,
        model_form: if a.other_code { rodbox_diagnose::model_form::MODEL_FORM } else { [0.0; rodbox_diagnose::NF] },
        ..Default::default()
    };
    let packs: Vec<Option<PathBuf>> =
        if a.packing.is_empty() { vec![None; a.recording.len()] } else { a.packing.into_iter().map(Some).collect() };
    let (ctl, pb) = progress_control(a.quiet, "diagnose");
    let inputs = rodbox::input::read_diagnosis_cases(&a.recording, &packs, a.normal_stress_kpa, &a.column)?;
    let d = rodbox_diagnose::diagnose(&cfg, &inputs, &ctl)?;
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    rodbox::output::write_diagnosis(&a.out, &d, &d.report())?;
    println!(
        "{}missing physics: {}; wrote {}",
        super::common::partial_mark(ctl.cancelled()),
        d.missing_physics,
        a.out.join("diagnosis.md").display()
    );
    Ok(())
}

fn wall(ws: rodbox_scenarios::wall::WallTestSpec, a: DiagnoseArgs) -> Result<()> {
    let cfg = rodbox_diagnose::WallDiagnoseConfig {
        scenario: ws,
        branches: a.branch.clone(),
        window_mm: a.window_mm,
        ..Default::default()
    };
    let (ctl, pb) = progress_control(a.quiet, "diagnose wall");
    // a force column needs K = 2F/(γ·H²·t): γ and H of the scenario's settled backfill
    let mut norm = None;
    let mut recs = Vec::new();
    for p in &a.recording {
        let text = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
        let name = p.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let r = match rodbox_diagnose::parse_wall_recording(&text, &name, norm.as_ref(), &a.column) {
            Ok(r) => r,
            // only the missing normalisation is worth a settling run; other errors stand
            Err(rodbox_diagnose::RecordingError::NeedsNorm { .. }) if norm.is_none() => {
                norm = Some(rodbox_diagnose::scenario_norm(&cfg.scenario, cfg.seed, &ctl)?);
                rodbox_diagnose::parse_wall_recording(&text, &name, norm.as_ref(), &a.column)?
            }
            Err(e) => return Err(e.into()),
        };
        recs.push(r);
    }
    let d = rodbox_diagnose::diagnose_wall(&cfg, &recs, &ctl)?;
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    rodbox::output::write_diagnosis(&a.out, &d, &d.report())?;
    println!(
        "{}wall test: {} of {} regions beyond |z| 2 over {} recording(s), {} rig note(s); missing physics: {}; wrote {}",
        super::common::partial_mark(ctl.cancelled()),
        d.mismatch.len(),
        d.residuals.len(),
        d.recordings.len(),
        d.rig_notes.len(),
        d.missing_physics,
        a.out.join("diagnosis.md").display()
    );
    Ok(())
}

/// Arguments of `rodbox prove`.
#[derive(clap::Args)]
pub struct ProveArgs {
    /// Reduced proof (2 normal stresses, 2 mm, 3 cases; with `--foreign`: 2 stresses, 3 mm, case 1, a null,
    /// unless `--case` names others).
    #[arg(long)]
    pub(super) quick: bool,
    /// Output folder.
    #[arg(long, default_value = "results/prove")]
    pub(super) out: PathBuf,
    /// Diagnose only this case of the proof (from 1; repeatable); the others are still generated,
    /// so its draws and noise are the whole proof's.
    #[arg(long = "case")]
    pub(super) cases: Vec<usize>,
    /// No progress bar.
    #[arg(long)]
    pub(super) quiet: bool,
    /// Prove on recordings made by another code instead of rodbox's own (`lammps`: generated by
    /// `lmp` from benches/peer/foreign/direct-shear.in, 12 cases; `yade`: by `yade` from
    /// benches/peer/yade/direct-shear.py, 6 cases of its own draws, nulls and wall friction;
    /// skipped with the reason when the code is absent).
    #[arg(long, value_enum)]
    pub(super) foreign: Option<super::foreign::Peer>,
    /// With `--foreign lammps|yade`: the retaining-wall test (LAMMPS `benches/peer/foreign/wall.in`
    /// or YADE `benches/peer/yade/wall.py`, both branches per case; `--quick`: case 1, a null, at 1 mm
    /// active and 2 mm passive) instead of direct shear.
    #[arg(long)]
    pub(super) wall: bool,
    /// The LAMMPS executable of `--foreign lammps`.
    #[arg(long, default_value = "lmp")]
    pub(super) lmp: PathBuf,
    /// The YADE executable of `--foreign yade`.
    #[arg(long, default_value = "yade")]
    pub(super) yade: PathBuf,
}

/// Runs `rodbox prove`.
pub fn prove(a: ProveArgs) -> Result<()> {
    if let Some(peer) = a.foreign {
        return if a.wall {
            super::foreign::prove_foreign_wall(a, peer)
        } else {
            super::foreign::prove_foreign(a, peer)
        };
    }
    anyhow::ensure!(!a.wall, "--wall needs --foreign lammps or --foreign yade (the own-data proof is on direct shear)");
    let mut cfg = if a.quick { rodbox_diagnose::ProveConfig::quick() } else { rodbox_diagnose::ProveConfig::default() };
    cfg.only_cases = a.cases;
    run_proof(&a.out, a.quiet, "prove", |ctl| rodbox_diagnose::prove(&cfg, ctl), |d| d.report())
}

/// Prepares `out`, runs a proof under a progress bar (none when `quiet`), writes it
/// ([`write_proof`], each case's files by `report`) and prints its table.
pub(super) fn run_proof<D: serde::Serialize>(
    out: &Path,
    quiet: bool,
    label: &str,
    run: impl FnOnce(&rodbox_scenarios::Control) -> Result<rodbox_diagnose::ProveReport<D>, rodbox_diagnose::DiagnoseError>,
    report: impl Fn(&D) -> Vec<rodbox_scenarios::ReportFile>,
) -> Result<()> {
    prepare_out(out)?;
    let (ctl, pb) = progress_control(quiet, label);
    let rep = run(&ctl)?;
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    write_proof(out, &rep, report)?;
    println!("{}{}", super::common::partial_mark(ctl.cancelled()), rep.to_markdown());
    Ok(())
}

/// Writes `prove.md`, `prove.json` and each case's diagnosis (its JSON and report files) under `out`.
fn write_proof<D: serde::Serialize>(
    out: &Path,
    rep: &rodbox_diagnose::ProveReport<D>,
    report: impl Fn(&D) -> Vec<rodbox_scenarios::ReportFile>,
) -> Result<()> {
    rodbox::output::write_atomic(&out.join("prove.md"), &rep.to_markdown())?;
    rodbox::output::write_atomic(&out.join("prove.json"), &serde_json::to_string_pretty(rep)?)?;
    // each blind diagnosis in full (diagnosis.json/.md and the overlays), to see why a case failed
    for (c, d) in rep.cases.iter().zip(&rep.diagnoses) {
        rodbox::output::write_diagnosis(&out.join(format!("case_{}", c.case)), d, &report(d))?;
    }
    Ok(())
}
