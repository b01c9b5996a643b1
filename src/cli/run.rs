//! `rodbox run`: one scenario file, its outputs, and optionally its quasi-static certification.

use super::common::{partial_mark, prepare_out, progress_control, write_or_rescue};
use anyhow::Result;
use rodbox_scenarios::{wall, Control, ScenarioError, ScenarioResult, ScenarioSpec};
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
    /// Also rerun at half speed and report the change of K_a, K_p, φ (quasi-static check;
    /// wall and biaxial tests: also a jittered twin, the run's own scatter).
    #[arg(long)]
    certify: bool,
    /// With --certify (retaining wall): certify by an ensemble of N paired runs (full and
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
    println!("{}{}", partial_mark(res.partial()), headline(&res));
    if a.certify && !ctl.cancelled() {
        certify(&spec, &res, a.members, a.quiet, &written)?;
    }
    println!("wrote {}", written.display());
    Ok(())
}

fn check_members(spec: &ScenarioSpec, members: usize) -> Result<()> {
    anyhow::ensure!((1..=1000).contains(&members), "--members: {members} is outside the allowed range [1, 1000]");
    anyhow::ensure!(
        members == 1 || matches!(spec, ScenarioSpec::RetainingWall(_)),
        "--members {members}: the ensemble certification is for the retaining-wall test only; the other \
         scenarios certify with one half-speed run and a jittered twin (use --members 1)"
    );
    Ok(())
}

fn attach_vtk(ctl: &mut Control, out: &Path, n: usize) -> Result<VtkState> {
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

fn opt3(v: Option<f64>) -> String {
    v.map_or("-".into(), |v| format!("{v:.3}"))
}

fn pct(v: Option<f64>) -> String {
    v.map_or("-".to_string(), |v| format!("{:.2} %", 100.0 * v))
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

/// The one-line summary of a result.
pub fn headline(res: &ScenarioResult) -> String {
    match res {
        ScenarioResult::RetainingWall(r) => format!(
            "K0 = {:.3}, K_a = {}, K_p peak = {}, K_p residual = {} (Coulomb K_a = {}, K_p = {})",
            r.k0,
            opt3(r.ka),
            opt3(r.kp_peak),
            opt3(r.kp_residual),
            opt3(r.coulomb_ka),
            opt3(r.coulomb_kp),
        ),
        ScenarioResult::Biaxial(r) => format!(
            "biaxial at σ3 = {:.3} kPa: φ_peak = {:.2}° at ε1 = {:.2} %, φ_residual = {:.2}°, dilatancy at peak {:.2}°, \
             porosity {:.2} % -> {:.2} %; Rankine K_a = {} / K_p = {} (peak), {} / {} (residual), Jaky K0 = {}; I = {:.2e}",
            r.spec.confining_stress_pa / 1e3,
            r.phi_peak_deg,
            100.0 * r.axial_strain_at_peak,
            r.phi_residual_deg,
            r.dilatancy_angle_at_peak_deg,
            100.0 * r.packing_porosity,
            100.0 * r.consolidation.porosity,
            opt3(r.rankine_ka_peak),
            opt3(r.rankine_kp_peak),
            opt3(r.rankine_ka_residual),
            opt3(r.rankine_kp_residual),
            opt3(r.jaky_k0_peak),
            r.quasi_static.inertial_number,
        ),
        ScenarioResult::DirectShear(r) => {
            let v = serde_json::to_value(r).unwrap_or_default();
            format!("Mohr-Coulomb: {}", v.get("mohr_coulomb").map(|m| m.to_string()).unwrap_or_default())
        }
    }
}

/// Runs a certification with its own progress bar and writes it as OUT/certify.json.
fn certify_with<C: serde::Serialize>(
    quiet: bool,
    out: &Path,
    f: impl FnOnce(&Control) -> Result<C, ScenarioError>,
) -> Result<C> {
    let (ctl, pb) = progress_control(quiet, "half speed");
    let c = f(&ctl)?;
    if let Some(pb) = &pb {
        pb.finish_and_clear();
    }
    rodbox::output::write_atomic(&out.join("certify.json"), &serde_json::to_string_pretty(&c)?)?;
    Ok(c)
}

fn certify(spec: &ScenarioSpec, res: &ScenarioResult, members: usize, quiet: bool, out: &Path) -> Result<()> {
    match (spec, res) {
        (ScenarioSpec::RetainingWall(s), ScenarioResult::RetainingWall(r)) => {
            let c = certify_with(quiet, out, |ctl| wall::certify_ensemble(s, r, members, ctl))?;
            print_wall_certification(&c);
        }
        (ScenarioSpec::Biaxial(s), ScenarioResult::Biaxial(r)) => {
            let c = certify_with(quiet, out, |ctl| rodbox_scenarios::biaxial::certify(s, r, ctl))?;
            println!(
                "certify (half speed): φ_peak {:.2}° (change {}), φ_residual {:.2}° (change {}) -> {}",
                c.half_speed.phi_peak_deg,
                pct(c.phi_peak_change),
                c.half_speed.phi_residual_deg,
                pct(c.phi_residual_change),
                verdict(c.passed)
            );
            println!(
                "         (jittered twin, same speed): φ_peak {:.2}° ({}), φ_residual {:.2}° ({}) -> {}",
                c.twin.phi_peak_deg,
                pct(c.phi_peak_scatter),
                c.twin.phi_residual_deg,
                pct(c.phi_residual_scatter),
                scatter_verdict(c.within_scatter)
            );
        }
        (ScenarioSpec::DirectShear(s), ScenarioResult::DirectShear(r)) => {
            let c = certify_with(quiet, out, |ctl| rodbox_scenarios::direct_shear::certify(s, r, ctl))?;
            println!(
                "certify (half speed): change of phi {}, largest change of a peak {:.2} % -> {}",
                pct(c.phi_change),
                100.0 * c.max_peak_change,
                verdict(c.passed)
            );
        }
        _ => anyhow::bail!("internal: the result does not match its scenario"),
    }
    Ok(())
}

fn print_wall_certification(c: &wall::WallCertification) {
    println!(
        "certify (half speed): change K_a {}, K_p peak {}, K_p residual {} -> {}",
        pct(c.ka_change),
        pct(c.kp_peak_change),
        pct(c.kp_residual_change),
        verdict(c.passed)
    );
    println!(
        "         (jittered twin, same speed): K_a {}, K_p peak {}, K_p residual {} -> {}",
        pct(c.ka_scatter),
        pct(c.kp_peak_scatter),
        pct(c.kp_residual_scatter),
        scatter_verdict(c.within_scatter)
    );
    let Some(e) = &c.ensemble else { return };
    let show = |name: &str, x: &Option<wall::EnsembleChange>| {
        if let Some(x) = x {
            println!(
                "         ensemble of {} pairs, {name}: {:.3} -> {:.3} at half speed, mean change {:+.2} % \
                 (95 % CI {:+.2} .. {:+.2} %), one run's scatter sd {:.2} %",
                e.members,
                x.mean_full,
                x.mean_half,
                100.0 * x.change,
                100.0 * x.ci95[0],
                100.0 * x.ci95[1],
                100.0 * x.scatter_sd
            );
        }
    };
    show("K_a", &e.ka);
    show("K_p peak", &e.kp_peak);
    show("K_p residual", &e.kp_residual);
    let v = if e.passed {
        "CERTIFIED: every 95 % interval of the mean change lies within ±3 %"
    } else if e.rate_effect_detected {
        "RATE EFFECT: a 95 % interval excludes 0"
    } else {
        "no rate effect detected, but the intervals are wider than ±3 %: add members"
    };
    println!("         ensemble verdict: {v}");
}
