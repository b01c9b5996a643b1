//! The wall test as the wall diagnosis runs it: its settings, the scenario of one packing
//! realisation in one branch with a parameter point applied, one simulated branch, and a
//! simulated curve on the recording's instrument.
//!
//! Why a module of its own: locating the mismatch ([`crate::wall_diagnose`]) and fitting the
//! candidates ([`crate::wall_fit`]) both run the wall test the same way; keeping what they share
//! here lets the fit sit below the locating step instead of each depending on the other.

use crate::candidate::{apply_contact, apply_wall_rig, Candidate, Params};
use crate::error::DiagnoseError;
use crate::features::Instrument;
use crate::wall_recording::WALL_NF;
use rodbox_scenarios::wall::{self, BackfillPacking, WallMode, WallTestSpec};
use rodbox_scenarios::Control;
use serde::{Deserialize, Serialize};

/// Jitter (in rod diameters) that makes a realisation of a packing without a seed of its own.
const JITTER_D: f64 = 1e-4;
/// Settings of a wall diagnosis.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct WallDiagnoseConfig {
    /// The rig and the base model; `mode`, the branch's `*_max_ratio` and the packing's seed are
    /// replaced per recording and realisation.
    pub scenario: WallTestSpec,
    /// Packing realisations per recording (default 3, at least 2).
    pub scatter_seeds: usize,
    /// Realisations whose mean the fit compares at each parameter point (default 3; 1 to
    /// `scatter_seeds`): the first ones of the scatter seeds, the same at every point (common
    /// random numbers). Why more than one: a lattice backfill's wall friction ratio is chaotic in
    /// the wall friction (on LAMMPS case 2, μ_w 0.14 / 0.19 / 0.24 / 0.30 gave active ratios of
    /// 0.109 / 0.138 / 0.077 / 0.109 over 3 realisations, 0.003–0.035 sd), so a fit on one
    /// realisation followed its noise.
    #[serde(default = "default_fit_realisations")]
    pub fit_realisations: usize,
    /// Other sets of `fit_realisations` realisations on which an accepted magnitude is refitted,
    /// whose spread widens its interval (default 2; 0: the profile interval alone; see
    /// [`crate::wall_fit`]).
    #[serde(default = "default_interval_seeds")]
    pub interval_seeds: usize,
    /// Relative model-form tolerance added to every region's sd, as a fraction of the recorded
    /// value's magnitude (default 0.02).
    pub model_tolerance: f64,
    /// First packing seed of the realisations (default 1; realisation i uses `seed + i`).
    pub seed: u64,
    /// Candidates fitted when there are recordings on both branches (default: wall friction,
    /// cohesion, rolling resistance, Hertz contact; empty: locate the mismatch only).
    #[serde(default = "default_wall_candidates")]
    pub candidates: Vec<Candidate>,
    /// The branch held out for validation (default passive).
    #[serde(default)]
    pub holdout: WallHoldout,
    /// Fit μ to the fitted branch (default false: the scenario's μ, calibrated on direct shear;
    /// see [`crate::wall_fit`]).
    #[serde(default)]
    pub calibrate_mu: bool,
    /// μ search range of `calibrate_mu` (default [0.05, 1.5]).
    #[serde(default = "default_mu_range")]
    pub mu_range: [f64; 2],
    /// Golden-section iterations of `calibrate_mu` (default 5).
    #[serde(default = "default_golden_iters")]
    pub golden_iters: usize,
    /// μ factors around the calibrated μ at which candidates are fitted (`calibrate_mu` only;
    /// default {0.85, 1, 1.15}).
    #[serde(default = "default_mu_factors")]
    pub mu_factors: Vec<f64>,
    /// Evaluations of the golden-section refinement of a candidate's magnitude (default 4).
    #[serde(default = "default_refine_iters")]
    pub refine_iters: usize,
    /// Δχ² of the magnitude interval before the reduced-chi-square scaling (default 4: 2 sd).
    #[serde(default = "default_delta_chi2")]
    pub interval_delta_chi2: f64,
    /// The branch of each recording, in order, as declared by the user (`--branch`); empty: each
    /// is inferred ([`crate::wall_diagnose::infer_branch`]).
    #[serde(default)]
    pub branches: Vec<WallBranch>,
    /// Averaging window of every record (mm of wall displacement; `--window-mm`); None: each
    /// record's spacing ([`Instrument::of`]).
    #[serde(default)]
    pub window_mm: Option<f64>,
}

/// The branch of a wall recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum WallBranch {
    /// The wall moves away from the backfill.
    Active,
    /// The wall moves into the backfill.
    Passive,
}

impl std::str::FromStr for WallBranch {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim().to_lowercase().as_str() {
            "active" => Ok(Self::Active),
            "passive" => Ok(Self::Passive),
            o => Err(format!("branch `{o}`: expected active or passive")),
        }
    }
}

/// The branch of the wall test held out for validation.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WallHoldout {
    /// Fit the active branch, validate on the passive one.
    #[default]
    Passive,
    /// Fit the passive branch, validate on the active one.
    Active,
}

fn default_wall_candidates() -> Vec<Candidate> {
    vec![Candidate::WallFriction, Candidate::Cohesion, Candidate::RollingResistance, Candidate::HertzContact]
}
fn default_fit_realisations() -> usize {
    3
}
fn default_interval_seeds() -> usize {
    2
}
fn default_mu_range() -> [f64; 2] {
    [0.05, 1.5]
}
fn default_golden_iters() -> usize {
    5
}
fn default_mu_factors() -> Vec<f64> {
    vec![0.85, 1.0, 1.15]
}
fn default_refine_iters() -> usize {
    4
}
fn default_delta_chi2() -> f64 {
    4.0
}

impl Default for WallDiagnoseConfig {
    fn default() -> Self {
        Self {
            scenario: WallTestSpec::default(),
            scatter_seeds: 3,
            fit_realisations: default_fit_realisations(),
            interval_seeds: default_interval_seeds(),
            model_tolerance: 0.02,
            seed: 1,
            candidates: default_wall_candidates(),
            holdout: WallHoldout::default(),
            calibrate_mu: false,
            mu_range: default_mu_range(),
            golden_iters: default_golden_iters(),
            mu_factors: default_mu_factors(),
            refine_iters: default_refine_iters(),
            interval_delta_chi2: default_delta_chi2(),
            branches: Vec::new(),
            window_mm: None,
        }
    }
}

/// A curve (wall displacement in mm, + away from the backfill, K and the vertical wall force).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct WallCurve {
    /// Wall displacement (mm).
    pub u_mm: Vec<f64>,
    /// Earth-pressure coefficient K (-).
    pub k: Vec<f64>,
    /// The vertical wall force in K's normalisation (-); empty where not recorded.
    #[serde(default)]
    pub kv: Vec<f64>,
}

/// Region values of a wall curve on a given branch: [`crate::wall_recording::wall_features`], with the branch-dependent
/// regions (plateau or peak, mobilisation) recomputed by the same rules when the K-based reading
/// of the branch differs from `active`. Where the running mean of K never covers 90 % of the way
/// from K0 to the branch's extreme (the extreme lies on K0's other side), the mobilisation
/// displacement is the |u| of the extreme. `kv` is the vertical force (empty: none recorded).
pub fn branch_features(u_mm: &[f64], k: &[f64], kv: &[f64], active: bool) -> [f64; WALL_NF] {
    crate::wall_recording::wall_features_on(u_mm, k, kv, Some(active)).values
}

/// Median |Δu| between samples (mm), 0 for fewer than 2 samples.
pub(crate) fn spacing(u: &[f64]) -> f64 {
    let mut d: Vec<f64> = u.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    if d.is_empty() {
        return 0.0;
    }
    d.sort_by(|a, b| a.total_cmp(b));
    d[d.len() / 2]
}

/// A lower bound of the settled backfill height (m): the rods' area over the box width (a
/// porosity of 0), so that a wall travel sized on it reaches any recorded displacement.
pub(crate) fn height_lower_bound(spec: &WallTestSpec) -> f64 {
    let d = spec.diameter;
    let w = spec.columns as f64 * d;
    let area = |n: usize, dmin: f64| n as f64 * std::f64::consts::PI * 0.25 * dmin * dmin;
    let a = match &spec.packing {
        BackfillPacking::Square { diameter_spread_m, .. } => area(spec.columns * spec.layers, d - diameter_spread_m),
        BackfillPacking::Hexagonal => area(spec.layers * (spec.columns - 1), d),
        BackfillPacking::Random { dispersion, .. } | BackfillPacking::Deposited { dispersion, .. } => {
            area(spec.columns * spec.layers, d * (1.0 - dispersion))
        }
        BackfillPacking::Disks { disks } => disks.iter().map(|k| std::f64::consts::PI * k.radius * k.radius).sum(),
    };
    a / w
}

/// The scenario of realisation `seed` in the given branch, to a displacement of `umax_mm`.
pub(crate) fn realisation_spec(
    base: &WallTestSpec,
    active: bool,
    umax_mm: f64,
    seed: u64,
) -> Result<WallTestSpec, DiagnoseError> {
    let mut s = base.clone();
    s.mode = if active { WallMode::Active } else { WallMode::Passive };
    let ratio = 1e-3 * umax_mm / height_lower_bound(base);
    if !(1e-5..=0.5).contains(&ratio) {
        return Err(DiagnoseError::Input(format!(
            "a wall displacement of {umax_mm:.4} mm is {ratio:.2e} of the backfill height; the wall test runs 1e-5 to 0.5"
        )));
    }
    if active {
        s.active_max_ratio = ratio;
    } else {
        s.passive_max_ratio = ratio;
    }
    match &mut s.packing {
        BackfillPacking::Random { seed: ps, .. }
        | BackfillPacking::Deposited { seed: ps, .. }
        | BackfillPacking::Square { seed: ps, .. } => *ps = seed,
        BackfillPacking::Hexagonal | BackfillPacking::Disks { .. } => {
            s.initial_jitter_m = s.initial_jitter_m.max(JITTER_D * s.diameter);
            s.jitter_seed = seed;
        }
    }
    // a square lattice without a diameter spread has a seed that changes nothing: jitter it too
    if matches!(s.packing, BackfillPacking::Square { diameter_spread_m, .. } if diameter_spread_m == 0.0) {
        s.initial_jitter_m = s.initial_jitter_m.max(JITTER_D * s.diameter);
        s.jitter_seed = seed;
    }
    Ok(s)
}

/// One simulated branch: the curve (mm, K) cut at `umax_mm`, and the run's notes.
pub(crate) fn simulate(
    spec: &WallTestSpec,
    umax_mm: f64,
    ctl: &Control,
) -> Result<(WallCurve, Vec<String>), DiagnoseError> {
    if ctl.cancelled() {
        return Err(DiagnoseError::Cancelled);
    }
    let own = Control { cancel: ctl.cancel.clone(), progress: None, observer: None };
    let r = wall::run(spec, &own)?;
    if r.partial && ctl.cancelled() {
        return Err(DiagnoseError::Cancelled);
    }
    let b = r.branches.first().ok_or_else(|| DiagnoseError::Input("the wall test ran no branch".into()))?;
    let ratio = b.curve.column("displacement_ratio").unwrap_or_default();
    let k = b.curve.column("k_h").unwrap_or_default();
    let to_k = 2.0 / (r.unit_weight_n_per_m3 * r.height_m * r.height_m * spec.model.material.thickness);
    let kv: Vec<f64> = b.curve.column("wall_vertical_force_n").unwrap_or_default().iter().map(|f| f * to_k).collect();
    let u: Vec<f64> = ratio.iter().map(|x| x * r.height_m * 1e3).collect();
    let tol = 0.5 * spacing(&u);
    let keep = u.iter().take_while(|x| x.abs() <= umax_mm + tol).count();
    let mut notes = r.notes.clone();
    let reached = u.get(keep.saturating_sub(1)).map(|x| x.abs()).unwrap_or(0.0);
    if reached + tol < umax_mm {
        notes.push(format!("the simulation reached {reached:.4} mm of the recording's {umax_mm:.4} mm"));
    }
    // the settled state before the wall moves (K0 of the at-rest window), as a recording's first
    // record; its vertical force is the first moving record's (only the last third is compared)
    let mut cu = vec![0.0];
    cu.extend_from_slice(&u[..keep]);
    let mut ck = vec![r.k0];
    ck.extend_from_slice(&k[..keep]);
    let mut ckv = Vec::new();
    if kv.len() >= keep && keep > 0 {
        ckv.push(kv[0]);
        ckv.extend_from_slice(&kv[..keep]);
    }
    Ok((WallCurve { u_mm: cu, k: ck, kv: ckv }, notes))
}

/// A simulated curve as the recording's instrument would have recorded it: K sampled at the
/// recording's |u| (`inst`, abscissae as magnitudes along the wall's path), each record the mean
/// over its window, K quantised at `q[0]` and the vertical force at `q[1]`
/// ([`Instrument::record`]). Empty where the run failed.
pub(crate) fn as_recorded(c: &WallCurve, inst: &Instrument, q: [f64; 2]) -> WallCurve {
    if c.u_mm.is_empty() {
        return WallCurve::default();
    }
    let ua: Vec<f64> = c.u_mm.iter().map(|x| x.abs()).collect();
    let kv = if c.kv.len() == c.u_mm.len() { inst.record(&ua, &c.kv, q[1]) } else { Vec::new() };
    WallCurve { u_mm: inst.at_mm.clone(), k: inst.record(&ua, &c.k, q[0]), kv }
}

/// The region values of a simulated curve on the recording's instrument (quanta `q` of K and the
/// vertical force; +∞ where the run failed).
pub(crate) fn recorded_features(c: &WallCurve, inst: &Instrument, q: [f64; 2], active: bool) -> [f64; WALL_NF] {
    if c.u_mm.is_empty() {
        return [f64::INFINITY; WALL_NF];
    }
    let r = as_recorded(c, inst, q);
    branch_features(&r.u_mm, &r.k, &r.kv, active)
}

/// One recording as the fit sees it.
#[derive(Debug, Clone)]
pub(crate) struct Target {
    /// Index of its (branch, travel) key.
    pub key: usize,
    /// Active branch.
    pub active: bool,
    /// The recording's instrument: a simulated curve is compared as it would have recorded it.
    pub inst: Instrument,
    /// The recording's quanta of K and of the vertical force (0: not quantised).
    pub q: [f64; 2],
    /// Recorded region values.
    pub features: [f64; WALL_NF],
    /// sd of one evaluation's residual per region (NaN: the region is not compared).
    pub sd: [f64; WALL_NF],
    /// The base model's realisation variance per region (its part `(1 + 1/n)·var` of `sd²`, n
    /// the fit's realisations per point).
    pub var_sim: [f64; WALL_NF],
}

/// The scenario with the parameters `p`: the contact law ([`apply_contact`]), the rig candidates
/// ([`apply_wall_rig`]: wall friction, size dispersion of a random or deposited backfill; `Err`
/// for what the wall rig cannot carry) and the speeds.
pub fn wall_spec_with(base: &WallTestSpec, p: &Params) -> Result<WallTestSpec, DiagnoseError> {
    let mut s = base.clone();
    apply_contact(&mut s.model.material.contact, p);
    apply_wall_rig(&mut s, p).map_err(DiagnoseError::Input)?;
    s.active_speed_m_per_s *= p.speed_factor;
    s.passive_speed_m_per_s *= p.speed_factor;
    keep_stable(base, &mut s);
    Ok(s)
}

/// Where the scenario fixes dt (a peer code's script) and candidate `s` is stiffer than `base` (a
/// Hertz law stiffens beyond its reference force), shrinks dt by the square root of the stiffness
/// bounds' ratio (the stable step scales as 1/√k: see `World::critical_dt`) and lengthens the
/// settling script and the at-rest window by its inverse, so that the candidate settles for the
/// same physical time and runs stable instead of being refused.
fn keep_stable(base: &WallTestSpec, s: &mut WallTestSpec) {
    use rodbox_contact::{ContactLaw, ContactModel};
    let Some(dt) = s.model.dt else { return };
    let bound = |spec| {
        let l = ContactLaw::new(spec);
        (l.normal_stiffness() + l.shear_stiffness()).max(4.0 * l.shear_stiffness())
    };
    let ratio = bound(&base.model.material.contact) / bound(&s.model.material.contact);
    if ratio.is_nan() || ratio >= 1.0 {
        return;
    }
    let f = ratio.sqrt();
    s.model.dt = Some(dt * f);
    let longer = |n: u64| (n as f64 / f).ceil() as u64;
    if let wall::SettleProtocol::FixedSteps { drag_steps, free_steps, .. } = &mut s.settle {
        *drag_steps = longer(*drag_steps);
        *free_steps = longer(*free_steps);
    }
    s.rest_window_steps = longer(s.rest_window_steps);
}

/// Whether the wall rig models candidate `c` on this scenario ([`Candidate::wall_support`]).
pub fn wall_supports(spec: &WallTestSpec, c: Candidate) -> Result<(), &'static str> {
    c.wall_support(spec)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stiffer_candidate_gets_a_stable_dt_and_the_same_settling_time() {
        let base = crate::foreign_wall::lammps_wall_rig().unwrap();
        let p0 = Params::base(base.model.material.contact.mu(), 0.0);
        // a linear candidate keeps the script as it is
        let wf = wall_spec_with(&base, &p0.with(Candidate::WallFriction, 0.3)).unwrap();
        assert_eq!(
            (wf.model.dt, wf.settle, wf.rest_window_steps),
            (base.model.dt, base.settle, base.rest_window_steps)
        );
        // a Hertz law with a low reference force is stiffer at its largest overlap
        let hz = wall_spec_with(&base, &p0.with(Candidate::HertzContact, 3.0)).unwrap();
        let (dt0, dt1) = (base.model.dt.unwrap(), hz.model.dt.unwrap());
        assert!(dt1 < dt0, "{dt1} vs {dt0}");
        let (
            wall::SettleProtocol::FixedSteps { drag_steps: a, .. },
            wall::SettleProtocol::FixedSteps { drag_steps: b, .. },
        ) = (base.settle, hz.settle)
        else {
            panic!("the LAMMPS rig settles by a fixed script")
        };
        let (t0, t1) = (a as f64 * dt0, b as f64 * dt1);
        assert!((t1 - t0).abs() <= dt1, "settling {t1} s vs {t0} s");
        assert!(hz.rest_window_steps > base.rest_window_steps);
    }
}
