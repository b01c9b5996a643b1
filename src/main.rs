//! The `rodbox` command line: runs scenarios, studies and benchmarks.
use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use rodbox_scenarios::{Control, ScenarioResult, ScenarioSpec};
use std::path::{Path, PathBuf};
use std::sync::Arc;

#[derive(Parser)]
#[command(name = "rodbox", version, about = "A fast, trustworthy 2D DEM lab for rod (Schneebeli) analog soils")]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Runs one scenario file (direct shear, retaining wall or biaxial) and writes its results into --out.
    Run {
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
    },
    /// Parameter studies: `study friction|stiffness|diameter|packing|all|FILE`, or
    /// `study plan NAME`, `study run-one SPEC --out DIR`, `study aggregate DIR`,
    /// `study submit NAME --slurm`, `study status DIR`.
    Study {
        /// A study name or file, or one of `plan`, `run-one`, `aggregate`, `submit`, `status`.
        target: String,
        /// The argument of `plan` / `run-one` / `aggregate`.
        arg: Option<String>,
        /// Output folder (default results/<study>/).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Small sizes for a smoke run (under a minute).
        #[arg(long)]
        quick: bool,
        /// No progress bar or per-run lines.
        #[arg(long)]
        quiet: bool,
        /// rayon threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// `study submit` flags (see docs/cluster.md).
        #[command(flatten)]
        slurm: rodbox::slurm::SlurmArgs,
    },
    /// Diagnoses direct shear recordings against the model: locates the mismatch, names the
    /// missing physics, refits, validates on a held-out recording. For a retaining_wall scenario
    /// it locates the mismatch only (docs/diagnosis-wall.md).
    Diagnose {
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
        #[arg(long)]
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
        /// Averaging window of every record (mm of displacement; default: each record's spacing).
        #[arg(long)]
        window_mm: Option<f64>,
        /// Output folder.
        #[arg(long, default_value = "results/diagnosis")]
        out: PathBuf,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Blind proof of the diagnosis on concealed synthetic recordings (confusion matrix).
    Prove {
        /// Reduced proof (2 normal stresses, 2 mm, 3 cases).
        #[arg(long)]
        quick: bool,
        /// Output folder.
        #[arg(long, default_value = "results/prove")]
        out: PathBuf,
        /// Diagnose only this case of the proof (from 1; repeatable); the others are still generated,
        /// so its draws and noise are the whole proof's.
        #[arg(long = "case")]
        cases: Vec<usize>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Benchmarks.
    Bench {
        #[command(subcommand)]
        which: BenchCmd,
    },
}

#[derive(Subcommand)]
enum BenchCmd {
    /// The LAMMPS peer bed (shared/peers/lammps/bed.in), settling under gravity.
    Bed {
        /// Disks per (odd) row.
        #[arg(long, default_value_t = 100)]
        nx: usize,
        /// Layers (the bed has ny + 1 rows).
        #[arg(long, default_value_t = 20)]
        ny: usize,
        /// Time steps.
        #[arg(long, default_value_t = 20000)]
        steps: u64,
        /// rayon threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
}

fn pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        anyhow::ensure!(n >= 1, "--threads must be at least 1 (got {n})");
        b = b.num_threads(n);
    }
    b.build().context("building the thread pool")
}

/// Reads a scenario file, resolving `packing.csv` paths relative to the file.
fn read_scenario(path: &Path) -> Result<ScenarioSpec> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading scenario {}", path.display()))?;
    let mut v: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{} is not valid JSON", path.display()))?;
    // A wall test may name a CSV of imaged rods: {"packing": {"type": "csv", "path": "rods.csv"}}.
    if let Some(p) = v.get_mut("packing") {
        if p.get("type").and_then(|t| t.as_str()) == Some("csv") {
            let rel = p.get("path").and_then(|x| x.as_str()).context("packing.path is missing for packing type csv")?;
            let full = path.parent().unwrap_or(Path::new(".")).join(rel);
            let csv =
                std::fs::read_to_string(&full).with_context(|| format!("reading packing.path {}", full.display()))?;
            let disks = rodbox_packing::parse_csv(&csv).with_context(|| format!("in {}", full.display()))?;
            *p = serde_json::json!({"type": "disks", "disks": disks});
        }
    }
    let spec: ScenarioSpec = serde_json::from_value(v).with_context(|| format!("in scenario {}", path.display()))?;
    spec.validate().with_context(|| format!("in scenario {}", path.display()))?;
    Ok(spec)
}

/// A progress bar driven by a scenario's progress callback.
fn progress_control(quiet: bool, label: &str) -> (Control, Option<ProgressBar>) {
    let mut ctl = Control::default();
    let cancel = ctl.cancel.clone();
    let _ = ctrlc::set_handler(move || {
        if cancel.swap(true, std::sync::atomic::Ordering::SeqCst) {
            std::process::exit(130);
        }
        eprintln!("\ninterrupted: finishing with a partial result (Ctrl-C again to abort)");
    });
    if quiet {
        return (ctl, None);
    }
    let pb = ProgressBar::new(1000);
    pb.set_style(
        ProgressStyle::with_template("{prefix} [{bar:40}] {percent:>3}% {msg} (eta {eta})")
            .expect("template")
            .progress_chars("=> "),
    );
    pb.set_prefix(label.to_string());
    let pb2 = pb.clone();
    ctl.progress = Some(Arc::new(move |f, phase| {
        pb2.set_position((f * 1000.0) as u64);
        pb2.set_message(phase.to_string());
    }));
    (ctl, Some(pb))
}

/// Runs a certification with its own progress bar and writes it as OUT/certify.json.
fn certify_with<C: serde::Serialize>(
    quiet: bool,
    out: &Path,
    f: impl FnOnce(&Control) -> Result<C, rodbox_scenarios::ScenarioError>,
) -> Result<C> {
    let (ctl, pb) = progress_control(quiet, "half speed");
    let c = f(&ctl)?;
    if let Some(pb) = &pb {
        pb.finish_and_clear();
    }
    rodbox::output::write_atomic(&out.join("certify.json"), &serde_json::to_string_pretty(&c)?)?;
    Ok(c)
}

fn headline(res: &ScenarioResult) -> String {
    match res {
        ScenarioResult::RetainingWall(r) => format!(
            "K0 = {:.3}, K_a = {}, K_p peak = {}, K_p residual = {} (Coulomb K_a = {}, K_p = {})",
            r.k0,
            r.ka.map_or("-".into(), |v| format!("{v:.3}")),
            r.kp_peak.map_or("-".into(), |v| format!("{v:.3}")),
            r.kp_residual.map_or("-".into(), |v| format!("{v:.3}")),
            r.coulomb_ka.map_or("-".into(), |v| format!("{v:.3}")),
            r.coulomb_kp.map_or("-".into(), |v| format!("{v:.3}")),
        ),
        ScenarioResult::Biaxial(r) => format!(
            "biaxial at σ3 = {:.3} kPa: φ_peak = {:.2}° at ε1 = {:.2} %, φ_residual = {:.2}°, dilatancy at peak {:.2}°, porosity {:.2} % -> {:.2} %; Rankine K_a = {} / K_p = {} (peak), {} / {} (residual), Jaky K0 = {}; I = {:.2e}{}",
            r.spec.confining_stress_pa / 1e3,
            r.phi_peak_deg,
            100.0 * r.axial_strain_at_peak,
            r.phi_residual_deg,
            r.dilatancy_angle_at_peak_deg,
            100.0 * r.packing_porosity,
            100.0 * r.consolidation.porosity,
            r.rankine_ka_peak.map_or("-".into(), |v| format!("{v:.3}")),
            r.rankine_kp_peak.map_or("-".into(), |v| format!("{v:.3}")),
            r.rankine_ka_residual.map_or("-".into(), |v| format!("{v:.3}")),
            r.rankine_kp_residual.map_or("-".into(), |v| format!("{v:.3}")),
            r.jaky_k0_peak.map_or("-".into(), |v| format!("{v:.3}")),
            r.quasi_static.inertial_number,
            if r.partial { " (partial)" } else { "" }
        ),
        ScenarioResult::DirectShear(r) => {
            let v = serde_json::to_value(r).unwrap_or_default();
            format!("Mohr-Coulomb: {}", v.get("mohr_coulomb").map(|m| m.to_string()).unwrap_or_default())
        }
    }
}

fn study_cmd(
    target: &str,
    arg: Option<&str>,
    out: Option<PathBuf>,
    quick: bool,
    quiet: bool,
    slurm: &rodbox::slurm::SlurmArgs,
) -> Result<()> {
    use rodbox::study_run;
    let load = |name: &str| -> Result<rodbox_study::StudySpec> {
        let s = study_run::load(name)?;
        Ok(if quick { s.quick() } else { s })
    };
    match target {
        "plan" => {
            let name = arg.context("usage: rodbox study plan NAME")?;
            for r in rodbox_study::plan(&load(name)?)? {
                println!("{}", serde_json::to_string(&r)?);
            }
        }
        "run-one" => {
            let spec =
                arg.context("usage: rodbox study run-one SPEC.json --out DIR (SPEC: one line of `study plan`)")?;
            let text = if spec == "-" {
                std::io::read_to_string(std::io::stdin())?
            } else {
                std::fs::read_to_string(spec).with_context(|| format!("reading {spec}"))?
            };
            let run: rodbox_study::RunSpec =
                serde_json::from_str(text.trim()).context("run spec is not a line of `rodbox study plan`")?;
            let dir = out.context("--out DIR is required for run-one")?;
            let (ctl, pb) = progress_control(quiet, &run.key);
            let r = study_run::run_one(&dir, &run, &ctl)?;
            if let Some(pb) = pb {
                pb.finish_and_clear();
            }
            println!(
                "{}: K0 {:.3}, K_a {:?}, K_p peak {:?}{}",
                run.key,
                r.k0,
                r.ka,
                r.kp_peak,
                if r.partial { " (partial, not saved)" } else { "" }
            );
        }
        "aggregate" => {
            let dir = PathBuf::from(arg.context("usage: rodbox study aggregate DIR")?);
            let text = std::fs::read_to_string(dir.join("study.spec.json"))
                .with_context(|| format!("{} has no study.spec.json", dir.display()))?;
            let study: rodbox_study::StudySpec = serde_json::from_str(&text)?;
            let runs = rodbox_study::plan(&study)?;
            let o = study_run::write_aggregate(&study, &runs, &dir)?;
            println!("aggregated {} of {} runs into {}", o.finished, o.planned, dir.join("study.json").display());
        }
        "submit" => {
            let name = arg.context("usage: rodbox study submit STUDY --slurm [--quick] [--out DIR] [--resume]")?;
            let s = load(name)?;
            let out = out.unwrap_or_else(|| PathBuf::from("results").join(&s.name));
            rodbox::slurm::submit(&s, &out, slurm)?;
        }
        "status" => {
            let dir = PathBuf::from(arg.context("usage: rodbox study status DIR")?);
            print!("{}", rodbox::slurm::status(&dir)?.text);
        }
        name => {
            let names: Vec<&str> =
                if name == "all" { vec!["friction", "stiffness", "diameter", "packing"] } else { vec![name] };
            let (ctl, _) = progress_control(true, "");
            for n in names {
                let s = load(n)?;
                let out = out
                    .clone()
                    .map(|o| if name == "all" { o.join(&s.name) } else { o })
                    .unwrap_or_else(|| PathBuf::from("results").join(&s.name));
                let o = study_run::run_study(&s, &study_run::Options { out: out.clone(), quiet }, &ctl)?;
                if !quiet {
                    println!("wrote {} and {}", out.join("study.json").display(), out.join("study.md").display());
                    for c in &o.conclusions {
                        println!("  {} -> {} ({})", c.claim, c.reproduced, c.evidence);
                    }
                }
                if ctl.cancelled() {
                    anyhow::bail!("interrupted: finished runs are kept; run the same command again to resume");
                }
            }
        }
    }
    Ok(())
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    match cli.cmd {
        Cmd::Run { scenario, out, certify, members, quiet, vtk } => {
            let spec = read_scenario(&scenario)?;
            if !(1..=1000).contains(&members) {
                anyhow::bail!("--members: {members} is outside the allowed range [1, 1000]");
            }
            if members > 1 && !matches!(spec, ScenarioSpec::RetainingWall(_)) {
                anyhow::bail!(
                    "--members {members}: the ensemble certification is for the retaining-wall test only; \
                     the other scenarios certify with one half-speed run and a jittered twin (use --members 1)"
                );
            }
            let out = out.unwrap_or_else(|| PathBuf::from("results").join(scenario.file_stem().unwrap_or_default()));
            let (mut ctl, pb) = progress_control(quiet, "run");
            let vtk_state = vtk.map(|n| {
                if n == 0 || n > 10_000 {
                    anyhow::bail!("--vtk: {n} snapshots per phase is outside the allowed range [1, 10000]");
                }
                let w = Arc::new(std::sync::Mutex::new((rodbox::vtk::VtkWriter::new(&out.join("vtk"), n), None)));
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
            });
            let vtk_state = vtk_state.transpose()?;
            let res = spec.run(&ctl)?;
            if let Some(v) = &vtk_state {
                let g = v.lock().expect("vtk writer");
                match &g.1 {
                    Some(e) => eprintln!("warning: VTK snapshots stopped: {e}"),
                    None => println!("wrote {} VTK snapshots into {}", g.0.count(), out.join("vtk").display()),
                }
            }
            if let Some(pb) = &pb {
                pb.finish_and_clear();
            }
            rodbox::output::write_scenario(&out, &res)?;
            println!("{}", headline(&res));
            if certify {
                if let (ScenarioSpec::RetainingWall(s), ScenarioResult::RetainingWall(r)) = (&spec, &res) {
                    let c =
                        certify_with(quiet, &out, |ctl| rodbox_scenarios::wall::certify_ensemble(s, r, members, ctl))?;
                    let pc = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{:.2} %", 100.0 * v));
                    println!(
                        "certify (half speed): change K_a {}, K_p peak {}, K_p residual {} -> {}",
                        pc(c.ka_change),
                        pc(c.kp_peak_change),
                        pc(c.kp_residual_change),
                        if c.passed { "passed (< 3 %)" } else { "FAILED (>= 3 %)" }
                    );
                    println!(
                        "         (jittered twin, same speed): K_a {}, K_p peak {}, K_p residual {} -> {}",
                        pc(c.ka_scatter),
                        pc(c.kp_peak_scatter),
                        pc(c.kp_residual_scatter),
                        if c.within_scatter {
                            "the half-speed change is within max(3 %, 2 x the run's own chaotic scatter)"
                        } else {
                            "the half-speed change EXCEEDS the run's own chaotic scatter: a rate effect"
                        }
                    );
                    if let Some(e) = &c.ensemble {
                        let show = |name: &str, x: &Option<rodbox_scenarios::wall::EnsembleChange>| {
                            if let Some(x) = x {
                                println!(
                                    "         ensemble of {} pairs, {name}: {:.3} -> {:.3} at half speed, mean change \
                                     {:+.2} % (95 % CI {:+.2} .. {:+.2} %), one run's scatter sd {:.2} %",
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
                        println!(
                            "         ensemble verdict: {}",
                            if e.passed {
                                "CERTIFIED: every 95 % interval of the mean change lies within ±3 %"
                            } else if e.rate_effect_detected {
                                "RATE EFFECT: a 95 % interval excludes 0"
                            } else {
                                "no rate effect detected, but the intervals are wider than ±3 %: add members"
                            }
                        );
                    }
                } else if let (ScenarioSpec::Biaxial(s), ScenarioResult::Biaxial(r)) = (&spec, &res) {
                    let c = certify_with(quiet, &out, |ctl| rodbox_scenarios::biaxial::certify(s, r, ctl))?;
                    println!(
                        "certify (half speed): φ_peak {:.2}° (change {:.2} %), φ_residual {:.2}° (change {:.2} %) -> {}",
                        c.half_speed.phi_peak_deg,
                        100.0 * c.phi_peak_change,
                        c.half_speed.phi_residual_deg,
                        100.0 * c.phi_residual_change,
                        if c.passed { "passed (< 3 %)" } else { "FAILED (>= 3 %)" }
                    );
                    println!(
                        "         (jittered twin, same speed): φ_peak {:.2}° ({:.2} %), φ_residual {:.2}° ({:.2} %) -> {}",
                        c.twin.phi_peak_deg,
                        100.0 * c.phi_peak_scatter,
                        c.twin.phi_residual_deg,
                        100.0 * c.phi_residual_scatter,
                        if c.within_scatter {
                            "the half-speed change is within max(3 %, 2 x the run's own chaotic scatter)"
                        } else {
                            "the half-speed change EXCEEDS the run's own chaotic scatter: a rate effect"
                        }
                    );
                } else if let (ScenarioSpec::DirectShear(s), ScenarioResult::DirectShear(r)) = (&spec, &res) {
                    let c = certify_with(quiet, &out, |ctl| rodbox_scenarios::direct_shear::certify(s, r, ctl))?;
                    println!(
                        "certify (half speed): change of phi {}, largest change of a peak {:.2} % -> {}",
                        c.phi_change.map_or("-".into(), |v| format!("{:.2} %", 100.0 * v)),
                        100.0 * c.max_peak_change,
                        if c.passed { "passed (< 3 %)" } else { "FAILED (>= 3 %)" }
                    );
                }
            }
            println!("wrote {}", out.display());
        }
        Cmd::Study { target, arg, out, quick, quiet, threads, slurm } => {
            let pool = pool(threads)?;
            pool.install(|| study_cmd(&target, arg.as_deref(), out, quick, quiet, &slurm))?;
        }
        Cmd::Diagnose {
            scenario,
            recording,
            packing,
            normal_stress_kpa,
            column,
            fit_stiffness,
            branch,
            window_mm,
            out,
            quiet,
        } => {
            let ds = match read_scenario(&scenario)? {
                ScenarioSpec::DirectShear(ds) => ds,
                ScenarioSpec::RetainingWall(ws) => {
                    anyhow::ensure!(
                        packing.is_empty() && normal_stress_kpa.is_none() && !fit_stiffness,
                        "--packing, --normal-stress-kpa and --fit-stiffness apply to direct shear recordings, not to the wall test"
                    );
                    let cfg = rodbox_diagnose::WallDiagnoseConfig {
                        scenario: ws,
                        branches: branch,
                        window_mm,
                        ..Default::default()
                    };
                    let (ctl, pb) = progress_control(quiet, "diagnose wall");
                    // a force column needs K = 2F/(γ·H²·t): γ and H of the scenario's settled backfill
                    let mut norm = None;
                    let mut recs = Vec::new();
                    for p in &recording {
                        let text = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
                        let name = p.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
                        let r = match rodbox_diagnose::parse_wall_recording(&text, &name, norm.as_ref(), &column) {
                            Ok(r) => r,
                            // only the missing normalisation is worth a settling run; other errors stand
                            Err(rodbox_diagnose::RecordingError::NeedsNorm { .. }) if norm.is_none() => {
                                norm = Some(rodbox_diagnose::scenario_norm(&cfg.scenario, cfg.seed, &ctl)?);
                                rodbox_diagnose::parse_wall_recording(&text, &name, norm.as_ref(), &column)?
                            }
                            Err(e) => return Err(e.into()),
                        };
                        recs.push(r);
                    }
                    let d = rodbox_diagnose::diagnose_wall(&cfg, &recs, &ctl)?;
                    if let Some(pb) = pb {
                        pb.finish_and_clear();
                    }
                    d.write(&out).with_context(|| format!("writing {}", out.display()))?;
                    println!(
                        "wall test: {} of {} regions beyond |z| 2 over {} recording(s), {} rig note(s); missing physics: {}; wrote {}",
                        d.mismatch.len(),
                        d.residuals.len(),
                        d.recordings.len(),
                        d.rig_notes.len(),
                        d.missing_physics,
                        out.join("diagnosis.md").display()
                    );
                    return Ok(());
                }
                ScenarioSpec::Biaxial(_) => anyhow::bail!(
                    "{}: diagnose needs a direct_shear or retaining_wall scenario (not biaxial)",
                    scenario.display()
                ),
            };
            anyhow::ensure!(
                packing.is_empty() || packing.len() == recording.len(),
                "give one --packing per --recording ({} packings for {} recordings)",
                packing.len(),
                recording.len()
            );
            let cfg = rodbox_diagnose::DiagnoseConfig {
                scenario: ds,
                stiffness_evals: if fit_stiffness { 16 } else { 0 },
                window_mm,
                ..Default::default()
            };
            let packs: Vec<Option<PathBuf>> =
                if packing.is_empty() { vec![None; recording.len()] } else { packing.into_iter().map(Some).collect() };
            let (ctl, pb) = progress_control(quiet, "diagnose");
            let d = rodbox_diagnose::diagnose_files(&cfg, &recording, &packs, normal_stress_kpa, &column, &out, &ctl)?;
            if let Some(pb) = pb {
                pb.finish_and_clear();
            }
            println!("missing physics: {}; wrote {}", d.missing_physics, out.join("diagnosis.md").display());
        }
        Cmd::Prove { quick, out, cases, quiet } => {
            let mut cfg =
                if quick { rodbox_diagnose::ProveConfig::quick() } else { rodbox_diagnose::ProveConfig::default() };
            cfg.only_cases = cases;
            let (ctl, pb) = progress_control(quiet, "prove");
            let rep = rodbox_diagnose::prove(&cfg, &ctl)?;
            if let Some(pb) = pb {
                pb.finish_and_clear();
            }
            std::fs::create_dir_all(&out)?;
            rodbox::output::write_atomic(&out.join("prove.md"), &rep.to_markdown())?;
            rodbox::output::write_atomic(&out.join("prove.json"), &serde_json::to_string_pretty(&rep)?)?;
            // each blind diagnosis in full (diagnosis.json/.md and the overlays), to see why a case failed
            for (c, d) in rep.cases.iter().zip(&rep.diagnoses) {
                d.write(&out.join(format!("case_{}", c.case)))?;
            }
            println!("{}", rep.to_markdown());
        }
        Cmd::Bench { which: BenchCmd::Bed { nx, ny, steps, threads, json } } => {
            anyhow::ensure!(nx >= 2 && ny >= 1, "--nx must be >= 2 and --ny >= 1 (got {nx}, {ny})");
            let r = pool(threads)?.install(|| rodbox::bench::run_bed(nx, ny, steps))?;
            if json {
                println!("{}", serde_json::to_string(&r)?);
            } else {
                println!(
                    "bed: {} particles, {} steps, {} thread(s): {:.3} s, {:.2} M particle-steps/s (KE {:.3e} J, floor {:.2} N, {} rebuilds)",
                    r.particles,
                    r.steps,
                    r.threads,
                    r.wall_s,
                    r.particle_steps_per_s / 1e6,
                    r.kinetic_energy_j,
                    r.floor_force_n,
                    r.rebuilds
                );
            }
        }
    }
    Ok(())
}
