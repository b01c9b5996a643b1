//! Model-form spread: how far two codes that implement the same model disagree on each feature.
//!
//! Two DEM codes given the same rig and contact law do not produce the same curve: after the rows
//! of a crystal re-register, each follows its own failure path, and that difference is
//! systematic (the replicates of one code agree with each other; measured on LAMMPS's
//! `direct-shear.in`: the residual within ±1.1 kPa over `-var JIT` replicates, against 2–10 kPa
//! between LAMMPS and rodbox). A scatter built from one code's own realisations cannot cover it,
//! so without a model-form term another code's null recording reads as missing physics (issue 19:
//! a LAMMPS null named `cohesion`, μ moved 0.38 → 0.53 by the base calibration).
//!
//! The term is a per-feature standard deviation, a fraction `c_j` of the feature's mean magnitude
//! over the recordings, added to every feature's sd. The fractions are **data**, not tuning: they
//! are estimated from null recordings of other codes (the rows of
//! `data/model_form_nulls.csv`: recording and rodbox at the true model, per null, curve and
//! feature, with every other part of the sd) by [`calibrate`], as the smallest `c_j` for which the
//! mean z² of feature `j` over those rows is at most 1, i.e. χ²/dof ≈ 1 on other codes' nulls. The
//! table [`MODEL_FORM`] is that estimate rounded up to 3 decimals; the test
//! `model_form_table_is_the_calibration_of_the_null_data` recomputes it from the file, so the table
//! cannot drift from its data. A feature whose codes agree within the other terms gets 0 and the
//! diagnosis's general 2 % tolerance applies (`DiagnoseConfig::model_tolerance`: the larger of the
//! two is used). The estimate is post-peak heavy as the physics says it should be: the peak and the
//! pre-peak slope are set by the contact law and the lattice, the post-peak path by chaos and by
//! how each code resolves the rows' re-registration at sharp edges.
//!
//! What it is not: a fit to one case. It is calibrated on nulls only (no effect concealed), and it
//! is a property of the features (how transferable each is between codes), used unchanged for
//! recordings of any code. Its limit is its data: LAMMPS is the one other code rodbox can run here,
//! so the fractions come from LAMMPS nulls (replicates and a time-step variant); a code whose
//! post-peak path differs more (YADE's end dilation differs from LAMMPS's by up to 1.1 mm on the
//! same rig, issue 19) would need its nulls added to the file.

use crate::features::{FEATURE_NAMES, NF};
use serde::{Deserialize, Serialize};

/// Relative model-form sd of each feature (order of [`FEATURE_NAMES`]), calibrated by
/// [`calibrate`] on `data/model_form_nulls.csv` and rounded up to 3 decimals.
pub const MODEL_FORM: [f64; NF] = [0.024, 0.005, 0.013, 0.018, 0.721, 0.046, 0.290, 0.081];

/// The calibration rows shipped with the crate (CSV, see [`parse_rows`]).
pub const NULL_DATA: &str = include_str!("../data/model_form_nulls.csv");

/// One feature of one curve of one null recording of another code, against rodbox at the true
/// model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NullRow {
    /// Which null recording (code and realisation).
    pub null: String,
    /// Normal stress of the curve (kPa).
    pub normal_stress_kpa: f64,
    /// Feature index (order of [`FEATURE_NAMES`]).
    pub feature: usize,
    /// The feature in the other code's recording.
    pub recording: f64,
    /// The feature of rodbox at the true model (mean over its realisations).
    pub simulation: f64,
    /// Every part of the feature's sd but the model-form term (realisation scatter, recording
    /// noise, quantisation).
    pub sd_other: f64,
    /// The feature's mean magnitude over that null's curves (the scale of the relative term).
    pub scale: f64,
}

/// Why a calibration file could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ModelFormError {
    /// A line has the wrong number of fields or a field is not a number / known feature.
    #[error("model-form data line {line}: {what}")]
    Line {
        /// 1-based line number.
        line: usize,
        /// What is wrong, with the value.
        what: String,
    },
}

/// Reads calibration rows: header `null,normal_stress_kpa,feature,recording,simulation,sd_other,scale`,
/// `#` lines are comments.
pub fn parse_rows(text: &str) -> Result<Vec<NullRow>, ModelFormError> {
    let mut rows = Vec::new();
    for (i, l) in text.lines().enumerate() {
        let l = l.trim();
        if l.is_empty() || l.starts_with('#') || l.starts_with("null,") {
            continue;
        }
        let f: Vec<&str> = l.split(',').map(str::trim).collect();
        let err = |what: String| ModelFormError::Line { line: i + 1, what };
        if f.len() != 7 {
            return Err(err(format!("{} fields, expected 7", f.len())));
        }
        let num = |k: usize| -> Result<f64, ModelFormError> {
            f[k].parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| err(format!("field {} = {:?} is not a finite number", k + 1, f[k])))
        };
        let feature = FEATURE_NAMES
            .iter()
            .position(|n| *n == f[2])
            .ok_or_else(|| err(format!("feature = {:?} is not one of {FEATURE_NAMES:?}", f[2])))?;
        rows.push(NullRow {
            null: f[0].to_string(),
            normal_stress_kpa: num(1)?,
            feature,
            recording: num(3)?,
            simulation: num(4)?,
            sd_other: num(5)?,
            scale: num(6)?,
        });
    }
    Ok(rows)
}

/// Mean z² of `rows` with the relative model-form sd `c`.
pub fn mean_z2(rows: &[&NullRow], c: f64) -> f64 {
    let s: f64 = rows
        .iter()
        .map(|r| {
            let var = r.sd_other.powi(2) + (c * r.scale).powi(2);
            (r.simulation - r.recording).powi(2) / var.max(f64::MIN_POSITIVE)
        })
        .sum();
    s / rows.len().max(1) as f64
}

/// Per feature, the smallest relative model-form sd `c ≥ 0` with mean z² ≤ 1 over the rows of that
/// feature (bisection; 0 where the other terms already give mean z² ≤ 1 or there is no row).
pub fn calibrate(rows: &[NullRow]) -> [f64; NF] {
    let mut out = [0.0; NF];
    for (j, o) in out.iter_mut().enumerate() {
        let rj: Vec<&NullRow> = rows.iter().filter(|r| r.feature == j && r.scale > 0.0).collect();
        if rj.is_empty() || mean_z2(&rj, 0.0) <= 1.0 {
            continue;
        }
        let (mut lo, mut hi) = (0.0, 1.0);
        while mean_z2(&rj, hi) > 1.0 {
            hi *= 2.0;
        }
        for _ in 0..60 {
            let m = 0.5 * (lo + hi);
            if mean_z2(&rj, m) > 1.0 {
                lo = m;
            } else {
                hi = m;
            }
        }
        *o = hi;
    }
    out
}

/// `c` rounded up to 3 decimals (the form of [`MODEL_FORM`]).
pub fn round_up(c: &[f64; NF]) -> [f64; NF] {
    c.map(|x| (x * 1000.0 - 1e-9).ceil().max(0.0) / 1000.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(f: usize, rec: f64, sim: f64, sd: f64, scale: f64) -> NullRow {
        NullRow {
            null: "t".into(),
            normal_stress_kpa: 1.0,
            feature: f,
            recording: rec,
            simulation: sim,
            sd_other: sd,
            scale,
        }
    }

    #[test]
    fn calibrate_gives_unit_mean_z2_and_zero_where_the_codes_agree() {
        // feature 4 misses by 3 and 5 with sd 1 on scale 10; feature 1 within its sd
        let rows = vec![row(4, 0.0, 3.0, 1.0, 10.0), row(4, 0.0, 5.0, 1.0, 10.0), row(1, 0.0, 0.5, 1.0, 10.0)];
        let c = calibrate(&rows);
        assert_eq!(c[1], 0.0);
        let r4: Vec<&NullRow> = rows.iter().filter(|r| r.feature == 4).collect();
        assert!((mean_z2(&r4, c[4]) - 1.0).abs() < 1e-9, "{}", mean_z2(&r4, c[4]));
        // (9 + 25)/2 = 17 = 1 + 100 c² on average, so c is near 0.4 (exact for equal sd)
        assert!(c[4] > 0.35 && c[4] < 0.45, "{}", c[4]);
        assert_eq!(round_up(&[0.4001, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0])[0], 0.401);
        assert_eq!(round_up(&[0.0, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0])[2], 0.1);
    }

    #[test]
    fn parse_rows_names_the_line_and_the_field() {
        let e = parse_rows("null,normal_stress_kpa,feature,recording,simulation,sd_other,scale\na,1,peak,x,1,1,1")
            .unwrap_err();
        assert!(e.to_string().contains("line 2") && e.to_string().contains("\"x\""), "{e}");
        let e = parse_rows("a,1,bogus,1,1,1,1").unwrap_err();
        assert!(e.to_string().contains("bogus"), "{e}");
        assert_eq!(parse_rows("# c\na,27.24,residual,1,2,0.5,3").unwrap()[0].feature, 4);
    }

    #[test]
    fn model_form_table_is_the_calibration_of_the_null_data() {
        let rows = parse_rows(NULL_DATA).expect("the shipped calibration data parse");
        assert!(rows.len() >= NF * 8, "calibration rows: {}", rows.len());
        let c = round_up(&calibrate(&rows));
        assert_eq!(c, MODEL_FORM, "MODEL_FORM must be round_up(calibrate(data/model_form_nulls.csv))");
    }
}
