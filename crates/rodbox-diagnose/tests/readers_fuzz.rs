//! Fuzz-style property tests of the recording readers: random mutations of real recordings
//! (byte flips, deletions, insertions of a byte-order mark, `NaN`, `inf`, quotes, CR, commas,
//! truncation, duplicated and swapped lines) give a recording or a typed error, never a panic;
//! edits that only add a byte-order mark, switch to CRLF or quote the header read the same values.

#[path = "../../rodbox-packing/tests/mutate/mod.rs"]
mod mutate;

use proptest::prelude::*;
use rodbox_diagnose::recording::{parse_recording, RecordingError};
use rodbox_diagnose::wall_recording::{parse_wall_recording, WallNorm};
use rodbox_packing::csv_table::CsvTableError;

mod readers_data;
use readers_data::{DIRECT_SHEAR, WALL_ACTIVE, WALL_PASSIVE};

const NORM: WallNorm = WallNorm { unit_weight_n_per_m3: 15_000.0, height_m: 0.2, thickness_m: 0.06 };

/// The line an error names (1 where it names none), and checks that it names the file.
fn line_of(e: &RecordingError, file: &str) -> usize {
    assert!(e.to_string().contains(file), "{e}");
    match e {
        RecordingError::BadNumber { line, .. }
        | RecordingError::NonFinite { line, .. }
        | RecordingError::RaggedRow { line, .. }
        | RecordingError::NotMonotonic { line, .. } => *line,
        RecordingError::Table { source, .. } => match source {
            CsvTableError::NoRows { header_line, .. } => *header_line,
            CsvTableError::RaggedRow { line, .. }
            | CsvTableError::DuplicateColumn { line, .. }
            | CsvTableError::Syntax { line, .. } => *line,
            _ => 1,
        },
        _ => 1,
    }
}

fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_direct_shear_recordings_are_read_or_refused(m in prop::collection::vec(mutate::mutation(), 1..5)) {
        let text = mutate::apply(DIRECT_SHEAR, &m);
        match parse_recording(&text, "sigma_54480.csv", None, &[]) {
            Ok(r) => {
                prop_assert!(r.u_mm.len() >= 3 && r.u_mm.len() == r.tau_kpa.len());
                prop_assert!(r.v_mm.is_empty() || r.v_mm.len() == r.u_mm.len());
                prop_assert!(all_finite(&r.u_mm) && all_finite(&r.tau_kpa) && all_finite(&r.v_mm));
            }
            Err(e) => {
                let line = line_of(&e, "sigma_54480.csv");
                prop_assert!(line >= 1 && line <= mutate::editor_lines(&text), "{} of {}", e, text);
            }
        }
    }

    #[test]
    fn mutated_wall_recordings_are_read_or_refused(
        m in prop::collection::vec(mutate::mutation(), 1..5),
        passive in any::<bool>(),
    ) {
        let (seed, name) = if passive { (WALL_PASSIVE, "p.csv") } else { (WALL_ACTIVE, "a.csv") };
        let text = mutate::apply(seed, &m);
        match parse_wall_recording(&text, name, Some(&NORM), &[]) {
            Ok(r) => {
                prop_assert!(r.u_mm.len() >= 3 && r.u_mm.len() == r.k.len());
                prop_assert!(all_finite(&r.u_mm) && all_finite(&r.k));
            }
            Err(e) => {
                let line = line_of(&e, name);
                prop_assert!(line >= 1 && line <= mutate::editor_lines(&text), "{} of {}", e, text);
            }
        }
    }

    #[test]
    fn harmless_edits_read_the_same_recordings(h in mutate::harmless()) {
        let ds = |t: &str| parse_recording(t, "sigma_54480.csv", None, &[]);
        prop_assert_eq!(ds(&mutate::apply_harmless(DIRECT_SHEAR, h)).unwrap(), ds(DIRECT_SHEAR).unwrap());
        let wall = |t: &str| parse_wall_recording(t, "w.csv", Some(&NORM), &[]);
        for seed in [WALL_ACTIVE, WALL_PASSIVE] {
            prop_assert_eq!(wall(&mutate::apply_harmless(seed, h)).unwrap(), wall(seed).unwrap());
        }
    }
}
