//! Reading recordings: CSV text with unit-tagged headers.
//!
//! A direct shear recording has one row per sample and (at least) the columns of the shear
//! displacement and the shear stress; the vertical (platen) displacement is optional. A column is
//! recognised by its name and its unit suffix, e.g. `shear_displacement_mm`,
//! `shear_displacement_m`, `shear_stress_kPa`, `shear_stress_Pa`, `platen_vertical_displacement_m`,
//! `vertical_displacement_mm`; a unit may also be written in brackets, `tau [kPa]` or `tau (kPa)`.
//! Other labs' names are mapped by overrides `quantity=HEADER` (quantity one of
//! `shear_displacement`, `shear_stress`, `vertical_displacement`). Everything is converted to mm
//! and kPa. Errors name the column.

use serde::{Deserialize, Serialize};

/// Errors of the recording reader; each names the file and, where one is at fault, the column.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum RecordingError {
    /// The file has no header or no data rows.
    #[error("{file}: no data (need a header line and at least 3 rows)")]
    Empty {
        /// File name.
        file: String,
    },
    /// A required quantity has no column.
    #[error("{file}: no column for `{quantity}` (header: {header}); map one with `{quantity}=HEADER`")]
    MissingColumn {
        /// File name.
        file: String,
        /// The quantity looked for.
        quantity: String,
        /// The header line.
        header: String,
    },
    /// A column was found by name but its unit is not readable.
    #[error("{file}: column `{column}`: unit `{unit}` not understood for {quantity} (use {allowed})")]
    BadUnit {
        /// File name.
        file: String,
        /// The column header.
        column: String,
        /// The unit as written.
        unit: String,
        /// The quantity.
        quantity: String,
        /// Units that would be accepted.
        allowed: String,
    },
    /// A column override names a header that is not in the file, or an unknown quantity.
    #[error("{file}: column override `{spec}`: {message}")]
    BadOverride {
        /// File name.
        file: String,
        /// The override as given.
        spec: String,
        /// What is wrong.
        message: String,
    },
    /// A wall force column, but no backfill unit weight, height and rod length to turn it into K.
    #[error("{file}: column `{column}` is a wall force; it needs the backfill's unit weight, height and rod length (from the scenario) to become K = 2F/(γ·H²·t)")]
    NeedsNorm {
        /// File name.
        file: String,
        /// The force column header.
        column: String,
    },
    /// A cell is not a number.
    #[error("{file}: line {line}, column `{column}`: `{text}` is not a number")]
    BadNumber {
        /// File name.
        file: String,
        /// 1-based line.
        line: usize,
        /// The column header.
        column: String,
        /// The cell text.
        text: String,
    },
    /// A row has fewer cells than the header.
    #[error("{file}: line {line} has {found} cells, the header has {expected}")]
    RaggedRow {
        /// File name.
        file: String,
        /// 1-based line.
        line: usize,
        /// Cells found.
        found: usize,
        /// Cells expected.
        expected: usize,
    },
    /// The normal stress is neither given nor in the file name.
    #[error("{file}: normal stress unknown: give it, or name the file `sigma_<Pa>.csv`")]
    NoNormalStress {
        /// File name.
        file: String,
    },
}

/// One direct shear recording, in mm and kPa.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Recording {
    /// Name (file name without directory).
    pub name: String,
    /// Normal stress (kPa).
    pub normal_stress_kpa: f64,
    /// Shear displacement (mm).
    pub u_mm: Vec<f64>,
    /// Shear stress (kPa).
    pub tau_kpa: Vec<f64>,
    /// Vertical displacement, + up (mm); empty when the file has none.
    pub v_mm: Vec<f64>,
}

/// The quantities of a direct shear recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Shear displacement (length).
    ShearDisplacement,
    /// Shear stress (stress).
    ShearStress,
    /// Vertical displacement of the platen (length).
    VerticalDisplacement,
}

impl Quantity {
    /// The key used in overrides.
    pub fn key(self) -> &'static str {
        match self {
            Quantity::ShearDisplacement => "shear_displacement",
            Quantity::ShearStress => "shear_stress",
            Quantity::VerticalDisplacement => "vertical_displacement",
        }
    }
    fn from_key(k: &str) -> Option<Self> {
        match k.trim() {
            "shear_displacement" => Some(Quantity::ShearDisplacement),
            "shear_stress" => Some(Quantity::ShearStress),
            "vertical_displacement" => Some(Quantity::VerticalDisplacement),
            _ => None,
        }
    }
    /// Column base names recognised without an override (lower case, unit stripped).
    fn aliases(self) -> &'static [&'static str] {
        match self {
            Quantity::ShearDisplacement => &["shear_displacement", "horizontal_displacement", "shear_disp", "u", "dx"],
            Quantity::ShearStress => &["shear_stress", "tau", "shear_stress_upper"],
            Quantity::VerticalDisplacement => &[
                "vertical_displacement",
                "platen_vertical_displacement",
                "platen_displacement",
                "dilation",
                "normal_displacement",
                "dy",
            ],
        }
    }
    /// Factor to mm or kPa for a unit, or None.
    fn factor(self, unit: &str) -> Option<f64> {
        let u = unit.trim().to_lowercase();
        match self {
            Quantity::ShearDisplacement | Quantity::VerticalDisplacement => match u.as_str() {
                "m" => Some(1e3),
                "mm" => Some(1.0),
                "um" | "µm" | "micron" => Some(1e-3),
                "cm" => Some(10.0),
                _ => None,
            },
            Quantity::ShearStress => match u.as_str() {
                "pa" => Some(1e-3),
                "kpa" => Some(1.0),
                "mpa" => Some(1e3),
                _ => None,
            },
        }
    }
    fn allowed(self) -> &'static str {
        match self {
            Quantity::ShearStress => "Pa, kPa, MPa",
            _ => "m, mm, cm, um",
        }
    }
}

/// Splits a header into (base name lower case, unit as written): `tau [kPa]`, `tau (kPa)`,
/// `shear_stress_kPa`. Without a unit the unit is empty.
pub fn split_unit(header: &str) -> (String, String) {
    let h = header.trim();
    for (open, close) in [('[', ']'), ('(', ')')] {
        if let (Some(a), Some(b)) = (h.rfind(open), h.rfind(close)) {
            if a < b {
                let base = h[..a].trim().trim_end_matches('_').to_lowercase().replace(' ', "_");
                return (base, h[a + 1..b].trim().to_string());
            }
        }
    }
    match h.rfind('_') {
        Some(k) => (h[..k].to_lowercase(), h[k + 1..].to_string()),
        None => (h.to_lowercase(), String::new()),
    }
}

/// Normal stress (kPa) from a file name `sigma_<Pa>.csv` (also `sigma_<x>kPa.csv`).
pub fn normal_stress_from_name(name: &str) -> Option<f64> {
    let stem = name.rsplit(['/', '\\']).next()?.trim_end_matches(".csv");
    let rest = stem.strip_prefix("sigma_")?;
    if let Some(k) = rest.strip_suffix("kPa").or_else(|| rest.strip_suffix("kpa")) {
        return k.parse::<f64>().ok();
    }
    rest.trim_end_matches("Pa").parse::<f64>().ok().map(|pa| pa * 1e-3)
}

/// Parses a recording. `name` is the file name (for errors and the normal stress),
/// `normal_stress_kpa` overrides the file name, `overrides` are `quantity=HEADER` strings.
pub fn parse_recording(
    text: &str,
    name: &str,
    normal_stress_kpa: Option<f64>,
    overrides: &[String],
) -> Result<Recording, RecordingError> {
    let file = name.to_string();
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let (_, header) = lines.next().ok_or(RecordingError::Empty { file: file.clone() })?;
    let cols: Vec<String> = header.split(',').map(|c| c.trim().to_string()).collect();
    let mut chosen: Vec<(Quantity, usize)> = Vec::new();
    for o in overrides {
        let (q, h) = o.split_once('=').ok_or_else(|| RecordingError::BadOverride {
            file: file.clone(),
            spec: o.clone(),
            message: "expected quantity=HEADER".into(),
        })?;
        let q = Quantity::from_key(q).ok_or_else(|| RecordingError::BadOverride {
            file: file.clone(),
            spec: o.clone(),
            message: "quantity must be shear_displacement, shear_stress or vertical_displacement".into(),
        })?;
        let k = cols.iter().position(|c| c == h.trim()).ok_or_else(|| RecordingError::BadOverride {
            file: file.clone(),
            spec: o.clone(),
            message: format!("no column `{}` in header `{header}`", h.trim()),
        })?;
        chosen.push((q, k));
    }
    let mut find = |q: Quantity, required: bool| -> Result<Option<(usize, f64)>, RecordingError> {
        let k = match chosen.iter().find(|(cq, _)| *cq == q) {
            Some(&(_, k)) => Some(k),
            None => cols.iter().position(|c| q.aliases().contains(&split_unit(c).0.as_str())),
        };
        let Some(k) = k else {
            if required {
                return Err(RecordingError::MissingColumn {
                    file: file.clone(),
                    quantity: q.key().into(),
                    header: header.to_string(),
                });
            }
            return Ok(None);
        };
        let unit = split_unit(&cols[k]).1;
        let f = q.factor(&unit).ok_or_else(|| RecordingError::BadUnit {
            file: file.clone(),
            column: cols[k].clone(),
            unit: unit.clone(),
            quantity: q.key().into(),
            allowed: q.allowed().into(),
        })?;
        chosen.push((q, k));
        Ok(Some((k, f)))
    };
    let (cu, fu) = find(Quantity::ShearDisplacement, true)?.expect("required");
    let (ct, ft) = find(Quantity::ShearStress, true)?.expect("required");
    let cv = find(Quantity::VerticalDisplacement, false)?;
    let sigma = match normal_stress_kpa.or_else(|| normal_stress_from_name(name)) {
        Some(s) => s,
        None => return Err(RecordingError::NoNormalStress { file }),
    };
    let mut rec =
        Recording { name: file.clone(), normal_stress_kpa: sigma, u_mm: vec![], tau_kpa: vec![], v_mm: vec![] };
    for (ln, l) in lines {
        let row = Row::split(&file, ln, l, &cols)?;
        let num = |k: usize| row.num(k);
        rec.u_mm.push(num(cu)? * fu);
        rec.tau_kpa.push(num(ct)? * ft);
        if let Some((k, fv)) = cv {
            rec.v_mm.push(num(k)? * fv);
        }
    }
    if rec.u_mm.len() < 3 {
        return Err(RecordingError::Empty { file });
    }
    Ok(rec)
}

impl Recording {
    /// CSV text in rodbox's own units (`shear_displacement_mm,shear_stress_kPa,vertical_displacement_mm`).
    pub fn to_csv(&self) -> String {
        let mut s = String::from("shear_displacement_mm,shear_stress_kPa,vertical_displacement_mm\n");
        for i in 0..self.u_mm.len() {
            let v = self.v_mm.get(i).copied().unwrap_or(f64::NAN);
            s.push_str(&format!("{},{},{}\n", self.u_mm[i], self.tau_kpa[i], v));
        }
        s
    }
}

/// One data row of a recording: its trimmed cells, refused when it has fewer cells than the
/// header; [`Row::num`] parses a cell, naming file, line and column on error.
pub(crate) struct Row<'a> {
    cells: Vec<&'a str>,
    file: &'a str,
    line: usize,
    cols: &'a [String],
}

impl<'a> Row<'a> {
    /// Splits line `ln` (0-based) of `file`.
    pub(crate) fn split(file: &'a str, ln: usize, text: &'a str, cols: &'a [String]) -> Result<Self, RecordingError> {
        let cells: Vec<&str> = text.split(',').map(|s| s.trim()).collect();
        if cells.len() < cols.len() {
            return Err(RecordingError::RaggedRow {
                file: file.to_string(),
                line: ln + 1,
                found: cells.len(),
                expected: cols.len(),
            });
        }
        Ok(Self { cells, file, line: ln + 1, cols })
    }
    /// The number in cell `k`.
    pub(crate) fn num(&self, k: usize) -> Result<f64, RecordingError> {
        self.cells[k].parse::<f64>().map_err(|_| RecordingError::BadNumber {
            file: self.file.to_string(),
            line: self.line,
            column: self.cols[k].clone(),
            text: self.cells[k].to_string(),
        })
    }
}
