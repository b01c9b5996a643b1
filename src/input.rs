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
