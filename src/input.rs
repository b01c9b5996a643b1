//! Reading scenario files: JSON paths in errors, a byte-order mark accepted, `packing.csv` paths
//! resolved relative to the file.

use anyhow::{Context, Result};
use rodbox_scenarios::{Scenario, ScenarioSpec};
use std::path::Path;

/// Reads and validates a scenario file. A wall test may name a CSV of imaged rods
/// (`{"packing": {"type": "csv", "path": "rods.csv"}}`), read relative to the scenario file.
pub fn read_scenario(path: &Path) -> Result<ScenarioSpec> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading scenario {}", path.display()))?;
    scenario_from_text(&text, path.parent().unwrap_or(Path::new(".")))
        .with_context(|| format!("in scenario {}", path.display()))
}

/// Parses and validates scenario JSON text, reading a `packing.csv` path relative to `base`.
pub fn scenario_from_text(text: &str, base: &Path) -> Result<ScenarioSpec> {
    let mut v = rodbox_scenarios::input::parse_value(text)?;
    if let Some(p) = v.get_mut("packing") {
        if p.get("type").and_then(|t| t.as_str()) == Some("csv") {
            let rel = p.get("path").and_then(|x| x.as_str()).context("packing.path is missing for packing type csv")?;
            let full = base.join(rel);
            let csv =
                std::fs::read_to_string(&full).with_context(|| format!("reading packing.path {}", full.display()))?;
            let disks = rodbox_packing::parse_csv(&csv).with_context(|| format!("in {}", full.display()))?;
            *p = serde_json::json!({"type": "disks", "disks": disks});
        }
    }
    let spec = ScenarioSpec::from_value(v)?;
    spec.validate()?;
    Ok(spec)
}

/// Why the inputs of a direct shear diagnosis could not be read ([`read_diagnosis_cases`]).
#[derive(Debug)]
#[non_exhaustive]
pub enum DiagnosisInputError {
    /// A file could not be read.
    Io {
        /// The path.
        path: String,
        /// The error.
        source: std::io::Error,
    },
    /// A recording is unreadable.
    Recording(rodbox_diagnose::RecordingError),
    /// A packing is unreadable.
    Parse(String),
}

impl std::fmt::Display for DiagnosisInputError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Io { path, source } => write!(f, "{path}: {source}"),
            Self::Recording(e) => e.fmt(f),
            Self::Parse(s) => f.write_str(s),
        }
    }
}

impl std::error::Error for DiagnosisInputError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Io { source, .. } => Some(source),
            Self::Recording(e) => e.source(),
            Self::Parse(_) => None,
        }
    }
}

fn read_text(p: &Path) -> Result<String, DiagnosisInputError> {
    std::fs::read_to_string(p).map_err(|e| DiagnosisInputError::Io { path: p.display().to_string(), source: e })
}

/// Reads the recordings of a direct shear diagnosis (and, for each, an optional packing CSV
/// `x_m,y_m,radius_m`, e.g. the settled positions) into the inputs of
/// [`rodbox_diagnose::diagnose()`]. `normal_stress_kpa` applies to every recording (None: from the
/// file names `sigma_<Pa>.csv`); `columns` are `quantity=HEADER` overrides.
pub fn read_diagnosis_cases(
    recordings: &[std::path::PathBuf],
    packings: &[Option<std::path::PathBuf>],
    normal_stress_kpa: Option<f64>,
    columns: &[String],
) -> Result<Vec<rodbox_diagnose::CaseInput>, DiagnosisInputError> {
    let mut inputs = Vec::new();
    for (i, p) in recordings.iter().enumerate() {
        let name = p.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let recording = rodbox_diagnose::parse_recording(&read_text(p)?, &name, normal_stress_kpa, columns)
            .map_err(DiagnosisInputError::Recording)?;
        let packing = match packings.get(i).cloned().flatten() {
            Some(pp) => Some(
                rodbox_packing::parse_csv(&read_text(&pp)?)
                    .map_err(|e| DiagnosisInputError::Parse(format!("{}: {e}", pp.display())))?,
            ),
            None => None,
        };
        inputs.push(rodbox_diagnose::CaseInput { recording, packing });
    }
    Ok(inputs)
}
