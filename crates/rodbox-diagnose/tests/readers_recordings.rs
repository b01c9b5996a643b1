//! The recording readers (direct shear and wall) on hostile input: what they accept (byte-order
//! mark, CRLF, quotes, comments, noisy abscissae), and each class of refusal with the exact
//! variant and a message that names the line, the column and the value.

use rodbox_diagnose::recording::{parse_recording, RecordingError, ABSCISSA_FALLBACK_TOLERANCE};
use rodbox_diagnose::wall_recording::{parse_wall_recording, WallNorm};
use rodbox_packing::csv_table::CsvTableError;

mod readers_data;
use readers_data::{DIRECT_SHEAR, WALL_ACTIVE, WALL_PASSIVE};

const NORM: WallNorm = WallNorm { unit_weight_n_per_m3: 15_000.0, height_m: 0.2, thickness_m: 0.06 };

fn ds(text: &str) -> Result<rodbox_diagnose::Recording, RecordingError> {
    parse_recording(text, "sigma_54480.csv", None, &[])
}

fn wall(text: &str) -> Result<rodbox_diagnose::WallRecording, RecordingError> {
    parse_wall_recording(text, "w.csv", Some(&NORM), &[])
}

fn has(e: &RecordingError, parts: &[&str]) {
    let m = e.to_string();
    for p in parts {
        assert!(m.contains(p), "`{p}` not in: {m}");
    }
}

#[test]
fn examples_and_their_spreadsheet_variants_read_the_same() {
    let base = ds(DIRECT_SHEAR).unwrap();
    assert_eq!(base.u_mm.len(), 41);
    assert!((base.u_mm[0] - 2.78).abs() < 1e-12 && (base.normal_stress_kpa - 54.48).abs() < 1e-12);
    let header = DIRECT_SHEAR.lines().next().unwrap();
    let quoted: String = header.split(',').map(|c| format!(" \"{c}\" ")).collect::<Vec<_>>().join(",");
    for v in [
        format!("\u{feff}{DIRECT_SHEAR}"),
        DIRECT_SHEAR.replace('\n', "\r\n"),
        DIRECT_SHEAR.trim_end().to_string(),
        DIRECT_SHEAR.replacen(header, &quoted, 1),
        format!("# exported\n\n{}", DIRECT_SHEAR.replace(',', " ,\t")),
    ] {
        assert_eq!(ds(&v).unwrap(), base, "{v:?}");
    }
    let a = wall(WALL_ACTIVE).unwrap();
    assert_eq!(a.u_mm.len(), 30);
    assert_eq!(wall(&format!("\u{feff}{}", WALL_ACTIVE.replace('\n', "\r\n"))).unwrap(), a);
    let p = wall(WALL_PASSIVE).unwrap();
    assert!(p.u_mm[29] < -1.4 && p.k[0] > 0.4);
    // the same magnitudes without the sign: accepted, sign kept as written
    let magnitudes = WALL_PASSIVE.replace(",-", ",").replace("\n-", "\n");
    let m = wall(&magnitudes).unwrap();
    assert!(m.u_mm.iter().zip(&p.u_mm).all(|(a, b)| (a + b).abs() < 1e-12 || (*a == 0.0 && *b == 0.0)));
}

#[test]
fn the_shared_lammps_recordings_pass_when_present() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/recordings/ds-lammps-example");
    let Ok(entries) = std::fs::read_dir(dir) else {
        eprintln!("skipped: {dir} not present");
        return;
    };
    let mut n = 0;
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with("sigma_") && name.ends_with(".csv") {
            let r = parse_recording(&std::fs::read_to_string(e.path()).unwrap(), &name, None, &[])
                .unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(r.u_mm.len(), 601, "{name}");
            n += 1;
        }
    }
    assert_eq!(n, 4, "recordings found in {dir}");
}

#[test]
fn non_finite_and_unreadable_numbers() {
    let rows = "shear_displacement_mm,shear_stress_kPa,vertical_displacement_mm\n0,0,0\n# note\n1,10,0.1\n2,20,0.2\n";
    for (bad, finite) in [
        ("NaN", false),
        ("inf", false),
        ("-infinity", false),
        ("1e999", false),
        ("1,5", true),
        ("abc", true),
        ("", true),
    ] {
        let cell = if bad.contains(',') { format!("\"{bad}\"") } else { bad.to_string() };
        let text = rows.replace("2,20,0.2", &format!("2,{cell},0.2"));
        let e = ds(&text).unwrap_err();
        if finite {
            assert!(
                matches!(&e, RecordingError::BadNumber { line: 5, column, text, .. } if column == "shear_stress_kPa" && text == bad),
                "{e:?}"
            );
        } else {
            assert!(
                matches!(&e, RecordingError::NonFinite { line: 5, column, text, .. } if column == "shear_stress_kPa" && text == bad),
                "{e:?}"
            );
        }
        has(&e, &["sigma_54480.csv", "line 5", "`shear_stress_kPa`", &format!("`{bad}`")]);
        // the same in the wall reader
        let w = format!("wall_displacement_mm,k\n0,0.5\n0.1,{cell}\n0.2,0.4\n");
        let e = wall(&w).unwrap_err();
        let variant_ok = if finite {
            matches!(e, RecordingError::BadNumber { line: 3, .. })
        } else {
            matches!(e, RecordingError::NonFinite { line: 3, .. })
        };
        assert!(variant_ok, "{e:?}");
        has(&e, &["w.csv", "line 3", "`k`"]);
    }
}

#[test]
fn ragged_rows_empty_files_duplicates_and_missing_columns() {
    let e = ds("shear_displacement_mm,shear_stress_kPa\n0,0\n1,1,1\n2,2\n").unwrap_err();
    assert!(matches!(e, RecordingError::RaggedRow { line: 3, found: 3, expected: 2, .. }), "{e:?}");
    has(&e, &["line 3", "3 cells", "2"]);
    let e = wall("wall_displacement_mm,k\n0,0.5\n0.1\n0.2,0.4\n").unwrap_err();
    assert!(matches!(e, RecordingError::RaggedRow { line: 3, found: 1, expected: 2, .. }), "{e:?}");
    for t in ["", "\u{feff}\r\n", "# nothing here\n"] {
        let e = ds(t).unwrap_err();
        assert!(matches!(e, RecordingError::Table { source: CsvTableError::Empty, .. }), "{e:?}");
        assert!(matches!(wall(t).unwrap_err(), RecordingError::Table { source: CsvTableError::Empty, .. }));
    }
    let e = ds("# one comment\nshear_displacement_mm,shear_stress_kPa\n").unwrap_err();
    assert!(matches!(e, RecordingError::Table { source: CsvTableError::NoRows { header_line: 2, .. }, .. }), "{e:?}");
    has(&e, &["line 2", "shear_stress_kPa"]);
    let e = ds("shear_displacement_mm,shear_stress_kPa\n0,0\n1,1\n").unwrap_err();
    assert!(matches!(e, RecordingError::Empty { .. }), "{e:?}");
    let e = ds("shear_displacement_mm,shear_stress_kPa,Shear_Stress_kPa\n0,0,0\n1,1,1\n2,2,2\n").unwrap_err();
    assert!(
        matches!(&e, RecordingError::Table { source: CsvTableError::DuplicateColumn { line: 1, first: 2, second: 3, name }, .. } if name == "Shear_Stress_kPa"),
        "{e:?}"
    );
    let e = wall("k,wall_displacement_mm,k\n0.5,0,0.5\n0.4,1,0.4\n0.3,2,0.3\n").unwrap_err();
    assert!(matches!(e, RecordingError::Table { source: CsvTableError::DuplicateColumn { .. }, .. }), "{e:?}");
    // a byte-order mark inside the header (after a comment line) stays visible in the message
    let e = ds("# exported\n\u{feff}shear_displacement_mm,\"tau\"\"\"\n0,0\n1,1\n2,2\n").unwrap_err();
    assert!(matches!(&e, RecordingError::MissingColumn { quantity, .. } if quantity == "shear_displacement"), "{e:?}");
    has(&e, &[r#"["\u{feff}shear_displacement_mm", "tau\""]"#]);
    let e = wall("wall_displacement_mm,pressure\n0,1\n1,1\n2,1\n").unwrap_err();
    assert!(matches!(&e, RecordingError::MissingColumn { quantity, .. } if quantity == "wall_force or k"), "{e:?}");
    has(&e, &[r#"["wall_displacement_mm", "pressure"]"#]);
}

#[test]
fn an_abscissa_that_goes_back_is_refused_naming_both_lines() {
    // the example in reverse row order
    let mut lines: Vec<&str> = DIRECT_SHEAR.lines().collect();
    lines[1..].reverse();
    let e = ds(&lines.join("\n")).unwrap_err();
    let RecordingError::NotMonotonic { line, peak_line, value, peak, .. } = &e else { panic!("{e:?}") };
    assert!(*line > *peak_line && peak - value > ABSCISSA_FALLBACK_TOLERANCE * 0.003, "{e}");
    has(&e, &["shear_displacement_m", &format!("line {line}"), &format!("line {peak_line}")]);
    // two tests in one file: the second starts again at 0 on line 7
    let two = "shear_displacement_mm,shear_stress_kPa\n0,0\n1,10\n2,12\n# second test\n\n0,0\n1,11\n2,13\n";
    let e = ds(two).unwrap_err();
    assert!(
        matches!(e, RecordingError::NotMonotonic { line: 7, peak_line: 4, value, peak, .. } if value == 0.0 && peak == 2.0),
        "{e:?}"
    );
    has(&e, &["0 at line 7", "2 at line 4", "`shear_displacement_mm`", "10 %"]);
    // noise within the tolerance is accepted (repeated and slightly smaller values)
    let noisy = "shear_displacement_mm,shear_stress_kPa\n0,0\n1,10\n1,11\n0.95,11\n2,12\n";
    assert_eq!(ds(noisy).unwrap().u_mm, vec![0.0, 1.0, 1.0, 0.95, 2.0]);
    // wall: |u| must grow, whatever the sign
    let e = wall("wall_displacement_mm,k\n0,0.5\n-1,0.6\n-2,0.7\n-0.5,0.6\n").unwrap_err();
    assert!(
        matches!(e, RecordingError::NotMonotonic { line: 5, peak_line: 4, value, peak, .. } if value == 0.5 && peak == 2.0),
        "{e:?}"
    );
    has(&e, &["|wall displacement|", "line 5", "line 4"]);
    let e = wall("wall_displacement_mm,k\n0,0.5\n1,0.4\n2,0.3\n-2.5,0.6\n0.1,0.5\n").unwrap_err();
    assert!(matches!(e, RecordingError::NotMonotonic { line: 6, peak_line: 5, .. }), "{e:?}");
    // a wall that never moves is read (the diagnosis names it)
    assert!(wall("wall_displacement_mm,k\n0,0.5\n0,0.5\n0,0.5\n").is_ok());
}
