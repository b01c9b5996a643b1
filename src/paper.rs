//! Running `rodbox paper`: every study of the plan through the study runner (so it resumes), the
//! direct shear rigs, LAMMPS beside the LAMMPS rig when `lmp` is installed, and the element test;
//! then paper.json, paper.md and the figures (SVG and PNG).
//!
//! Layout of the output folder: `<study>/` per study (as `rodbox study` writes it),
//! `shear/<rig>/` per direct shear rig (`result.json` plus the scenario's own report),
//! `shear/<rig>/lammps/` for the LAMMPS runs, `biaxial/`, and at the top `paper.json`,
//! `paper.md`, `fig*.svg` / `fig*.png`. A scenario whose `spec.json` matches the plan is not run
//! again.

use crate::output::{write_atomic, write_scenario};
use crate::study_run::{self, read_result};
use anyhow::{Context, Result};
use rodbox_paper::plan::{PaperInputs, PaperPlan, ShearCase};
use rodbox_paper::wedge::{Rods, WedgeInput};
use rodbox_paper::{Paper, PaperData, ShearData, StudyData};
use rodbox_scenarios::biaxial::{BiaxialResult, BiaxialSpec};
use rodbox_scenarios::direct_shear::DirectShearResult;
use rodbox_scenarios::wall::{Branch, WallTestResult};
use rodbox_scenarios::{Outcome, RunControl, Scenario, ScenarioResult, ScenarioSpec};
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Arc, Mutex};

/// The paper's built-in inputs: the study files and the direct shear and biaxial scenarios.
pub fn inputs() -> Result<PaperInputs> {
    let scenario = |name: &str, text: &str| {
        crate::input::scenario_from_text(text, Path::new(name)).with_context(|| format!("built-in scenario {name}"))
    };
    let ScenarioSpec::DirectShear(shear) = scenario("direct-shear.json", include_str!("../studies/direct-shear.json"))?
    else {
        anyhow::bail!("studies/direct-shear.json is not a direct shear scenario");
    };
    let ScenarioSpec::Biaxial(biaxial) = scenario("biaxial.json", include_str!("../studies/biaxial.json"))? else {
        anyhow::bail!("studies/biaxial.json is not a biaxial scenario");
    };
    Ok(PaperInputs {
        packing: study_run::load("packing")?,
        friction: study_run::load("friction")?,
        stiffness: study_run::load("stiffness")?,
        diameter: study_run::load("diameter")?,
        shear,
        biaxial,
    })
}

/// Options of a paper run.
#[derive(Debug, Clone)]
pub struct Options {
    /// Output folder.
    pub out: PathBuf,
    /// No progress bars or per-run lines.
    pub quiet: bool,
    /// Run LAMMPS beside the LAMMPS rig when `lmp` is on PATH.
    pub lammps: bool,
}

/// The result of a scenario stored in `dir` if it was made from `spec` and is complete.
fn cached<S: Serialize, R: DeserializeOwned>(dir: &Path, spec: &S, partial: impl Fn(&R) -> bool) -> Option<R> {
    let want = serde_json::to_string_pretty(spec).ok()?;
    let have = std::fs::read_to_string(dir.join("spec.json")).ok()?;
    if want != have {
        return None;
    }
    let r: R = serde_json::from_str(&std::fs::read_to_string(dir.join("result.json")).ok()?).ok()?;
    (!partial(&r)).then_some(r)
}

fn run_scenario(dir: &Path, spec: ScenarioSpec, ctl: &RunControl) -> Result<ScenarioResult> {
    std::fs::create_dir_all(dir)?;
    let res = spec.run(ctl)?;
    write_scenario(dir, &res)?;
    if !res.partial() {
        write_atomic(&dir.join("spec.json"), &spec.spec_json()?)?;
    }
    Ok(res)
}

fn shear(case: &ShearCase, out: &Path, ctl: &RunControl, quiet: bool) -> Result<Option<DirectShearResult>> {
    let dir = out.join("shear").join(&case.name);
    if let Some(r) = cached::<_, DirectShearResult>(&dir, &case.spec, |r| r.partial) {
        return Ok(Some(r));
    }
    if ctl.cancelled() {
        return Ok(None);
    }
    let t = std::time::Instant::now();
    let res = run_scenario(&dir, ScenarioSpec::DirectShear(case.spec.clone()), ctl)
        .with_context(|| format!("direct shear rig {}", case.name))?;
    let ScenarioResult::DirectShear(r) = res else { anyhow::bail!("direct shear rig {}: wrong result", case.name) };
    if !quiet {
        println!(
            "  direct shear, {}: φ origin {}°, free {}° / c {} kPa ({:.1} s)",
            case.name,
            r.phi_origin_deg.map_or("-".into(), |p| format!("{p:.2}")),
            r.mohr_coulomb.as_ref().map_or("-".into(), |m| format!("{:.1}", m.phi_deg)),
            r.mohr_coulomb.as_ref().map_or("-".into(), |m| format!("{:.1}", m.c_kpa)),
            t.elapsed().as_secs_f64()
        );
    }
    Ok((!r.partial).then_some(r))
}

fn biaxial(spec: &BiaxialSpec, out: &Path, ctl: &RunControl) -> Result<Option<BiaxialResult>> {
    let dir = out.join("biaxial");
    if let Some(r) = cached::<_, BiaxialResult>(&dir, spec, |_| false) {
        return Ok(Some(r));
    }
    if ctl.cancelled() {
        return Ok(None);
    }
    let res = run_scenario(&dir, ScenarioSpec::Biaxial(spec.clone()), ctl).context("biaxial element test")?;
    Ok(match res {
        ScenarioResult::Biaxial(r) if !r.partial() => Some(r),
        _ => None,
    })
}

/// True when `lmp` (LAMMPS) runs.
pub fn have_lmp() -> bool {
    Command::new("lmp").arg("-h").output().map(|o| o.status.success()).unwrap_or(false)
}

/// The peak of `tau_upper_Pa` in a `rec_SIG.csv` of `direct-shear.in`, in kPa.
pub fn lammps_peak_kpa(csv: &str) -> Option<f64> {
    let mut lines = csv.lines().filter(|l| !l.starts_with('#'));
    let head: Vec<&str> = lines.next()?.split(',').collect();
    let col = head.iter().position(|h| h.trim() == "tau_upper_Pa")?;
    let peak = lines.filter_map(|l| l.split(',').nth(col)?.trim().parse::<f64>().ok()).reduce(f64::max)?;
    Some(peak / 1e3)
}

/// Runs `direct-shear.in` at each normal stress of the case (cached in `dir`) and returns LAMMPS's
/// peaks (σ kPa, τ kPa).
fn lammps_peaks(case: &ShearCase, dir: &Path) -> Result<Vec<(f64, f64)>> {
    std::fs::create_dir_all(dir)?;
    let input = dir.join("direct-shear.in");
    write_atomic(&input, include_str!("../benches/peer/direct-shear.in"))?;
    let mut out = Vec::new();
    for &s in &case.spec.normal_stresses_kpa {
        let pa = (s * 1e3).round() as i64;
        let rec = dir.join(format!("rec_{pa}.csv"));
        let done = std::fs::read_to_string(&rec).ok().filter(|t| t.lines().count() > 500);
        let text = match done {
            Some(t) => t,
            None => {
                let o = Command::new("lmp")
                    .current_dir(dir)
                    .env("OMP_NUM_THREADS", "1")
                    .args([
                        "-in",
                        "direct-shear.in",
                        "-log",
                        "none",
                        "-var",
                        "SIG",
                        &pa.to_string(),
                        "-var",
                        "OUT",
                        ".",
                    ])
                    .output()
                    .context("running lmp")?;
                anyhow::ensure!(o.status.success(), "lmp failed at σ {pa} Pa:\n{}", String::from_utf8_lossy(&o.stderr));
                std::fs::read_to_string(&rec).with_context(|| format!("reading {}", rec.display()))?
            }
        };
        let peak = lammps_peak_kpa(&text).with_context(|| format!("{}: no tau_upper_Pa column", rec.display()))?;
        out.push((s, peak));
    }
    Ok(out)
}

fn run_shear(plan: &PaperPlan, opts: &Options, ctl: &RunControl) -> Result<Vec<ShearData>> {
    let mut out = Vec::new();
    for case in &plan.shear {
        let result = shear(case, &opts.out, ctl, opts.quiet)?;
        let lammps_peaks = if case.lammps_peer && opts.lammps && !ctl.cancelled() {
            Some(lammps_peaks(case, &opts.out.join("shear").join(&case.name).join("lammps"))?)
        } else {
            None
        };
        out.push(ShearData { case: case.clone(), result, lammps_peaks });
    }
    Ok(out)
}

/// States kept by the wedge run's observer: at rest, and every sample of each branch.
#[derive(Default)]
struct Kept {
    at_rest: Option<Rods>,
    active: Vec<Rods>,
    passive: Vec<Rods>,
}

fn rods_of(w: &rodbox_sim::Simulation) -> Rods {
    Rods { x: w.p.x.clone(), y: w.p.y.clone(), r: w.p.radius.clone() }
}

/// The branch's state at its (smoothed) extreme, from the kept samples.
fn wedge_input(b: &Branch, kept: &[Rods], at_rest: &Rods, r: &WallTestResult) -> Option<WedgeInput> {
    let ratios = b.curve.column("displacement_ratio")?;
    let k = b.curve.column("k_h")?;
    let i = ratios.iter().position(|&x| x == b.ratio_at_extreme)?;
    Some(WedgeInput {
        direction: b.direction.clone(),
        at_rest: at_rest.clone(),
        peak: kept.get(i)?.clone(),
        ratio_at_peak: ratios[i],
        k_at_peak: k[i],
        height_m: r.height_m,
        width_m: r.width_m,
    })
}

/// Runs the wedge's wall test with an observer that keeps the rods, or reads `wedge/` back.
fn wedges(plan: &PaperPlan, out: &Path, ctl: &RunControl) -> Result<Vec<WedgeInput>> {
    let Some(spec) = &plan.wedge else { return Ok(Vec::new()) };
    let dir = out.join("wedge");
    let want = serde_json::to_string_pretty(spec)?;
    if std::fs::read_to_string(dir.join("spec.json")).ok().as_deref() == Some(want.as_str()) {
        if let Ok(t) = std::fs::read_to_string(dir.join("wedges.json")) {
            return Ok(serde_json::from_str(&t)?);
        }
    }
    if ctl.cancelled() {
        return Ok(Vec::new());
    }
    let kept = Arc::new(Mutex::new(Kept::default()));
    let k2 = kept.clone();
    let observer: rodbox_scenarios::common::ObserveFn = Arc::new(move |w, phase, _, _| {
        let mut k = k2.lock().expect("wedge observer");
        match phase {
            "at_rest" => k.at_rest = Some(rods_of(w)),
            "active" => k.active.push(rods_of(w)),
            "passive" => k.passive.push(rods_of(w)),
            _ => {}
        }
    });
    let c = RunControl { observer: Some(observer), ..ctl.clone() };
    let r = rodbox_scenarios::wall::run(spec, &c).context("the failure-wedge wall test")?;
    if r.partial {
        return Ok(Vec::new());
    }
    let k = kept.lock().expect("wedge observer");
    let Some(rest) = &k.at_rest else { anyhow::bail!("the wall test showed no state at rest") };
    let inputs: Vec<WedgeInput> = r
        .branches
        .iter()
        .filter_map(|b| wedge_input(b, if b.direction == "active" { &k.active } else { &k.passive }, rest, &r))
        .collect();
    std::fs::create_dir_all(&dir)?;
    write_atomic(&dir.join("wedges.json"), &serde_json::to_string(&inputs)?)?;
    write_atomic(&dir.join("spec.json"), &want)?;
    Ok(inputs)
}

fn run_studies(plan: &PaperPlan, opts: &Options, ctl: &RunControl) -> Result<Vec<StudyData>> {
    let mut out = Vec::new();
    for s in &plan.studies {
        let dir = opts.out.join(&s.spec.name);
        let output = if ctl.cancelled() {
            study_run::write_aggregate(&s.spec, &rodbox_study::plan(&s.spec)?, &dir)?
        } else {
            study_run::run_study(&s.spec, &study_run::Options { out: dir.clone(), quiet: opts.quiet }, ctl)?
        };
        let runs = rodbox_study::plan(&s.spec)?;
        let results = runs.iter().map(|r| read_result(&dir, &r.key)).collect();
        out.push(StudyData { role: s.role, spec: s.spec.clone(), runs, results, output });
    }
    Ok(out)
}

/// Runs (or resumes) the whole plan and writes paper.json, paper.md and the figures.
pub fn run_paper(
    plan: &PaperPlan,
    opts: &Options,
    ctl: &RunControl,
    prov: &rodbox_paper::Provenance,
    started: std::time::Instant,
) -> Result<Paper> {
    std::fs::create_dir_all(&opts.out)?;
    write_atomic(&opts.out.join("paper.plan.json"), &serde_json::to_string_pretty(plan)?)?;
    let shear = run_shear(plan, opts, ctl)?;
    let biaxial = biaxial(&plan.biaxial, &opts.out, ctl)?;
    let studies = run_studies(plan, opts, ctl)?;
    let wedges = wedges(plan, &opts.out, ctl)?;
    let data = PaperData { plan: plan.clone(), studies, shear, biaxial, wedges };
    let paper = Paper::from_data(&data);
    let figures = rodbox_paper::figures(&data, &paper);
    for f in &figures {
        write_atomic(&opts.out.join(format!("{}.svg", f.stem)), &f.svg)?;
        crate::png::write_png(&f.svg, &opts.out.join(format!("{}.png", f.stem)))
            .with_context(|| format!("{}.png", f.stem))?;
    }
    write_atomic(&opts.out.join("paper.json"), &serde_json::to_string_pretty(&paper)?)?;
    let mut prov = prov.clone();
    prov.wall_s = started.elapsed().as_secs_f64();
    write_atomic(&opts.out.join("paper.md"), &rodbox_paper::markdown(&paper, &figures, &prov))?;
    Ok(paper)
}
