//! One CSV reading layer for every rodbox reader (packings, direct shear and wall recordings).
//!
//! Files reach rodbox from spreadsheets, lab loggers and other simulators, so the reader accepts
//! what those write and refuses, with the line a text editor shows, what would otherwise be read
//! wrongly:
//!
//! * accepted: a UTF-8 byte-order mark, `\n` or `\r\n` line ends, a last line with or without its
//!   line end, quoted headers and cells (`"x_m"`, RFC 4180 `""` escapes), spaces around cells
//!   (also around a quoted cell), blank lines and `#` comment lines anywhere;
//! * refused: no header, a header without data rows, a row whose number of cells differs from the
//!   header's, two columns with the same name (compared trimmed and case-insensitively; empty names,
//!   as trailing separators give, are not compared).
//!
//! Line numbers are 1-based and count every line of the file (comments and blank lines
//! included), as an editor numbers them. Splitting is the `csv` crate's (a maintained RFC 4180
//! reader) rather than `str::split(',')`, which cannot read quotes. Numbers are read by
//! [`parse_finite`]: NaN and infinities are refused, as no rodbox input means them.

/// A CSV file read into its header and data rows, comments and blank lines dropped.
#[derive(Debug, Clone, PartialEq)]
pub struct CsvTable {
    /// Column names, trimmed and unquoted.
    pub header: Vec<String>,
    /// Line of the header (1-based).
    pub header_line: usize,
    /// Data rows, each with as many cells as the header.
    pub rows: Vec<CsvRow>,
}

/// One data row.
#[derive(Debug, Clone, PartialEq)]
pub struct CsvRow {
    /// Line where the row starts (1-based).
    pub line: usize,
    /// Cells, trimmed and unquoted.
    pub cells: Vec<String>,
}

/// Why a CSV file cannot be read as a table.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CsvTableError {
    /// No header line (an empty file, or only blank and comment lines).
    #[error("empty file: no header line (need a header and at least one data row)")]
    Empty,
    /// A header, but no data row after it.
    #[error("line {header_line}: header {header} is followed by no data rows")]
    NoRows {
        /// Line of the header.
        header_line: usize,
        /// The header as read (`{:?}` of its cells, so quotes and stray bytes are visible).
        header: String,
    },
    /// A row with another number of cells than the header.
    #[error("line {line}: {found} cells, but the header (line {header_line}) has {expected} columns {header}")]
    RaggedRow {
        /// Line of the row.
        line: usize,
        /// Cells found.
        found: usize,
        /// Columns of the header.
        expected: usize,
        /// Line of the header.
        header_line: usize,
        /// The header as read.
        header: String,
    },
    /// Two columns with one name.
    #[error("line {line}: column {name:?} appears twice (columns {first} and {second}); rename one")]
    DuplicateColumn {
        /// Line of the header.
        line: usize,
        /// The name as written in the second column.
        name: String,
        /// 1-based column of the first occurrence.
        first: usize,
        /// 1-based column of the second occurrence.
        second: usize,
    },
    /// The CSV syntax itself cannot be read.
    #[error("line {line}: {message}")]
    Syntax {
        /// Line where reading stopped.
        line: usize,
        /// The CSV reader's message.
        message: String,
    },
}

/// Why a cell is not a usable number.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum NumberProblem {
    /// Not a decimal number at all.
    NotANumber,
    /// NaN or an infinity (also a literal too large for `f64`, such as `1e400`).
    NotFinite,
}

impl NumberProblem {
    /// What is wrong and what is allowed, for messages.
    pub fn describe(self) -> &'static str {
        match self {
            NumberProblem::NotANumber => "is not a number (allowed: a finite decimal number such as 0.25 or 2.5e-3)",
            NumberProblem::NotFinite => "is not finite (NaN and infinities are refused; allowed: a finite number)",
        }
    }
}

/// A finite `f64` from a cell (already trimmed by [`read_table`]; trimmed again here).
pub fn parse_finite(cell: &str) -> Result<f64, NumberProblem> {
    let v: f64 = cell.trim().parse().map_err(|_| NumberProblem::NotANumber)?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(NumberProblem::NotFinite)
    }
}

/// `{:?}` of the header cells: quotes, control characters and stray byte-order marks visible.
pub fn show_header(header: &[String]) -> String {
    format!("{header:?}")
}

/// Trims a cell and removes one level of quotes left around it by spaces before the opening
/// quote (` "x_m"`), which the CSV reader keeps as text.
fn clean(cell: &str) -> String {
    let t = cell.trim();
    if t.len() >= 2 && t.starts_with('"') && t.ends_with('"') {
        t[1..t.len() - 1].replace("\"\"", "\"").trim().to_string()
    } else {
        t.to_string()
    }
}

/// A blank line, or a comment whose `#` follows leading spaces (the CSV reader itself skips the
/// lines that start with `#`).
fn skipped(rec: &csv::StringRecord) -> bool {
    match rec.get(0) {
        None => true,
        Some(first) => (rec.len() == 1 && first.trim().is_empty()) || first.trim_start().starts_with('#'),
    }
}

/// Byte offsets where the lines of `body` start: after each `\n`, and after each `\r` not
/// followed by `\n` (a line end too, for the CSV reader and for editors).
fn line_starts(body: &str) -> Vec<usize> {
    let b = body.as_bytes();
    let mut starts = vec![0];
    for (i, &c) in b.iter().enumerate() {
        if c == b'\n' || (c == b'\r' && b.get(i + 1) != Some(&b'\n')) {
            starts.push(i + 1);
        }
    }
    starts
}

/// The first byte at or after `at` (a line start) that is not in an empty line or a `#`
/// comment line: where the CSV reader's next record really starts.
fn record_start(b: &[u8], mut at: usize) -> usize {
    while at < b.len() {
        match b[at] {
            b'\r' | b'\n' => at += 1,
            b'#' => {
                while at < b.len() && b[at] != b'\n' && b[at] != b'\r' {
                    at += 1;
                }
            }
            _ => break,
        }
    }
    at
}

/// Reads `text` as a table (see the module docs for what is accepted and refused).
pub fn read_table(text: &str) -> Result<CsvTable, CsvTableError> {
    let body = text.strip_prefix('\u{feff}').unwrap_or(text);
    // The CSV reader's own line count and record offsets leave out the blank and comment lines it
    // skips before a record: count lines from the first byte of the record itself.
    let starts = line_starts(body);
    let line_at = |pos: Option<&csv::Position>| {
        let at = pos.map_or(0, |p| record_start(body.as_bytes(), p.byte() as usize));
        starts.partition_point(|&s| s <= at)
    };
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(body.as_bytes());
    let mut header: Option<(usize, Vec<String>)> = None;
    let mut rows = Vec::new();
    for rec in reader.records() {
        let rec = rec.map_err(|e| CsvTableError::Syntax { line: line_at(e.position()), message: e.to_string() })?;
        if skipped(&rec) {
            continue;
        }
        let line = line_at(rec.position());
        let cells: Vec<String> = rec.iter().map(clean).collect();
        match &header {
            None => {
                for (j, name) in cells.iter().enumerate() {
                    if name.is_empty() {
                        continue;
                    }
                    if let Some(i) = cells[..j].iter().position(|c| c.eq_ignore_ascii_case(name)) {
                        return Err(CsvTableError::DuplicateColumn {
                            line,
                            name: name.clone(),
                            first: i + 1,
                            second: j + 1,
                        });
                    }
                }
                header = Some((line, cells));
            }
            Some((header_line, h)) => {
                if cells.len() != h.len() {
                    return Err(CsvTableError::RaggedRow {
                        line,
                        found: cells.len(),
                        expected: h.len(),
                        header_line: *header_line,
                        header: show_header(h),
                    });
                }
                rows.push(CsvRow { line, cells });
            }
        }
    }
    let (header_line, header) = header.ok_or(CsvTableError::Empty)?;
    if rows.is_empty() {
        return Err(CsvTableError::NoRows { header_line, header: show_header(&header) });
    }
    Ok(CsvTable { header, header_line, rows })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_count_comments_blanks_and_crlf() {
        let t = read_table(
            "\u{feff}# a comment\r\n\r\n\"x_m\", \"y_m\" ,r\r\n  # indented comment\r\n1,2,3\r\n\r\n4, 5 ,6",
        )
        .unwrap();
        assert_eq!(t.header, vec!["x_m", "y_m", "r"]);
        assert_eq!(t.header_line, 3);
        assert_eq!(t.rows.iter().map(|r| r.line).collect::<Vec<_>>(), vec![5, 7]);
        assert_eq!(t.rows[1].cells, vec!["4", "5", "6"]);
    }

    #[test]
    fn refusals() {
        assert_eq!(read_table(""), Err(CsvTableError::Empty));
        assert_eq!(read_table("\u{feff}\n# only\n"), Err(CsvTableError::Empty));
        assert!(matches!(read_table("a,b\n"), Err(CsvTableError::NoRows { header_line: 1, .. })));
        assert!(matches!(
            read_table("a,b\n1,2\n\n1,2,3\n"),
            Err(CsvTableError::RaggedRow { line: 4, found: 3, expected: 2, .. })
        ));
        assert!(matches!(
            read_table("a,b,A\n1,2,3\n"),
            Err(CsvTableError::DuplicateColumn { first: 1, second: 3, .. })
        ));
        // trailing separators give empty names, which are not duplicates
        assert!(read_table("a,b,,\n1,2,,\n").is_ok());
    }

    #[test]
    fn numbers_are_finite() {
        assert_eq!(parse_finite(" 2.5e-3 "), Ok(2.5e-3));
        for bad in ["NaN", "nan", "inf", "-Infinity", "1e400"] {
            assert_eq!(parse_finite(bad), Err(NumberProblem::NotFinite), "{bad}");
        }
        for bad in ["", "zz", "1,5", "0x10"] {
            assert_eq!(parse_finite(bad), Err(NumberProblem::NotANumber), "{bad}");
        }
    }
}
