//! # rodbox-py
//!
//! The native half of the `rodbox` Python package (`rodbox._native`). It is deliberately thin:
//! every function takes JSON text, runs one of the library entry points the CLI runs
//! ([`Scenario::run`], [`rodbox::study_run::run_study`], [`rodbox_diagnose::diagnose()`] /
//! [`rodbox_diagnose::diagnose_wall`]) and returns the JSON the CLI would write. The pure-Python
//! package (`python/rodbox/`) turns that JSON into result objects and numpy arrays, so the
//! conversion code lives where numpy and pandas are, and the numbers a Python user sees are the
//! same serialised numbers as the CLI's `result.json` (no second conversion path to drift).
//!
//! Why a worker thread: a run takes seconds to hours. It runs on its own thread while the
//! calling thread, with the GIL released, waits on a channel in 50 ms slices; between slices it
//! takes the GIL back to run Python's signal handlers (`check_signals`: Ctrl-C in a notebook) and
//! to call the progress callback. A `KeyboardInterrupt` sets the run's cancel flag; the driver
//! then returns its partial result (marked `partial`), which is handed back with `interrupted =
//! true`. A second Ctrl-C while the partial result is being finished raises at once. The progress
//! callback is called from the calling thread, never from the worker, so a callback that raises
//! cancels the run and its exception propagates normally.
//!
//! Errors become the Python classes of `rodbox._errors` (`InputError` subclasses `ValueError`)
//! and carry the library's message: the field, the value and the allowed range.
#![forbid(unsafe_code)]

use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError};
use pyo3::prelude::*;
use rodbox_scenarios::{RunControl, Scenario, ScenarioError, ScenarioResult, ScenarioSpec};
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// How often the calling thread looks at signals and progress while a run is going.
const POLL: Duration = Duration::from_millis(50);

/// A Python exception of class `kind` from `rodbox._errors`, with message `msg`.
fn py_error(py: Python<'_>, kind: &str, msg: String) -> PyErr {
    let made = py
        .import("rodbox._errors")
        .and_then(|m| m.getattr(kind))
        .and_then(|cls| cls.call1((msg.clone(),)))
        .map(PyErr::from_value);
    match made {
        Ok(e) => e,
        Err(import_failed) => import_failed,
    }
}

/// The class of a scenario error: bad input is an `InputError` (a `ValueError`).
fn scenario_kind(e: &ScenarioError) -> &'static str {
    match e {
        ScenarioError::Input(_) | ScenarioError::Packing(_) => "InputError",
        ScenarioError::Sim(_) => "SimulationError",
        _ => "RodboxError",
    }
}

/// The class of an error from the root crate's (anyhow) study runner, by the typed error
/// inside it.
fn anyhow_kind(e: &anyhow::Error) -> &'static str {
    for cause in e.chain() {
        if let Some(s) = cause.downcast_ref::<ScenarioError>() {
            return scenario_kind(s);
        }
        if cause.downcast_ref::<rodbox_core::InputError>().is_some()
            || cause.downcast_ref::<rodbox_study::StudyError>().is_some()
            || cause.downcast_ref::<serde_json::Error>().is_some()
        {
            return "InputError";
        }
    }
    "RodboxError"
}

/// The class of a diagnosis error (`Cancelled` is not a class: it becomes a KeyboardInterrupt).
fn diagnose_kind(e: &rodbox_diagnose::DiagnoseError) -> &'static str {
    use rodbox_diagnose::DiagnoseError;
    match e {
        DiagnoseError::Scenario(s) => scenario_kind(s),
        DiagnoseError::Cancelled => "Cancelled",
        _ => "InputError",
    }
}

/// The class of a diagnosis error read from files.
fn input_kind(e: &rodbox::input::DiagnosisInputError) -> &'static str {
    match e {
        rodbox::input::DiagnosisInputError::Io { .. } => "OSError",
        _ => "InputError",
    }
}

/// Parses a scenario from JSON text, resolving a `packing.csv` path against `base` (the folder
/// of the scenario file; the working directory for a dict), and validates it: the CLI's own
/// reader, which names the JSON path of a wrong field.
fn read_scenario(text: &str, base: &Path, origin: &str) -> Result<ScenarioSpec, String> {
    rodbox::input::scenario_from_text(text, base).map_err(|e| format!("in {origin}: {e:#}"))
}

/// Where the progress shown to Python comes from.
enum Probe {
    /// No progress callback.
    None,
    /// The driver's own progress reports (the latest one since the last poll).
    Driver(Py<PyAny>),
    /// A function polled from the calling thread (e.g. the share of a study's runs on disk); its
    /// argument is true for the last call, once the job is done.
    Poll(Py<PyAny>, Box<dyn FnMut(bool) -> Option<(f64, String)> + Send>),
}

/// Runs `job` on a worker thread with a fresh [`RunControl`], polling signals and progress from
/// the calling thread (see the crate docs). Returns the job's value and whether a Ctrl-C
/// interrupted it.
fn drive<T, F>(py: Python<'_>, probe: Probe, job: F) -> PyResult<(T, bool)>
where
    T: Send + 'static,
    F: FnOnce(RunControl) -> T + Send + 'static,
{
    let mut ctl = RunControl::default();
    let cancel = ctl.cancel.clone();
    let latest: Arc<Mutex<Option<(f64, String)>>> = Arc::new(Mutex::new(None));
    if matches!(probe, Probe::Driver(_)) {
        let slot = latest.clone();
        ctl.progress = Some(Arc::new(move |f, phase| {
            if let Ok(mut g) = slot.lock() {
                *g = Some((f, phase.to_string()));
            }
        }));
    }
    let (tx, mut rx) = mpsc::channel();
    let worker = std::thread::Builder::new()
        .name("rodbox-run".into())
        .spawn(move || {
            let _ = tx.send(job(ctl));
        })
        .map_err(|e| PyRuntimeError::new_err(format!("cannot start the run's thread: {e}")))?;
    let mut probe = probe;
    let mut report = |py: Python<'_>, last: bool| -> PyResult<()> {
        let (cb, next) = match &mut probe {
            Probe::None => return Ok(()),
            Probe::Driver(cb) => (&*cb, latest.lock().ok().and_then(|mut g| g.take())),
            Probe::Poll(cb, f) => {
                let next = f(last);
                (&*cb, next)
            }
        };
        if let Some((f, phase)) = next {
            cb.call1(py, (f, phase))?;
        }
        Ok(())
    };
    let mut interrupted = false;
    let mut failure: Option<PyErr> = None;
    loop {
        // the receiver travels into the GIL-free closure and back (it is Send, not Sync)
        let (got, back) = py.detach(move || {
            let got = rx.recv_timeout(POLL);
            (got, rx)
        });
        rx = back;
        match got {
            Ok(value) => {
                let _ = worker.join();
                if failure.is_none() {
                    if let Err(e) = report(py, true) {
                        failure = Some(e);
                    }
                }
                return match failure {
                    Some(e) => Err(e),
                    None => Ok((value, interrupted)),
                };
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => {
                return Err(PyRuntimeError::new_err("the run's thread stopped without a result (a panic in rodbox)"));
            }
        }
        if let Err(e) = py.check_signals() {
            let already = cancel.swap(true, Ordering::SeqCst);
            if already || !e.is_instance_of::<PyKeyboardInterrupt>(py) {
                // a second Ctrl-C, or another signal's exception: stop waiting (the worker sees
                // the cancel flag and ends on its own)
                return Err(e);
            }
            interrupted = true;
        }
        if failure.is_none() && !cancel.load(Ordering::SeqCst) {
            if let Err(e) = report(py, false) {
                cancel.store(true, Ordering::SeqCst);
                failure = Some(e);
            }
        }
    }
}

/// Runs a scenario given as JSON text; returns `(result_json, interrupted)`.
///
/// `result_json` is the envelope of the CLI's `result.json` (version, `partial`, `wall_s` and the
/// result). `base_dir` resolves a `packing.csv` path; `out`, when given, receives the CLI's files
/// (result.json, curves.csv, report.md, plots).
#[pyfunction]
#[pyo3(signature = (spec_json, base_dir=None, origin=None, out=None, progress=None))]
fn run_scenario(
    py: Python<'_>,
    spec_json: &str,
    base_dir: Option<PathBuf>,
    origin: Option<String>,
    out: Option<PathBuf>,
    progress: Option<Py<PyAny>>,
) -> PyResult<(String, bool)> {
    let origin = origin.unwrap_or_else(|| "the scenario".into());
    let base = base_dir.unwrap_or_else(|| PathBuf::from("."));
    let spec = read_scenario(spec_json, &base, &origin).map_err(|m| py_error(py, "InputError", m))?;
    let probe = progress.map_or(Probe::None, Probe::Driver);
    let (res, interrupted) = drive(py, probe, move |ctl| spec.run(&ctl))?;
    let res = res.map_err(|e| py_error(py, scenario_kind(&e), e.to_string()))?;
    if let Some(dir) = &out {
        rodbox::output::write_scenario(dir, &res).map_err(|e| py_error(py, "OSError", format!("{e:#}")))?;
    }
    let json = envelope(&res).map_err(|e| py_error(py, "RodboxError", e.to_string()))?;
    Ok((json, interrupted))
}

/// Runs (or resumes) a study: `target` is a built-in name or a file path, or study JSON when
/// `is_json`. Returns `(study_json, interrupted)`: the CLI's study.json.
#[pyfunction]
#[pyo3(signature = (target, is_json, out, threads=None, quick=false, progress=None))]
fn run_study(
    py: Python<'_>,
    target: String,
    is_json: bool,
    out: PathBuf,
    threads: Option<usize>,
    quick: bool,
    progress: Option<Py<PyAny>>,
) -> PyResult<(String, bool)> {
    use rodbox::study_run;
    let study = if is_json {
        let s: rodbox_study::StudySpec =
            serde_path_to_error::deserialize(&mut serde_json::Deserializer::from_str(&target)).map_err(|e| {
                py_error(py, "InputError", format!("in the study: field `{}`: {}", e.path(), e.inner()))
            })?;
        s.validate().map_err(|e| py_error(py, "InputError", format!("in the study `{}`: {e}", s.name)))?;
        s
    } else {
        // load only reads and checks the file: every failure is the caller's input
        study_run::load(&target).map_err(|e| py_error(py, "InputError", format!("{e:#}")))?
    };
    let study = if quick { study.quick() } else { study };
    if threads == Some(0) {
        return Err(py_error(py, "InputError", "`threads` = 0 is out of range: allowed >= 1".into()));
    }
    let planned = rodbox_study::plan(&study).map_err(|e| py_error(py, "InputError", e.to_string()))?.len();
    // progress: the share of planned runs whose result is on disk (runs go in parallel, so one
    // run's own fraction says little); looked at every 10th poll (0.5 s)
    let probe = match progress {
        None => Probe::None,
        Some(cb) => {
            let runs_dir = out.join("runs");
            let mut polls = 0usize;
            let mut shown = -1.0;
            Probe::Poll(
                cb,
                Box::new(move |done| {
                    polls += 1;
                    if !done && polls % 10 != 1 {
                        return None;
                    }
                    let f = finished_runs(&runs_dir, planned);
                    (f != shown).then(|| {
                        shown = f;
                        (f, "study".to_string())
                    })
                }),
            )
        }
    };
    let (res, interrupted) = drive(py, probe, move |ctl| {
        let go = || study_run::run_study(&study, &study_run::Options { out: out.clone(), quiet: true }, &ctl);
        let mut b = rayon::ThreadPoolBuilder::new();
        if let Some(n) = threads {
            b = b.num_threads(n);
        }
        match b.build() {
            Ok(pool) => pool.install(go),
            Err(e) => Err(anyhow::Error::msg(format!("building the thread pool: {e}"))),
        }
    })?;
    let o = res.map_err(|e| py_error(py, anyhow_kind(&e), format!("{e:#}")))?;
    let json = serde_json::to_string(&o).map_err(|e| py_error(py, "RodboxError", e.to_string()))?;
    Ok((json, interrupted))
}

/// The CLI's result.json text of a scenario result.
fn envelope(res: &ScenarioResult) -> anyhow::Result<String> {
    rodbox::output::envelope_json(res)
}

/// Share of `planned` runs with a result.json under `runs_dir`.
fn finished_runs(runs_dir: &Path, planned: usize) -> f64 {
    let n = std::fs::read_dir(runs_dir)
        .map(|d| d.filter_map(|e| e.ok()).filter(|e| e.path().join("result.json").exists()).count())
        .unwrap_or(0);
    if planned == 0 {
        1.0
    } else {
        (n as f64 / planned as f64).min(1.0)
    }
}

/// Diagnoses recordings against a scenario (JSON text); returns `(diagnosis_json, interrupted)`:
/// the CLI's diagnosis.json, also written with diagnosis.md and the overlays into `out`.
///
/// `config_json` overrides fields of the diagnosis settings (`DiagnoseConfig` of a direct shear,
/// `WallDiagnoseConfig` of a wall test) other than the scenario.
#[pyfunction]
#[pyo3(signature = (scenario_json, base_dir, origin, recordings, out, packings=Vec::new(), normal_stress_kpa=None,
                    columns=Vec::new(), fit_stiffness=false, config_json=None, progress=None))]
fn diagnose(
    py: Python<'_>,
    scenario_json: &str,
    base_dir: PathBuf,
    origin: String,
    recordings: Vec<PathBuf>,
    out: PathBuf,
    packings: Vec<PathBuf>,
    normal_stress_kpa: Option<f64>,
    columns: Vec<String>,
    fit_stiffness: bool,
    config_json: Option<String>,
    progress: Option<Py<PyAny>>,
) -> PyResult<(String, bool)> {
    let input = |m: String| py_error(py, "InputError", m);
    let spec = read_scenario(scenario_json, &base_dir, &origin).map_err(input)?;
    if recordings.is_empty() {
        return Err(input("`recordings`: no recording given (need at least one CSV)".into()));
    }
    let overrides: serde_json::Value = match &config_json {
        Some(t) => serde_json::from_str(t).map_err(|e| input(format!("`config` is not valid JSON: {e}")))?,
        None => serde_json::json!({}),
    };
    let with_overrides = |base: serde_json::Value| -> Result<serde_json::Value, String> {
        let mut v = base;
        if let (Some(dst), Some(src)) = (v.as_object_mut(), overrides.as_object()) {
            for (k, x) in src {
                if k == "scenario" {
                    return Err("`config.scenario`: give the scenario as the first argument, not in config".into());
                }
                if !dst.contains_key(k) {
                    return Err(format!("`config.{k}` is not a diagnosis setting (allowed: {})", keys(dst)));
                }
                dst.insert(k.clone(), x.clone());
            }
        }
        Ok(v)
    };
    let (res, interrupted) = match spec {
        ScenarioSpec::DirectShear(ds) => {
            if !packings.is_empty() && packings.len() != recordings.len() {
                return Err(input(format!(
                    "`packings`: give one packing per recording ({} packings for {} recordings)",
                    packings.len(),
                    recordings.len()
                )));
            }
            let base = rodbox_diagnose::DiagnoseConfig {
                scenario: ds,
                stiffness_evals: if fit_stiffness { 16 } else { 0 },
                ..Default::default()
            };
            let v = serde_json::to_value(&base).map_err(|e| input(e.to_string()))?;
            let cfg: rodbox_diagnose::DiagnoseConfig =
                serde_path_to_error::deserialize(with_overrides(v).map_err(input)?)
                    .map_err(|e| input(format!("`config.{}`: {}", e.path(), e.inner())))?;
            let packs: Vec<Option<PathBuf>> = if packings.is_empty() {
                vec![None; recordings.len()]
            } else {
                packings.into_iter().map(Some).collect()
            };
            let (r, interrupted) = drive(py, progress.map_or(Probe::None, Probe::Driver), move |ctl| {
                let inputs = rodbox::input::read_diagnosis_cases(&recordings, &packs, normal_stress_kpa, &columns)
                    .map_err(|e| (input_kind(&e), e.to_string()))?;
                let d = rodbox_diagnose::diagnose(&cfg, &inputs, &ctl).map_err(|e| (diagnose_kind(&e), e.to_string()))?;
                rodbox::output::write_diagnosis(&out, &d, &d.report()).map_err(|e| ("OSError", format!("{e:#}")))?;
                serde_json::to_string(&d).map_err(|e| ("RodboxError", e.to_string()))
            })?;
            (r, interrupted)
        }
        ScenarioSpec::RetainingWall(ws) => {
            if !packings.is_empty() || normal_stress_kpa.is_some() || fit_stiffness {
                return Err(input(
                    "`packings`, `normal_stress_kpa` and `fit_stiffness` apply to direct shear recordings, not to the wall test"
                        .into(),
                ));
            }
            let base = rodbox_diagnose::WallDiagnoseConfig { scenario: ws, ..Default::default() };
            let v = serde_json::to_value(&base).map_err(|e| input(e.to_string()))?;
            let cfg: rodbox_diagnose::WallDiagnoseConfig =
                serde_path_to_error::deserialize(with_overrides(v).map_err(input)?)
                    .map_err(|e| input(format!("`config.{}`: {}", e.path(), e.inner())))?;
            drive(py, progress.map_or(Probe::None, Probe::Driver), move |ctl| {
                wall_diagnosis(&cfg, &recordings, &columns, &out, &ctl)
            })?
        }
        other => {
            return Err(input(format!(
                "{origin}: diagnose needs a direct_shear or retaining_wall scenario (not {})",
                other.name()
            )))
        }
    };
    match res {
        Ok(json) => Ok((json, interrupted)),
        Err(("Cancelled", _)) => Err(PyKeyboardInterrupt::new_err("diagnosis interrupted")),
        Err((kind, msg)) => Err(py_error(py, kind, msg)),
    }
}

/// The keys of a JSON object, comma separated.
fn keys(m: &serde_json::Map<String, serde_json::Value>) -> String {
    m.keys().filter(|k| *k != "scenario").cloned().collect::<Vec<_>>().join(", ")
}

/// The CLI's wall diagnosis: parse each recording (a settling run gives γ and H when a force
/// column needs them), diagnose, write into `out`.
fn wall_diagnosis(
    cfg: &rodbox_diagnose::WallDiagnoseConfig,
    recordings: &[PathBuf],
    columns: &[String],
    out: &Path,
    ctl: &RunControl,
) -> Result<String, (&'static str, String)> {
    let mut norm = None;
    let mut recs = Vec::new();
    for p in recordings {
        let text = std::fs::read_to_string(p).map_err(|e| ("OSError", format!("reading {}: {e}", p.display())))?;
        let name = p.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let r = match rodbox_diagnose::parse_wall_recording(&text, &name, norm.as_ref(), columns) {
            Ok(r) => r,
            Err(rodbox_diagnose::RecordingError::NeedsNorm { .. }) if norm.is_none() => {
                norm = Some(
                    rodbox_diagnose::scenario_norm(&cfg.scenario, cfg.seed, ctl)
                        .map_err(|e| (diagnose_kind(&e), e.to_string()))?,
                );
                rodbox_diagnose::parse_wall_recording(&text, &name, norm.as_ref(), columns)
                    .map_err(|e| ("InputError", e.to_string()))?
            }
            Err(e) => return Err(("InputError", e.to_string())),
        };
        recs.push(r);
    }
    let d = rodbox_diagnose::diagnose_wall(cfg, &recs, ctl).map_err(|e| (diagnose_kind(&e), e.to_string()))?;
    rodbox::output::write_diagnosis(out, &d, &d.report()).map_err(|e| ("OSError", format!("{e:#}")))?;
    serde_json::to_string(&d).map_err(|e| ("RodboxError", e.to_string()))
}

/// The default settings of a diagnosis, as JSON: `direct_shear` or `retaining_wall`.
#[pyfunction]
fn diagnose_defaults(py: Python<'_>, scenario: &str) -> PyResult<String> {
    let v = match scenario {
        "direct_shear" => serde_json::to_value(rodbox_diagnose::DiagnoseConfig::default()),
        "retaining_wall" => serde_json::to_value(rodbox_diagnose::WallDiagnoseConfig::default()),
        other => {
            return Err(py_error(
                py,
                "InputError",
                format!("`scenario` = {other:?} is not allowed: direct_shear or retaining_wall"),
            ))
        }
    };
    let mut v = v.map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    if let Some(m) = v.as_object_mut() {
        m.remove("scenario");
    }
    Ok(v.to_string())
}

/// Parses and validates a scenario (JSON text) without running it; returns the full spec with
/// every default filled in, as JSON.
#[pyfunction]
#[pyo3(signature = (spec_json, base_dir=None, origin=None))]
fn check_scenario(
    py: Python<'_>,
    spec_json: &str,
    base_dir: Option<PathBuf>,
    origin: Option<String>,
) -> PyResult<String> {
    let origin = origin.unwrap_or_else(|| "the scenario".into());
    let base = base_dir.unwrap_or_else(|| PathBuf::from("."));
    let spec = read_scenario(spec_json, &base, &origin).map_err(|m| py_error(py, "InputError", m))?;
    serde_json::to_string(&spec).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// The native module `rodbox._native`.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(run_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(run_study, m)?)?;
    m.add_function(wrap_pyfunction!(diagnose, m)?)?;
    m.add_function(wrap_pyfunction!(diagnose_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(check_scenario, m)?)?;
    Ok(())
}
