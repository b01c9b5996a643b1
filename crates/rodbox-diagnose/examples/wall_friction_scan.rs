//! The base model's regions at several wall frictions against a pair of wall recordings: what the
//! wall diagnosis's residual table says with the scenario's wall friction set to each μ_w in turn
//! (no candidates fitted), on `SEEDS` packing realisations.
//!
//! `cargo run --release -p rodbox-diagnose --example wall_friction_scan -- DIR SEEDS MU_W...`
//! where DIR holds `active.csv` and `passive.csv` (e.g. a foreign wall proof case's
//! `lammps/case_K/`), read with the γ and H of the LAMMPS rig's settled backfill, as the proof
//! does. Why: to see whether a wall friction fit follows the physics or a realisation's noise
//! (docs/diagnosis-wall.md, step 9).
use rodbox_diagnose::foreign_wall::lammps_wall_rig;
use rodbox_diagnose::wall_diagnose::{diagnose_wall, scenario_norm};
use rodbox_diagnose::wall_recording::parse_wall_recording;
use rodbox_diagnose::{WallBranch, WallDiagnoseConfig};
use rodbox_scenarios::Control;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let dir = &a[1];
    let seeds: usize = a[2].parse().unwrap();
    let rig = lammps_wall_rig().unwrap();
    let norm = scenario_norm(&rig, 1, &Control::default()).unwrap();
    let recs: Vec<_> = ["active.csv", "passive.csv"]
        .iter()
        .map(|n| {
            let t = std::fs::read_to_string(format!("{dir}/{n}")).unwrap();
            parse_wall_recording(&t, n, Some(&norm), &[]).unwrap()
        })
        .collect();
    for m in &a[3..] {
        let mut s = rig.clone();
        s.wall_friction = m.parse().unwrap();
        let cfg = WallDiagnoseConfig {
            scenario: s,
            candidates: vec![],
            scatter_seeds: seeds,
            branches: vec![WallBranch::Active, WallBranch::Passive],
            ..Default::default()
        };
        let d = diagnose_wall(&cfg, &recs, &Control::default()).unwrap();
        for r in &d.residuals {
            println!(
                "muw {m} {} {:28} rec {:9.4} ± {:7.4} sim {:9.4} ± {:7.4} z {:+7.2}",
                r.mode, r.region, r.recording, r.recording_sd, r.simulation, r.simulation_sd, r.z
            );
        }
    }
}
