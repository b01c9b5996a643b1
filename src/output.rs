//! Writing scenario results: result.json beside the report files each scenario makes
//! ([`Outcome::report`]: curves.csv, report.md, SVG plots); likewise a diagnosis's
//! diagnosis.json beside its report files ([`write_diagnosis`]).
//!
//! Files are written atomically (temporary file, then rename), so an interrupted run never
//! leaves a half-written file behind.

use anyhow::{Context, Result};
use rodbox_scenarios::{Outcome, ReportFile, ScenarioResult};
use serde::Serialize;
use std::path::Path;

/// Writes `text` to `path` atomically.
pub fn write_atomic(path: &Path, text: &str) -> Result<()> {
    Ok(rodbox_study::runner::write_atomic(path, text)?)
}

/// The envelope of every result.json: the rodbox version beside the result's own fields (which
/// include `partial` and `wall_s`).
#[derive(Serialize)]
pub struct Envelope<'a, T: Serialize> {
    /// rodbox version.
    pub rodbox_version: &'a str,
    /// The result (inputs echoed inside).
    #[serde(flatten)]
    pub result: &'a T,
}

/// Writes every output of a scenario into `dir`: result.json and the scenario's report files.
pub fn write_scenario(dir: &Path, res: &ScenarioResult) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    write_atomic(&dir.join("result.json"), &envelope_json(res)?)?;
    for f in res.report() {
        write_atomic(&dir.join(&f.name), &f.text)?;
    }
    Ok(())
}

/// Writes a diagnosis into `dir` (created if need be): `diagnosis.json` (the value) and its
/// report files (`diagnosis.md`, the SVG overlays: [`rodbox_diagnose::Diagnosis::report`],
/// [`rodbox_diagnose::WallDiagnosis::report`]).
pub fn write_diagnosis<T: Serialize>(dir: &Path, value: &T, report: &[ReportFile]) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    write_atomic(&dir.join("diagnosis.json"), &serde_json::to_string_pretty(value)?)?;
    for f in report {
        write_atomic(&dir.join(&f.name), &f.text)?;
    }
    Ok(())
}

/// The text of a scenario's result.json.
pub fn envelope_json(res: &ScenarioResult) -> Result<String> {
    Ok(serde_json::to_string_pretty(&Envelope { rodbox_version: env!("CARGO_PKG_VERSION"), result: res })?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn biaxial_outputs_are_written() {
        let mut s = rodbox_scenarios::biaxial::BiaxialSpec::default();
        s.columns = 8;
        s.layers = 8;
        s.confining_stress_pa = 10e3;
        s.axial_strain_rate = 0.2;
        s.max_axial_strain = 0.005;
        s.samples = 10;
        let r = rodbox_scenarios::biaxial::run(&s, &rodbox_scenarios::RunControl::default()).unwrap();
        let dir = std::env::temp_dir().join(format!("rodbox-biaxial-out-{}", std::process::id()));
        write_scenario(&dir, &ScenarioResult::Biaxial(r)).unwrap();
        for f in ["result.json", "curves.csv", "report.md", "phi_mob.svg", "stresses.svg", "volumetric_strain.svg"] {
            assert!(dir.join(f).exists(), "{f} missing");
        }
        let csv = std::fs::read_to_string(dir.join("curves.csv")).unwrap();
        assert!(csv.starts_with("axial_strain,sigma1_kpa,sigma1_bottom_kpa,sigma3_kpa,"), "{csv}");
        assert_eq!(csv.lines().count(), 12, "header, the consolidated state and 10 records");
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("result.json")).unwrap()).unwrap();
        assert_eq!(v["scenario"], "biaxial");
        assert!(v["phi_peak_deg"].is_number() && v["rankine_ka_residual"].is_number());
        let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
        assert!(md.contains("φ_peak") && md.contains("Consolidation: converged"), "{md}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
