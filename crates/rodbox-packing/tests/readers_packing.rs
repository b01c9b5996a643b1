//! The packing CSV reader on hostile input: what it accepts (byte-order mark, CRLF, quotes,
//! comments), each class of refusal with its line, column and value, the overlap check against its
//! O(N²) oracle and on 100 000 rods, and random mutations of a real settled packing.

mod mutate;

use proptest::prelude::*;
use rodbox_core::{Disk, Vec2};
use rodbox_packing::csv_io::{excess_overlap, excess_overlap_naive, read_packing_csv};
use rodbox_packing::csv_table::{CsvTableError, NumberProblem};
use rodbox_packing::{parse_csv, PackingCsvError};

/// The first 30 rods of `shared/recordings/ds-lammps-example/settled_positions_sigma_217930.csv`
/// (LAMMPS, settled under 218 kPa: the contacts overlap a little under load).
const SETTLED: &str = "\
id,x_m,y_m,radius_m\n\
1,0.002997544219,0.002995762089,0.003\n\
2,0.006002985487,0.008182215903,0.003\n\
3,0.009002849273,0.002992019387,0.003\n\
4,0.01200237926,0.008182364411,0.003\n\
5,0.01500207054,0.002991754567,0.003\n\
6,0.01800190075,0.008181595823,0.003\n\
7,0.02100160163,0.002991589686,0.003\n\
8,0.02400154823,0.00818139954,0.003\n\
9,0.02700117227,0.002991420269,0.003\n\
10,0.03000100179,0.008181411277,0.003\n\
11,0.0330006786,0.002991468136,0.003\n\
12,0.03600046854,0.008181496243,0.003\n\
13,0.0390001241,0.002991532066,0.003\n\
14,0.04199989139,0.008181655354,0.003\n\
15,0.04499945904,0.002991597071,0.003\n\
16,0.04799908947,0.00818184386,0.003\n\
17,0.05099867103,0.002991625657,0.003\n\
18,0.05399800923,0.008181903255,0.003\n\
19,0.05700264808,0.00299542901,0.003\n\
20,0.002997509712,0.01337023283,0.003\n\
21,0.005997902359,0.01856119278,0.003\n\
22,0.009001221063,0.01337262063,0.003\n\
23,0.01200250233,0.0185617497,0.003\n\
24,0.01500270518,0.01337200849,0.003\n\
25,0.01800217761,0.01856180491,0.003\n\
26,0.02100192511,0.01337155315,0.003\n\
27,0.02400166107,0.0185615115,0.003\n\
28,0.02700136472,0.01337153337,0.003\n\
29,0.03000119727,0.01856146808,0.003\n\
30,0.03300083766,0.01337152372,0.003\n\
";

fn err(text: &str) -> PackingCsvError {
    parse_csv(text).expect_err(text)
}

#[test]
fn settled_example_is_read() {
    let d = parse_csv(SETTLED).unwrap();
    assert_eq!(d.len(), 30);
    assert!((d[0].pos.x - 0.002997544219).abs() < 1e-15 && (d[0].radius - 0.003).abs() < 1e-15);
}

#[test]
fn shared_settled_packings_pass_when_present() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/recordings/ds-lammps-example");
    let Ok(entries) = std::fs::read_dir(dir) else {
        eprintln!("skipped: {dir} not present");
        return;
    };
    let mut n = 0;
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with("settled_positions") && name.ends_with(".csv") {
            let d = parse_csv(&std::fs::read_to_string(e.path()).unwrap()).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(d.len(), 57, "{name}");
            n += 1;
        }
    }
    assert_eq!(n, 4, "settled packings found in {dir}");
}

#[test]
fn spreadsheet_and_editor_variants_read_the_same_disks() {
    let base = parse_csv(SETTLED).unwrap();
    let variants = [
        format!("\u{feff}{SETTLED}"),
        SETTLED.replace('\n', "\r\n"),
        SETTLED.trim_end().to_string(),
        SETTLED.replacen("id,x_m,y_m,radius_m", "\"id\", \"x_m\" ,\"y_m\",  \"radius_m\"", 1),
        format!("# settled by LAMMPS\n\n{}", SETTLED.replace(',', " , ")),
    ];
    for v in &variants {
        assert_eq!(parse_csv(v).unwrap(), base, "{v:?}");
    }
    // mm and diameter columns, in any case
    let d = parse_csv("X_MM,Y_mm,Diameter_mm\n3,3,6\n9,3,6\n").unwrap();
    assert!((d[1].pos.x - 0.009).abs() < 1e-15 && (d[1].radius - 0.003).abs() < 1e-15);
}

#[test]
fn lines_are_counted_as_an_editor_does() {
    let p = read_packing_csv("# comment\n\nx,y,r\n0,0,1\n# another\n3,0,1\n").unwrap();
    assert_eq!(p.lines, vec![4, 6]);
    let e = err("# comment\r\n\r\nx,y,r\r\n0,0,1\r\n# another\r\n3,zz,1\r\n");
    assert!(matches!(&e, PackingCsvError::BadNumber { line: 6, .. }), "{e}");
    assert!(e.to_string().contains("line 6"), "{e}");
}

#[test]
fn refusals_name_line_column_and_value() {
    // not a number, NaN, inf, overflow
    for (cell, problem) in [
        ("zz", NumberProblem::NotANumber),
        ("NaN", NumberProblem::NotFinite),
        ("inf", NumberProblem::NotFinite),
        ("-1e400", NumberProblem::NotFinite),
    ] {
        let e = err(&format!("id,x_m,y_m,radius_m\n1,0.003,0.003,0.003\n2,0.009,{cell},0.003\n"));
        assert!(
            matches!(&e, PackingCsvError::BadNumber { line: 3, column, text, problem: p }
                if column == "y_m" && text == cell && *p == problem),
            "{e:?}"
        );
        let m = e.to_string();
        assert!(m.contains("line 3") && m.contains("`y_m`") && m.contains(cell), "{m}");
    }
    // radius <= 0
    for r in ["0", "-0.003"] {
        let e = err(&format!("x_m,y_m,radius_m\n0.003,0.003,0.003\n0.01,0.003,{r}\n"));
        assert!(matches!(&e, PackingCsvError::NonPositiveRadius { line: 3, text, .. } if text == r), "{e:?}");
        let m = e.to_string();
        assert!(m.contains("line 3") && m.contains("radius_m") && m.contains(r) && m.contains("> 0"), "{m}");
    }
    // overlap: the same rod written twice, five lines apart
    let mut text = String::from("x_m,y_m,radius_m\n");
    for i in 0..8 {
        text += &format!("{},0.003,0.003\n", 0.003 + 0.006 * i as f64);
    }
    text += "0.015,0.003,0.003\n";
    let e = err(&text);
    assert!(matches!(&e, PackingCsvError::Overlap { line_a: 4, line_b: 10, .. }), "{e:?}");
    let m = e.to_string();
    assert!(m.contains("lines 4 and 10") && m.contains("0.015") && m.contains("10 %"), "{m}");
    // missing column: the header as read, quotes visible
    let e = err("\"x_m\",\"y_m\",\"rad\"\"ius_m\"\n1,2,3\n");
    assert!(matches!(&e, PackingCsvError::MissingColumn { line: 1, quantity, .. } if quantity == "radius"), "{e}");
    assert!(e.to_string().contains(r#"["x_m", "y_m", "rad\"ius_m"]"#), "{e}");
    let e = err("a,b,c\n1,2,3\n");
    assert!(e.to_string().contains("`x`"), "{e}");
    // two columns for one quantity, and two columns with one name
    let e = err("x_m,y_m,r_m,x_mm\n1,2,3,4\n");
    assert!(
        matches!(&e, PackingCsvError::AmbiguousColumn { first, second, .. } if first == "x_m" && second == "x_mm"),
        "{e}"
    );
    let e = err("x_m,y_m,radius_m,Y_M\n1,2,3,4\n");
    assert!(
        matches!(&e, PackingCsvError::Table(CsvTableError::DuplicateColumn { line: 1, first: 2, second: 4, .. })),
        "{e}"
    );
    assert!(e.to_string().contains("Y_M"), "{e}");
    // ragged rows, in both directions
    for row in ["1,2", "1,2,3,4"] {
        let e = err(&format!("x_m,y_m,radius_m\n0.003,0.003,0.003\n\n{row}\n"));
        assert!(matches!(&e, PackingCsvError::Table(CsvTableError::RaggedRow { line: 4, expected: 3, .. })), "{e}");
        assert!(e.to_string().contains("line 4"), "{e}");
    }
    // empty, header only
    for t in ["", "\u{feff}", "\n\n# nothing\n"] {
        assert!(matches!(err(t), PackingCsvError::Table(CsvTableError::Empty)), "{t:?}");
    }
    let e = err("# c\nx_m,y_m,radius_m\n");
    assert!(matches!(&e, PackingCsvError::Table(CsvTableError::NoRows { header_line: 2, .. })), "{e}");
}

/// Rods on a hexagonal lattice of pitch `d`, `n` of them, radius `d/2 · (1 + squeeze)`.
fn hex(n: usize, d: f64, squeeze: f64) -> Vec<Disk> {
    let cols = (n as f64).sqrt().ceil() as usize;
    (0..n)
        .map(|k| {
            let (i, j) = (k % cols, k / cols);
            let x = i as f64 * d + if j % 2 == 1 { 0.5 * d } else { 0.0 };
            Disk::at_rest(Vec2::new(x, j as f64 * d * 0.75_f64.sqrt()), 0.5 * d * (1.0 + squeeze))
        })
        .collect()
}

#[test]
fn overlap_check_is_fast_on_100k_rods() {
    // touching and slightly squeezed rods pass, in well under a second
    let ok = hex(100_000, 0.006, 0.05);
    let t = std::time::Instant::now();
    assert_eq!(excess_overlap(&ok, 0.1), None);
    let s = t.elapsed().as_secs_f64();
    eprintln!("100k rods on a lattice: {s:.3} s");
    assert!(s < 1.0, "{s} s");
    // a bimodal mix (every tenth rod 8 times larger, on its own lattice) and one pile at a point
    let mut mix = hex(90_000, 0.006, 0.0);
    mix.extend(hex(10_000, 0.048, 0.0).into_iter().map(|mut d| {
        d.pos.y += 10.0;
        d
    }));
    let t = std::time::Instant::now();
    assert_eq!(excess_overlap(&mix, 0.1), None);
    let mut pile = vec![Disk::at_rest(Vec2::new(0.5, 0.5), 0.003); 100_000];
    pile[0].radius = 1.0;
    assert!(excess_overlap(&pile, 0.1).is_some());
    let s = t.elapsed().as_secs_f64();
    eprintln!("100k bimodal rods + 100k piled rods: {s:.3} s");
    assert!(s < 1.0, "{s} s");
    // one rod pushed into its neighbour is found among the 100k
    let mut bad = ok.clone();
    bad[77_777].pos.x += 0.004;
    let (a, b) = excess_overlap(&bad, 0.1).unwrap();
    assert!(a == 77_777 || b == 77_777, "{a} {b}");
}

fn disks() -> impl Strategy<Value = Vec<Disk>> {
    prop::collection::vec((0.0..0.1_f64, 0.0..0.1_f64, prop_oneof![0.001..0.004_f64, 0.01..0.03_f64]), 1..60)
        .prop_map(|v| v.into_iter().map(|(x, y, r)| Disk::at_rest(Vec2::new(x, y), r)).collect())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    /// The grid finds an excessive overlap exactly when the O(N²) oracle does, at overlap fractions
    /// that make both outcomes common.
    #[test]
    fn overlap_grid_agrees_with_the_oracle(d in disks(), f in prop_oneof![Just(0.1), 0.0..3.0_f64]) {
        let fast = excess_overlap(&d, f);
        let naive = excess_overlap_naive(&d, f);
        prop_assert_eq!(fast.is_some(), naive.is_some());
        if let Some((a, b)) = fast {
            let (da, db) = (&d[a], &d[b]);
            prop_assert!(a != b);
            prop_assert!(da.radius + db.radius - (da.pos - db.pos).length() > f * da.radius.min(db.radius));
        }
    }

    /// Mutated settled packings give disks or a typed error, never a panic; a line named by an
    /// error is a line of the file.
    #[test]
    fn mutated_packings_are_read_or_refused(m in prop::collection::vec(mutate::mutation(), 1..5)) {
        let text = mutate::apply(SETTLED, &m);
        let lines = mutate::editor_lines(&text);
        match read_packing_csv(&text) {
            Ok(p) => {
                prop_assert_eq!(p.disks.len(), p.lines.len());
                prop_assert!(p.disks.iter().all(|d| d.pos.is_finite() && d.radius > 0.0 && d.radius.is_finite()));
                prop_assert!(p.lines.iter().all(|&l| l >= 1 && l <= lines));
            }
            Err(e) => {
                let line = match &e {
                    PackingCsvError::BadNumber { line, .. } | PackingCsvError::NonPositiveRadius { line, .. }
                    | PackingCsvError::MissingColumn { line, .. } | PackingCsvError::AmbiguousColumn { line, .. } => *line,
                    PackingCsvError::Overlap { line_b, .. } => *line_b,
                    PackingCsvError::Table(CsvTableError::RaggedRow { line, .. })
                    | PackingCsvError::Table(CsvTableError::DuplicateColumn { line, .. })
                    | PackingCsvError::Table(CsvTableError::Syntax { line, .. }) => *line,
                    PackingCsvError::Table(CsvTableError::NoRows { header_line, .. }) => *header_line,
                    _ => 1,
                };
                prop_assert!(line >= 1 && line <= lines, "{} (of {} lines)", e, lines);
                prop_assert!(!e.to_string().is_empty());
            }
        }
    }

    /// A byte-order mark, CRLF, quotes or a missing final line end change nothing.
    #[test]
    fn harmless_edits_read_the_same_disks(h in mutate::harmless()) {
        let text = mutate::apply_harmless(SETTLED, h);
        prop_assert_eq!(parse_csv(&text).unwrap(), parse_csv(SETTLED).unwrap());
    }
}
