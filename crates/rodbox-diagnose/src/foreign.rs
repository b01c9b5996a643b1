//! The foreign proof (`rodbox prove --foreign lammps`): recordings made by another code, with one
//! effect concealed or none, diagnosed blind.
//!
//! Why: the own-data proof ([`crate::prove()`]) generates its recordings with rodbox, so it cannot
//! show that the diagnosis names no physics where only the code differs (issue 19: a LAMMPS null
//! was named `cohesion`). Here LAMMPS makes the recordings from `benches/peer/foreign/direct-shear.in`
//! (a copy of the shared `direct-shear.in` with the concealed effects that `pair granular` and its
//! walls provide, each off by default): nulls (replicates by `-var JIT`, a random packing jitter),
//! rolling resistance (`rolling sds`), a Hertz normal law, friction of the box walls and the platen,
//! and a constant adhesive pull (a `pair_style table` overlay, as `ds-lammps-example` was made). The
//! magnitudes are drawn from a seed inside the candidates' plausible ranges; each recording is then
//! made instrument-like: a record every `stride` LAMMPS records (stride drawn in 1..=`max_stride`),
//! each the mean of the records in its interval (an averaging load cell), then the noise and
//! quantisation of [`crate::prove::add_noise`] (1 % of the causal 5-record amplitude, 0.01 mm,
//! 0.3 kPa). The diagnosis gets the recordings, the settled positions as packings and the scenario
//! written from the test description ([`lammps_rig`]), nothing else.
//!
//! The truth's magnitude is given in the candidate's parameter (rolling: LAMMPS μ_roll, the same
//! torque cap μ·R_eff·F_n as rodbox's μ_r; Hertz: F_ref, the force at which the secant stiffness is
//! kn; walls: μ of the walls and the platen; adhesion: the pull F0 per contact, rodbox's f0). The
//! laws are not identical (LAMMPS keeps a linear tangential spring under Hertz where rodbox scales
//! ks Mindlin-like; its adhesion ramps over F0/kn beyond contact), which is the point: the proof
//! measures the diagnosis on another code's physics.
//!
//! A second code, YADE, makes the recordings of `rodbox prove --foreign yade` from
//! `benches/peer/yade/direct-shear.py` ([`DIRECT_SHEAR_PY`]: the same rig, records and files as
//! the LAMMPS input; its README says what is matched and where the two codes' models differ). Its
//! cases are drawn from their own seed ([`ForeignConfig::yade`]) and conceal only what YADE has a
//! matching law for: nulls and wall friction. Why a second code: a diagnosis that names no physics
//! on LAMMPS's nulls might still be fitted to LAMMPS's particular numerics; YADE's integrator,
//! contact geometry and dashpot clipping are its own.
//!
//! The library draws the cases ([`plan_cases`]), makes the instrument's recordings from the
//! other code's output ([`make_recordings`]), diagnoses and scores them; running LAMMPS or YADE
//! and keeping their files is the caller's ([`ForeignCode`]; the binary's `rodbox prove --foreign`).

use crate::diagnose::{diagnose, CaseInput, DiagnoseConfig, DiagnoseError};
use crate::prove::{add_noise, ProveCase, ProveReport};
use crate::recording::parse_recording;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use rodbox_contact::{CoulombCap, DampingSpec};
use rodbox_scenarios::Control;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::process::Command;
use std::time::Instant;

/// The LAMMPS input of the foreign proof (`benches/peer/foreign/direct-shear.in`).
pub const DIRECT_SHEAR_IN: &str = include_str!("../../../benches/peer/foreign/direct-shear.in");

/// `benches/peer/yade/direct-shear.py`: the rig of [`DIRECT_SHEAR_IN`] for YADE
/// (`yade -n -j1 -x direct-shear.py KEY=VALUE ...`), writing the same `rec_SIG.csv` and
/// `settled_SIG.dump` ([`lammps_outputs`]); `ROLL`, `HERTZ` and `COH` are refused there.
pub const DIRECT_SHEAR_PY: &str = include_str!("../../../benches/peer/yade/direct-shear.py");

/// The base of YADE's jitter seeds in both foreign proofs: case k's is `YADE_SEED_BASE + k`.
/// 4711 is the seed of the LAMMPS inputs' `displace_atoms`, and `direct-shear.py` reproduces
/// LAMMPS's draws for a given seed, so a YADE case (k ≥ 1) is a realisation of its own, never a
/// LAMMPS case's.
pub const YADE_SEED_BASE: u64 = 4711;

/// What a foreign case conceals.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum ForeignEffect {
    /// The null model (a replicate: its own packing jitter).
    None,
    /// `rolling sds` with μ_roll drawn in [0.05, 0.3].
    Rolling,
    /// Hertz normal law, F_ref drawn log-uniformly in [10, 100] N.
    Hertz,
    /// Friction of the box walls and the platen, μ drawn in [0.1, 0.5].
    WallFriction,
    /// Constant adhesive pull F0 drawn in [3, 10] N.
    Adhesion,
}

impl ForeignEffect {
    /// The name the diagnosis should give.
    pub fn name(self) -> &'static str {
        match self {
            ForeignEffect::None => "none",
            ForeignEffect::Rolling => "rolling_resistance",
            ForeignEffect::Hertz => "hertz_contact",
            ForeignEffect::WallFriction => "wall_friction",
            ForeignEffect::Adhesion => "cohesion",
        }
    }

    /// Draws the magnitude (None for the null).
    pub fn draw(self, rng: &mut Pcg64) -> Option<f64> {
        match self {
            ForeignEffect::None => None,
            ForeignEffect::Rolling => Some(rng.gen_range(0.05..0.3)),
            ForeignEffect::Hertz => Some(rng.gen_range(10f64.ln()..100f64.ln()).exp()),
            ForeignEffect::WallFriction => Some(rng.gen_range(0.1..0.5)),
            ForeignEffect::Adhesion => Some(rng.gen_range(3.0..10.0)),
        }
    }

    /// The LAMMPS variable that sets it (`-var NAME value`).
    pub fn lammps_var(self) -> Option<&'static str> {
        match self {
            ForeignEffect::None => None,
            ForeignEffect::Rolling => Some("ROLL"),
            ForeignEffect::Hertz => Some("HERTZ"),
            ForeignEffect::WallFriction => Some("MUW"),
            ForeignEffect::Adhesion => Some("COH"),
        }
    }
}

/// Settings of the foreign proof.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ForeignConfig {
    /// The cases, in order.
    pub cases: Vec<ForeignEffect>,
    /// Normal stresses (Pa).
    pub normal_stresses_pa: Vec<f64>,
    /// Shear displacement of the runs (m).
    pub shear_m: f64,
    /// Largest record stride of the instrument (1: every LAMMPS record, 1e-5 m).
    pub max_stride: usize,
    /// Seed of the draws (magnitudes, jitters, strides, noise).
    pub seed: u64,
    /// The diagnosis (its scenario is the LAMMPS rig, [`lammps_rig`]).
    pub diagnose: DiagnoseConfig,
    /// Diagnose only these cases (from 1; empty = all); the others are drawn, not run.
    pub only_cases: Vec<usize>,
}

impl Default for ForeignConfig {
    /// The foreign proof as documented in docs/validation.md: three stresses of the shared input
    /// (27.24, 108.96 held out, 217.93 kPa), 6 mm (the length the model-form term is calibrated
    /// at), 12 cases (3 nulls, 3 each of rolling and adhesion, 2 Hertz, 1 wall friction), every
    /// candidate, the model-form sd of other codes ([`crate::model_form::MODEL_FORM`]), and a
    /// search sized to about 10 min a case on 2 cores (μ factors 0.85, 1.15 with
    /// one extension round, golden 5, one magnitude refinement, the best candidate refined jointly
    /// with 12 evaluations, one realisation refit; the rate check on).
    fn default() -> Self {
        use ForeignEffect as E;
        let mut diagnose = DiagnoseConfig::default();
        lammps_rig(&mut diagnose);
        diagnose.model_form = crate::model_form::MODEL_FORM;
        diagnose.golden_iters = 5;
        diagnose.mu_factors = vec![0.85, 1.15];
        diagnose.mu_extend = 1;
        diagnose.refine_iters = 1;
        diagnose.refine2d_top = 1;
        diagnose.refine2d_evals = 12;
        diagnose.interval_seeds = 1;
        Self {
            cases: vec![
                E::None,
                E::Adhesion,
                E::Rolling,
                E::None,
                E::Hertz,
                E::WallFriction,
                E::Rolling,
                E::Adhesion,
                E::None,
                E::Hertz,
                E::Rolling,
                E::Adhesion,
            ],
            normal_stresses_pa: vec![27240.0, 108960.0, 217930.0],
            shear_m: 0.006,
            max_stride: 4,
            seed: 19,
            diagnose,
            only_cases: Vec::new(),
        }
    }
}

impl ForeignConfig {
    /// The reduced foreign proof (CI, `--quick`): the full proof's cases with case 1 (a null) the
    /// one diagnosed unless `only_cases` is set otherwise, two stresses (27.24 held out, 108.96 kPa
    /// fitted), 3 mm, cohesion and rolling resistance as candidates, a coarse search, no rate
    /// check. What it can show in ~2 min: a LAMMPS null is not named.
    pub fn quick() -> Self {
        Self::default().reduced()
    }

    /// The foreign proof on YADE's recordings (`benches/peer/yade/direct-shear.py`): 6 cases (3
    /// nulls, 3 wall friction: YADE has no law like LAMMPS's rolling resistance, Hertz contact or
    /// constant adhesive pull), drawn from their own seed (23; the jitter's seed is
    /// [`YADE_SEED_BASE`] + the case), otherwise as the LAMMPS proof ([`Self::default`]: the same
    /// stresses, shear length, instrument and diagnosis).
    pub fn yade() -> Self {
        use ForeignEffect as E;
        let cases = vec![E::None, E::WallFriction, E::None, E::WallFriction, E::None, E::WallFriction];
        Self { cases, seed: 23, ..Self::default() }
    }

    /// `self` reduced as [`Self::quick`] reduces [`Self::default`] (its case list and seed kept).
    pub fn reduced(self) -> Self {
        let mut c = ForeignConfig { only_cases: vec![1], ..self };
        c.normal_stresses_pa = vec![27240.0, 108960.0];
        c.shear_m = 0.003;
        let d = &mut c.diagnose;
        d.candidates = vec![crate::Candidate::Cohesion, crate::Candidate::RollingResistance];
        d.golden_iters = 4;
        d.mu_factors = vec![0.8, 1.25];
        d.refine_iters = 0;
        d.refine2d_top = 1;
        d.refine2d_evals = 8;
        d.mu_extend = 0;
        d.rate_check = false;
        c
    }
}

/// Sets the scenario of `cfg` to the rig of `direct-shear.in` as its description gives it: zero
/// gap, sharp split edges, a 0.5 kg platen moving vertically only, no local damping, a
/// mass-velocity normal dashpot 6720 1/s, a total Coulomb cap and μ = 0.3819 (kn, ks: Table 1's,
/// the input's).
pub fn lammps_rig(cfg: &mut DiagnoseConfig) {
    let s = &mut cfg.scenario;
    s.gap_m = 0.0;
    s.platen_rotate = false;
    s.model.local_damping = 0.0;
    let c = &mut s.model.material.contact;
    c.damping = DampingSpec::MassVelocity { gamma_n: 6720.0, gamma_t: 0.0 };
    c.coulomb_cap = CoulombCap::Total;
    let (kn, ks) = (c.kn(), c.ks());
    c.set_kn_ks_mu(kn, ks, 0.3819);
}

/// The adhesion table of `pair_style table` (`linear 100001`, keyword `ADH`): force −F0 for
/// r ≤ d, released linearly to 0 over ε = F0/kn beyond contact, points equally spaced in r²
/// from 0.0055 m (as `ds-lammps-example`'s table).
pub fn adhesion_table(f0: f64, kn: f64, d: f64) -> String {
    let eps = f0 / kn;
    let n = 100_001;
    let (r2a, r2b) = (0.0055f64.powi(2), (d + eps).powi(2));
    let mut s = format!("ADH\nN {n} RSQ 0.0055 {:.12}\n\n", d + eps);
    for i in 0..n {
        let r = (r2a + (r2b - r2a) * i as f64 / (n - 1) as f64).sqrt();
        let (e, f) = if r <= d {
            (-f0 * eps / 2.0 - f0 * (d - r), -f0)
        } else {
            let x = (d + eps - r).max(0.0);
            (-f0 * x * x / (2.0 * eps), -f0 * x / eps)
        };
        s.push_str(&format!("{} {r:.12e} {e:.12e} {f:.12e}\n", i + 1));
    }
    s
}

/// The command-line arguments of one LAMMPS run at `sigma_pa` with the case's `-var` pairs, for
/// `lmp` started in a folder holding [`DIRECT_SHEAR_IN`] as `direct-shear.in` (and
/// `adhesion.table` for an adhesion case): it writes `rec_SIG.csv`, `settled_SIG.dump` and
/// `log_SIG.txt` there ([`lammps_outputs`]).
pub fn lammps_args(sigma_pa: f64, vars: &[(String, String)]) -> Vec<String> {
    let sig = format!("{sigma_pa:.0}");
    let mut a: Vec<String> = ["-in", "direct-shear.in", "-var", "SIG", &sig, "-var", "OUT", ".", "-log"]
        .iter()
        .map(|x| x.to_string())
        .collect();
    a.push(format!("log_{sig}.txt"));
    for (k, v) in vars {
        a.extend([String::from("-var"), k.clone(), v.clone()]);
    }
    a
}

/// The record and settled-dump file names of the LAMMPS run at `sigma_pa` ([`lammps_args`]; the
/// YADE run's too, [`yade_args`]).
pub fn lammps_outputs(sigma_pa: f64) -> (String, String) {
    (format!("rec_{sigma_pa:.0}.csv"), format!("settled_{sigma_pa:.0}.dump"))
}

/// Why YADE has no law for the effect that the LAMMPS variable `key` conceals (`ROLL`, `HERTZ`,
/// `COH`, as the YADE scripts' headers say); None for a variable YADE's scripts take.
pub fn yade_lacks(key: &str) -> Option<&'static str> {
    match key {
        "ROLL" => Some(
            "YADE's ViscElMat rolling resistance is a velocity-proportional moment without a rolling spring or a cap, \
             not LAMMPS's `rolling sds`",
        ),
        "HERTZ" => Some(
            "YADE's Hertz law (Law2_ScGeom_MindlinPhys_Mindlin) makes the tangential law Mindlin's, \
             not a linear spring beside a Hertz normal law with a mass-velocity dashpot",
        ),
        "COH" => Some(
            "YADE's cohesive laws (CohFrictMat) are bonds with a strength, \
             not a constant pull between touching disks released over F0/kn beyond contact",
        ),
        _ => None,
    }
}

/// Refuses case `case` of a YADE proof where one of its `-var` pairs conceals an effect YADE has
/// no law for ([`yade_lacks`]), naming the variable, its value and why; `script` is the YADE
/// script that would run it.
pub fn refuse_what_yade_lacks(case: usize, vars: &[(String, String)], script: &str) -> Result<(), DiagnoseError> {
    match vars.iter().find_map(|(k, v)| yade_lacks(k).map(|why| (k, v, why))) {
        Some((k, v, why)) => Err(DiagnoseError::Input(format!(
            "cases: case {case} conceals {k} = {v}, which YADE cannot run: {why} \
             (benches/peer/yade/{script}); conceal wall friction or nothing"
        ))),
        None => Ok(()),
    }
}

/// The `yade` arguments of one run of `case` at `sigma_pa`, for `yade` started in a folder
/// holding [`DIRECT_SHEAR_PY`] as `direct-shear.py`: the case's `-var` pairs as `KEY=VALUE`
/// words, and `SEED` ([`YADE_SEED_BASE`] + the case). It writes the files of
/// [`lammps_outputs`] there. Refused where the case conceals an effect YADE has no law for
/// ([`refuse_what_yade_lacks`]).
pub fn yade_args(sigma_pa: f64, case: &ForeignCase) -> Result<Vec<String>, DiagnoseError> {
    refuse_what_yade_lacks(case.case, &case.vars, "direct-shear.py")?;
    let seed = YADE_SEED_BASE + case.case as u64;
    let mut a: Vec<String> = ["-n", "-j1", "-x", "direct-shear.py"].iter().map(|x| x.to_string()).collect();
    a.extend([format!("SIG={sigma_pa:.0}"), "OUT=.".into(), format!("SEED={seed}")]);
    a.extend(case.vars.iter().map(|(k, v)| format!("{k}={v}")));
    Ok(a)
}

/// The instrument's recording of a LAMMPS `rec_SIG.csv`: the rest row, then one record per
/// `stride` LAMMPS records, each the mean of the records in its interval, with the noise and
/// quantisation of [`add_noise`]; CSV text as the readers take it.
pub fn instrument_recording(rec_csv: &str, stride: usize, rng: &mut Pcg64) -> Result<String, DiagnoseError> {
    let bad = |what: String| DiagnoseError::Input(format!("LAMMPS record: {what}"));
    let mut rows: Vec<[f64; 3]> = Vec::new();
    for l in rec_csv.lines().skip(1).filter(|l| !l.starts_with('#')) {
        let f: Vec<f64> = l
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|e| bad(format!("{l:?}: {e}")))?;
        if f.len() < 5 {
            return Err(bad(format!("{l:?}: {} fields, expected 7", f.len())));
        }
        if rows.is_empty() || f[1] > 0.0 {
            rows.push([f[1] * 1e3, f[2] * 1e-3, f[4] * 1e3]);
        }
    }
    let stride = stride.max(1);
    let mut recs = vec![rows[0]];
    for block in rows[1..].chunks(stride).filter(|b| b.len() == stride) {
        let m = |k: usize| block.iter().map(|r| r[k]).sum::<f64>() / stride as f64;
        recs.push([block[stride - 1][0], m(1), m(2)]);
    }
    let col = |k: usize| recs.iter().map(|r| r[k]).collect::<Vec<f64>>();
    let (mut u, t, mut v) =
        (add_noise(&col(0), 0.01, rng), add_noise(&col(1), 0.3, rng), add_noise(&col(2), 0.01, rng));
    u[0] = 0.0;
    v[0] = 0.0;
    let mut s = String::from("shear_displacement_mm,shear_stress_kPa,platen_vertical_displacement_mm\n");
    for i in 0..u.len() {
        s.push_str(&format!("{:.2},{:.1},{:.2}\n", u[i], t[i], v[i]));
    }
    Ok(s)
}

/// The settled particles (type 1) of a LAMMPS dump as the packing CSV (`id,x_m,y_m,radius_m`).
pub fn dump_to_packing(dump: &str) -> Result<String, DiagnoseError> {
    let start = dump
        .lines()
        .position(|l| l.starts_with("ITEM: ATOMS"))
        .ok_or_else(|| DiagnoseError::Input("LAMMPS dump: no ITEM: ATOMS section".into()))?;
    let mut s = String::from("id,x_m,y_m,radius_m\n");
    for l in dump.lines().skip(start + 1) {
        let p: Vec<&str> = l.split_whitespace().collect();
        if p.len() >= 5 && p[1] == "1" {
            s.push_str(&format!("{},{},{},{}\n", p[0], p[2], p[3], p[4]));
        }
    }
    Ok(s)
}

/// One recording as the instrument made it from a LAMMPS run: its file name
/// (`sigma_<Pa>.csv`), its CSV text and the settled positions as a packing CSV.
#[derive(Debug, Clone, PartialEq)]
pub struct MadeRecording {
    /// `sigma_<Pa>.csv` (the packing is `settled_positions_<name>`).
    pub name: String,
    /// The recording (CSV text, as [`instrument_recording`] makes it).
    pub recording: String,
    /// The settled particles (CSV text, as [`dump_to_packing`] makes it).
    pub packing: String,
}

/// The instrument's recordings of one case from its LAMMPS runs (`(rec_SIG.csv, settled_SIG.dump)`
/// per stress, in the order of `cfg.normal_stresses_pa`), and the diagnosis inputs read from them.
pub fn make_recordings(
    cfg: &ForeignConfig,
    case: &ForeignCase,
    runs: &[(String, String)],
) -> Result<(Vec<MadeRecording>, Vec<CaseInput>), DiagnoseError> {
    if runs.len() != cfg.normal_stresses_pa.len() {
        return Err(DiagnoseError::Input(format!(
            "foreign case {}: {} LAMMPS runs for {} stresses",
            case.case,
            runs.len(),
            cfg.normal_stresses_pa.len()
        )));
    }
    let mut rng = Pcg64::seed_from_u64(case.noise_seed);
    let (mut made, mut inputs) = (Vec::new(), Vec::new());
    for ((rec, dump), (&sg, &stride)) in runs.iter().zip(cfg.normal_stresses_pa.iter().zip(&case.strides)) {
        let name = format!("sigma_{sg:.0}.csv");
        let text = instrument_recording(rec, stride, &mut rng)?;
        let pack = dump_to_packing(dump)?;
        let recording = parse_recording(&text, &name, None, &[]).map_err(|e| DiagnoseError::Input(e.to_string()))?;
        let packing = rodbox_packing::parse_csv(&pack).map_err(|e| DiagnoseError::Input(format!("{name}: {e}")))?;
        inputs.push(CaseInput { recording, packing: Some(packing) });
        made.push(MadeRecording { name, recording: text, packing: pack });
    }
    Ok((made, inputs))
}

/// One case of the foreign proof as drawn from the seed: what LAMMPS is to run and how the
/// instrument records it.
#[derive(Debug, Clone)]
pub struct ForeignCase {
    /// Case number (from 1).
    pub case: usize,
    /// What it conceals.
    pub effect: ForeignEffect,
    /// The concealed magnitude (None for a null).
    pub truth: Option<f64>,
    /// The `-var` pairs of its LAMMPS runs (jitter, shear length, the effect's variable).
    pub vars: Vec<(String, String)>,
    /// The `pair_style table` file `adhesion.table` of an adhesion case ([`adhesion_table`]).
    pub adhesion_table: Option<String>,
    /// Record stride of the instrument at each stress.
    pub strides: Vec<usize>,
    /// Seed of the recording noise.
    pub noise_seed: u64,
}

/// The largest contact force (N) a Hertz case's time step is sized for: 4 times the platen load
/// at the proof's top stress (217.93 kPa on the 0.06 m box and rod, 784 N), since a jammed split
/// edge concentrates the load on a few contacts (the bottom force reached 2370 N before LAMMPS lost
/// its atoms at F_ref 19.9 N, `DT` 8e-6).
pub const HERTZ_FORCE_MAX_N: f64 = 3200.0;

/// LAMMPS sub-steps per `DT` for a Hertz law of reference force `f_ref` (N): `SUB` of
/// `direct-shear.in`. The Hertz tangent stiffness at force F is 1.5·kn·√(F/F_ref), so the
/// critical step shrinks as (F_ref/F)^(1/4): `ceil((HERTZ_FORCE_MAX_N/F_ref)^(1/4))`, at least 1
/// (3 to 5 on the draw's [10, 100] N).
pub fn hertz_substeps(f_ref: f64) -> u32 {
    (HERTZ_FORCE_MAX_N / f_ref).powf(0.25).ceil().max(1.0) as u32
}

/// Draws every case of `cfg` from its seed (every draw is made for every case, so a case's
/// recordings do not depend on `only_cases`) and returns those to diagnose.
pub fn plan_cases(cfg: &ForeignConfig) -> Result<Vec<ForeignCase>, DiagnoseError> {
    crate::prove::check_only_cases(&cfg.only_cases, cfg.cases.len())?;
    if cfg.normal_stresses_pa.len() < 2 {
        return Err(DiagnoseError::Input(format!(
            "normal_stresses_pa: {} given, at least 2 needed",
            cfg.normal_stresses_pa.len()
        )));
    }
    let kn = cfg.diagnose.scenario.model.material.contact.kn();
    let mut rng = Pcg64::seed_from_u64(cfg.seed);
    let mut out = Vec::new();
    for (k, &effect) in cfg.cases.iter().enumerate() {
        let truth = effect.draw(&mut rng);
        let jit: f64 = rng.gen_range(1e-7f64.ln()..1e-5f64.ln()).exp();
        let strides: Vec<usize> =
            cfg.normal_stresses_pa.iter().map(|_| rng.gen_range(1..=cfg.max_stride.max(1))).collect();
        let noise_seed: u64 = rng.gen();
        if !cfg.only_cases.is_empty() && !cfg.only_cases.contains(&(k + 1)) {
            continue;
        }
        let mut vars =
            vec![("JIT".to_string(), format!("{jit:.6e}")), ("SHEAR".to_string(), format!("{}", cfg.shear_m))];
        if let (Some(name), Some(m)) = (effect.lammps_var(), truth) {
            vars.push((name.to_string(), format!("{m:.6}")));
        }
        if let (ForeignEffect::Hertz, Some(f_ref)) = (effect, truth) {
            vars.push(("SUB".to_string(), hertz_substeps(f_ref).to_string()));
        }
        let adhesion_table =
            (effect == ForeignEffect::Adhesion).then(|| adhesion_table(truth.unwrap_or(0.0), kn, 0.006));
        out.push(ForeignCase { case: k + 1, effect, truth, vars, adhesion_table, strides, noise_seed });
    }
    Ok(out)
}

/// The other code of the foreign proof, as the caller runs it (the binary: `lmp` in a folder per
/// case, the recordings written beside it); the library neither starts processes for it nor
/// writes files.
pub trait ForeignCode {
    /// Runs `case` at each of `stresses_pa`; returns `(rec_SIG.csv, settled_SIG.dump)` as text,
    /// one per stress in that order.
    fn run(&mut self, case: &ForeignCase, stresses_pa: &[f64]) -> Result<Vec<(String, String)>, DiagnoseError>;
    /// Receives the recordings made from those runs before they are diagnosed (to keep them);
    /// does nothing by default.
    fn keep(&mut self, _case: &ForeignCase, _made: &[MadeRecording]) -> Result<(), DiagnoseError> {
        Ok(())
    }
}

/// Whether `lmp` runs (`lmp -h`); the reason when it does not.
pub fn lammps_available(lmp: &Path) -> Result<(), String> {
    code_available(lmp, "-h", "LAMMPS", "lammps")
}

/// Whether `exe PROBE` runs; the reason when it does not, with the Debian `package` that
/// installs `name`.
pub fn code_available(exe: &Path, probe: &str, name: &str, package: &str) -> Result<(), String> {
    match Command::new(exe).arg(probe).output() {
        Ok(o) if o.status.success() => Ok(()),
        Ok(o) => Err(format!("{} {probe} exited with {}", exe.display(), o.status)),
        Err(e) => Err(format!("{} not found ({e}); install {name} (apt-get install {package})", exe.display())),
    }
}

/// Runs the foreign proof: every case drawn from the seed ([`plan_cases`]), run by `code`, recorded
/// by the instrument ([`make_recordings`]), diagnosed blind.
pub fn prove_foreign(
    cfg: &ForeignConfig,
    code: &mut dyn ForeignCode,
    ctl: &Control,
) -> Result<ProveReport, DiagnoseError> {
    let t0 = Instant::now();
    let plan = plan_cases(cfg)?;
    let (mut cases, mut diagnoses) = (Vec::new(), Vec::new());
    for (i, case) in plan.iter().enumerate() {
        ctl.report(i as f64 / plan.len() as f64, &format!("foreign case {} ({})", case.case, case.effect.name()));
        let runs = code.run(case, &cfg.normal_stresses_pa)?;
        let (made, inputs) = make_recordings(cfg, case, &runs)?;
        code.keep(case, &made)?;
        let sub = Control { cancel: ctl.cancel.clone(), progress: None, observer: None };
        let d = diagnose(&cfg.diagnose, &inputs, &sub)?;
        cases.push(ProveCase::scored(case.case - 1, case.effect.name(), case.truth, &d));
        diagnoses.push(d);
    }
    Ok(ProveReport::tally(crate::prove::direct_shear_labels(), cases, diagnoses, t0.elapsed().as_secs_f64()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn instrument_recording_averages_blocks_and_keeps_the_rest_row() {
        let mut rec = String::from("step,shear_disp_m,tau_upper_Pa,tau_lower_Pa,platen_dy_m,sigma_bottom_Pa,KE_J\n");
        rec.push_str("0,0.0,100.0,0,0.0,1,0\n# Fix print output\n0,0,0,0,-0.03,0,0\n");
        for i in 1..=9 {
            rec.push_str(&format!("{i},{},{},0,{},1,0\n", i as f64 * 1e-5, 1000.0 * i as f64, i as f64 * 1e-6));
        }
        let mut rng = Pcg64::seed_from_u64(1);
        let s = instrument_recording(&rec, 3, &mut rng).unwrap();
        let lines: Vec<&str> = s.lines().collect();
        // header, the rest row, 3 records of 3 (the stray LAMMPS row at u = 0 is dropped)
        assert_eq!(lines.len(), 5, "{s}");
        assert!(lines[1].starts_with("0.00,"), "{s}");
        // the second record ends at u = 0.06 mm and averages τ over 4, 5, 6 kPa (1 % noise)
        let f: Vec<f64> = lines[3].split(',').map(|x| x.parse().unwrap()).collect();
        assert!((f[0] - 0.06).abs() < 0.011 && (f[1] - 5.0).abs() < 0.5, "{s}");
    }

    #[test]
    fn adhesion_table_pulls_f0_in_contact_and_releases_over_f0_over_kn() {
        let t = adhesion_table(8.0, 10.35e6, 0.006);
        let rows: Vec<Vec<f64>> =
            t.lines().skip(3).map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect()).collect();
        assert_eq!(rows.len(), 100_001);
        assert_eq!(rows[0][3], -8.0);
        let last = rows.last().unwrap();
        assert!((last[1] - (0.006 + 8.0 / 10.35e6)).abs() < 1e-12 && last[3].abs() < 1e-6, "{last:?}");
        assert!(t.starts_with("ADH\nN 100001 RSQ 0.0055 "), "{}", &t[..40]);
    }

    #[test]
    fn plan_cases_draws_every_case_whatever_is_selected() {
        let all = plan_cases(&ForeignConfig::default()).unwrap();
        assert_eq!(all.len(), 12);
        let only = plan_cases(&ForeignConfig { only_cases: vec![2, 5], ..Default::default() }).unwrap();
        assert_eq!(only.iter().map(|c| c.case).collect::<Vec<_>>(), vec![2, 5]);
        assert_eq!((only[0].truth, &only[0].vars, only[0].noise_seed), (all[1].truth, &all[1].vars, all[1].noise_seed));
        // the effect's variable is passed; only adhesion has a table
        assert_eq!(all[1].effect, ForeignEffect::Adhesion);
        assert!(all[1].vars.iter().any(|(k, _)| k == "COH") && all[1].adhesion_table.is_some());
        assert!(all[0].vars.len() == 2 && all[0].adhesion_table.is_none() && all[0].truth.is_none());
        // a Hertz case runs LAMMPS at its sub-steps, the others at DT
        for c in &all {
            let sub = c.vars.iter().find(|(k, _)| k == "SUB").map(|(_, v)| v.parse::<u32>().unwrap());
            match c.effect {
                ForeignEffect::Hertz => assert_eq!(sub, Some(hertz_substeps(c.truth.unwrap())), "case {}", c.case),
                _ => assert_eq!(sub, None, "case {}", c.case),
            }
        }
        // the quick proof diagnoses case 1 of the same draws (a null), at its own 2 stresses
        let q = plan_cases(&ForeignConfig::quick()).unwrap();
        assert_eq!((q.len(), q[0].effect, q[0].strides.len()), (1, ForeignEffect::None, 2));
        let bad = ForeignConfig { only_cases: vec![13], ..Default::default() };
        assert!(plan_cases(&bad).unwrap_err().to_string().contains("case 13"));
    }

    #[test]
    fn hertz_substeps_keep_the_critical_step_at_the_largest_force() {
        // the tangent stiffness 1.5 kn sqrt(F/F_ref) at HERTZ_FORCE_MAX_N, times (DT/SUB)^2,
        // stays below the linear law's kn DT^2 times 1.5 (the shortest sub-step that does)
        for f_ref in [10.0, 19.9, 36.9, 63.0, 100.0] {
            let sub = hertz_substeps(f_ref) as f64;
            let stiffer = 1.5 * (HERTZ_FORCE_MAX_N / f_ref).sqrt();
            assert!(stiffer / (sub * sub) <= 1.5, "F_ref {f_ref}: SUB {sub}");
            assert!(stiffer / ((sub - 1.0) * (sub - 1.0)) > 1.5, "F_ref {f_ref}: SUB {sub} is not the smallest");
        }
        assert_eq!((hertz_substeps(10.0), hertz_substeps(19.9), hertz_substeps(100.0)), (5, 4, 3));
        assert_eq!(hertz_substeps(1e6), 1);
    }

    #[test]
    fn lammps_args_name_the_stress_log_and_variables() {
        let a = lammps_args(27240.0, &[("JIT".into(), "1e-6".into())]);
        let want = ["-in", "direct-shear.in", "-var", "SIG", "27240", "-var", "OUT", ".", "-log", "log_27240.txt"];
        assert_eq!(&a[..10], &want.map(String::from));
        assert_eq!(&a[10..], &["-var", "JIT", "1e-6"].map(String::from));
        assert_eq!(lammps_outputs(27240.0), ("rec_27240.csv".to_string(), "settled_27240.dump".to_string()));
    }

    #[test]
    fn dump_to_packing_keeps_the_particles_only() {
        let d = "ITEM: TIMESTEP\n0\nITEM: ATOMS id type x y radius\n1 1 0.003 0.003 0.003\n58 2 0.03 500.1 500\n";
        assert_eq!(dump_to_packing(d).unwrap(), "id,x_m,y_m,radius_m\n1,0.003,0.003,0.003\n");
        assert!(dump_to_packing("nothing").is_err());
    }

    #[test]
    fn the_yade_cases_are_nulls_and_wall_friction_of_their_own_draws() {
        let (y, l) = (ForeignConfig::yade(), ForeignConfig::default());
        let all = plan_cases(&y).unwrap();
        use ForeignEffect as E;
        let effects = [E::None, E::WallFriction, E::None, E::WallFriction, E::None, E::WallFriction];
        assert_eq!(all.iter().map(|c| c.effect).collect::<Vec<_>>(), effects);
        // the stresses, shear length, instrument and diagnosis are the LAMMPS proof's
        let json = |c: &ForeignConfig| serde_json::to_string(&c.diagnose).unwrap();
        assert_eq!((&y.normal_stresses_pa, y.shear_m, y.max_stride), (&l.normal_stresses_pa, l.shear_m, l.max_stride));
        assert_eq!(json(&y), json(&l));
        // their own draws: no jitter amplitude or noise seed is a LAMMPS case's
        let lammps = plan_cases(&l).unwrap();
        for (c, k) in all.iter().flat_map(|c| lammps.iter().map(move |k| (c, k))) {
            assert!(c.vars[0] != k.vars[0] && c.noise_seed != k.noise_seed, "YADE {} / LAMMPS {}", c.case, k.case);
        }
        // every case runs in YADE, each with its own jitter seed, none LAMMPS's 4711
        for c in &all {
            let a = yade_args(217930.0, c).unwrap();
            let seed = format!("SEED={}", 4711 + c.case);
            assert!(a.contains(&seed) && !a.contains(&"SEED=4711".to_string()), "{a:?}");
            assert!(c.adhesion_table.is_none() && !c.vars.iter().any(|(k, _)| k == "SUB"), "case {}", c.case);
        }
        // the quick YADE proof: case 1 (a null) of the same draws, reduced as the LAMMPS quick proof
        let q = ForeignConfig::yade().reduced();
        let qc = plan_cases(&q).unwrap();
        assert_eq!((qc.len(), qc[0].case, qc[0].effect, qc[0].strides.len()), (1, 1, E::None, 2));
        assert_eq!((qc[0].truth, &qc[0].vars[0], &qc[0].strides[..]), (None, &all[0].vars[0], &all[0].strides[..2]));
        assert_eq!(
            (&q.normal_stresses_pa, q.shear_m, json(&q)),
            (&vec![27240.0, 108960.0], 0.003, json(&ForeignConfig::quick()))
        );
    }

    #[test]
    fn yade_args_are_key_value_words_with_their_own_seed_and_refuse_laws_yade_lacks() {
        let case = |k: usize, vars: &[(&str, &str)]| ForeignCase {
            case: k,
            effect: ForeignEffect::WallFriction,
            truth: Some(0.2),
            vars: vars.iter().map(|&(k, v)| (k.to_string(), v.to_string())).collect(),
            adhesion_table: None,
            strides: vec![1, 1, 1],
            noise_seed: 0,
        };
        let a = yade_args(27240.0, &case(2, &[("JIT", "1e-6"), ("SHEAR", "0.006"), ("MUW", "0.2")])).unwrap();
        let want = [
            "-n",
            "-j1",
            "-x",
            "direct-shear.py",
            "SIG=27240",
            "OUT=.",
            "SEED=4713",
            "JIT=1e-6",
            "SHEAR=0.006",
            "MUW=0.2",
        ];
        assert_eq!(a, want.map(String::from));
        // the quick YADE proof's runs, pinned (its CI test diagnoses these)
        let q = plan_cases(&ForeignConfig::yade().reduced()).unwrap();
        let a = yade_args(108960.0, &q[0]).unwrap();
        let want = [
            "-n",
            "-j1",
            "-x",
            "direct-shear.py",
            "SIG=108960",
            "OUT=.",
            "SEED=4712",
            "JIT=9.674477e-6",
            "SHEAR=0.003",
        ];
        assert_eq!(a, want.map(String::from));
        // a law YADE lacks is refused naming the case, the variable, its value and why
        for (k, v, why) in
            [("ROLL", "0.275022", "rolling sds"), ("HERTZ", "19.898723", "Mindlin"), ("COH", "8.787853", "F0/kn")]
        {
            let e = yade_args(27240.0, &case(3, &[("JIT", "1e-6"), (k, v)])).unwrap_err().to_string();
            assert!(
                e.contains(&format!("case 3 conceals {k} = {v}")) && e.contains(why) && e.contains("direct-shear.py"),
                "{e}"
            );
        }
        // of the LAMMPS cases, YADE runs the nulls and the wall friction only
        for c in plan_cases(&ForeignConfig::default()).unwrap() {
            let runs = matches!(c.effect, ForeignEffect::None | ForeignEffect::WallFriction);
            assert_eq!(yade_args(27240.0, &c).is_ok(), runs, "case {} ({})", c.case, c.effect.name());
        }
    }

    /// The LAMMPS proof's draws, pinned (effects, truths, vars, strides and noise seeds of all 12
    /// cases and of the quick proof's case): a change to the drawing code that moves any of them
    /// makes other recordings than those the documented LAMMPS results were measured on.
    #[test]
    fn the_lammps_draws_are_pinned() {
        use ForeignEffect as E;
        /// Effect, truth, JIT, the effect's `-var` pairs, strides, noise seed.
        type Draw = (E, Option<f64>, &'static str, &'static [(&'static str, &'static str)], [usize; 3], u64);
        #[rustfmt::skip]
        let want: [Draw; 12] = [
            (E::None, None, "3.759896e-7", &[], [4, 1, 4], 2663982704911220277),
            (E::Adhesion, Some(8.787853109086845), "1.593112e-7", &[("COH", "8.787853")], [4, 4, 1], 12405392188637775035),
            (E::Rolling, Some(0.2750215920112038), "2.042750e-6", &[("ROLL", "0.275022")], [1, 3, 2], 8150305447583826522),
            (E::None, None, "7.458942e-6", &[], [2, 1, 3], 10379757766501706588),
            (E::Hertz, Some(19.89872324896343), "2.887327e-7", &[("HERTZ", "19.898723"), ("SUB", "4")], [4, 2, 2], 10073914005578377460),
            (E::WallFriction, Some(0.4281283775592357), "2.689615e-6", &[("MUW", "0.428128")], [3, 3, 1], 12165338221739714623),
            (E::Rolling, Some(0.17548913108706943), "2.980215e-7", &[("ROLL", "0.175489")], [2, 4, 3], 2596170719498137847),
            (E::Adhesion, Some(6.138354269820011), "1.668759e-6", &[("COH", "6.138354")], [3, 3, 4], 11799723592338848735),
            (E::None, None, "1.679883e-6", &[], [4, 1, 3], 17930515441089884031),
            (E::Hertz, Some(32.302165257491495), "1.445818e-7", &[("HERTZ", "32.302165"), ("SUB", "4")], [1, 3, 2], 18229801595127838819),
            (E::Rolling, Some(0.16206817478399282), "1.301121e-7", &[("ROLL", "0.162068")], [2, 3, 4], 16813085672234690174),
            (E::Adhesion, Some(8.568211401211704), "1.302078e-6", &[("COH", "8.568211")], [4, 2, 3], 9633350208474363814),
        ];
        let words = |v: &[(&str, &str)]| v.iter().map(|&(k, x)| (k.to_string(), x.to_string())).collect::<Vec<_>>();
        let all = plan_cases(&ForeignConfig::default()).unwrap();
        assert_eq!(all.len(), want.len());
        for (c, (effect, truth, jit, extra, strides, noise)) in all.iter().zip(want) {
            let mut vars = words(&[("JIT", jit), ("SHEAR", "0.006")]);
            vars.extend(words(extra));
            assert_eq!((c.effect, c.truth, &c.vars), (effect, truth, &vars), "case {}", c.case);
            assert_eq!((c.strides.as_slice(), c.noise_seed), (&strides[..], noise), "case {}", c.case);
        }
        let q = plan_cases(&ForeignConfig::quick()).unwrap();
        let vars = words(&[("JIT", "3.759896e-7"), ("SHEAR", "0.003")]);
        assert_eq!((q.len(), q[0].case, &q[0].vars), (1, 1, &vars));
        assert_eq!((q[0].strides.as_slice(), q[0].noise_seed), (&[4, 1][..], 14334714322107661913));
    }
}
