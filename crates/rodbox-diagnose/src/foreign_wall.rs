//! The foreign wall proof (`rodbox prove --foreign lammps --wall`): retaining-wall recordings
//! made by LAMMPS, null or with one effect concealed, diagnosed blind by the wall diagnosis.
//!
//! Why: the wall diagnosis ([`crate::diagnose_wall`]) was validated on rodbox's own curves only,
//! and issue 19's LAMMPS wall pair showed what another code's recording does to it (a passive
//! recording simulated as active, K0 of a sampling window). Here LAMMPS makes the recordings
//! from `benches/peer/foreign/wall.in`, a copy of the shared `wall.in` (1990 hexagonal rods,
//! settling by a fixed script, the wall at 5 mm/s) with the concealed effects that `pair
//! granular` and its walls provide, each off by default: nulls (replicates by `-var JIT`, a
//! random jitter of the lattice before settling), friction of the retaining wall, rolling
//! resistance between rods and a Hertz normal law. Cohesion is not concealed here: its
//! candidate's grid is sized to the direct shear's contact forces (1–20 N), a hundred times the
//! wall backfill's (~0.05–1 N), so a pull drawn in that grid makes a solid block, not a test.
//!
//! Each case runs both branches (the wall diagnosis fits one and validates on the other). The
//! instrument turns LAMMPS's records (every 52 µm of wall travel, each the mean over the last
//! 0.8 ms) into what a lab would write: a record every `stride` LAMMPS records (drawn in
//! 1..=`max_stride`), its horizontal and vertical forces (a two-axis load cell: the vertical one
//! is what wall friction carries) the mean of the records in its interval, the wall displacement
//! written as a **positive magnitude on both branches** (as the user had it), 1 % noise,
//! 1 µm and 1 mN quantisation. Odd cases declare each recording's branch (`--branch`), even
//! cases leave it to be inferred from K's shape. The diagnosis gets the two recordings and the
//! scenario written from the test's description ([`lammps_wall_rig`]: `benches/peer/wall-active.json`,
//! the same file the speed comparison runs), nothing else; K comes from the recorded force with
//! the γ and H of rodbox's own settled backfill, as `rodbox diagnose` does.

use crate::error::DiagnoseError;
use crate::foreign::{refuse_what_yade_lacks, ForeignEffect, YADE_SEED_BASE};
use crate::prove::{add_noise, ProveCase, ProveReport};
use crate::wall_diagnose::{diagnose_wall, scenario_norm, WallDiagnosis};
use crate::wall_model::{WallBranch, WallDiagnoseConfig};
use crate::wall_recording::{parse_wall_recording, WallNorm, WallRecording};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use rodbox_scenarios::wall::WallTestSpec;
use rodbox_scenarios::{Control, ScenarioSpec};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// The LAMMPS input of the foreign wall proof (`benches/peer/foreign/wall.in`).
pub const WALL_IN: &str = include_str!("../../../benches/peer/foreign/wall.in");

/// `benches/peer/yade/wall.py`: the same test for YADE (`yade -n -j1 -x wall.py KEY=VALUE ...`),
/// writing the same `rec_MODE.csv`. Its README says what it matches and where the two codes'
/// models differ (no pulling dashpot in YADE; no rolling resistance or Hertz law like LAMMPS's).
pub const WALL_PY: &str = include_str!("../../../benches/peer/yade/wall.py");

/// The rig of `wall.in` as its description gives it (`benches/peer/wall-active.json`).
const WALL_RIG_JSON: &str = include_str!("../../../benches/peer/wall-active.json");

/// The scenario of `wall.in` as its description gives it: 100 × 20 hexagonal rods of 6 mm, the
/// paper's contact law with a mass-velocity dashpot of 6720 1/s and a total Coulomb cap,
/// frictionless walls, dt 8 µs, LAMMPS's settling script (13 000 steps under a drag of
/// 10 N·s/m, 10 400 free, K0 the mean of the next 2 600), the wall at 5 mm/s.
pub fn lammps_wall_rig() -> Result<WallTestSpec, DiagnoseError> {
    match ScenarioSpec::from_json_str(WALL_RIG_JSON) {
        Ok(ScenarioSpec::RetainingWall(s)) => Ok(s),
        Ok(other) => Err(DiagnoseError::Input(format!("wall rig: a {} scenario, not a wall test", other.name()))),
        Err(e) => Err(DiagnoseError::Input(format!("wall rig: {e}"))),
    }
}

/// Settings of the foreign wall proof.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct WallForeignConfig {
    /// The cases, in order (a null, wall friction, rolling resistance or Hertz contact each).
    pub cases: Vec<ForeignEffect>,
    /// LAMMPS records after the wall starts to move (52 µm each), active and passive
    /// (`-var NRECS`; `wall.in`'s defaults 41 and 202: 2.1 and 10.5 mm).
    pub records: [usize; 2],
    /// Largest record stride of the instrument (1: every LAMMPS record).
    pub max_stride: usize,
    /// Seed of the draws (magnitudes, jitters, strides, noise).
    pub seed: u64,
    /// The diagnosis (its scenario is the LAMMPS rig, [`lammps_wall_rig`]; `branches` is set per
    /// case).
    pub diagnose: WallDiagnoseConfig,
    /// Diagnose only these cases (from 1; empty = all); the others are drawn, not run.
    pub only_cases: Vec<usize>,
}

impl WallForeignConfig {
    /// The foreign wall proof of docs/validation.md: 7 cases (3 nulls, 2 wall friction, 1 rolling
    /// resistance, 1 Hertz contact), `wall.in`'s travel (2.1 mm active, 10.5 mm passive), a record every 1–2
    /// LAMMPS records, the wall diagnosis's defaults (candidates wall friction, rolling
    /// resistance and Hertz contact; passive held out).
    pub fn full() -> Result<Self, DiagnoseError> {
        use ForeignEffect as E;
        let mut diagnose = WallDiagnoseConfig { scenario: lammps_wall_rig()?, ..Default::default() };
        diagnose.candidates.retain(|c| *c != crate::Candidate::Cohesion);
        Ok(Self {
            cases: vec![E::None, E::WallFriction, E::Rolling, E::None, E::WallFriction, E::None, E::Hertz],
            records: [41, 202],
            max_stride: 2,
            seed: 19,
            diagnose,
            only_cases: Vec::new(),
        })
    }

    /// The foreign wall proof on YADE's recordings (`benches/peer/yade/wall.py`): 6 cases (3 nulls,
    /// 3 wall friction: YADE has no law like LAMMPS's rolling resistance or Hertz contact), drawn
    /// from their own seed, otherwise as [`Self::full`].
    pub fn yade() -> Result<Self, DiagnoseError> {
        use ForeignEffect as E;
        let cases = vec![E::None, E::WallFriction, E::None, E::WallFriction, E::None, E::WallFriction];
        Ok(Self { cases, seed: 23, ..Self::full()? })
    }

    /// The reduced foreign wall proof (CI, `--quick`): case 1 (a null) of the full proof's draws
    /// unless `only_cases` says otherwise, 1.04 mm active and 2.08 mm passive, wall friction the
    /// only candidate, two realisations and a short refinement.
    pub fn quick() -> Result<Self, DiagnoseError> {
        Ok(Self::full()?.reduced())
    }

    /// `self` reduced as [`Self::quick`] reduces [`Self::full`].
    pub fn reduced(self) -> Self {
        let mut c = Self { only_cases: vec![1], records: [20, 40], ..self };
        let d = &mut c.diagnose;
        d.candidates = vec![crate::Candidate::WallFriction];
        d.scatter_seeds = 2;
        d.refine_iters = 2;
        c
    }
}

/// One case of the foreign wall proof as drawn from the seed.
#[derive(Debug, Clone)]
pub struct WallForeignCase {
    /// Case number (from 1).
    pub case: usize,
    /// What it conceals.
    pub effect: ForeignEffect,
    /// The concealed magnitude (None for a null).
    pub truth: Option<f64>,
    /// The `-var` pairs of both LAMMPS runs (jitter, the effect's variable); `MODE`, `OUT` and
    /// `NRECS` are the caller's ([`wall_lammps_args`]).
    pub vars: Vec<(String, String)>,
    /// Record stride of the instrument, active and passive.
    pub strides: [usize; 2],
    /// Whether the recordings' branches are declared to the diagnosis (else inferred).
    pub declared: bool,
    /// Seed of the recording noise.
    pub noise_seed: u64,
}

/// Draws every case of `cfg` from its seed (every draw for every case, so a case's recordings
/// do not depend on `only_cases`) and returns those to diagnose.
pub fn plan_wall_cases(cfg: &WallForeignConfig) -> Result<Vec<WallForeignCase>, DiagnoseError> {
    crate::prove::check_only_cases(&cfg.only_cases, cfg.cases.len())?;
    if let Some(e) = cfg.cases.iter().find(|e| **e == ForeignEffect::Adhesion) {
        return Err(DiagnoseError::Input(format!(
            "cases: {} is not concealed in the wall proof (its grid is the direct shear's)",
            e.name()
        )));
    }
    let mut rng = Pcg64::seed_from_u64(cfg.seed);
    let mut out = Vec::new();
    for (k, &effect) in cfg.cases.iter().enumerate() {
        let truth = effect.draw(&mut rng);
        let jit: f64 = rng.gen_range(1e-7f64.ln()..1e-5f64.ln()).exp();
        let mut stride = || rng.gen_range(1..=cfg.max_stride.max(1));
        let strides = [stride(), stride()];
        let noise_seed: u64 = rng.gen();
        if !cfg.only_cases.is_empty() && !cfg.only_cases.contains(&(k + 1)) {
            continue;
        }
        let mut vars = vec![("JIT".to_string(), format!("{jit:.6e}"))];
        if let (Some(name), Some(m)) = (effect.lammps_var(), truth) {
            vars.push((name.to_string(), format!("{m:.6}")));
        }
        out.push(WallForeignCase { case: k + 1, effect, truth, vars, strides, declared: k % 2 == 0, noise_seed });
    }
    Ok(out)
}

/// The `lmp` arguments of one branch of a case, for `lmp` started in a folder holding
/// [`WALL_IN`] as `wall.in`: it writes `rec_MODE.csv`, `rest_MODE.csv` and the dumps there.
pub fn wall_lammps_args(passive: bool, records: usize, vars: &[(String, String)]) -> Vec<String> {
    let mode = if passive { "passive" } else { "active" };
    let mut a: Vec<String> =
        ["-in", "wall.in", "-var", "MODE", mode, "-var", "OUT", ".", "-log"].iter().map(|x| x.to_string()).collect();
    a.push(format!("log_{mode}.txt"));
    a.extend(["-var".to_string(), "NRECS".to_string(), records.to_string()]);
    for (k, v) in vars {
        a.extend([String::from("-var"), k.clone(), v.clone()]);
    }
    a
}

/// The `yade` arguments of one branch of `case`, for `yade` started in a folder holding
/// [`WALL_PY`] as `wall.py`: the variables of [`wall_lammps_args`] as `KEY=VALUE` words, and
/// `SEED` ([`YADE_SEED_BASE`] + the case: the jitter's draws are numpy's, so a case's realisation
/// is its own). Refused where the case conceals an effect that YADE has no law for (`ROLL`,
/// `HERTZ`: [`refuse_what_yade_lacks`]).
pub fn wall_yade_args(passive: bool, records: usize, case: &WallForeignCase) -> Result<Vec<String>, DiagnoseError> {
    refuse_what_yade_lacks(case.case, &case.vars, "wall.py")?;
    let mode = if passive { "passive" } else { "active" };
    let seed = YADE_SEED_BASE + case.case as u64;
    let mut a: Vec<String> = ["-n", "-j1", "-x", "wall.py"].iter().map(|x| x.to_string()).collect();
    a.extend([format!("MODE={mode}"), "OUT=.".into(), format!("NRECS={records}"), format!("SEED={seed}")]);
    a.extend(case.vars.iter().map(|(k, v)| format!("{k}={v}")));
    Ok(a)
}

/// The instrument's recording of a LAMMPS `rec_MODE.csv` (see the module docs): the at-rest
/// row, then one record per `stride` LAMMPS records, its forces the mean over them; |u| in mm and
/// the wall's horizontal and vertical forces in N (a two-axis load cell), with 1 % noise, 1 µm
/// and 1 mN quantisation. CSV text as [`parse_wall_recording`] reads it.
pub fn wall_instrument_recording(rec_csv: &str, stride: usize, rng: &mut Pcg64) -> Result<String, DiagnoseError> {
    let bad = |what: String| DiagnoseError::Input(format!("LAMMPS wall record: {what}"));
    let mut rows: Vec<[f64; 3]> = Vec::new();
    for l in rec_csv.lines().skip(1).filter(|l| !l.starts_with('#') && !l.trim().is_empty()) {
        let f: Vec<f64> = l
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|e| bad(format!("{l:?}: {e}")))?;
        if f.len() < 4 {
            return Err(bad(format!("{l:?}: {} fields, expected 8", f.len())));
        }
        // the at-rest row, then the moved records (`fix print` repeats the start with zeros)
        if rows.is_empty() || f[1] != 0.0 {
            rows.push([f[1].abs() * 1e3, f[2], f[3]]);
        }
    }
    if rows.len() < 2 {
        return Err(bad(format!("{} records, at least the at-rest one and one moved", rows.len())));
    }
    let stride = stride.max(1);
    let mut recs = vec![rows[0]];
    for block in rows[1..].chunks(stride).filter(|b| b.len() == stride) {
        let mean = |k: usize| block.iter().map(|r| r[k]).sum::<f64>() / stride as f64;
        recs.push([block[stride - 1][0], mean(1), mean(2)]);
    }
    let col = |k: usize| recs.iter().map(|r| r[k]).collect::<Vec<f64>>();
    let (mut u, f) = (add_noise(&col(0), 0.001, rng), add_noise(&col(1), 0.001, rng));
    let fv = add_noise(&col(2), 0.001, rng);
    u[0] = 0.0;
    let mut s = String::from("wall_displacement_mm,wall_force_N,wall_vertical_force_N\n");
    for ((ui, fi), vi) in u.iter().zip(&f).zip(&fv) {
        s.push_str(&format!("{:.3},{:.3},{:.3}\n", ui.abs(), fi, vi));
    }
    Ok(s)
}

/// The other code of the foreign wall proof, as the caller runs it (the binary: `lmp`, both
/// branches of a case at once, in a folder per case).
pub trait WallForeignCode {
    /// Runs both branches of `case` with `records` records each (active, passive); returns
    /// their `rec_MODE.csv` texts in that order.
    fn run(&mut self, case: &WallForeignCase, records: [usize; 2]) -> Result<[String; 2], DiagnoseError>;
    /// Receives the instrument's recordings (`active.csv`, `passive.csv`: name and CSV text)
    /// before they are diagnosed; does nothing by default.
    fn keep(&mut self, _case: &WallForeignCase, _made: &[(String, String)]) -> Result<(), DiagnoseError> {
        Ok(())
    }
}

/// The files an instrument made: `(name, CSV text)` each.
pub type MadeFiles = Vec<(String, String)>;

/// The two recordings of a case as the instrument makes them from its LAMMPS records
/// (`(name, csv)`, active first), and as the diagnosis reads them with `norm`.
pub fn make_wall_recordings(
    case: &WallForeignCase,
    recs: &[String; 2],
    norm: &WallNorm,
) -> Result<(MadeFiles, Vec<WallRecording>), DiagnoseError> {
    let mut rng = Pcg64::seed_from_u64(case.noise_seed);
    let (mut made, mut parsed) = (Vec::new(), Vec::new());
    for (i, name) in ["active.csv", "passive.csv"].iter().enumerate() {
        let text = wall_instrument_recording(&recs[i], case.strides[i], &mut rng)?;
        let r = parse_wall_recording(&text, name, Some(norm), &[]).map_err(|e| DiagnoseError::Input(e.to_string()))?;
        made.push((name.to_string(), text));
        parsed.push(r);
    }
    Ok((made, parsed))
}

/// The score of one wall diagnosis as a proof row.
fn scored(case: &WallForeignCase, d: &WallDiagnosis) -> ProveCase {
    let heldout = d.errors.as_ref().map(|e| [e.heldout_before, e.heldout_after]).unwrap_or([f64::NAN; 2]);
    ProveCase::from_verdict(
        case.case - 1,
        case.effect.name(),
        case.truth,
        &d.missing_physics,
        &d.candidates,
        heldout,
        &d.also_consistent_with,
    )
}

/// Runs the foreign wall proof: every case drawn from the seed ([`plan_wall_cases`]), run by
/// `code`, recorded by the instrument ([`make_wall_recordings`]), diagnosed blind.
pub fn prove_foreign_wall(
    cfg: &WallForeignConfig,
    code: &mut dyn WallForeignCode,
    ctl: &Control,
) -> Result<ProveReport<WallDiagnosis>, DiagnoseError> {
    let t0 = Instant::now();
    let plan = plan_wall_cases(cfg)?;
    let sub = || Control { cancel: ctl.cancel.clone(), progress: None, observer: None };
    // K = 2F/(γH²t) with the γ and H of rodbox's own settled backfill, as `rodbox diagnose` does
    let norm = scenario_norm(&cfg.diagnose.scenario, cfg.diagnose.seed, &sub())?;
    let (mut cases, mut diagnoses) = (Vec::new(), Vec::new());
    for (i, case) in plan.iter().enumerate() {
        ctl.report(i as f64 / plan.len() as f64, &format!("foreign wall case {} ({})", case.case, case.effect.name()));
        let recs = code.run(case, cfg.records)?;
        let (made, parsed) = make_wall_recordings(case, &recs, &norm)?;
        code.keep(case, &made)?;
        let mut dc = cfg.diagnose.clone();
        dc.branches = if case.declared { vec![WallBranch::Active, WallBranch::Passive] } else { Vec::new() };
        let d = diagnose_wall(&dc, &parsed, &sub())?;
        cases.push(scored(case, &d));
        diagnoses.push(d);
    }
    let mut labels = vec!["none".to_string()];
    labels.extend(cfg.diagnose.candidates.iter().map(|c| c.name().to_string()));
    labels.push("not_diagnosed".into());
    Ok(ProveReport::tally(labels, cases, diagnoses, t0.elapsed().as_secs_f64()))
}

#[cfg(test)]
mod tests {
    use super::*;

    const REC: &str = "step,wall_disp_m,F_h_N,F_v_N,F_left_N,F_floor_N,KE_J,ymax_m\n\
        26000,0.0,2.0,0,2.0,89,0,0.1\n# Fix print output for fix rec\n26000,0,0,0,0,0,0,0\n\
        27300,-5.2e-05,4.0,-2,1,89,0,0.1\n28600,-1.04e-04,6.0,-3,1,89,0,0.1\n\
        29900,-1.56e-04,8.0,-4,1,89,0,0.1\n31200,-2.08e-04,10.0,-5,1,89,0,0.1\n32500,-2.6e-04,1.0,0,1,89,0,0.1\n";

    #[test]
    fn the_instrument_averages_blocks_writes_magnitudes_and_keeps_the_rest_row() {
        let mut rng = Pcg64::seed_from_u64(3);
        let s = wall_instrument_recording(REC, 2, &mut rng).unwrap();
        let rows: Vec<Vec<f64>> =
            s.lines().skip(1).map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
        // the rest row, then two full blocks of two (the stray zero row and the partial block dropped)
        assert_eq!(rows.len(), 3, "{s}");
        assert_eq!(rows[0][0], 0.0);
        assert!((rows[0][1] - 2.0).abs() < 0.1, "{s}");
        // |u| at the block's end, both forces the block's mean (1 % noise), F_v with its sign
        assert!((rows[1][0] - 0.104).abs() < 0.003 && (rows[1][1] - 5.0).abs() < 0.2, "{s}");
        assert!((rows[2][0] - 0.208).abs() < 0.005 && (rows[2][1] - 9.0).abs() < 0.4, "{s}");
        assert!((rows[1][2] + 2.5).abs() < 0.1 && (rows[2][2] + 4.5).abs() < 0.2 && rows[0][2] == 0.0, "{s}");
        assert!(s.starts_with("wall_displacement_mm,wall_force_N,wall_vertical_force_N\n"));
        assert!(wall_instrument_recording("h\n0,0.0,1\n", 1, &mut rng).is_err());
    }

    #[test]
    fn cases_are_drawn_whatever_is_selected_and_alternate_declared_branches() {
        let full = WallForeignConfig::full().unwrap();
        let all = plan_wall_cases(&full).unwrap();
        assert_eq!(all.len(), 7);
        assert_eq!(all.iter().filter(|c| c.effect == ForeignEffect::None).count(), 3);
        assert!(all[6].vars.iter().any(|(k, _)| k == "HERTZ"));
        // a case appended to the list leaves every earlier case's draws as they were
        let first6 = plan_wall_cases(&WallForeignConfig { cases: full.cases[..6].to_vec(), ..full.clone() }).unwrap();
        for (a, b) in first6.iter().zip(&all) {
            assert_eq!((a.truth, &a.vars, a.strides, a.noise_seed), (b.truth, &b.vars, b.strides, b.noise_seed));
        }
        let only = plan_wall_cases(&WallForeignConfig { only_cases: vec![2], ..full.clone() }).unwrap();
        assert_eq!((only.len(), only[0].truth, &only[0].vars), (1, all[1].truth, &all[1].vars));
        assert!(all[1].vars.iter().any(|(k, _)| k == "MUW") && all[0].vars.len() == 1);
        assert!(all[0].declared && !all[1].declared);
        let bad = WallForeignConfig { cases: vec![ForeignEffect::Adhesion], ..full.clone() };
        assert!(plan_wall_cases(&bad).unwrap_err().to_string().contains("cohesion"));
        let bad = WallForeignConfig { only_cases: vec![8], ..full };
        assert!(plan_wall_cases(&bad).unwrap_err().to_string().contains("case 8"));
    }

    #[test]
    fn lammps_args_name_the_mode_travel_and_variables() {
        let a = wall_lammps_args(true, 40, &[("MUW".into(), "0.2".into())]);
        let want = ["-in", "wall.in", "-var", "MODE", "passive", "-var", "OUT", ".", "-log", "log_passive.txt"];
        assert_eq!(&a[..10], &want.map(String::from));
        assert_eq!(&a[10..], &["-var", "NRECS", "40", "-var", "MUW", "0.2"].map(String::from));
    }

    #[test]
    fn yade_args_are_key_value_words_and_refuse_laws_yade_lacks() {
        let case = |vars: &[(&str, &str)]| WallForeignCase {
            case: 1,
            effect: ForeignEffect::None,
            truth: None,
            vars: vars.iter().map(|&(k, v)| (k.to_string(), v.to_string())).collect(),
            strides: [1, 1],
            declared: true,
            noise_seed: 0,
        };
        let a = wall_yade_args(false, 20, &case(&[("JIT", "1e-6"), ("MUW", "0.2")])).unwrap();
        let want =
            ["-n", "-j1", "-x", "wall.py", "MODE=active", "OUT=.", "NRECS=20", "SEED=4712", "JIT=1e-6", "MUW=0.2"];
        assert_eq!(a, want.map(String::from));
        for k in ["ROLL", "HERTZ"] {
            let e = wall_yade_args(true, 40, &case(&[(k, "0.1")])).unwrap_err().to_string();
            assert!(e.contains(&format!("case 1 conceals {k} = 0.1")) && e.contains("wall.py"), "{e}");
        }
        // the YADE proof conceals only what wall.py can: every case's variables pass
        let y = WallForeignConfig::yade().unwrap();
        for c in plan_wall_cases(&y).unwrap() {
            assert!(wall_yade_args(false, 41, &c).is_ok(), "{:?}", c.vars);
        }
        assert_eq!(y.cases.iter().filter(|e| **e == ForeignEffect::None).count(), 3);
    }

    #[test]
    fn the_rig_is_the_described_lammps_case() {
        let s = lammps_wall_rig().unwrap();
        assert_eq!((s.columns, s.layers, s.wall_friction), (100, 20, 0.0));
        assert_eq!(s.model.material.contact.mu(), 0.3819);
        assert_eq!(s.model.dt, Some(8e-6));
    }
}
