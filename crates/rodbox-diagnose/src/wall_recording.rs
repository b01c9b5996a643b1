//! Retaining-wall recordings: the reader (same unit and column rules as the direct shear reader)
//! and their region features (K0, mobilisation displacement, active plateau, passive peak,
//! residual).
//!
//! A wall recording has one row per sample with the wall displacement (`wall_displacement_mm`,
//! `_m`, `_cm`, `_um`, or `name [unit]`), **+ away from the backfill** (the active direction;
//! a passive test has negative displacements, or positive ones with `passive` in the file name
//! is *not* guessed: give the sign), and either the horizontal wall force (`wall_force_N`, `_kN`,
//! `_MN`) or the earth-pressure coefficient itself (a column `k`, `k_h`, `K [-]`, dimensionless).
//! A two-axis load cell's vertical wall force (`wall_vertical_force_N`, or `k_v` in K's
//! normalisation) is read where present: it is what a wall's friction carries, the one quantity
//! that tells wall friction from everything else that lowers or raises K.
//! A force is turned into `K = 2F/(γ·H²·t)` with the backfill's unit weight γ, height H and the rod
//! length t ([`WallNorm`], from the scenario), as rodbox's own wall test does. Overrides
//! `wall_displacement=HEADER`, `wall_force=HEADER`, `k=HEADER`, `wall_vertical_force=HEADER`,
//! `k_v=HEADER` map other labs' names. Errors
//! name the file and the column ([`RecordingError`]).
//!
//! These features are what the wall test's diagnosis compares ([`crate::wall_diagnose`]: it
//! locates the mismatch by region; candidate fitting runs on direct shear recordings only so far).

use crate::recording::{split_unit, RecordingError};
use serde::{Deserialize, Serialize};

/// What turns a wall force into an earth-pressure coefficient: `K = 2F/(γ·H²·t)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WallNorm {
    /// Unit weight of the backfill γ (N/m³).
    pub unit_weight_n_per_m3: f64,
    /// Backfill height H (m).
    pub height_m: f64,
    /// Out-of-plane thickness, the rod length t (m).
    pub thickness_m: f64,
}

/// One wall recording, displacement in mm (+ away from the backfill) and K.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WallRecording {
    /// Name (file name).
    pub name: String,
    /// Wall displacement (mm), + away from the backfill.
    pub u_mm: Vec<f64>,
    /// Earth-pressure coefficient.
    pub k: Vec<f64>,
    /// The vertical wall force (+ up or down: only its magnitude is compared) in K's
    /// normalisation, `2F_v/(γ·H²·t)`; empty where the recording has no such column.
    #[serde(default)]
    pub kv: Vec<f64>,
}

#[derive(Clone, Copy, PartialEq)]
enum Q {
    Displacement,
    Force,
    K,
    VForce,
    Kv,
}

impl Q {
    fn key(self) -> &'static str {
        match self {
            Q::Displacement => "wall_displacement",
            Q::Force => "wall_force",
            Q::K => "k",
            Q::VForce => "wall_vertical_force",
            Q::Kv => "k_v",
        }
    }
    fn aliases(self) -> &'static [&'static str] {
        match self {
            Q::Displacement => &["wall_displacement", "displacement", "wall_disp", "disp", "dx"],
            Q::Force => &["wall_force", "force", "horizontal_force", "fx"],
            Q::K => &["k", "k_h", "earth_pressure_coefficient"],
            Q::VForce => &["wall_vertical_force", "vertical_force", "wall_shear_force", "fy"],
            Q::Kv => &["k_v"],
        }
    }
    fn factor(self, unit: &str) -> Option<f64> {
        let u = unit.trim().to_lowercase();
        match self {
            Q::Displacement => match u.as_str() {
                "m" => Some(1e3),
                "mm" => Some(1.0),
                "cm" => Some(10.0),
                "um" | "µm" => Some(1e-3),
                _ => None,
            },
            Q::Force | Q::VForce => match u.as_str() {
                "n" => Some(1.0),
                "kn" => Some(1e3),
                "mn" => Some(1e6),
                _ => None,
            },
            Q::K | Q::Kv => match u.as_str() {
                "" | "-" | "1" => Some(1.0),
                _ => None,
            },
        }
    }
    fn allowed(self) -> &'static str {
        match self {
            Q::Displacement => "m, mm, cm, um",
            Q::Force | Q::VForce => "N, kN, MN",
            Q::K => "no unit (`k`, `k_h`, `k [-]`)",
            Q::Kv => "no unit (`k_v`, `k_v [-]`)",
        }
    }
}

/// Finds the column of `q`: an override first, else a header whose base name (or whole name, for
/// the unitless K) is an alias.
fn column(cols: &[String], q: Q, overrides: &[(String, usize)]) -> Option<usize> {
    if let Some((_, k)) = overrides.iter().find(|(o, _)| o == q.key()) {
        return Some(*k);
    }
    cols.iter().position(|c| {
        let (base, unit) = split_unit(c);
        let whole = c.trim().to_lowercase();
        let unitless = matches!(q, Q::K | Q::Kv);
        q.aliases().contains(&base.as_str()) && (!unitless || q.factor(&unit).is_some())
            || (unitless && q.aliases().contains(&whole.as_str()))
    })
}

/// Parses a wall recording; `norm` is needed when it gives a force instead of K.
pub fn parse_wall_recording(
    text: &str,
    name: &str,
    norm: Option<&WallNorm>,
    overrides: &[String],
) -> Result<WallRecording, RecordingError> {
    let file = name.to_string();
    let table = crate::recording::read_csv(text, &file)?;
    let cols = &table.header;
    let header = rodbox_packing::csv_table::show_header(cols);
    let mut ov = Vec::new();
    for o in overrides {
        let bad = |m: String| RecordingError::BadOverride { file: file.clone(), spec: o.clone(), message: m };
        let (q, h) = o.split_once('=').ok_or_else(|| bad("expected quantity=HEADER".into()))?;
        if ![Q::Displacement, Q::Force, Q::K, Q::VForce, Q::Kv].iter().any(|x| x.key() == q.trim()) {
            return Err(bad("quantity must be wall_displacement, wall_force, k, wall_vertical_force or k_v".into()));
        }
        let k = cols
            .iter()
            .position(|c| c == h.trim())
            .ok_or_else(|| bad(format!("no column `{}` in header {header}", h.trim())))?;
        ov.push((q.trim().to_string(), k));
    }
    let unit_factor = |q: Q, k: usize| -> Result<f64, RecordingError> {
        // a unitless K column: the whole header is the name (`k`, `k_h`)
        if matches!(q, Q::K | Q::Kv) && q.aliases().contains(&cols[k].trim().to_lowercase().as_str()) {
            return Ok(1.0);
        }
        let unit = split_unit(&cols[k]).1;
        q.factor(&unit).ok_or_else(|| RecordingError::BadUnit {
            file: file.clone(),
            column: cols[k].clone(),
            unit,
            quantity: q.key().into(),
            allowed: q.allowed().into(),
        })
    };
    let norm_factor = |k: usize| -> Result<f64, RecordingError> {
        let n = norm.ok_or_else(|| RecordingError::NeedsNorm { file: file.clone(), column: cols[k].clone() })?;
        Ok(2.0 / (n.unit_weight_n_per_m3 * n.height_m * n.height_m * n.thickness_m))
    };
    let cu = column(cols, Q::Displacement, &ov).ok_or_else(|| RecordingError::MissingColumn {
        file: file.clone(),
        quantity: Q::Displacement.key().into(),
        header: header.clone(),
    })?;
    let fu = unit_factor(Q::Displacement, cu)?;
    // K if there is one, else the force (which needs the norm)
    let (ck, fk) = match column(cols, Q::K, &ov) {
        Some(k) => (k, unit_factor(Q::K, k)?),
        None => {
            let k = column(cols, Q::Force, &ov).ok_or_else(|| RecordingError::MissingColumn {
                file: file.clone(),
                quantity: "wall_force or k".into(),
                header: header.clone(),
            })?;
            (k, unit_factor(Q::Force, k)? * norm_factor(k)?)
        }
    };
    // the vertical force, if recorded: as k_v, or as a force in K's normalisation
    let cv = match (column(cols, Q::Kv, &ov), column(cols, Q::VForce, &ov)) {
        (Some(k), _) => Some((k, unit_factor(Q::Kv, k)?)),
        (None, Some(k)) => Some((k, unit_factor(Q::VForce, k)? * norm_factor(k)?)),
        (None, None) => None,
    };
    let mut rec = WallRecording { name: file.clone(), u_mm: vec![], k: vec![], kv: vec![] };
    // the displacement may carry the branch's sign or be a magnitude: |u| must grow
    let mut u_abs = Vec::with_capacity(table.rows.len());
    for row in &table.rows {
        let num = |k: usize| crate::recording::number(&file, row, cols, k);
        let u = num(cu)?;
        u_abs.push(u.abs());
        rec.u_mm.push(u * fu);
        rec.k.push(num(ck)? * fk);
        if let Some((c, f)) = cv {
            rec.kv.push(num(c)? * f);
        }
    }
    crate::recording::check_abscissa(&file, &cols[cu], "|wall displacement|", &u_abs, &table.rows)?;
    if rec.u_mm.len() < 3 {
        return Err(RecordingError::Empty { file });
    }
    Ok(rec)
}

/// Number of leading records at the curve's first abscissa (at least 1 for a non-empty curve): the
/// at-rest state of a recording that logs it once or several times before the wall moves.
pub fn at_rest_records(u_mm: &[f64]) -> usize {
    let Some(&u0) = u_mm.first() else { return 0 };
    let scale = u_mm.iter().fold(0.0f64, |a, u| a.max(u.abs()));
    u_mm.iter().take_while(|&&u| (u - u0).abs() <= 1e-12 * scale).count().max(1)
}

/// Whether the curve's first record is at rest: its |u| is within half the mean record spacing
/// of zero (a recording that logs the state before the wall moves; a simulated curve's settled
/// state).
pub fn starts_at_rest(u_mm: &[f64]) -> bool {
    let gaps: Vec<f64> = u_mm.windows(2).map(|w| (w[1] - w[0]).abs()).filter(|&d| d > 0.0).collect();
    let gap = gaps.iter().sum::<f64>() / gaps.len().max(1) as f64;
    u_mm.first().is_some_and(|&x| x.abs() <= 0.5 * gap)
}

/// Number of records that K0 averages: the at-rest records ([`at_rest_records`]) where the curve
/// starts at rest ([`starts_at_rest`]), else its first two records — the earliest state it
/// recorded, compared with the simulation sampled at the same abscissae (a count of records, so
/// its content does not depend on the travel).
pub fn k0_records(u_mm: &[f64]) -> usize {
    if starts_at_rest(u_mm) {
        at_rest_records(u_mm)
    } else {
        u_mm.len().min(2)
    }
}

/// Number of wall features.
pub const WALL_NF: usize = 6;
/// Names of the wall features, in [`WallFeatures::values`] order.
pub const WALL_FEATURE_NAMES: [&str; WALL_NF] =
    ["k0", "mobilisation_displacement", "active_plateau", "passive_peak", "residual", "wall_friction_ratio"];
/// Units of the wall features.
pub const WALL_FEATURE_UNITS: [&str; WALL_NF] = ["-", "mm", "-", "-", "-", "-"];
/// Index of the wall friction ratio in [`WALL_FEATURE_NAMES`].
pub const FRICTION_RATIO: usize = 5;

/// Region features of one wall curve (NaN where a region does not apply: no passive peak on an
/// active branch and vice versa).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WallFeatures {
    /// `true` for an active branch (K falls below K0), `false` for a passive one.
    pub active: bool,
    /// K0, mobilisation displacement (mm), active plateau, passive peak, residual, wall
    /// friction ratio.
    pub values: [f64; WALL_NF],
}

/// Region features of a wall curve (u in mm, + away from the backfill, and K):
/// * `k0`: the at-rest state — the mean K of the leading records at the curve's first abscissa
///   (a recording's record(s) before the wall moves; a simulated curve's settled state). It is
///   defined by the state, not by a window of a fraction of the largest |u|, whose content depends
///   on the sampling density (a recording with one record every 52 µm and a simulation with one
///   every 3 µm held different states in the same 2 % window). Where the first record is not at
///   rest, K0 is the mean of the first two records ([`k0_records`]): the simulation sampled at
///   the same abscissae ([`crate::features::Instrument`]) gives the same quantity;
/// * the branch is active when the residual (mean K over the last third of |u|) is below K0;
/// * `active_plateau`: the lowest 5-sample running mean of K, K0 included (the lowest K of the
///   path: on a curve that never falls below its at-rest value it is K0);
/// * `passive_peak`: the highest 5-sample running mean of K, K0 included;
/// * `mobilisation_displacement`: the first |u| at which K has covered 90 % of the way from K0 to
///   the plateau (active) or the peak (passive); |u| of the first record where the extreme is K0;
/// * `residual`: mean K over the last third of |u|;
/// * `wall_friction_ratio`: [`friction_ratio`] over the moving records, NaN without a vertical
///   force (`kv` empty).
pub fn wall_features(u_mm: &[f64], k: &[f64], kv: &[f64]) -> WallFeatures {
    wall_features_on(u_mm, k, kv, None)
}

/// The wall friction the backfill mobilises along the wall's path, `|Σ F_v| / Σ F_h` over the
/// moving records ([`moving_records`]): tan δ of the wall's mean resultant, 0 on a frictionless
/// wall and at most its friction coefficient. The whole path, not its end: a lattice backfill
/// mobilises its wall friction as its wedge forms and may then stop sliding along the wall
/// (rodbox and LAMMPS alike, μ_w 0.2 on the active branch: tan δ ≈ 0.17 over the first 0.2 mm,
/// ≈ 0.01 over the last third of 1 mm). The magnitude, so a load cell's sign convention for F_v
/// does not matter (active and passive branches mobilise it in opposite directions). NaN where
/// `kv` (F_v in K's normalisation) does not cover the curve.
pub fn friction_ratio(u_mm: &[f64], k: &[f64], kv: &[f64]) -> f64 {
    let n = u_mm.len().min(k.len());
    if n == 0 || kv.len() < n {
        return f64::NAN;
    }
    let moving = moving_records(&u_mm[..n]);
    let (sv, sh) = moving.fold((0.0, 0.0), |(v, h), i| (v + kv[i], h + k[i]));
    if sh > 0.0 {
        sv.abs() / sh
    } else {
        f64::NAN
    }
}

/// The records after the at-rest ones ([`at_rest_records`], where the curve starts at rest
/// ([`starts_at_rest`]); every record otherwise).
pub fn moving_records(u_mm: &[f64]) -> std::ops::Range<usize> {
    let rest = if starts_at_rest(u_mm) { at_rest_records(u_mm) } else { 0 };
    rest.min(u_mm.len())..u_mm.len()
}

/// [`wall_features`] on a given branch (`Some(true)`: active) instead of the one read from K
/// (`None`). Where the running mean of K never covers 90 % of the way from K0 to the branch's
/// extreme (the extreme lies on K0's other side, as on a model's active curve that dips at its
/// first sample and then rises), the mobilisation displacement is the |u| of the extreme.
pub fn wall_features_on(u_mm: &[f64], k: &[f64], kv: &[f64], branch: Option<bool>) -> WallFeatures {
    let n = u_mm.len().min(k.len());
    let nan = WallFeatures { active: branch.unwrap_or(true), values: [f64::NAN; WALL_NF] };
    if n < 3 {
        return nan;
    }
    let umax = u_mm[..n].iter().fold(0.0f64, |a, u| a.max(u.abs()));
    let rest = k0_records(&u_mm[..n]);
    let k0 = k[..rest].iter().sum::<f64>() / rest as f64;
    let last: Vec<f64> = (0..n).filter(|&i| u_mm[i].abs() >= 2.0 / 3.0 * umax).map(|i| k[i]).collect();
    let residual = last.iter().sum::<f64>() / last.len().max(1) as f64;
    let run = rodbox_theory::moving_average(&k[..n], 2);
    let active = branch.unwrap_or(residual < k0);
    let (plateau, peak, target) = if active {
        let m = run.iter().cloned().fold(k0, f64::min);
        (m, f64::NAN, m)
    } else {
        let m = run.iter().cloned().fold(k0, f64::max);
        (f64::NAN, m, m)
    };
    let goal = k0 + 0.9 * (target - k0);
    let mob = if target == k0 {
        u_mm[0].abs()
    } else {
        (0..n)
            .find(|&i| if active { run[i] <= goal } else { run[i] >= goal })
            .or_else(|| run.iter().position(|&r| r == target))
            .map(|i| u_mm[i].abs())
            .unwrap_or(f64::NAN)
    };
    WallFeatures { active, values: [k0, mob, plateau, peak, residual, friction_ratio(u_mm, k, kv)] }
}
