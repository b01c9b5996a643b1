//! Packings read from CSV: positions and radii imaged from real rods, or another code's settled
//! state.
//!
//! The header names `x`, `y` and `radius` (or `diameter`) columns with a unit suffix `_m` or
//! `_mm` (no suffix: metres), e.g. `id,x_m,y_m,radius_m`; other columns are ignored. The file
//! syntax (byte-order mark, CRLF, quotes, comments, ragged rows, duplicate names) is
//! [`crate::csv_table`]'s. Every refusal names the line as a text editor numbers it, so a user
//! can go to the rod at fault; the disks keep the file's order.
//!
//! Besides numbers that must be finite and radii that must be positive, two rods may not overlap
//! by more than [`MAX_OVERLAP_FRACTION`] of the smaller radius. Settled packings overlap a little
//! under load (the shared LAMMPS example at 218 kPa: well under 1 % of a radius), so the
//! tolerance is far above that and far below what a typing error, a duplicated line or a
//! mm-for-m mix-up gives. The check is a multi-level cell grid ([`excess_overlap`]), linear in
//! the number of rods for any mix of radii, so that a large file is checked in milliseconds.

use crate::csv_table::{parse_finite, read_table, show_header, CsvTableError, NumberProblem};
use rodbox_core::{Disk, Real, Vec2};

/// Largest overlap of two rods, as a fraction of the smaller radius, that a packing CSV may have.
pub const MAX_OVERLAP_FRACTION: Real = 0.10;

/// Why a packing CSV is refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PackingCsvError {
    /// The file is not a table (empty, no rows, ragged rows, duplicate names, bad syntax).
    #[error(transparent)]
    Table(#[from] CsvTableError),
    /// A required column is missing.
    #[error(
        "line {line}: no `{quantity}` column (expected e.g. `{quantity}_m` or `{quantity}_mm`) in header {header}"
    )]
    MissingColumn {
        /// Line of the header.
        line: usize,
        /// `x`, `y` or `radius`.
        quantity: String,
        /// The header as read (`{:?}` of its cells).
        header: String,
    },
    /// Two columns give one quantity.
    #[error("line {line}: columns `{first}` and `{second}` both give `{quantity}`; keep one")]
    AmbiguousColumn {
        /// Line of the header.
        line: usize,
        /// The quantity.
        quantity: String,
        /// First column header.
        first: String,
        /// Second column header.
        second: String,
    },
    /// A cell that must be a finite number is not.
    #[error("line {line}, column `{column}`: `{text}` {}", problem.describe())]
    BadNumber {
        /// Line of the row.
        line: usize,
        /// The column header.
        column: String,
        /// The cell as written.
        text: String,
        /// What is wrong with it.
        problem: NumberProblem,
    },
    /// A radius (or diameter) that is zero or negative.
    #[error("line {line}, column `{column}`: `{text}` gives a radius of {radius_m} m; allowed: > 0")]
    NonPositiveRadius {
        /// Line of the row.
        line: usize,
        /// The column header.
        column: String,
        /// The cell as written.
        text: String,
        /// The radius it gives (m).
        radius_m: Real,
    },
    /// Two rods overlap by more than [`MAX_OVERLAP_FRACTION`] of the smaller radius.
    #[error(
        "lines {line_a} and {line_b}: rods at ({xa}, {ya}) m, r = {ra} m and ({xb}, {yb}) m, r = {rb} m overlap by \
         {overlap_m:.4e} m; allowed: at most {:.0} % of the smaller radius ({tolerance_m:.4e} m)",
        MAX_OVERLAP_FRACTION * 100.0
    )]
    Overlap {
        /// Line of the first rod.
        line_a: usize,
        /// Line of the second rod.
        line_b: usize,
        /// First rod's centre x (m).
        xa: Real,
        /// First rod's centre y (m).
        ya: Real,
        /// First rod's radius (m).
        ra: Real,
        /// Second rod's centre x (m).
        xb: Real,
        /// Second rod's centre y (m).
        yb: Real,
        /// Second rod's radius (m).
        rb: Real,
        /// Overlap `ra + rb - distance` (m).
        overlap_m: Real,
        /// Allowed overlap (m).
        tolerance_m: Real,
    },
}

/// The column of `names` (with `_m`, `_mm` or no suffix) and its factor to metres; two matches
/// are refused.
fn find(
    cols: &[String],
    names: &[&str],
    line: usize,
    quantity: &str,
) -> Result<Option<(usize, Real)>, PackingCsvError> {
    let mut hit: Option<(usize, Real)> = None;
    for (k, c) in cols.iter().enumerate() {
        let c = c.to_lowercase();
        let f = names.iter().find_map(|n| {
            if c == *n || c == format!("{n}_m") {
                Some(1.0)
            } else if c == format!("{n}_mm") {
                Some(1e-3)
            } else {
                None
            }
        });
        if let Some(f) = f {
            if let Some((first, _)) = hit {
                return Err(PackingCsvError::AmbiguousColumn {
                    line,
                    quantity: quantity.into(),
                    first: cols[first].clone(),
                    second: cols[k].clone(),
                });
            }
            hit = Some((k, f));
        }
    }
    Ok(hit)
}

/// A packing read from CSV, with the line of each disk (to name a rod in later messages the way
/// the user's file does).
#[derive(Debug, Clone, PartialEq)]
pub struct PackingCsv {
    /// The disks, in the file's order.
    pub disks: Vec<Disk>,
    /// 1-based line of each disk.
    pub lines: Vec<usize>,
}

/// Reads disks from CSV text with a header naming `x`, `y` and `radius` (or `r`, `diameter`,
/// `d`) columns, with unit suffixes `_m` or `_mm` (e.g. `id,x_m,y_m,radius_m`); other columns
/// are ignored. See the module docs for what is refused.
pub fn parse_csv(text: &str) -> Result<Vec<Disk>, PackingCsvError> {
    read_packing_csv(text).map(|p| p.disks)
}

/// [`parse_csv`], keeping the line of each disk.
pub fn read_packing_csv(text: &str) -> Result<PackingCsv, PackingCsvError> {
    let t = read_table(text)?;
    let hl = t.header_line;
    let missing =
        |q: &str| PackingCsvError::MissingColumn { line: hl, quantity: q.into(), header: show_header(&t.header) };
    let (cx, sx) = find(&t.header, &["x"], hl, "x")?.ok_or_else(|| missing("x"))?;
    let (cy, sy) = find(&t.header, &["y"], hl, "y")?.ok_or_else(|| missing("y"))?;
    let (cr, sr) = match find(&t.header, &["radius", "r"], hl, "radius")? {
        Some(c) => c,
        None => {
            let (k, s) = find(&t.header, &["diameter", "d"], hl, "radius")?.ok_or_else(|| missing("radius"))?;
            (k, 0.5 * s)
        }
    };
    let mut disks = Vec::with_capacity(t.rows.len());
    for row in &t.rows {
        let get = |k: usize, s: Real| -> Result<Real, PackingCsvError> {
            parse_finite(&row.cells[k]).map(|v| v * s).map_err(|problem| PackingCsvError::BadNumber {
                line: row.line,
                column: t.header[k].clone(),
                text: row.cells[k].clone(),
                problem,
            })
        };
        let (x, y, r) = (get(cx, sx)?, get(cy, sy)?, get(cr, sr)?);
        if r <= 0.0 {
            return Err(PackingCsvError::NonPositiveRadius {
                line: row.line,
                column: t.header[cr].clone(),
                text: row.cells[cr].clone(),
                radius_m: r,
            });
        }
        disks.push(Disk::at_rest(Vec2::new(x, y), r));
    }
    if let Some((a, b)) = excess_overlap(&disks, MAX_OVERLAP_FRACTION) {
        let (a, b) = (a.min(b), a.max(b));
        let (da, db) = (&disks[a], &disks[b]);
        let overlap_m = da.radius + db.radius - (da.pos - db.pos).length();
        return Err(PackingCsvError::Overlap {
            line_a: t.rows[a].line,
            line_b: t.rows[b].line,
            xa: da.pos.x,
            ya: da.pos.y,
            ra: da.radius,
            xb: db.pos.x,
            yb: db.pos.y,
            rb: db.radius,
            overlap_m,
            tolerance_m: MAX_OVERLAP_FRACTION * da.radius.min(db.radius),
        });
    }
    Ok(PackingCsv { disks, lines: t.rows.iter().map(|r| r.line).collect() })
}

/// Whether disks `a` and `b` overlap by more than `fraction` of the smaller radius.
fn excessive(a: &Disk, b: &Disk, fraction: Real) -> bool {
    let d = (a.pos - b.pos).length();
    a.radius + b.radius - d > fraction * a.radius.min(b.radius)
}

/// `floor(log2 r)` of a positive finite radius, exactly (from the exponent bits; subnormals
/// give -1023, which still bounds them from above).
fn level(r: Real) -> i32 {
    ((r.to_bits() >> 52) & 0x7ff) as i32 - 1023
}

/// A pair of disks (indices) that overlap by more than `fraction` of the smaller radius, or None.
/// Positions and radii must be finite, radii positive.
///
/// Disks are sorted into levels by radius (`2^l <= r < 2^(l+1)`) and each level into square
/// cells of side `2^(l+2)` (one sorted array of `(level, cell, index)`, searched by bisection). A disk of level `la` can only overlap a disk of level `l >= la` that
/// lies in the 3 × 3 cells of level `l` around it (their distance is below `r_a + r_b <
/// 2^(l+2)`), so each disk looks at a fixed number of cells per level above its own. In a packing
/// without excessive overlaps a cell holds a bounded number of disks of its level, so the work is
/// linear in the number of disks times the number of radius levels in use (1 for monodisperse
/// rods, 2 or 3 for real mixes). A pile of coincident disks is found at its first pair. The order
/// of the search is the disks' order, so the pair returned is the same on every run.
pub fn excess_overlap(disks: &[Disk], fraction: Real) -> Option<(usize, usize)> {
    let side = |l: i32| 2.0_f64.powi(l + 2);
    let cell = |p: Vec2, s: Real| ((p.x / s).floor() as i64, (p.y / s).floor() as i64);
    let levels: Vec<i32> = disks.iter().map(|d| level(d.radius)).collect();
    let key = |k: usize| {
        let (cx, cy) = cell(disks[k].pos, side(levels[k]));
        (levels[k], cx, cy)
    };
    // the disks sorted by (level, cell, index): a cell's disks are one run, found by bisection
    let mut order: Vec<((i32, i64, i64), u32)> = (0..disks.len()).map(|k| (key(k), k as u32)).collect();
    order.sort_unstable();
    let mut used = levels.clone();
    used.sort_unstable();
    used.dedup();
    for (a, da) in disks.iter().enumerate() {
        let la = levels[a];
        for &l in used.iter().filter(|&&l| l >= la) {
            let (cx, cy) = cell(da.pos, side(l));
            for dy in -1..=1_i64 {
                for dx in -1..=1_i64 {
                    let q = (l, cx.saturating_add(dx), cy.saturating_add(dy));
                    let from = order.partition_point(|(k, _)| *k < q);
                    for &(_, b) in order[from..].iter().take_while(|(k, _)| *k == q) {
                        let b = b as usize;
                        // a pair within one level is looked at from both sides; once is enough
                        if b == a || (l == la && b < a) {
                            continue;
                        }
                        if excessive(da, &disks[b], fraction) {
                            return Some((a, b));
                        }
                    }
                }
            }
        }
    }
    None
}

/// [`excess_overlap`] by brute force, O(N²): the oracle of the tests.
pub fn excess_overlap_naive(disks: &[Disk], fraction: Real) -> Option<(usize, usize)> {
    for a in 0..disks.len() {
        for b in a + 1..disks.len() {
            if excessive(&disks[a], &disks[b], fraction) {
                return Some((a, b));
            }
        }
    }
    None
}
