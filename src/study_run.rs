//! Running a study: parallel, resumable, with a progress bar; then study.json, study.md, plots.
//!
//! Each run's result is written atomically to `DIR/runs/<key>/result.json` (key = hash of the
//! run's full spec). A rerun of the same command skips every run whose result exists, so an
//! interrupted study (Ctrl-C or kill -9 at any moment) resumes where it stopped and ends with the
//! same study.json as an uninterrupted one (study.json holds no wall-clock times).

use crate::output::write_atomic;
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use rodbox_scenarios::wall::{self, WallTestResult};
use rodbox_scenarios::RunControl;
use rodbox_study::{Parameter, Row, RunSpec, StudyOutput, StudySpec};
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;

/// Studies embedded in the binary, so `rodbox study friction` works from any folder.
pub const EMBEDDED: &[(&str, &str)] = &[
    ("friction", include_str!("../studies/friction.json")),
    ("stiffness", include_str!("../studies/stiffness.json")),
    ("diameter", include_str!("../studies/diameter.json")),
    ("packing", include_str!("../studies/packing.json")),
];

/// Loads a study by embedded name or from a file path.
pub fn load(name: &str) -> Result<StudySpec> {
    let text = match EMBEDDED.iter().find(|(n, _)| *n == name) {
        Some((_, t)) => t.to_string(),
        None => std::fs::read_to_string(name).with_context(|| {
            format!("`{name}` is neither a built-in study (friction, stiffness, diameter, packing, all) nor a readable file")
        })?,
    };
    let v = rodbox_scenarios::input::parse_value(&text).with_context(|| format!("in study `{name}`"))?;
    let s: StudySpec = rodbox_scenarios::input::from_value_at(v, "").with_context(|| format!("in study `{name}`"))?;
    s.validate().with_context(|| format!("in study `{name}`"))?;
    Ok(s)
}

fn result_path(dir: &Path, key: &str) -> PathBuf {
    dir.join("runs").join(key).join("result.json")
}

/// Reads a finished run's result, if any (a partial or unreadable file counts as not finished).
pub fn read_result(dir: &Path, key: &str) -> Option<WallTestResult> {
    let path = result_path(dir, key);
    let text = std::fs::read_to_string(&path).ok()?;
    let r: WallTestResult = match serde_json::from_str(&text) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("warning: {} is unreadable ({e}); the run will be redone", path.display());
            return None;
        }
    };
    (!r.partial).then_some(r)
}

/// Runs one planned run and writes its result atomically.
pub fn run_one(dir: &Path, run: &RunSpec, ctl: &RunControl) -> Result<WallTestResult> {
    let r = wall::run(&run.wall, ctl).with_context(|| {
        format!("run {} ({} = {}, {} seed {})", run.key, run.parameter.label(), run.value, run.packing, run.seed)
    })?;
    if !r.partial {
        let p = result_path(dir, &run.key);
        std::fs::create_dir_all(p.parent().expect("parent"))?;
        write_atomic(&p, &serde_json::to_string_pretty(&r)?)?;
    }
    Ok(r)
}

/// Prints a line above the progress bar (or to stderr when there is no terminal).
fn say(pb: &ProgressBar, line: String) {
    if pb.is_hidden() {
        eprintln!("{line}");
    } else {
        pb.println(line);
    }
}

/// Options of a study run.
pub struct Options {
    /// Output folder.
    pub out: PathBuf,
    /// No progress output.
    pub quiet: bool,
}

/// An exclusive claim on a study folder: `DIR/.rodbox.lock` holds the owner's pid and is removed
/// when the guard drops. A lock whose process is gone (killed with `kill -9`) is taken over, so
/// resuming after a hard kill needs nothing by hand.
pub struct FolderLock {
    path: PathBuf,
}

/// Whether process `pid` is alive (Linux: `/proc/<pid>`; elsewhere assumed alive).
fn process_alive(pid: u32) -> bool {
    if cfg!(target_os = "linux") {
        Path::new("/proc").join(pid.to_string()).exists()
    } else {
        true
    }
}

impl FolderLock {
    /// Claims `dir` (created if needed) or refuses, naming the process that holds it.
    pub fn acquire(dir: &Path) -> Result<FolderLock> {
        use std::io::Write;
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let path = dir.join(".rodbox.lock");
        for _ in 0..2 {
            match std::fs::OpenOptions::new().write(true).create_new(true).open(&path) {
                Ok(mut f) => {
                    write!(f, "{}", std::process::id()).with_context(|| format!("writing {}", path.display()))?;
                    return Ok(FolderLock { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let holder = std::fs::read_to_string(&path).unwrap_or_default();
                    match holder.trim().parse::<u32>() {
                        Ok(pid) if pid != std::process::id() && process_alive(pid) => anyhow::bail!(
                            "{} is in use by another rodbox (pid {pid}, lock file {}): wait for it to finish, or \
                             choose another --out",
                            dir.display(),
                            path.display()
                        ),
                        _ => {
                            eprintln!(
                                "note: taking over the stale lock {} (holder `{}` is gone)",
                                path.display(),
                                holder.trim()
                            );
                            std::fs::remove_file(&path).with_context(|| format!("removing {}", path.display()))?;
                        }
                    }
                }
                Err(e) => return Err(e).with_context(|| format!("cannot write into {}", dir.display())),
            }
        }
        anyhow::bail!("could not lock {}", dir.display())
    }
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Runs (or resumes) a study and writes its outputs. Refuses a folder another process is
/// running a study in ([`FolderLock`]).
pub fn run_study(study: &StudySpec, opts: &Options, ctl: &RunControl) -> Result<StudyOutput> {
    let runs = rodbox_study::plan(study)?;
    let _lock = FolderLock::acquire(&opts.out)?;
    write_atomic(&opts.out.join("study.spec.json"), &serde_json::to_string_pretty(study)?)?;
    let todo: Vec<&RunSpec> = runs.iter().filter(|r| read_result(&opts.out, &r.key).is_none()).collect();
    let t0 = std::time::Instant::now();
    let pb = if opts.quiet { ProgressBar::hidden() } else { ProgressBar::new(runs.len() as u64) };
    pb.set_style(
        ProgressStyle::with_template("{prefix} [{bar:40}] {pos}/{len} runs (eta {eta})")
            .expect("template")
            .progress_chars("=> "),
    );
    pb.set_prefix(study.name.clone());
    pb.set_position((runs.len() - todo.len()) as u64);
    if todo.len() < runs.len() && !opts.quiet {
        say(&pb, format!("resuming: {} of {} runs already finished", runs.len() - todo.len(), runs.len()));
    }
    let errors: Vec<String> = todo
        .par_iter()
        .filter_map(|run| {
            if ctl.cancel.load(Ordering::Relaxed) {
                return None;
            }
            let t = std::time::Instant::now();
            match run_one(&opts.out, run, ctl) {
                Ok(r) => {
                    pb.inc(1);
                    if !opts.quiet && !r.partial {
                        say(
                            &pb,
                            format!(
                                "  {} = {:<6} {:<7} seed {}: K0 {:.3}  K_a {}  K_p peak {}  ({:.1} s){}",
                                run.parameter.label(),
                                run.value,
                                run.packing,
                                run.seed,
                                r.k0,
                                r.ka.map_or("-".into(), |v| format!("{v:.3}")),
                                r.kp_peak.map_or("-".into(), |v| format!("{v:.3}")),
                                t.elapsed().as_secs_f64(),
                                if r.branches.iter().any(|b| b.quasi_static.flagged) {
                                    "  [inertial number above 1e-3: flagged]"
                                } else {
                                    ""
                                }
                            ),
                        );
                    }
                    None
                }
                Err(e) => Some(format!("{e:#}")),
            }
        })
        .collect();
    pb.finish_and_clear();
    let out = write_aggregate(study, &runs, &opts.out)?;
    if !opts.quiet {
        println!(
            "{}: {} of {} runs finished in {:.1} s (this session)",
            study.name,
            out.finished,
            out.planned,
            t0.elapsed().as_secs_f64()
        );
    }
    if !errors.is_empty() {
        anyhow::bail!("{} run(s) failed:\n{}", errors.len(), errors.join("\n"));
    }
    Ok(out)
}

/// Aggregates the finished runs of `runs` found in `dir` into study.json, study.md and plots.
pub fn write_aggregate(study: &StudySpec, runs: &[RunSpec], dir: &Path) -> Result<StudyOutput> {
    let results: Vec<Option<WallTestResult>> = runs.iter().map(|r| read_result(dir, &r.key)).collect();
    let rows = rodbox_study::aggregate(runs, &results);
    let conclusions = rodbox_study::conclusions(study.parameter, &rows);
    let out = StudyOutput {
        study: study.clone(),
        planned: runs.len(),
        finished: results.iter().filter(|r| r.is_some()).count(),
        rows,
        conclusions,
    };
    write_atomic(&dir.join("study.json"), &serde_json::to_string_pretty(&out)?)?;
    write_plots(study, runs, &results, &out.rows, dir)?;
    write_atomic(&dir.join("study.md"), &markdown(&out))?;
    Ok(out)
}

fn f3(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| format!("{x:.3}"))
}

fn with_ci(v: Option<f64>, ci: Option<(f64, f64)>) -> String {
    match (v, ci) {
        (Some(v), Some((lo, hi))) => format!("{v:.3} [{lo:.3}, {hi:.3}]"),
        (Some(v), None) => format!("{v:.3}"),
        _ => "-".into(),
    }
}

fn markdown(o: &StudyOutput) -> String {
    let s = &o.study;
    let mut md = format!("# Study `{}`\n\n{}\n\n", s.name, s.description);
    if o.finished < o.planned {
        md.push_str(&format!(
            "> **Incomplete**: {} of {} runs finished. Run the same command again to resume.\n\n",
            o.finished, o.planned
        ));
    }
    if s.parameter == Parameter::DiameterMm {
        md.push_str(&format!(
            "Domain: **{:?}** ({}).\n\n",
            s.domain,
            if s.domain == rodbox_study::Domain::Scaled {
                "rod count kept, the box scales with d"
            } else {
                "the box is kept, the rod count scales"
            }
        ));
    }
    md.push_str(&format!(
        "Backfill {} × {} rods, wall speeds {:.1} mm/s (active, to dH/H = {}) and {:.1} mm/s (passive, to dH/H = {}); random packings: {} seeds, mean and 95 % interval (Student t). Coulomb with δ = atan(μ_wall) = {:.1}°.\n\n",
        s.base.columns, s.base.layers, s.base.active_speed_m_per_s * 1e3, s.base.active_max_ratio, s.base.passive_speed_m_per_s * 1e3, s.base.passive_max_ratio, s.seeds.len(), s.base.wall_friction.atan().to_degrees()
    ));
    md.push_str(&format!("| {} | packing | n | K0 | K_a | Coulomb K_a | K_p peak | K_p residual | Coulomb K_p | max inertial number |\n|---|---|---|---|---|---|---|---|---|---|\n", s.parameter.label()));
    for r in o.rows.iter().filter(|r| r.kind == "mean") {
        md.push_str(&format!(
            "| {} | {} | {} | {:.3} | {} | {} | {} | {} | {} | {:.1e}{} |\n",
            r.value,
            r.packing,
            r.seed,
            r.k0,
            with_ci(r.ka, r.ka_ci95),
            f3(r.coulomb_ka),
            with_ci(r.kp_peak, r.kp_peak_ci95),
            with_ci(r.kp_residual, r.kp_residual_ci95),
            f3(r.coulomb_kp),
            r.inertial_number,
            if r.flagged { " **flagged**" } else { "" }
        ));
    }
    md.push_str("\nFlagged rows broke the quasi-static limit (inertial number > 1e-3) in at least one run; they are kept, not hidden, and should be rerun slower. I ≤ 1e-3 is necessary, not sufficient: `rodbox run FILE --certify --members N` measures a run's rate effect (half speed) against its own chaotic scatter. Single runs of a random packing scatter from chaos alone: read the intervals, not single runs.\n\n");
    md.push_str("## Paper conclusions\n\n| finding | reproduced here | evidence |\n|---|---|---|\n");
    for c in &o.conclusions {
        md.push_str(&format!("| {} | {} | {} |\n", c.claim, c.reproduced, c.evidence));
    }
    md.push_str("\nVerdicts are computed from the data: a trend counts as reproduced when the fitted slope has the paper's sign and its 95 % interval excludes zero.\n\n");
    md.push_str("## Plots\n\n![K_a](ka.svg)\n\n![K_p](kp.svg)\n\n![K_h curves](curves.svg)\n\n## Runs\n\n| value | packing | seed | K0 | K_a | K_p peak | K_p residual | inertial number | key |\n|---|---|---|---|---|---|---|---|---|\n");
    for r in o.rows.iter().filter(|r| r.kind == "run") {
        md.push_str(&format!(
            "| {} | {} | {} | {:.3} | {} | {} | {} | {:.1e} | `{}` |\n",
            r.value,
            r.packing,
            r.seed,
            r.k0,
            f3(r.ka),
            f3(r.kp_peak),
            f3(r.kp_residual),
            r.inertial_number,
            r.key.clone().unwrap_or_default()
        ));
    }
    md
}

fn write_plots(
    study: &StudySpec,
    runs: &[RunSpec],
    results: &[Option<WallTestResult>],
    rows: &[Row],
    dir: &Path,
) -> Result<()> {
    let [ka, kp] = rodbox_study::plots::trend_charts(study, rows);
    write_atomic(&dir.join("ka.svg"), &ka.to_svg())?;
    write_atomic(&dir.join("kp.svg"), &kp.to_svg())?;
    write_atomic(&dir.join("curves.svg"), &rodbox_study::plots::curves_svg(study, runs, results))?;
    Ok(())
}
