//! Random mutations of the shipped scenario files must parse and validate to `Ok` or a typed error,
//! never panic: the reader is the first thing hostile input meets.

use proptest::prelude::*;
use rodbox_scenarios::{Scenario, ScenarioSpec};

const FILES: &[&str] = &[
    include_str!("../../../studies/direct-shear.json"),
    include_str!("../../../studies/wall-passive.json"),
    include_str!("../../../studies/wall-active-ordered.json"),
    include_str!("../../../studies/biaxial.json"),
];

/// Pieces a mutation may insert: structure, hostile numbers, a BOM, line ends, quotes.
const PIECES: &[&str] = &[
    "\u{feff}", "\r\n", "\"", ",", ":", "{", "}", "[", "]", "NaN", "1e999", "-1", "0", "null", "\"x\"", "true",
    "1e-320",
];

fn mutate(text: &str, ops: &[(u8, usize, usize)]) -> String {
    let mut s: Vec<char> = text.chars().collect();
    for &(op, at, k) in ops {
        if s.is_empty() {
            break;
        }
        let at = at % s.len();
        match op % 4 {
            0 => {
                s.remove(at);
            }
            1 => {
                let piece = PIECES[k % PIECES.len()];
                for (n, c) in piece.chars().enumerate() {
                    s.insert(at + n, c);
                }
            }
            2 => s[at] = char::from(b' ' + (k % 95) as u8),
            _ => s.truncate(at),
        }
    }
    s.into_iter().collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn mutated_scenarios_never_panic(file in 0..FILES.len(), ops in prop::collection::vec((any::<u8>(), any::<usize>(), any::<usize>()), 1..6)) {
        let text = mutate(FILES[file], &ops);
        if let Ok(spec) = ScenarioSpec::from_json_str(&text) {
            let _ = spec.validate();
        }
    }
}

#[test]
fn every_shipped_scenario_reads_and_validates() {
    for f in FILES {
        let s = ScenarioSpec::from_json_str(f).unwrap();
        s.validate().unwrap();
        // and the same as serde's own reading of the tagged enum
        assert_eq!(s, serde_json::from_str::<ScenarioSpec>(f).unwrap());
    }
}

/// `Default` of every spec is what a scenario file that gives no field reads as.
#[test]
fn defaults_are_the_empty_file() {
    use rodbox_scenarios::{biaxial::BiaxialSpec, direct_shear::DirectShearSpec, wall::WallTestSpec};
    assert_eq!(WallTestSpec::default(), serde_json::from_str::<WallTestSpec>("{}").unwrap());
    assert_eq!(BiaxialSpec::default(), serde_json::from_str::<BiaxialSpec>("{}").unwrap());
    assert_eq!(DirectShearSpec::default(), serde_json::from_str::<DirectShearSpec>("{}").unwrap());
}
