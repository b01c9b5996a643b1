//! `rodbox run`: one scenario file, its outputs, and optionally its quasi-static certification.

use super::common::{partial_mark, prepare_out, progress_control, write_or_rescue};
use anyhow::Result;
use rodbox_scenarios::scenario::{Certification, CertifiedChange, EnsembleCertification, MAX_MEMBERS};
use rodbox_scenarios::{Outcome, RunControl, Scenario, ScenarioResult, ScenarioSpec};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// Arguments of `rodbox run`.
#[derive(clap::Args)]
pub struct RunArgs {
    /// Scenario JSON file (see studies/).
    scenario: PathBuf,
    /// Output folder (default: results/<file stem>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Also rerun at half speed and report the change of the certified numbers (K_a, K_p; φ)
    /// (quasi-static check; scenarios that can jitter their packing, the wall and biaxial tests:
    /// also a jittered twin, the run's own scatter).
    #[arg(long)]
    certify: bool,
    /// With --certify (wall and biaxial tests): certify by an ensemble of N paired runs (full and
    /// half speed, rods jittered by 1e-6 d, run in parallel), reporting the mean change with
    /// its 95 % interval; one random-packing run cannot be certified to 3 % (its own
    /// chaotic scatter is larger).
    #[arg(long, value_name = "N", default_value_t = 1, requires = "certify")]
    members: usize,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Write N VTK snapshots per phase (particles, contact forces, walls) into OUT/vtk for
    /// ParaView (retaining wall: at rest, active, passive; direct shear: each normal stress
    /// after consolidation and while shearing).
    #[arg(long, value_name = "N")]
    vtk: Option<usize>,
}

type VtkState = Arc<Mutex<(rodbox::vtk::VtkWriter, Option<String>)>>;

/// Runs `rodbox run`.
pub fn run(a: RunArgs) -> Result<()> {
    let spec = rodbox::input::read_scenario(&a.scenario)?;
    check_members(&spec, a.members)?;
    let out = a.out.unwrap_or_else(|| PathBuf::from("results").join(a.scenario.file_stem().unwrap_or_default()));
    prepare_out(&out)?;
    let (mut ctl, pb) = progress_control(a.quiet, "run");
    let vtk = a.vtk.map(|n| attach_vtk(&mut ctl, &out, n)).transpose()?;
    let res = spec.run(&ctl)?;
    if let Some(pb) = &pb {
        pb.finish_and_clear();
    }
    if let Some(v) = &vtk {
        report_vtk(v, &out);
    }
    let written = write_or_rescue(&out, |dir| rodbox::output::write_scenario(dir, &res))?;
    println!("{}{}", partial_mark(res.partial()), res.headline());
    if a.certify && !ctl.cancelled() {
        certify(&spec, &res, a.members, a.quiet, &written)?;
    }
    println!("wrote {}", written.display());
    Ok(())
}

fn check_members(spec: &ScenarioSpec, members: usize) -> Result<()> {
    anyhow::ensure!(
        (1..=MAX_MEMBERS).contains(&members),
        "--members: {members} is outside the allowed range [1, {MAX_MEMBERS}]"
    );
    anyhow::ensure!(
        members == 1 || spec.jittered(1).is_some(),
        "--members {members}: the ensemble certification needs jittered twins, and the {} test has no jitter \
         option; it certifies with one half-speed run (use --members 1)",
        spec.name()
    );
    Ok(())
}

fn attach_vtk(ctl: &mut RunControl, out: &Path, n: usize) -> Result<VtkState> {
    anyhow::ensure!(
        (1..=10_000).contains(&n),
        "--vtk: {n} snapshots per phase is outside the allowed range [1, 10000]"
    );
    let w: VtkState = Arc::new(Mutex::new((rodbox::vtk::VtkWriter::new(&out.join("vtk"), n), None)));
    let w2 = w.clone();
    ctl.observer = Some(Arc::new(move |sim, phase, k, n| {
        let mut g = w2.lock().expect("vtk writer");
        if g.1.is_none() {
            if let Err(e) = g.0.observe(sim, phase, k, n) {
                g.1 = Some(e.to_string());
            }
        }
    }));
    Ok(w)
}

fn report_vtk(v: &VtkState, out: &Path) {
    let g = v.lock().expect("vtk writer");
    match &g.1 {
        Some(e) => eprintln!("warning: VTK snapshots stopped: {e}"),
        None => println!("wrote {} VTK snapshots into {}", g.0.count(), out.join("vtk").display()),
    }
}

fn pct(v: Option<f64>) -> String {
    v.map_or("-".to_string(), |v| format!("{:.2} %", 100.0 * v))
}

fn opt3(v: Option<f64>) -> String {
    v.map_or("-".into(), |v| format!("{v:.3}"))
}

fn verdict(passed: bool) -> &'static str {
    if passed {
        "passed (< 3 %)"
    } else {
        "FAILED (>= 3 %)"
    }
}

fn scatter_verdict(within: bool) -> &'static str {
    if within {
        "the half-speed change is within max(3 %, 2 x the run's own chaotic scatter)"
    } else {
        "the half-speed change EXCEEDS the run's own chaotic scatter: a rate effect"
    }
}

/// Certifies the run (its own progress bar), writes OUT/certify.json and prints the verdicts.
fn certify(spec: &ScenarioSpec, res: &ScenarioResult, members: usize, quiet: bool, out: &Path) -> Result<()> {
    let (ctl, pb) = progress_control(quiet, "half speed");
    let c = rodbox_scenarios::certify(spec, res, members, &ctl)?;
    if let Some(pb) = &pb {
        pb.finish_and_clear();
    }
    rodbox::output::write_atomic(&out.join("certify.json"), &serde_json::to_string_pretty(&c)?)?;
    print_certification(&c);
    Ok(())
}

fn print_certification(c: &Certification<ScenarioResult>) {
    let list = |f: &dyn Fn(&CertifiedChange) -> String| c.changes.iter().map(f).collect::<Vec<_>>().join(", ");
    println!(
        "certify (half speed): {} -> {}",
        list(&|x| format!("{} {} -> {} (change {})", x.name, opt3(x.full), opt3(x.half_speed), pct(x.change))),
        verdict(c.passed)
    );
    if let Some(within) = c.within_scatter {
        println!(
            "         (jittered twin, same speed): {} -> {}",
            list(&|x| format!("{} {} ({})", x.name, opt3(x.twin), pct(x.scatter))),
            scatter_verdict(within)
        );
    }
    if let Some(e) = &c.ensemble {
        print_ensemble(e);
    }
}

fn print_ensemble(e: &EnsembleCertification) {
    for n in &e.changes {
        if let Some(x) = &n.change {
            println!(
                "         ensemble of {} pairs, {}: {:.3} -> {:.3} at half speed, mean change {:+.2} % \
                 (95 % CI {:+.2} .. {:+.2} %), one run's scatter sd {:.2} %",
                e.members,
                n.name,
                x.mean_full,
                x.mean_half,
                100.0 * x.change,
                100.0 * x.ci95[0],
                100.0 * x.ci95[1],
                100.0 * x.scatter_sd
            );
        }
    }
    let v = if e.passed {
        "CERTIFIED: every 95 % interval of the mean change lies within ±3 %"
    } else if e.rate_effect_detected {
        "RATE EFFECT: a 95 % interval excludes 0"
    } else {
        "no rate effect detected, but the intervals are wider than ±3 %: add members"
    };
    println!("         ensemble verdict: {v}");
}
