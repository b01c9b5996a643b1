//! Reading recordings: CSV text with unit-tagged headers.
//!
//! A direct shear recording has one row per sample and (at least) the columns of the shear
//! displacement and the shear stress; the vertical (platen) displacement is optional. A column is
//! recognised by its name and its unit suffix, e.g. `shear_displacement_mm`,
//! `shear_displacement_m`, `shear_stress_kPa`, `shear_stress_Pa`, `platen_vertical_displacement_m`,
//! `vertical_displacement_mm`; a unit may also be written in brackets, `tau [kPa]` or `tau (kPa)`.
//! Other labs' names are mapped by overrides `quantity=HEADER` (quantity one of
//! `shear_displacement`, `shear_stress`, `vertical_displacement`). Everything is converted to mm
//! and kPa. Errors name the file, the line (as a text editor numbers it), the column and the value.
//!
//! The CSV syntax (byte-order mark, CRLF, quoted headers and cells, `#` comments, ragged rows,
//! duplicate column names) is read by [`rodbox_packing::csv_table`], shared with the packing
//! reader. Every number read must be finite. The shear displacement is the abscissa of every
//! feature and of the comparison with the simulation, so it must grow with the test: a value may
//! fall back below the largest one before it by at most [`ABSCISSA_FALLBACK_TOLERANCE`] of the
//! column's largest magnitude. Measured displacements carry noise: the shared LAMMPS example
//! falls back by up to 0.26 mm (4.3 % of its 6 mm travel) and repeats values (0.01 mm
//! quantisation), and `rodbox prove` makes its recordings the same way, so a strictly increasing
//! abscissa would refuse real recordings. The noise grows with the displacement, hence a scale of
//! the largest magnitude rather than the range of a file that may start mid-test. Rows in reverse
//! order, two tests in one file or a cyclic test fall back by far more and are refused, naming
//! both lines; a fall within the tolerance (one swapped pair of neighbouring rows, a repeated
//! row) cannot be told from noise and is accepted.

use rodbox_packing::csv_table::{
    parse_finite, read_table, show_header, CsvRow, CsvTable, CsvTableError, NumberProblem,
};
use serde::{Deserialize, Serialize};

/// How far (as a fraction of the column's largest magnitude) a recording's abscissa may fall back
/// below the largest value before it: noise, not a test that goes back.
pub const ABSCISSA_FALLBACK_TOLERANCE: f64 = 0.10;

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
    #[error("{file}: no column for `{quantity}` (header: {header}); map one with `--column QUANTITY=HEADER` (quantity: {quantity})")]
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
    #[error("{file}: line {line}, column `{column}`: `{text}` is not a number (allowed: a finite decimal number)")]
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
    /// A cell is NaN or an infinity (or a literal beyond the `f64` range, such as `1e400`).
    #[error("{file}: line {line}, column `{column}`: `{text}` is not finite (NaN and infinities are refused; allowed: a finite number)")]
    NonFinite {
        /// File name.
        file: String,
        /// 1-based line.
        line: usize,
        /// The column header.
        column: String,
        /// The cell text.
        text: String,
    },
    /// The abscissa goes back by more than [`ABSCISSA_FALLBACK_TOLERANCE`] of its largest magnitude.
    #[error(
        "{file}: column `{column}`: {quantity} {value} at line {line} falls back from {peak} at line {peak_line}, \
         by more than {} % of the column's largest magnitude {scale} (allowed: a {quantity} that grows with the \
         test, noise up to that tolerance); sort the rows or split the file into one test each",
        ABSCISSA_FALLBACK_TOLERANCE * 100.0
    )]
    NotMonotonic {
        /// File name.
        file: String,
        /// The column header.
        column: String,
        /// What must grow, e.g. `shear displacement` or `|wall displacement|`.
        quantity: &'static str,
        /// 1-based line of the value that falls back.
        line: usize,
        /// That value, as read (in the column's unit; a magnitude where `quantity` says so).
        value: f64,
        /// 1-based line of the largest value before it.
        peak_line: usize,
        /// The largest value before it.
        peak: f64,
        /// The column's largest magnitude.
        scale: f64,
    },
    /// The file is not a table: no header, a header without rows, duplicate column names, bad
    /// CSV syntax.
    #[error("{file}: {source}")]
    Table {
        /// File name.
        file: String,
        /// What is wrong.
        source: CsvTableError,
    },
    /// A row has another number of cells than the header.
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
    let table = read_csv(text, &file)?;
    let cols = &table.header;
    let header = show_header(cols);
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
            message: format!("no column `{}` in header {header}", h.trim()),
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
                    header: header.clone(),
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
    let mut u_raw = Vec::with_capacity(table.rows.len());
    for row in &table.rows {
        let num = |k: usize| number(&file, row, cols, k);
        let u = num(cu)?;
        u_raw.push(u);
        rec.u_mm.push(u * fu);
        rec.tau_kpa.push(num(ct)? * ft);
        if let Some((k, fv)) = cv {
            rec.v_mm.push(num(k)? * fv);
        }
    }
    check_abscissa(&file, &cols[cu], "shear displacement", &u_raw, &table.rows)?;
    if rec.u_mm.len() < 3 {
        return Err(RecordingError::Empty { file });
    }
    Ok(rec)
}

impl Recording {
    /// CSV text in rodbox's own units (`shear_displacement_mm,shear_stress_kPa,vertical_displacement_mm`,
    /// without the last column when there is no vertical displacement), which [`parse_recording`]
    /// reads back.
    pub fn to_csv(&self) -> String {
        let with_v = self.v_mm.len() == self.u_mm.len() && !self.v_mm.is_empty();
        let mut s = String::from("shear_displacement_mm,shear_stress_kPa");
        s.push_str(if with_v { ",vertical_displacement_mm\n" } else { "\n" });
        for i in 0..self.u_mm.len() {
            s.push_str(&format!("{},{}", self.u_mm[i], self.tau_kpa[i]));
            if with_v {
                s.push_str(&format!(",{}", self.v_mm[i]));
            }
            s.push('\n');
        }
        s
    }
}

/// Reads `text` as a CSV table, errors named by `file`; a ragged row keeps its own variant.
pub(crate) fn read_csv(text: &str, file: &str) -> Result<CsvTable, RecordingError> {
    read_table(text).map_err(|e| match e {
        CsvTableError::RaggedRow { line, found, expected, .. } => {
            RecordingError::RaggedRow { file: file.to_string(), line, found, expected }
        }
        source => RecordingError::Table { file: file.to_string(), source },
    })
}

/// The finite number in cell `k` of `row`, naming file, line, column and cell text on error.
pub(crate) fn number(file: &str, row: &CsvRow, cols: &[String], k: usize) -> Result<f64, RecordingError> {
    let (file, line, column, text) = (file.to_string(), row.line, cols[k].clone(), row.cells[k].clone());
    parse_finite(&row.cells[k]).map_err(|p| match p {
        NumberProblem::NotFinite => RecordingError::NonFinite { file, line, column, text },
        _ => RecordingError::BadNumber { file, line, column, text },
    })
}

/// Refuses an abscissa `values` (as read, one per row of `rows`) that falls back below the
/// largest value before it by more than [`ABSCISSA_FALLBACK_TOLERANCE`] of its largest magnitude.
pub(crate) fn check_abscissa(
    file: &str,
    column: &str,
    quantity: &'static str,
    values: &[f64],
    rows: &[CsvRow],
) -> Result<(), RecordingError> {
    let scale = values.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
    let allowed = ABSCISSA_FALLBACK_TOLERANCE * scale;
    let mut peak = 0;
    for (i, &v) in values.iter().enumerate() {
        if v > values[peak] {
            peak = i;
        } else if values[peak] - v > allowed {
            return Err(RecordingError::NotMonotonic {
                file: file.to_string(),
                column: column.to_string(),
                quantity,
                line: rows[i].line,
                value: v,
                peak_line: rows[peak].line,
                peak: values[peak],
                scale,
            });
        }
    }
    Ok(())
}
