//! The diagnosis: base calibration, standardised region residuals, candidate physics, acceptance.

use crate::features::{
    feature_sd, features, mean_var, quantum, Features, Instrument, FEATURE_NAMES, FEATURE_UNITS, NF,
};
#[cfg(doc)]
use crate::model_form::MODEL_FORM;
use crate::recording::Recording;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use rayon::prelude::*;
use rodbox_contact::{CohesionSpec, ContactLawSpec, NormalSpec, RollingSpec};
use rodbox_core::{Disk, Vec2};
use rodbox_scenarios::direct_shear::{self, DirectShearSpec};
use rodbox_scenarios::{Control, ScenarioError};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// Errors of a diagnosis.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DiagnoseError {
    /// The scenario (rig) cannot be run.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// Too few recordings or inconsistent inputs.
    #[error("diagnose: {0}")]
    Input(String),
    /// Cancelled by the caller.
    #[error("diagnose: cancelled")]
    Cancelled,
}

/// Candidate physics that the engine can model and the diagnosis fits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Candidate {
    /// Constant pull-off force per contact, `CohesionSpec::ConstantPull { f0 }` (N).
    Cohesion,
    /// PFC rrlinear-type rolling resistance, `RollingSpec::Linear { mu_r }`.
    RollingResistance,
    /// Friction of the box walls and the platen (`wall_friction`).
    WallFriction,
    /// Friction of the rod ends on the side plates, proportional to the normal stress
    /// (`DsEndFriction { mu, lateral_ratio: 1 }`): the magnitude is the product μ_end·λ (the cap per
    /// rod is `μ_end·λ·σ_n·2πr²`; only the product is identifiable).
    EndFriction,
    /// Hertz-type normal law (`NormalSpec::Hertz` with Mindlin tangential scaling): the magnitude
    /// is the reference contact force F_ref (N) at which the Hertz law has the scenario's kn as its
    /// secant stiffness (`overlap_ref = F_ref/kn`): stiffer than the linear law above F_ref,
    /// softer below. F_ref and a common stiffness scale s are one parameter for this law (its
    /// modulus is (s·kn)^{3/2}/√F_ref, and the Mindlin tangential law scales alike), so this
    /// candidate is fitted at s = 1, the scenario's kn that defines F_ref.
    HertzContact,
    /// Size dispersion of the rods: each diameter is `d·(1 − δ·u)`, u uniform in [0, 1) (seeded
    /// with the packing perturbation), positions kept (no new overlaps; consolidation closes the
    /// gaps); the magnitude is δ.
    SizeDispersion,
}

impl Candidate {
    /// The name used in `missing_physics`.
    pub fn name(self) -> &'static str {
        match self {
            Candidate::Cohesion => "cohesion",
            Candidate::RollingResistance => "rolling_resistance",
            Candidate::WallFriction => "wall_friction",
            Candidate::EndFriction => "end_friction",
            Candidate::HertzContact => "hertz_contact",
            Candidate::SizeDispersion => "size_dispersion",
        }
    }
    /// Every candidate the diagnosis can fit.
    pub fn all() -> Vec<Candidate> {
        vec![
            Candidate::Cohesion,
            Candidate::RollingResistance,
            Candidate::WallFriction,
            Candidate::EndFriction,
            Candidate::HertzContact,
            Candidate::SizeDispersion,
        ]
    }
    /// The magnitude of this candidate in `p`.
    pub fn magnitude(self, p: &Params) -> f64 {
        match self {
            Candidate::Cohesion => p.cohesion_f0,
            Candidate::RollingResistance => p.rolling_mu_r,
            Candidate::WallFriction => p.wall_friction,
            Candidate::EndFriction => p.end_friction,
            Candidate::HertzContact => p.hertz_f_ref,
            Candidate::SizeDispersion => p.dispersion,
        }
    }
    /// A test that separates this candidate from `other` when the data cannot tell them apart.
    pub fn separating_test(self, other: Candidate) -> &'static str {
        use Candidate::*;
        let pair = |a: Candidate, b: Candidate| (self == a && other == b) || (self == b && other == a);
        if pair(EndFriction, WallFriction) {
            "rerun with lubricated (or removed) side plates: end friction goes, wall friction stays; or a retaining-wall test, where wall friction sets the wall force directly"
        } else if self == Cohesion || other == Cohesion {
            "a test at a lower normal stress (e.g. 10 kPa): a pull-off force gives an intercept that does not shrink with σ_n"
        } else if self == HertzContact || other == HertzContact {
            "an unload-reload cycle at two normal stresses: the Hertz contact stiffness grows as σ_n^(1/3), the linear one does not"
        } else if pair(RollingResistance, SizeDispersion) {
            "measure the rod diameters, or track rod rotations (rolling resistance stops them, dispersion does not)"
        } else if self == EndFriction || other == EndFriction {
            "a test with another side-plate pressure (clamping), which scales end friction alone"
        } else {
            "another normal stress (e.g. 54.48 kPa) and a rerun at half the shear speed"
        }
    }
    /// Parameter name and unit.
    pub fn parameter(self) -> (&'static str, &'static str) {
        match self {
            Candidate::Cohesion => ("f0", "N per contact"),
            Candidate::RollingResistance => ("mu_r", "-"),
            Candidate::WallFriction => ("mu_wall", "-"),
            Candidate::EndFriction => ("mu_end_times_lateral_ratio", "-"),
            Candidate::HertzContact => ("f_ref", "N"),
            Candidate::SizeDispersion => ("dispersion", "-"),
        }
    }
    /// Default magnitude grid (physically plausible range).
    pub fn default_grid(self) -> Vec<f64> {
        match self {
            Candidate::Cohesion => vec![1.0, 2.5, 5.0, 10.0, 20.0],
            Candidate::RollingResistance => vec![0.02, 0.05, 0.1, 0.2, 0.4],
            Candidate::WallFriction => vec![0.05, 0.15, 0.3, 0.5],
            // aluminium on glass/acrylic μ_end 0.2-0.6 times a plate pressure of 0.1-1 σ_n
            Candidate::EndFriction => vec![0.02, 0.05, 0.1, 0.2, 0.5],
            // the contact forces of the paper's tests are ~5-100 N (σ_n·d·t = 10-80 N)
            Candidate::HertzContact => vec![3.0, 10.0, 30.0, 100.0, 300.0],
            // machined rods (< 1 %) to deliberately mixed sizes (20 %)
            Candidate::SizeDispersion => vec![0.005, 0.01, 0.02, 0.05, 0.1, 0.2],
        }
    }
}

/// Model parameters varied by the diagnosis (everything else comes from the scenario).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Params {
    /// Inter-particle friction coefficient.
    pub mu: f64,
    /// Pull-off force per contact (N); 0 = off.
    pub cohesion_f0: f64,
    /// Rolling resistance coefficient; 0 = off.
    pub rolling_mu_r: f64,
    /// Wall friction coefficient (replaces the scenario's).
    pub wall_friction: f64,
    /// Factor on the shear speed (1 = as the scenario; 0.5 = the rate check).
    pub speed_factor: f64,
    /// End friction μ_end·λ (side-plate pressure λ·σ_n); 0 = the scenario's end friction.
    #[serde(default)]
    pub end_friction: f64,
    /// Hertz law reference force F_ref (N), `overlap_ref = F_ref/kn`; 0 = the scenario's law.
    #[serde(default)]
    pub hertz_f_ref: f64,
    /// Size dispersion δ (diameters `d·(1 − δ·u)`); 0 = the packing as given.
    #[serde(default)]
    pub dispersion: f64,
    /// Factor on the scenario's contact stiffnesses kn and ks (both; their ratio is kept): the
    /// base calibration fits it (1 = Table 1).
    #[serde(default = "one")]
    pub stiffness_scale: f64,
}

fn one() -> f64 {
    1.0
}

impl Params {
    /// The bits of every field: a key for memoising the (deterministic) simulations.
    pub fn bits(&self) -> [u64; 9] {
        [
            self.mu,
            self.cohesion_f0,
            self.rolling_mu_r,
            self.wall_friction,
            self.speed_factor,
            self.end_friction,
            self.hertz_f_ref,
            self.dispersion,
            self.stiffness_scale,
        ]
        .map(f64::to_bits)
    }

    /// The base model: friction `mu`, the scenario's wall friction, nothing else added.
    pub fn base(mu: f64, wall_friction: f64) -> Self {
        Self {
            mu,
            cohesion_f0: 0.0,
            rolling_mu_r: 0.0,
            wall_friction,
            speed_factor: 1.0,
            end_friction: 0.0,
            hertz_f_ref: 0.0,
            dispersion: 0.0,
            stiffness_scale: 1.0,
        }
    }

    /// The same parameters with candidate `c` at magnitude `m`.
    pub fn with(mut self, c: Candidate, m: f64) -> Self {
        match c {
            Candidate::Cohesion => self.cohesion_f0 = m,
            Candidate::RollingResistance => self.rolling_mu_r = m,
            Candidate::WallFriction => self.wall_friction = m,
            Candidate::EndFriction => self.end_friction = m,
            Candidate::HertzContact => self.hertz_f_ref = m,
            Candidate::SizeDispersion => self.dispersion = m,
        }
        self
    }
}

/// Settings of a diagnosis.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DiagnoseConfig {
    /// The rig and the base model; its `normal_stresses_kpa` is ignored (the recordings' are used)
    /// and its `shear_displacement_m` is replaced by the recordings' last displacement.
    pub scenario: DirectShearSpec,
    /// Index (in order of increasing normal stress) of the held-out recording; default the second
    /// highest.
    pub holdout: Option<usize>,
    /// Perturbed packings used for the simulation's own scatter (default 3).
    pub scatter_seeds: usize,
    /// Seeds averaged per loss evaluation (default 1).
    pub seeds_per_eval: usize,
    /// Jitter of the packing positions, in rod diameters (default 1e-4).
    pub jitter_d: f64,
    /// Jitter of the scatter realisations' packings, in rod diameters (None: `jitter_d`). Larger
    /// than `jitter_d` makes the realisation scatter cover the chaotic spread of a crystal's
    /// failure path between codes, time steps and summation orders, which 1e-4 d does not.
    #[serde(default)]
    pub scatter_jitter_d: Option<f64>,
    /// Time-step safety factors of extra scatter realisations (one per factor, on the first
    /// scatter packing seed): the integrator's own variant of the chaotic spread.
    #[serde(default)]
    pub scatter_dt_safety: Vec<f64>,
    /// Search range of μ (default [0.1, 1.0]).
    pub mu_range: [f64; 2],
    /// Golden-section iterations for μ (default 8).
    pub golden_iters: usize,
    /// Candidates tried (default all: [`Candidate::all`]).
    pub candidates: Vec<Candidate>,
    /// Factors on the base μ tried with each candidate magnitude (default 0.75, 0.95, 1.15; with 3
    /// or more, μ is profiled at each magnitude by a parabola through their losses).
    pub mu_factors: Vec<f64>,
    /// Rounds of extending the μ factors of a magnitude whose best μ is at an edge (default 2).
    #[serde(default = "two")]
    pub mu_extend: usize,
    /// Golden-section refinements of the best magnitude between its grid neighbours (default 3).
    pub refine_iters: usize,
    /// Loss evaluations of the base calibration's joint (μ, stiffness) Nelder–Mead after the
    /// golden section on μ (default 0: kn and ks stay the scenario's; 16 is a working budget; the
    /// CLI's `--fit-stiffness`). kn and ks are scaled together (ratio kept). Off by default
    /// because it is measured to make the full proof worse: the base stiffness absorbs part of the
    /// missing effect (end friction, size dispersion, Hertz: scales 0.33–1.40 instead of 1), and
    /// candidates outside the jointly refined two are then profiled at that compensating stiffness
    /// (docs/diagnosis.md, "Full proof, measured").
    #[serde(default)]
    pub stiffness_evals: usize,
    /// How many of the best candidates (by fitted loss after the profile) get a joint Nelder–Mead
    /// refinement of (ln magnitude, μ, ln stiffness scale) (default 2; 0 = none; Hertz without
    /// the stiffness, see [`Candidate::HertzContact`]).
    #[serde(default = "two")]
    pub refine2d_top: usize,
    /// Loss evaluations of each joint refinement (default 24; each runs the fitted curves once).
    #[serde(default = "twenty_four")]
    pub refine2d_evals: usize,
    /// Δχ² of the magnitude interval before the reduced-chi-square scaling (default 4: 2 sd,
    /// about 95 %).
    #[serde(default = "four")]
    pub interval_delta_chi2: f64,
    /// Extra packing seeds on which the accepted candidate's magnitude is refitted to measure the
    /// realisation error of the fit (default 2; 0 = the profile interval alone). See
    /// [`realisation_interval`].
    #[serde(default = "two")]
    pub interval_seeds: usize,
    /// Relative model-form tolerance added to every feature's sd, as a fraction of the feature's
    /// mean magnitude over the recordings (default 0.02); per feature the larger of it and
    /// `model_form` is used.
    pub model_tolerance: f64,
    /// Relative model-form sd of each feature (order of [`FEATURE_NAMES`]): how far two codes of
    /// the same model disagree. Default none (zeros: the general `model_tolerance` only), for
    /// recordings of rodbox's own model; [`MODEL_FORM`] (calibrated on other codes' null
    /// recordings, see [`crate::model_form`]) for recordings made by another code: the foreign
    /// proof sets it, `rodbox diagnose --other-code` too. Not the default because it costs the
    /// own-data proof's weak post-peak effects (its rolling case μ_r 0.068 is named `none` with it).
    #[serde(default)]
    pub model_form: [f64; NF],
    /// Whether to rerun the base model at half the shear speed (default true).
    pub rate_check: bool,
    /// Seed offset of the packing perturbations (default 1).
    pub seed: u64,
    /// Time-step safety factor override (None = the scenario's).
    pub dt_safety: Option<f64>,
    /// Averaging window of every record (mm of shear displacement; `--window-mm`); None: each
    /// record's spacing. A simulated curve is compared as the recording's instrument would have
    /// recorded it ([`Instrument`]).
    #[serde(default)]
    pub window_mm: Option<f64>,
    /// Features left out of every loss (names of [`FEATURE_NAMES`]; default none). For recordings
    /// of another code whose post-peak path differs from rodbox's systematically (not within the
    /// realisation scatter): e.g. `residual` and `late_dilation` for the LAMMPS rig
    /// (docs/diagnosis.md, "Recordings of other codes"). The rate check still uses every feature.
    #[serde(default)]
    pub excluded_features: Vec<String>,
}

impl Default for DiagnoseConfig {
    fn default() -> Self {
        Self {
            scenario: DirectShearSpec::default(),
            holdout: None,
            scatter_seeds: 3,
            seeds_per_eval: 1,
            jitter_d: 1e-4,
            scatter_jitter_d: None,
            scatter_dt_safety: Vec::new(),
            mu_range: [0.1, 1.0],
            golden_iters: 8,
            candidates: Candidate::all(),
            mu_factors: vec![0.75, 0.95, 1.15],
            refine_iters: 3,
            mu_extend: 2,
            stiffness_evals: 0,
            refine2d_top: 2,
            refine2d_evals: 24,
            interval_delta_chi2: 4.0,
            interval_seeds: 2,
            model_tolerance: 0.02,
            model_form: [0.0; NF],
            rate_check: true,
            seed: 1,
            dt_safety: None,
            window_mm: None,
            excluded_features: Vec::new(),
        }
    }
}

fn two() -> usize {
    2
}

fn twenty_four() -> usize {
    24
}

fn four() -> f64 {
    4.0
}

/// One recording to diagnose, with its packing if the recording comes with one (e.g. the settled
/// positions); otherwise the scenario's packing is used.
#[derive(Debug, Clone)]
pub struct CaseInput {
    /// The recording.
    pub recording: Recording,
    /// Packing (box coordinates), or None for the scenario's.
    pub packing: Option<Vec<Disk>>,
}

/// A simulated curve (mm, kPa).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SimCurve {
    /// Shear displacement (mm).
    pub u_mm: Vec<f64>,
    /// Shear stress (kPa).
    pub tau_kpa: Vec<f64>,
    /// Platen rise (mm).
    pub v_mm: Vec<f64>,
    /// The simulation stopped (a rod left the box or the state went non-finite): its features are
    /// +∞, so the evaluation counts as an infinitely bad fit instead of aborting the diagnosis.
    pub failed: bool,
}

/// Features of a simulated curve; +∞ for every feature of a failed simulation.
fn feat(c: &SimCurve) -> Features {
    if c.failed {
        Features { values: [f64::INFINITY; NF] }
    } else {
        features(&c.u_mm, &c.tau_kpa, &c.v_mm)
    }
}

/// The residual of one region of one curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RegionResidual {
    /// Recording name.
    pub curve: String,
    /// Normal stress (kPa).
    pub normal_stress_kpa: f64,
    /// Whether the curve was fitted (false: held out).
    pub fitted: bool,
    /// Region / feature name.
    pub region: String,
    /// Unit of the values.
    pub unit: String,
    /// Value in the recording.
    pub recording: f64,
    /// Value in the simulation (mean over the seeds).
    pub simulation: f64,
    /// simulation − recording.
    pub difference: f64,
    /// Combined standard deviation (simulation scatter, recording noise, model tolerance).
    pub sd: f64,
    /// Standardised residual (difference / sd).
    pub z: f64,
}

/// A region where the base model misses the recording (|z| > 2 on some curve).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Mismatch {
    /// Region / feature name.
    pub region: String,
    /// Unit of the sizes.
    pub unit: String,
    /// (normal stress kPa, simulation − recording, z) per curve.
    pub by_normal_stress: Vec<(f64, f64, f64)>,
    /// "grows with normal stress", "shrinks with normal stress" or "roughly constant".
    pub trend: String,
}

/// The fit of one candidate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CandidateResult {
    /// Candidate name.
    pub name: String,
    /// Parameter name.
    pub parameter: String,
    /// Unit of the parameter.
    pub unit: String,
    /// Fitted magnitude.
    pub value: f64,
    /// Interval of the magnitude (about 95 %): the profile loss (min over μ) below
    /// `min + Δ·max(1, χ²/dof)` (Δ = `interval_delta_chi2`, scaled by the fit's reduced
    /// chi-square), widened to the search's resolution (half the log-spacing to the evaluated
    /// neighbours of the best point), and, for the accepted candidate, by the realisation error
    /// measured by refitting on other packing seeds ([`realisation_interval`]).
    pub interval: [f64; 2],
    /// μ fitted jointly.
    pub mu: f64,
    /// Stiffness scale (on the scenario's kn and ks) fitted jointly.
    #[serde(default = "one")]
    pub stiffness_scale: f64,
    /// Whether the best magnitude is at the edge of the plausible grid.
    pub at_grid_edge: bool,
    /// Fitted-set loss (sum of z²).
    pub fitted_loss: f64,
    /// Held-out loss (sum of z²).
    pub heldout_loss: f64,
    /// Held-out improvement Σ (z²_base − z²_candidate).
    pub heldout_improvement: f64,
    /// Its standard error, 2·sqrt(Σ (z_base − z_candidate)²) (from a 1-sd change of the data).
    pub heldout_se: f64,
    /// BIC (χ² + k ln n) of the base and of the candidate.
    pub bic: [f64; 2],
    /// Accepted as the missing physics.
    pub accepted: bool,
    /// (Best candidate only) other candidates whose losses are within the noise of this one's.
    #[serde(default)]
    pub indistinguishable_from: Vec<Indistinguishable>,
    /// The profile-loss interval alone (noise and misfit, before the realisation error).
    #[serde(default)]
    pub interval_profile: [f64; 2],
    /// (Accepted candidate only) the magnitudes refitted on other packing seeds, from which the
    /// realisation error in `interval` comes.
    #[serde(default)]
    pub interval_seed_estimates: Vec<f64>,
    /// Whether the joint (magnitude, μ, stiffness) refinement moved the fit (see
    /// `DiagnoseConfig::refine2d_top`).
    #[serde(default)]
    pub refined_2d: bool,
}

/// A candidate the data cannot tell apart from the best one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Indistinguishable {
    /// The other candidate.
    pub name: String,
    /// Its total loss (fitted + held out) minus the best's.
    pub loss_difference: f64,
    /// Standard error of that difference under a 1-sd change of the data.
    pub se: f64,
    /// The test that would separate the two.
    pub separating_test: String,
}

impl CandidateResult {
    /// The fit of `cand` at `pc`, not yet judged: its magnitude, interval (also the profile part),
    /// losses, held-out gain `(Σ Δz², SE)` and BIC `[base, candidate]`.
    pub fn new(
        cand: Candidate,
        pc: &Params,
        interval: [f64; 2],
        fitted_loss: f64,
        heldout_loss: f64,
        gain: (f64, f64),
        bic: [f64; 2],
    ) -> Self {
        let grid = cand.default_grid();
        let value = cand.magnitude(pc);
        let (parameter, unit) = cand.parameter();
        Self {
            name: cand.name().into(),
            parameter: parameter.into(),
            unit: unit.into(),
            value,
            interval,
            mu: pc.mu,
            stiffness_scale: pc.stiffness_scale,
            at_grid_edge: (value - grid[0]).abs() < 1e-12 || (value - grid[grid.len() - 1]).abs() < 1e-12,
            fitted_loss,
            heldout_loss,
            heldout_improvement: gain.0,
            heldout_se: gain.1,
            bic,
            accepted: false,
            indistinguishable_from: Vec::new(),
            interval_profile: interval,
            interval_seed_estimates: Vec::new(),
            refined_2d: false,
        }
    }

    /// One row of the candidates' Markdown table (the kn/ks-scale column where `stiffness`):
    /// candidate (parameter, unit), value, interval, μ, \[scale,\] fitted loss, held-out loss,
    /// held-out gain ± SE, BIC base → candidate, accepted.
    pub fn markdown_row(&self, stiffness: bool) -> String {
        format!(
            "| {} ({}, {}) | {:.4}{} | [{:.4}, {:.4}] | {:.3} |{} {:.1} | {:.1} | {:.2} ± {:.2} | {:.1} → {:.1} | {} |",
            self.name,
            self.parameter,
            self.unit,
            self.value,
            if self.at_grid_edge { " (grid edge)" } else { "" },
            self.interval[0],
            self.interval[1],
            self.mu,
            if stiffness { format!(" {:.3} |", self.stiffness_scale) } else { String::new() },
            self.fitted_loss,
            self.heldout_loss,
            self.heldout_improvement,
            self.heldout_se,
            self.bic[0],
            self.bic[1],
            if self.accepted { "yes" } else { "no" }
        )
    }

    /// The acceptance rule: the held-out loss improves by more than 2 SE and the BIC agrees.
    pub fn passes_acceptance(&self) -> bool {
        self.heldout_improvement > 2.0 * self.heldout_se && self.heldout_improvement > 0.0 && self.bic[1] < self.bic[0]
    }
}

/// The candidates (ranked, best first) as consistent with the data as an accepted best one: in
/// its `indistinguishable_from` and passing [`CandidateResult::passes_acceptance`] themselves.
/// Empty when the best is not accepted.
pub fn also_consistent(ranked: &[CandidateResult]) -> Vec<AlsoConsistent> {
    let Some(best) = ranked.first().filter(|b| b.accepted) else { return Vec::new() };
    best.indistinguishable_from
        .iter()
        .filter_map(|o| {
            let c = ranked.iter().find(|c| c.name == o.name)?;
            c.passes_acceptance().then(|| AlsoConsistent {
                name: c.name.clone(),
                value: c.value,
                unit: c.unit.clone(),
                heldout_improvement: [c.heldout_improvement, c.heldout_se],
                separating_test: o.separating_test.clone(),
            })
        })
        .collect()
}

/// A candidate as consistent with the data as the named one (see
/// [`Diagnosis::also_consistent_with`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AlsoConsistent {
    /// The candidate.
    pub name: String,
    /// Its fitted magnitude and the parameter's unit.
    pub value: f64,
    /// Unit of `value`.
    pub unit: String,
    /// Its held-out gain and that gain's SE.
    pub heldout_improvement: [f64; 2],
    /// The test that would separate it from the named one.
    pub separating_test: String,
}

/// A parameter of the final model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FittedParameter {
    /// Name.
    pub name: String,
    /// Value.
    pub value: f64,
    /// Interval (μ of the base fit: the evaluated μ whose loss is below the profile threshold
    /// min + Δ·max(1, χ²_min/dof); the
    /// candidate's magnitude: see [`CandidateResult::interval`]; NaN, written as null, where none).
    pub interval: [f64; 2],
    /// Unit.
    pub unit: String,
}

/// How far the base calibration moved one of the scenario's parameters, with the calibration's
/// interval: on a recording of the scenario's own model (another code's null) the scenario's value
/// should lie inside it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParameterShift {
    /// Name (`mu`, `kn`, `ks`).
    pub name: String,
    /// The scenario's value.
    pub scenario: f64,
    /// The calibrated value.
    pub calibrated: f64,
    /// calibrated − scenario.
    pub shift: f64,
    /// shift / scenario.
    pub relative: f64,
    /// The calibration's interval (see [`Diagnosis::base_fitted`]).
    pub interval: [f64; 2],
    /// Whether the scenario's value lies inside that interval.
    pub scenario_within: bool,
    /// Unit.
    pub unit: String,
}

/// Losses (sums of z²) before and after.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Errors {
    /// Fitted set, base model.
    pub fitted_before: f64,
    /// Fitted set, final model.
    pub fitted_after: f64,
    /// Held-out set, base model.
    pub heldout_before: f64,
    /// Held-out set, final model.
    pub heldout_after: f64,
    /// Number of fitted features.
    pub n_fitted: usize,
    /// Number of held-out features.
    pub n_heldout: usize,
}

pub use crate::rate::RateCheck;

/// Physics on the list that the engine does not model yet.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NotModelled {
    /// Name.
    pub name: String,
    /// Why it was not tested.
    pub reason: String,
}

/// Curves of one recording for the plots.
#[derive(Debug, Clone, Default)]
pub struct CurveSet {
    /// Name.
    pub name: String,
    /// Normal stress (kPa).
    pub normal_stress_kpa: f64,
    /// The recording.
    pub recording: SimCurve,
    /// Base model (seed 1).
    pub base: SimCurve,
    /// Final model (seed 1), equal to base when nothing was accepted.
    pub improved: SimCurve,
}

/// The result of a diagnosis.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Diagnosis {
    /// Recording names, in order of increasing normal stress.
    pub recordings: Vec<String>,
    /// Their normal stresses (kPa).
    pub normal_stresses_kpa: Vec<f64>,
    /// Names of the held-out recordings.
    pub heldout: Vec<String>,
    /// Base calibration: μ and its interval.
    pub base_mu: FittedParameter,
    /// Base calibration: every fitted parameter (μ, and kn, ks when the stiffness is fitted) with
    /// its interval.
    #[serde(default)]
    pub base_fitted: Vec<FittedParameter>,
    /// How far the base calibration moved μ (and kn, ks when fitted) from the scenario's values,
    /// with its interval.
    #[serde(default)]
    pub base_shift: Vec<ParameterShift>,
    /// Regions where the base model misses (|z| > 2), sizes in the recording's units.
    pub mismatch: Vec<Mismatch>,
    /// Residuals of the base model.
    pub residuals_before: Vec<RegionResidual>,
    /// Residuals of the final model.
    pub residuals_after: Vec<RegionResidual>,
    /// Candidates, ranked by fitted-set improvement (best first).
    pub candidates: Vec<CandidateResult>,
    /// Candidates of the list not modelled yet.
    pub not_modelled: Vec<NotModelled>,
    /// Rate check, when run.
    pub rate: Option<RateCheck>,
    /// Mohr-Coulomb intercept of the peaks: recording and base simulation (kPa).
    pub intercept_kpa: [f64; 2],
    /// Notes on the rig (mismatches that the rig, not the particles, likely causes).
    pub rig_notes: Vec<String>,
    /// One of `none`, `cohesion`, `rolling_resistance`, `wall_friction`, `end_friction`,
    /// `hertz_contact`, `size_dispersion`, `rate`.
    pub missing_physics: String,
    /// Other candidates that the data cannot tell from `missing_physics` (total loss within 2 SE of
    /// its, see [`CandidateResult::indistinguishable_from`]) and that pass the acceptance rule
    /// themselves (held-out gain > 2 SE, BIC better): the verdict is then "one of these", and the
    /// named one is only the one with the lower fitted loss. Empty when the verdict is unique.
    #[serde(default)]
    pub also_consistent_with: Vec<AlsoConsistent>,
    /// Parameters of the final model with intervals.
    pub fitted: Vec<FittedParameter>,
    /// Errors before and after.
    pub errors: Errors,
    /// Simulations run.
    pub simulations: usize,
    /// Simulations that stopped (lost rod, non-finite state), counted as infinitely bad fits.
    #[serde(default)]
    pub failed_simulations: usize,
    /// Wall time (s).
    pub wall_s: f64,
    /// Curves for the plots (not serialised).
    #[serde(skip)]
    pub curves: Vec<CurveSet>,
}

/// Box width, split height (m) and shear displacement (mm) of the simulated rig.
#[derive(Debug, Clone, Copy)]
pub struct Rig {
    /// Inner box width (m).
    pub width: f64,
    /// Split height (m).
    pub split: f64,
    /// Shear displacement to reach (mm).
    pub shear_mm: f64,
}

/// The single-stress spec of one simulation: the scenario with `p` applied, the packing `disks`
/// jittered by `jitter_d` rod diameters (uniform, seeded by `seed`), and the rig fixed.
pub fn perturbed_spec(
    scenario: &DirectShearSpec,
    disks: &[Disk],
    rig: Rig,
    sigma_kpa: f64,
    p: &Params,
    seed: u64,
    jitter_d: f64,
    dt_safety: Option<f64>,
) -> DirectShearSpec {
    let mut s = scenario.clone();
    let d = 2.0 * disks.iter().map(|d| d.radius).sum::<f64>() / disks.len().max(1) as f64;
    let mut rng = Pcg64::seed_from_u64(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(1));
    let amp = jitter_d * d;
    let disks: Vec<Disk> = disks
        .iter()
        .map(|k| {
            let dx = amp * (rng.gen::<f64>() * 2.0 - 1.0);
            let dy = amp * (rng.gen::<f64>() * 2.0 - 1.0);
            // size dispersion shrinks only, so the given packing gains no overlap
            let shrink = if p.dispersion > 0.0 { 1.0 - p.dispersion * rng.gen::<f64>() } else { 1.0 };
            Disk::at_rest(k.pos + Vec2::new(dx, dy), k.radius * shrink)
        })
        .collect();
    s.packing_disks = Some(disks);
    s.box_width_m = Some(rig.width);
    s.split_height_m = Some(rig.split);
    s.normal_stresses_kpa = vec![sigma_kpa];
    s.shear_displacement_m = rig.shear_mm * 1e-3;
    s.shear_speed_m_per_s *= p.speed_factor;
    s.wall_friction = p.wall_friction;
    s.snapshot_displacements_mm.clear();
    if let Some(f) = dt_safety {
        s.model.dt_safety = f;
        s.model.dt = None;
    }
    apply_contact(&mut s.model.material.contact, p);
    if p.end_friction > 0.0 {
        s.end_friction = Some(direct_shear::DsEndFriction { mu: p.end_friction, lateral_ratio: 1.0 });
    }
    s
}

/// The contact law of `p` on a scenario's law `c`: kn and ks times `p.stiffness_scale`, μ, and
/// the contact candidates (cohesion, rolling resistance, Hertz; the scenario's own cohesion and
/// rolling resistance are replaced, off where `p` has none). Shared by the direct shear and the
/// wall diagnoses, so a candidate means the same law in both.
pub fn apply_contact(c: &mut ContactLawSpec, p: &Params) {
    let (kn, ks) = (c.kn() * p.stiffness_scale, c.ks() * p.stiffness_scale);
    c.set_kn_ks_mu(kn, ks, p.mu);
    c.cohesion =
        if p.cohesion_f0 > 0.0 { CohesionSpec::ConstantPull { f0: p.cohesion_f0 } } else { CohesionSpec::None };
    c.rolling = if p.rolling_mu_r > 0.0 { RollingSpec::Linear { mu_r: p.rolling_mu_r } } else { RollingSpec::None };
    if p.hertz_f_ref > 0.0 {
        c.normal = NormalSpec::hertz(kn, p.hertz_f_ref / kn);
    }
}

/// Runs one single-stress spec and returns its curve (mm, kPa).
pub fn run_curve(spec: &DirectShearSpec, ctl: &Control) -> Result<SimCurve, DiagnoseError> {
    let r = direct_shear::run(spec, ctl)?;
    let t = r.tests.first().ok_or(DiagnoseError::Cancelled)?;
    let col = |n: &str| t.curve.column(n).unwrap_or_default();
    Ok(SimCurve {
        u_mm: col("shear_displacement_mm"),
        tau_kpa: col("shear_stress_kpa"),
        v_mm: col("vertical_displacement_mm"),
        failed: false,
    })
}

/// Loss, z per case and curves of one evaluation.
type LossOut = (f64, Vec<[f64; NF]>, Vec<SimCurve>);

struct Engine<'a> {
    cfg: &'a DiagnoseConfig,
    cases: Vec<CaseInput>,
    width: f64,
    split: f64,
    shear_mm: f64,
    ctl: &'a Control,
    count: AtomicUsize,
    failed: AtomicUsize,
    /// Curves already run, by (case, seed, parameters' bits): a simulation is deterministic, so a
    /// point the search visits twice (the fit rescored after its refinement, a vertex equal to a
    /// refined point) is not run again.
    memo: Mutex<HashMap<MemoKey, SimCurve>>,
    /// Per case: the recording's instrument and its quanta of τ and of the platen rise.
    inst: Vec<(Instrument, f64, f64)>,
}

type MemoKey = (usize, u64, [u64; 9]);

fn memo_key(case: usize, p: &Params, seed: u64) -> MemoKey {
    (case, seed, p.bits())
}

impl Engine<'_> {
    fn spec(&self, case: usize, p: &Params, seed: u64) -> Result<DirectShearSpec, DiagnoseError> {
        self.spec_with(case, p, seed, self.cfg.jitter_d, self.cfg.dt_safety)
    }

    /// [`Engine::spec`] with another packing jitter and time-step safety factor (the scatter
    /// realisations).
    fn spec_with(
        &self,
        case: usize,
        p: &Params,
        seed: u64,
        jitter_d: f64,
        dt_safety: Option<f64>,
    ) -> Result<DirectShearSpec, DiagnoseError> {
        let base_disks = match &self.cases[case].packing {
            Some(d) => d.clone(),
            None => self.cfg.scenario.geometry()?.0,
        };
        let rig = Rig { width: self.width, split: self.split, shear_mm: self.shear_mm };
        Ok(perturbed_spec(
            &self.cfg.scenario,
            &base_disks,
            rig,
            self.cases[case].recording.normal_stress_kpa,
            p,
            seed ^ (case as u64).wrapping_mul(0x51_7CC1_B727_220A),
            jitter_d,
            dt_safety,
        ))
    }

    /// One scatter realisation (not memoised: its packing jitter and time step are not the
    /// evaluations'); a stopped run is a failed curve, as in [`Engine::simulate`].
    fn realisation(
        &self,
        case: usize,
        p: &Params,
        seed: u64,
        dt_safety: Option<f64>,
    ) -> Result<SimCurve, DiagnoseError> {
        if self.ctl.cancelled() {
            return Err(DiagnoseError::Cancelled);
        }
        let jitter = self.cfg.scatter_jitter_d.unwrap_or(self.cfg.jitter_d);
        let mut spec = self.spec_with(case, p, seed, jitter, dt_safety.or(self.cfg.dt_safety))?;
        // two touching rods jittered toward each other overlap by up to 2√2 × the amplitude
        // (jitter·d = 2·jitter·r): allow that, the consolidation relaxes it
        let m = &mut spec.model.initial_overlap_tolerance;
        *m = m.max((6.0 * jitter).min(0.5));
        let ctl = Control { cancel: self.ctl.cancel.clone(), progress: None, observer: None };
        self.count.fetch_add(1, Ordering::Relaxed);
        match run_curve(&spec, &ctl) {
            Ok(c) => Ok(c),
            Err(DiagnoseError::Scenario(ScenarioError::Sim(
                rodbox_sim::SimError::Lost { .. } | rodbox_sim::SimError::NonFinite { .. },
            ))) => {
                self.failed.fetch_add(1, Ordering::Relaxed);
                Ok(SimCurve { failed: true, ..SimCurve::default() })
            }
            Err(e) => Err(e),
        }
    }

    fn simulate(&self, case: usize, p: &Params, seed: u64) -> Result<SimCurve, DiagnoseError> {
        if self.ctl.cancelled() {
            return Err(DiagnoseError::Cancelled);
        }
        let key = memo_key(case, p, seed);
        if let Some(c) = self.memo.lock().expect("memo").get(&key) {
            return Ok(c.clone());
        }
        let spec = self.spec(case, p, seed)?;
        let ctl = Control { cancel: self.ctl.cancel.clone(), progress: None, observer: None };
        let c = match run_curve(&spec, &ctl) {
            Ok(c) => c,
            // a candidate (or μ) for which the rig loses a rod or blows up is a bad fit, not a
            // reason to abandon the diagnosis
            Err(DiagnoseError::Scenario(ScenarioError::Sim(
                rodbox_sim::SimError::Lost { .. } | rodbox_sim::SimError::NonFinite { .. },
            ))) => {
                self.failed.fetch_add(1, Ordering::Relaxed);
                SimCurve { failed: true, ..SimCurve::default() }
            }
            Err(e) => return Err(e),
        };
        self.count.fetch_add(1, Ordering::Relaxed);
        self.memo.lock().expect("memo").insert(key, c.clone());
        Ok(c)
    }

    /// A simulated curve of case `case` as the recording's instrument would have recorded it: at
    /// the recording's abscissae, each record the mean over its window, quantised at the
    /// recording's quanta ([`Instrument::record`]). A failed run stays failed.
    fn recorded(&self, case: usize, c: &SimCurve) -> SimCurve {
        let (inst, qt, qv) = &self.inst[case];
        if c.failed || c.u_mm.is_empty() {
            return c.clone();
        }
        SimCurve {
            u_mm: inst.at_mm.clone(),
            tau_kpa: inst.record(&c.u_mm, &c.tau_kpa, *qt),
            v_mm: if c.v_mm.is_empty() { Vec::new() } else { inst.record(&c.u_mm, &c.v_mm, *qv) },
            failed: false,
        }
    }

    /// Features of a simulated curve of case `case` on the recording's instrument.
    fn feat(&self, case: usize, c: &SimCurve) -> Features {
        feat(&self.recorded(case, c))
    }

    /// Runs a batch of (case, params, seed) jobs in parallel.
    fn batch(&self, jobs: &[(usize, Params, u64)]) -> Result<Vec<SimCurve>, DiagnoseError> {
        jobs.par_iter().map(|(c, p, s)| self.simulate(*c, p, *s)).collect()
    }

    /// Mean features over `seeds_per_eval` seeds for each (case, params).
    fn eval(&self, points: &[(usize, Params)]) -> Result<Vec<(Features, SimCurve)>, DiagnoseError> {
        let k = self.cfg.seeds_per_eval.max(1);
        let jobs: Vec<(usize, Params, u64)> =
            points.iter().flat_map(|&(c, p)| (0..k as u64).map(move |s| (c, p, self.cfg.seed + s))).collect();
        let curves = self.batch(&jobs)?;
        Ok(curves
            .chunks(k)
            .zip(points)
            .map(|(ch, &(case, _))| {
                let mut f = Features::default();
                for c in ch {
                    let g = self.feat(case, c);
                    for j in 0..NF {
                        f.values[j] += g.values[j] / k as f64;
                    }
                }
                (f, ch[0].clone())
            })
            .collect())
    }
}

fn z_vec(sim: &Features, rec: &Features, sd: &[f64; NF]) -> [f64; NF] {
    let mut z = [f64::NAN; NF];
    for j in 0..NF {
        z[j] = (sim.values[j] - rec.values[j]) / sd[j];
    }
    z
}

/// Σ z² over the defined features (NaN: a feature the curve does not have, e.g. no dilation
/// column); +∞ where the simulation failed.
fn loss_of(z: &[f64; NF]) -> f64 {
    z.iter().filter(|v| !v.is_nan()).map(|v| v * v).sum()
}

fn count_of(z: &[f64; NF]) -> usize {
    z.iter().filter(|v| v.is_finite()).count()
}

/// Held-out improvement ΔL = Σ (z_a² − z_b²) over the residuals both define (finite), and its
/// standard error with respect to the noise: a unit (1 sd) change of the recording moves ΔL by
/// 2 (z_a − z_b), so SE = 2·sqrt(Σ (z_a − z_b)²).
pub(crate) fn paired_gain(za: &[f64], zb: &[f64]) -> (f64, f64) {
    let pairs = || za.iter().zip(zb).filter(|(a, b)| a.is_finite() && b.is_finite());
    let md: f64 = pairs().map(|(a, b)| a * a - b * b).sum();
    let se = 2.0 * pairs().map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
    (md, se)
}

/// Golden-section minimisation on [a, b]; returns every evaluated (x, f).
pub(crate) fn golden<F>(mut a: f64, mut b: f64, iters: usize, mut f: F) -> Result<Vec<(f64, f64)>, DiagnoseError>
where
    F: FnMut(f64) -> Result<f64, DiagnoseError>,
{
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let mut evals = Vec::new();
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let mut fc = f(c)?;
    let mut fd = f(d)?;
    evals.push((c, fc));
    evals.push((d, fd));
    for _ in 0..iters {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(c)?;
            evals.push((c, fc));
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(d)?;
            evals.push((d, fd));
        }
    }
    Ok(evals)
}

/// The stiffness scale of the base calibration stays within exp(±this) (a factor 3 either way).
const STIFFNESS_LN_RANGE: f64 = 1.1;

/// Nelder–Mead minimisation of `f` from `x0`, with an initial simplex of `x0` and `x0` moved by
/// `step[i]` along each axis i, for at most `max_evals` evaluations (reflection 1, expansion 2,
/// contraction 1/2, shrink 1/2). Returns every evaluated (point, f); a NaN f is +∞ (a failed
/// simulation is a worst point). Deterministic: the same f gives the same sequence.
pub fn nelder_mead<F>(
    x0: &[f64],
    step: &[f64],
    max_evals: usize,
    mut f: F,
) -> Result<Vec<(Vec<f64>, f64)>, DiagnoseError>
where
    F: FnMut(&[f64]) -> Result<f64, DiagnoseError>,
{
    let d = x0.len();
    assert_eq!(step.len(), d, "one step per coordinate");
    let mut evals: Vec<(Vec<f64>, f64)> = Vec::new();
    let mut eval = |x: Vec<f64>, evals: &mut Vec<(Vec<f64>, f64)>| -> Result<f64, DiagnoseError> {
        let v = f(&x)?;
        let v = if v.is_nan() { f64::INFINITY } else { v };
        evals.push((x, v));
        Ok(v)
    };
    if max_evals < d + 1 {
        return Ok(evals);
    }
    let mut s: Vec<(Vec<f64>, f64)> = Vec::with_capacity(d + 1);
    for i in 0..=d {
        let mut x = x0.to_vec();
        if i > 0 {
            x[i - 1] += step[i - 1];
        }
        let v = eval(x.clone(), &mut evals)?;
        s.push((x, v));
    }
    let lerp = |a: &[f64], b: &[f64], t: f64| -> Vec<f64> { a.iter().zip(b).map(|(a, b)| a + t * (b - a)).collect() };
    while evals.len() < max_evals {
        s.sort_by(|a, b| a.1.total_cmp(&b.1));
        let c: Vec<f64> = (0..d).map(|k| s[..d].iter().map(|p| p.0[k]).sum::<f64>() / d as f64).collect();
        let w = s[d].clone();
        let xr = lerp(&c, &w.0, -1.0);
        let fr = eval(xr.clone(), &mut evals)?;
        if fr < s[0].1 {
            if evals.len() < max_evals {
                let xe = lerp(&c, &w.0, -2.0);
                let fe = eval(xe.clone(), &mut evals)?;
                s[d] = if fe < fr { (xe, fe) } else { (xr, fr) };
            } else {
                s[d] = (xr, fr);
            }
        } else if fr < s[d - 1].1 {
            s[d] = (xr, fr);
        } else {
            if evals.len() >= max_evals {
                break;
            }
            // contract toward the better of the reflected and the worst point
            let xc = if fr < w.1 { lerp(&c, &xr, 0.5) } else { lerp(&c, &w.0, 0.5) };
            let fc = eval(xc.clone(), &mut evals)?;
            if fc < w.1.min(fr) {
                s[d] = (xc, fc);
            } else {
                // shrink toward the best
                for i in 1..=d {
                    if evals.len() >= max_evals {
                        break;
                    }
                    let x = lerp(&s[0].0, &s[i].0, 0.5);
                    let v = eval(x.clone(), &mut evals)?;
                    s[i] = (x, v);
                }
            }
        }
    }
    Ok(evals)
}

/// Best point and the range of x where the (profiled) loss is below min + 1, with linear
/// interpolation to the crossing between evaluated neighbours.
/// The best of the evaluated points `(x, loss)` and the range of x where the loss, interpolated
/// linearly between them, is below `min + delta·max(1, min/dof)` (the candidates' profile
/// threshold: Δχ² scaled by the reduced chi-square).
fn best_and_interval(mut pts: Vec<(f64, f64)>, delta: f64, dof: f64) -> (f64, f64, [f64; 2]) {
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    pts.dedup_by(|a, b| (a.0 - b.0).abs() < 1e-12);
    let (ib, &(xb, fb)) = pts.iter().enumerate().min_by(|a, b| a.1 .1.total_cmp(&b.1 .1)).expect("points");
    let thr = fb + delta * (fb / dof.max(1.0)).max(1.0);
    let mut lo = xb;
    let mut i = ib;
    while i > 0 {
        let (x0, f0) = pts[i - 1];
        let (x1, f1) = pts[i];
        if f0 > thr {
            lo = x1 - (x1 - x0) * (thr - f1) / (f0 - f1).max(1e-12);
            break;
        }
        lo = x0;
        i -= 1;
    }
    let mut hi = xb;
    let mut i = ib;
    while i + 1 < pts.len() {
        let (x0, f0) = pts[i];
        let (x1, f1) = pts[i + 1];
        if f1 > thr {
            hi = x0 + (x1 - x0) * (thr - f0) / (f1 - f0).max(1e-12);
            break;
        }
        hi = x1;
        i += 1;
    }
    (xb, fb, [lo, hi])
}

/// Minimum over x of a least-squares parabola through `(x, loss)` points (x = μ): `(x*, loss*)`,
/// x* clamped to the evaluated range and loss* to [0, the smallest evaluated loss]. With fewer than
/// 3 points, or a parabola that is not convex, the best evaluated point.
pub fn parabola_min(pts: &[(f64, f64)]) -> (f64, f64) {
    let finite: Vec<(f64, f64)> = pts.iter().cloned().filter(|p| p.0.is_finite() && p.1.is_finite()).collect();
    let pts = &finite[..];
    let best = pts.iter().cloned().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap_or((f64::NAN, f64::NAN));
    if pts.len() < 3 {
        return best;
    }
    let n = pts.len() as f64;
    let xm = pts.iter().map(|p| p.0).sum::<f64>() / n;
    // normal equations of y = a + b·t + c·t², t = x − x̄
    let (mut s1, mut s2, mut s3, mut s4, mut y0, mut y1, mut y2) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for &(x, y) in pts {
        let t = x - xm;
        s1 += t;
        s2 += t * t;
        s3 += t * t * t;
        s4 += t * t * t * t;
        y0 += y;
        y1 += y * t;
        y2 += y * t * t;
    }
    let m = [[n, s1, s2], [s1, s2, s3], [s2, s3, s4]];
    let det = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(&m);
    if d.abs() < 1e-300 {
        return best;
    }
    let col = |k: usize| {
        let mut q = m;
        for (r, v) in [y0, y1, y2].iter().enumerate() {
            q[r][k] = *v;
        }
        det(&q) / d
    };
    let (a, b, c) = (col(0), col(1), col(2));
    if c <= 0.0 {
        return best;
    }
    let lo = pts.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
    let hi = pts.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max);
    let t = (-b / (2.0 * c)).clamp(lo - xm, hi - xm);
    let y = (a + b * t + c * t * t).clamp(0.0, best.1);
    (xm + t, y)
}

/// Linear interpolation in sorted-or-not nodes `(x, y)`, constant beyond the ends.
fn interp(nodes: &[(f64, f64)], x: f64) -> f64 {
    let mut v: Vec<(f64, f64)> = nodes.to_vec();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    match v.iter().position(|p| p.0 >= x) {
        None => v.last().map(|p| p.1).unwrap_or(f64::NAN),
        Some(0) => v[0].1,
        Some(k) => {
            let (a, b) = (v[k - 1], v[k]);
            a.1 + (b.1 - a.1) * (x - a.0) / (b.0 - a.0).max(1e-300)
        }
    }
}

/// Best point of a profile and its interval. `pts` are profile points `(x > 0, loss)`, the loss
/// minimised over μ at x (evaluated, never predicted); `bounds` are points evaluated at whatever μ
/// a search visited (the joint refinement's), upper bounds of the profile at their x. The
/// threshold is `min + Δ·max(1, min/dof)` over both (Δ = `delta_chi2`: 1 for 1 sd, 4 for 2 sd;
/// scaled by the reduced chi-square, so that a fit whose residuals exceed their sd gets a
/// proportionally wider interval). The interval spans every point, profile or bound, below the
/// threshold, and on each side extends by linear interpolation in ln x towards the nearest
/// profile point beyond it (which is above the threshold); with none beyond, it ends at the
/// outermost point below. A bound above the threshold ends nothing: a better μ may exist at its x
/// (a full proof's end-friction case, 0.179: refinement points at poor μ next to the fit 0.168 cut the
/// interval to [0.160, 0.176]). Finally the interval is widened to at least the search's
/// resolution: the log-midpoints from the best point to its profile neighbours (a grid cannot
/// locate a minimum better than that).
pub fn profile_interval(
    pts: Vec<(f64, f64)>,
    bounds: &[(f64, f64)],
    dof: f64,
    delta_chi2: f64,
) -> (f64, f64, [f64; 2]) {
    let ok = |p: &(f64, f64)| p.0 > 0.0 && p.1.is_finite();
    let mut prof: Vec<(f64, f64)> = pts.into_iter().filter(ok).collect();
    // equal magnitudes keep their lowest loss
    prof.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    prof.dedup_by(|a, b| (a.0 - b.0).abs() < 1e-12 * a.0.abs().max(1.0));
    let all: Vec<(f64, f64)> = prof.iter().cloned().chain(bounds.iter().cloned().filter(ok)).collect();
    let Some(&(xb, fb)) = all.iter().min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.total_cmp(&b.0))) else {
        return (f64::NAN, f64::NAN, [f64::NAN, f64::NAN]);
    };
    let thr = fb + delta_chi2 * (fb / dof.max(1.0)).max(1.0);
    let inside = all.iter().filter(|p| p.1 <= thr);
    let first = inside.clone().min_by(|a, b| a.0.total_cmp(&b.0)).copied().unwrap_or((xb, fb));
    let last = inside.max_by(|a, b| a.0.total_cmp(&b.0)).copied().unwrap_or((xb, fb));
    let cross = |(xi, fi): (f64, f64), (xo, fo): (f64, f64)| {
        let (li, lo) = (xi.ln(), xo.ln());
        li + (lo - li) * ((thr - fi) / (fo - fi).max(1e-12)).clamp(0.0, 1.0)
    };
    let below = |x: f64| prof.iter().rev().find(|p| p.0 < x * (1.0 - 1e-12)).copied();
    let above = |x: f64| prof.iter().find(|p| p.0 > x * (1.0 + 1e-12)).copied();
    let lo = below(first.0).map_or(first.0.ln(), |o| cross(first, o));
    let hi = above(last.0).map_or(last.0.ln(), |o| cross(last, o));
    // resolution of the search
    let lb = xb.ln();
    let res_lo = below(xb).map_or(lb, |o| 0.5 * (lb + o.0.ln()));
    let res_hi = above(xb).map_or(lb, |o| 0.5 * (lb + o.0.ln()));
    (xb, fb, [lo.min(res_lo).exp(), hi.max(res_hi).exp()])
}

/// Two-sided 97.5 % quantile of Student's t with `nu` degrees of freedom (2 for ν > 30).
fn t975(nu: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145, 2.131,
        2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042,
    ];
    if nu == 0 {
        f64::INFINITY
    } else {
        T.get(nu - 1).copied().unwrap_or(2.0)
    }
}

/// The magnitude interval with the realisation error of the fit: `profile` is the profile-loss
/// interval of the best magnitude `best` (noise, scaled for misfit; see [`profile_interval`]) and
/// `estimates` the magnitudes fitted on other packing seeds (the realisation of the diagnosis's
/// packing moves the fit). In ln(magnitude), with `s` the sample sd of `estimates ∪ {best}`, the
/// realisation half-width is `t₉₇.₅(ν)·√2·s` (ν = the number of estimates; √2 because the
/// recording is one realisation too, as uncertain as the diagnosis's), added in quadrature to
/// each side of the profile interval. With no estimates, or all equal, the profile interval is
/// returned unchanged, so the result is never narrower than it (and so never narrower than the
/// search's resolution).
pub fn realisation_interval(best: f64, profile: [f64; 2], estimates: &[f64]) -> [f64; 2] {
    let mut l: Vec<f64> = estimates.iter().filter(|x| **x > 0.0 && x.is_finite()).map(|x| x.ln()).collect();
    if l.is_empty() || best.is_nan() || best <= 0.0 {
        return profile;
    }
    l.push(best.ln());
    let s = mean_var(&l).1.sqrt();
    let w = t975(l.len() - 1) * std::f64::consts::SQRT_2 * s;
    let (lb, lo, hi) = (best.ln(), profile[0].ln(), profile[1].ln());
    let dlo = ((lb - lo).max(0.0).powi(2) + w * w).sqrt();
    let dhi = ((hi - lb).max(0.0).powi(2) + w * w).sqrt();
    [(lb - dlo).exp(), (lb + dhi).exp()]
}

/// Runs the diagnosis of direct shear recordings (one per normal stress, at least 2).
pub fn diagnose(cfg: &DiagnoseConfig, inputs: &[CaseInput], ctl: &Control) -> Result<Diagnosis, DiagnoseError> {
    let t0 = Instant::now();
    if inputs.len() < 2 {
        return Err(DiagnoseError::Input("need recordings at two normal stresses at least (one is held out)".into()));
    }
    let mut cases: Vec<CaseInput> = inputs.to_vec();
    cases.sort_by(|a, b| a.recording.normal_stress_kpa.total_cmp(&b.recording.normal_stress_kpa));
    let n = cases.len();
    let holdout = cfg.holdout.unwrap_or(n.saturating_sub(2)).min(n - 1);
    let fit_idx: Vec<usize> = (0..n).filter(|&i| i != holdout).collect();
    let (_, width, split) = cfg.scenario.geometry()?;
    let shear_mm = cases.iter().map(|c| c.recording.u_mm.last().copied().unwrap_or(0.0)).fold(f64::INFINITY, f64::min);
    if shear_mm.is_nan() || shear_mm <= 0.05 {
        return Err(DiagnoseError::Input(format!("recordings too short: last shear displacement {shear_mm} mm")));
    }
    // Recording features on the common displacement range.
    let rec: Vec<(Features, [f64; NF], SimCurve)> = cases
        .iter()
        .map(|c| {
            let r = &c.recording;
            let k = r.u_mm.iter().position(|&u| u > shear_mm + 1e-9).unwrap_or(r.u_mm.len());
            let v: &[f64] = if r.v_mm.len() >= k { &r.v_mm[..k] } else { &[] };
            let curve = SimCurve {
                u_mm: r.u_mm[..k].to_vec(),
                tau_kpa: r.tau_kpa[..k].to_vec(),
                v_mm: v.to_vec(),
                failed: false,
            };
            (features(&curve.u_mm, &curve.tau_kpa, v), feature_sd(&curve.u_mm, &curve.tau_kpa, v), curve)
        })
        .collect();
    let inst = rec
        .iter()
        .map(|(_, _, c)| (Instrument::of(&c.u_mm, cfg.window_mm), quantum(&c.tau_kpa), quantum(&c.v_mm)))
        .collect();
    let eng = Engine {
        cfg,
        cases,
        width,
        split,
        shear_mm,
        ctl,
        count: AtomicUsize::new(0),
        failed: AtomicUsize::new(0),
        memo: Mutex::new(HashMap::new()),
        inst,
    };
    let cases = &eng.cases;
    let mut scale = [0.0; NF];
    for j in 0..NF {
        let vals: Vec<f64> = rec.iter().map(|r| r.0.values[j].abs()).filter(|v| v.is_finite()).collect();
        scale[j] = if vals.is_empty() { 0.0 } else { vals.iter().sum::<f64>() / vals.len() as f64 };
    }
    let mu0 = cfg.scenario.model.material.contact.mu();
    let p0 = Params::base(mu0, cfg.scenario.wall_friction);
    let total_steps = 4.0;
    ctl.report(0.0, "simulation scatter");
    // 1. Simulation scatter at the scenario's μ: scatter_seeds perturbed packings per curve.
    // (packing seeds at `scatter_jitter_d`, then the time-step variants on the first seed)
    let nseeds = cfg.scatter_seeds.max(2) as u64;
    let ns = nseeds + cfg.scatter_dt_safety.len() as u64;
    let jobs: Vec<(usize, u64, Option<f64>)> = (0..n)
        .flat_map(|c| {
            (0..nseeds)
                .map(move |s| (c, cfg.seed + 100 + s, None))
                .chain(cfg.scatter_dt_safety.iter().map(move |&f| (c, cfg.seed + 100, Some(f))))
        })
        .collect();
    let scatter: Vec<SimCurve> =
        jobs.par_iter().map(|&(c, s, dt)| eng.realisation(c, &p0, s, dt)).collect::<Result<_, _>>()?;
    let mut sd = vec![[0.0; NF]; n];
    let mut real_mean = vec![[f64::NAN; NF]; n];
    let mut real_var = vec![[f64::NAN; NF]; n];
    for c in 0..n {
        let fs: Vec<Features> =
            scatter[c * ns as usize..(c + 1) * ns as usize].iter().map(|x| eng.feat(c, x)).collect();
        for j in 0..NF {
            // failed scatter runs (+∞) carry no scatter: the variance is over the others
            let vals: Vec<f64> = fs.iter().map(|f| f.values[j]).filter(|v| v.is_finite()).collect();
            let (m, var_sim) = mean_var(&vals);
            let var_sim = if var_sim.is_finite() { var_sim } else { 0.0 };
            real_mean[c][j] = m;
            real_var[c][j] = var_sim;
            let var_sim = var_sim / cfg.seeds_per_eval.max(1) as f64;
            let tol = cfg.model_tolerance.max(cfg.model_form[j]) * scale[j];
            let q = if FEATURE_UNITS[j] == "mm" { 0.01 } else { 0.3 };
            sd[c][j] = if cfg.excluded_features.iter().any(|x| x == FEATURE_NAMES[j]) {
                f64::NAN // not compared: its z is NaN, left out of every loss
            } else {
                (var_sim + rec[c].1[j].powi(2) + tol * tol + q * q / 12.0).sqrt()
            };
        }
    }
    let loss_cases = |idx: &[usize], p: Params| -> Result<LossOut, DiagnoseError> {
        let pts: Vec<(usize, Params)> = idx.iter().map(|&c| (c, p)).collect();
        let out = eng.eval(&pts)?;
        let zs: Vec<[f64; NF]> = idx.iter().zip(&out).map(|(&c, (f, _))| z_vec(f, &rec[c].0, &sd[c])).collect();
        Ok((zs.iter().map(loss_of).sum(), zs, out.into_iter().map(|o| o.1).collect()))
    };
    // 2. Base calibration of μ on the fitted curves.
    ctl.report(1.0 / total_steps, "base calibration");
    let evals = golden(cfg.mu_range[0], cfg.mu_range[1], cfg.golden_iters, |mu| {
        Ok(loss_cases(&fit_idx, Params { mu, ..p0 })?.0)
    })?;
    let dof_rec: usize = fit_idx
        .iter()
        .map(|&c| (0..NF).filter(|&j| rec[c].0.values[j].is_finite() && sd[c][j].is_finite()).count())
        .sum::<usize>();
    let (mu_g, _, mu_int) = best_and_interval(evals, cfg.interval_delta_chi2, dof_rec.saturating_sub(1) as f64);
    // Joint (μ, stiffness) calibration: Nelder–Mead in (μ, ln s) from the golden-section μ, kn and
    // ks scaled together by s. Its interval on s is the range of the evaluated points whose loss is
    // within the profile threshold (a lower bound of the profile interval: the points are few).
    let mut stiffness_fit: Option<(f64, [f64; 2])> = None;
    let mut mu_int = mu_int;
    let pb = if cfg.stiffness_evals > 0 {
        let clamp = |x: &[f64]| Params {
            mu: x[0].clamp(cfg.mu_range[0], cfg.mu_range[1]),
            stiffness_scale: x[1].clamp(-STIFFNESS_LN_RANGE, STIFFNESS_LN_RANGE).exp(),
            ..p0
        };
        let ev = nelder_mead(&[mu_g, 0.0], &[0.1 * mu_g, 0.2], cfg.stiffness_evals.max(3), |x| {
            Ok(loss_cases(&fit_idx, clamp(x))?.0)
        })?;
        let (xb, lb) = ev.iter().min_by(|a, b| a.1.total_cmp(&b.1)).map(|e| (e.0.clone(), e.1)).expect("evaluations");
        let nfit0 = fit_idx.len() * NF;
        let thr = lb + cfg.interval_delta_chi2 * (lb / nfit0.saturating_sub(2).max(1) as f64).max(1.0);
        let inside: Vec<Params> = ev.iter().filter(|e| e.1 <= thr).map(|e| clamp(&e.0)).collect();
        let pbest = clamp(&xb);
        let range = |g: fn(&Params) -> f64| {
            let v = g(&pbest);
            [inside.iter().map(g).fold(v, f64::min), inside.iter().map(g).fold(v, f64::max)]
        };
        stiffness_fit = Some((pbest.stiffness_scale, range(|p| p.stiffness_scale)));
        mu_int = range(|p| p.mu);
        pbest
    } else {
        Params { mu: mu_g, ..p0 }
    };
    let mu_b = pb.mu;
    let all: Vec<usize> = (0..n).collect();
    let (_, zb_all, base_curves) = loss_cases(&all, pb)?;
    let nfit: usize = fit_idx.iter().map(|&c| count_of(&zb_all[c])).sum();
    let nho = count_of(&zb_all[holdout]);
    let lb_fit: f64 = fit_idx.iter().map(|&c| loss_of(&zb_all[c])).sum();
    let lb_ho = loss_of(&zb_all[holdout]);
    // 3. Candidates: grid of magnitude × μ factor, then refine the magnitude.
    ctl.report(2.0 / total_steps, "candidates");
    // (result, parameters, candidate, z of every curve, μ profile nodes (ln magnitude, μ), profile
    // (magnitude, loss), bounds (magnitude, loss) of the refinement)
    type Fit = (CandidateResult, Params, Candidate, Vec<[f64; NF]>, Vec<(f64, f64)>, Vec<(f64, f64)>, Vec<(f64, f64)>);
    // The result of a candidate at its fitted point `pc`, with the profile `prof` and the bounds
    // `bounds` (magnitude, loss; see `profile_interval`) for its interval and the μ profile `mu_at`
    // (ln magnitude, μ) for the refits.
    let dof = nfit.saturating_sub(2).max(1) as f64;
    let score = |cand: Candidate,
                 pc: Params,
                 prof: Vec<(f64, f64)>,
                 bounds: Vec<(f64, f64)>,
                 mu_at: Vec<(f64, f64)>|
     -> Result<Fit, DiagnoseError> {
        let mbest = cand.magnitude(&pc);
        let (lfit, zfit_c, _) = loss_cases(&fit_idx, pc)?;
        // `pc` is the fit, the best point evaluated: no point counts as better than its loss
        // (the runs are deterministic, so this only guards the interval's invariant).
        let mut prof: Vec<(f64, f64)> = prof.into_iter().map(|(m, l)| (m, l.max(lfit))).collect();
        prof.push((mbest, lfit));
        let bounds: Vec<(f64, f64)> = bounds.into_iter().map(|(m, l)| (m, l.max(lfit))).collect();
        let (_, _, interval) = profile_interval(prof.clone(), &bounds, dof, cfg.interval_delta_chi2);
        debug_assert!(
            !lfit.is_finite() || (interval[0] <= mbest * (1.0 + 1e-9) && mbest <= interval[1] * (1.0 + 1e-9)),
            "{}: interval {interval:?} leaves out the fit {mbest}",
            cand.name()
        );
        let (lho, zho, _) = loss_cases(&[holdout], pc)?;
        let (md, se) = paired_gain(&zb_all[holdout], &zho[0]);
        let ln_n = (nfit.max(1) as f64).ln();
        let bic = [lb_fit + ln_n, lfit + 2.0 * ln_n];
        Ok((
            CandidateResult::new(cand, &pc, interval, lfit, lho, (md, se), bic),
            pc,
            cand,
            zfit_c.into_iter().chain(zho).collect::<Vec<[f64; NF]>>(),
            mu_at,
            prof,
            bounds,
        ))
    };
    let mut results: Vec<Fit> = Vec::new();
    for &cand in &cfg.candidates {
        // the Hertz law's F_ref is defined by the scenario's kn (see `Candidate::HertzContact`)
        let pb = if cand == Candidate::HertzContact { Params { stiffness_scale: 1.0, ..pb } } else { pb };
        let grid = cand.default_grid();
        let pts: Vec<Params> = grid
            .iter()
            .flat_map(|&m| {
                cfg.mu_factors.iter().map(move |&f| Params { mu: (mu_b * f).clamp(0.01, 2.0), ..pb }.with(cand, m))
            })
            .collect();
        let jobs: Vec<(usize, Params)> = pts.iter().flat_map(|&p| fit_idx.iter().map(move |&c| (c, p))).collect();
        let out = eng.eval(&jobs)?;
        let nf = fit_idx.len();
        let mut evals: Vec<(Params, f64)> = Vec::new();
        for (k, p) in pts.iter().enumerate() {
            let l: f64 =
                (0..nf).map(|i| loss_of(&z_vec(&out[k * nf + i].0, &rec[fit_idx[i]].0, &sd[fit_idx[i]]))).sum();
            evals.push((*p, l));
        }
        let mag = |p: &Params| cand.magnitude(p);
        // The base μ absorbed part of the missing effect, so the μ that goes with a magnitude may
        // lie outside the factors around it: where the best μ of a magnitude is at an edge of the
        // evaluated μ, extend that side by the factor step (up to `mu_extend` rounds, within
        // `mu_range`), so the profile brackets its μ instead of clamping to the edge.
        if cfg.mu_factors.len() >= 2 {
            let step = (cfg.mu_factors.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
                / cfg.mu_factors.iter().cloned().fold(f64::INFINITY, f64::min))
            .powf(1.0 / (cfg.mu_factors.len() - 1) as f64);
            for _ in 0..cfg.mu_extend {
                let mut more: Vec<Params> = Vec::new();
                for &m in &grid {
                    let at: Vec<(f64, f64)> =
                        evals.iter().filter(|(p, _)| (mag(p) - m).abs() < 1e-12).map(|(p, l)| (p.mu, *l)).collect();
                    let best = at.iter().cloned().min_by(|a, b| a.1.total_cmp(&b.1)).expect("grid");
                    let lo = at.iter().map(|a| a.0).fold(f64::INFINITY, f64::min);
                    let hi = at.iter().map(|a| a.0).fold(f64::NEG_INFINITY, f64::max);
                    let next = if best.0 >= hi {
                        hi * step
                    } else if best.0 <= lo {
                        lo / step
                    } else {
                        continue;
                    };
                    if next >= cfg.mu_range[0] && next <= cfg.mu_range[1] {
                        more.push(Params { mu: next, ..pb }.with(cand, m));
                    }
                }
                if more.is_empty() {
                    break;
                }
                let jobs: Vec<(usize, Params)> =
                    more.iter().flat_map(|&p| fit_idx.iter().map(move |&c| (c, p))).collect();
                let out = eng.eval(&jobs)?;
                for (k, p) in more.iter().enumerate() {
                    let l: f64 =
                        (0..nf).map(|i| loss_of(&z_vec(&out[k * nf + i].0, &rec[fit_idx[i]].0, &sd[fit_idx[i]]))).sum();
                    evals.push((*p, l));
                }
            }
        }
        // Profile over μ: at each magnitude, the vertex of a parabola through the losses at the μ
        // factors is run too (where it is not one of them), so that μ does not stay pinned to a
        // factor grid that may miss the truth; the profile is the best evaluated point at each
        // magnitude. The vertex is only a proposal: the loss is rugged in μ (a peak that moves
        // jumps the features), and a full proof's rolling-resistance case had a vertex of loss 0 predicted
        // at μ_r 0.1 where every run there was above 450, which sent the refinement to a
        // compensating pair at loss 62 while the truth (loss 3.8) sat next to a grid point of
        // loss 35.
        let at_mag = |evals: &[(Params, f64)], m: f64| -> Vec<(f64, f64)> {
            evals.iter().filter(|(p, _)| (mag(p) - m).abs() < 1e-12).map(|(p, l)| (p.mu, *l)).collect()
        };
        let vertices: Vec<Params> = grid
            .iter()
            .filter_map(|&m| {
                let at = at_mag(&evals, m);
                let (mu_s, _) = parabola_min(&at);
                let known = at.iter().any(|(mu, _)| (mu - mu_s).abs() <= 1e-3 * mu.abs());
                (mu_s.is_finite() && !known).then(|| Params { mu: mu_s, ..pb }.with(cand, m))
            })
            .collect();
        if !vertices.is_empty() {
            let jobs: Vec<(usize, Params)> =
                vertices.iter().flat_map(|&p| fit_idx.iter().map(move |&c| (c, p))).collect();
            let out = eng.eval(&jobs)?;
            for (k, p) in vertices.iter().enumerate() {
                let l: f64 =
                    (0..nf).map(|i| loss_of(&z_vec(&out[k * nf + i].0, &rec[fit_idx[i]].0, &sd[fit_idx[i]]))).sum();
                evals.push((*p, l));
            }
        }
        let mut prof: Vec<(f64, f64)> = Vec::new();
        let mut mu_at: Vec<(f64, f64)> = Vec::new();
        for &m in &grid {
            let (mu_s, l_s) =
                at_mag(&evals, m).into_iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap_or((f64::NAN, f64::INFINITY));
            prof.push((m, l_s));
            mu_at.push((m.ln(), mu_s));
        }
        let mu_of = |m: f64| interp(&mu_at, m.ln());
        let gi = prof.iter().enumerate().min_by(|a, b| a.1 .1.total_cmp(&b.1 .1)).map(|(i, _)| i).unwrap_or(0);
        let lo = grid[gi.saturating_sub(1)];
        let hi = grid[(gi + 1).min(grid.len() - 1)];
        if cfg.refine_iters > 0 && hi > lo {
            let ev = golden(lo.ln(), hi.ln(), cfg.refine_iters.saturating_sub(2), |x| {
                let m = x.exp();
                Ok(loss_cases(&fit_idx, Params { mu: mu_of(m), ..pb }.with(cand, m))?.0)
            })?;
            for (x, l) in ev {
                prof.push((x.exp(), l));
            }
        }
        let (mbest, _, _) = profile_interval(prof.clone(), &[], dof, cfg.interval_delta_chi2);
        let pc = Params { mu: mu_of(mbest), ..pb }.with(cand, mbest);
        results.push(score(cand, pc, prof, Vec::new(), mu_at)?);
    }
    results.sort_by(|a, b| a.0.fitted_loss.total_cmp(&b.0.fitted_loss));
    // 3b. Joint refinement of the best `refine2d_top` candidates: Nelder–Mead in (ln magnitude, μ,
    // ln stiffness scale) from the profile's best point (Hertz: without the stiffness). The
    // profile's μ at a magnitude is a parabola through a few μ factors, which can sit well off the
    // joint optimum where the loss is not a parabola in μ (a full proof's end friction 0.2 at
    // μ 0.317, loss 149, where the truth 0.179 at μ 0.382 fits within the noise), and the base
    // calibration's stiffness may have absorbed part of the effect. Each evaluated point bounds the
    // profile at its magnitude from above, so the points join the interval as bounds (inside where
    // below its threshold; see `profile_interval`).
    for k in 0..cfg.refine2d_top.min(results.len()) {
        let (r, p, cand) = (&results[k].0, results[k].1, results[k].2);
        let grid = cand.default_grid();
        let (g0, g1) = (grid[0], grid[grid.len() - 1]);
        let with_s = cfg.stiffness_evals > 0 && cand != Candidate::HertzContact;
        let at = |x: &[f64]| {
            let mut q =
                Params { mu: x[1].clamp(cfg.mu_range[0], cfg.mu_range[1]), ..p }.with(cand, x[0].exp().clamp(g0, g1));
            if with_s {
                q.stiffness_scale = x[2].clamp(-STIFFNESS_LN_RANGE, STIFFNESS_LN_RANGE).exp();
            }
            q
        };
        let (x0, step) = if with_s {
            (vec![r.value.ln(), p.mu, p.stiffness_scale.ln()], vec![0.35, 0.1 * p.mu, 0.15])
        } else {
            (vec![r.value.ln(), p.mu], vec![0.35, 0.1 * p.mu])
        };
        let evals = nelder_mead(&x0, &step, cfg.refine2d_evals, |x| Ok(loss_cases(&fit_idx, at(x))?.0))?;
        let Some((xb, lb)) = evals.iter().min_by(|a, b| a.1.total_cmp(&b.1)).map(|e| (e.0.clone(), e.1)) else {
            continue;
        };
        if lb < r.fitted_loss {
            let pc = at(&xb);
            let mb = cand.magnitude(&pc);
            let prof = results[k].5.clone();
            let mut bounds = results[k].6.clone();
            bounds.extend(evals.iter().map(|(x, l)| (cand.magnitude(&at(x)), *l)));
            // the μ that goes with a magnitude near the refined point: the profile's, shifted by
            // what the refinement moved it at the best magnitude
            let shift = pc.mu - interp(&results[k].4, mb.ln());
            let mu_at: Vec<(f64, f64)> = results[k].4.iter().map(|&(x, m)| (x, m + shift)).collect();
            results[k] = score(cand, pc, prof, bounds, mu_at)?;
            results[k].0.refined_2d = true;
        }
    }
    results.sort_by(|a, b| a.0.fitted_loss.total_cmp(&b.0.fitted_loss));
    // Candidates the data cannot tell apart from the best: the difference of their total losses
    // (fitted + held out) is within 2 SE of the noise, SE = 2·sqrt(Σ (z_best − z_other)²).
    if let Some(((best, _, cb, zb, _, _, _), rest)) = results.split_first_mut() {
        let lb: f64 = zb.iter().map(loss_of).sum();
        for (r, _, c, z, _, _, _) in rest.iter() {
            let lo: f64 = z.iter().map(loss_of).sum();
            let se = 2.0
                * zb.iter()
                    .zip(z)
                    .flat_map(|(a, b)| a.iter().zip(b).filter(|(x, y)| x.is_finite() && y.is_finite()))
                    .map(|(x, y)| (x - y).powi(2))
                    .sum::<f64>()
                    .sqrt();
            if lo - lb < 2.0 * se {
                best.indistinguishable_from.push(Indistinguishable {
                    name: r.name.clone(),
                    loss_difference: lo - lb,
                    se,
                    separating_test: cb.separating_test(*c).into(),
                });
            }
        }
    }
    type Ranked = (CandidateResult, Params, Candidate, Vec<(f64, f64)>);
    let mut results: Vec<Ranked> = results.into_iter().map(|(r, p, c, _, m, _, _)| (r, p, c, m)).collect();
    let mut missing = "none".to_string();
    let mut pfinal = pb;
    let (kn0, ks0) = (cfg.scenario.model.material.contact.kn(), cfg.scenario.model.material.contact.ks());
    let stiffness_params = |sc: f64, iv: [f64; 2]| {
        vec![
            FittedParameter {
                name: "kn".into(),
                value: kn0 * sc,
                interval: [kn0 * iv[0], kn0 * iv[1]],
                unit: "N/m".into(),
            },
            FittedParameter {
                name: "ks".into(),
                value: ks0 * sc,
                interval: [ks0 * iv[0], ks0 * iv[1]],
                unit: "N/m".into(),
            },
        ]
    };
    let nan2 = [f64::NAN, f64::NAN];
    let mut fitted = vec![FittedParameter { name: "mu".into(), value: mu_b, interval: mu_int, unit: "-".into() }];
    if let Some((sc, iv)) = stiffness_fit {
        fitted.extend(stiffness_params(sc, iv));
    }
    let base_fitted = fitted.clone();
    let base_shift = base_fitted
        .iter()
        .map(|f| {
            let scenario = match f.name.as_str() {
                "kn" => kn0,
                "ks" => ks0,
                _ => mu0,
            };
            ParameterShift {
                name: f.name.clone(),
                scenario,
                calibrated: f.value,
                shift: f.value - scenario,
                relative: (f.value - scenario) / scenario,
                interval: f.interval,
                scenario_within: f.interval[0] <= scenario && scenario <= f.interval[1],
                unit: f.unit.clone(),
            }
        })
        .collect();
    if let Some((r, p, cand, mu_at)) = results.first_mut() {
        if r.passes_acceptance() {
            // Realisation error of the fit: refit the magnitude on `interval_seeds` other packing
            // seeds (μ from this fit's profile at each magnitude) over the best magnitude, its grid
            // neighbours and the log-midpoints between them; the spread of those fits widens the
            // interval (see `realisation_interval`).
            if cfg.interval_seeds > 0 {
                ctl.report(2.9 / total_steps, "interval: refit on other packing seeds");
                let grid = cand.default_grid();
                let mb = r.value;
                let below = grid.iter().cloned().filter(|&g| g < mb * (1.0 - 1e-9)).fold(f64::NAN, f64::max);
                let above = grid.iter().cloned().filter(|&g| g > mb * (1.0 + 1e-9)).fold(f64::NAN, f64::min);
                let mut mags = vec![mb];
                for g in [below, above] {
                    if g.is_finite() {
                        mags.push(g);
                        mags.push((g * mb).sqrt());
                    }
                }
                mags.sort_by(|a, b| a.total_cmp(b));
                let pts: Vec<Params> =
                    mags.iter().map(|&m| Params { mu: interp(mu_at, m.ln()), ..*p }.with(*cand, m)).collect();
                let mut estimates = Vec::new();
                for k in 1..=cfg.interval_seeds as u64 {
                    let seed = cfg.seed + 1000 * k;
                    let jobs: Vec<(usize, Params, u64)> =
                        pts.iter().flat_map(|&q| fit_idx.iter().map(move |&c| (c, q, seed))).collect();
                    let out = eng.batch(&jobs)?;
                    let nf = fit_idx.len();
                    let prof: Vec<(f64, f64)> = (0..pts.len())
                        .map(|i| {
                            let l: f64 = (0..nf)
                                .map(|j| {
                                    let f = eng.feat(fit_idx[j], &out[i * nf + j]);
                                    loss_of(&z_vec(&f, &rec[fit_idx[j]].0, &sd[fit_idx[j]]))
                                })
                                .sum();
                            (mags[i].ln(), l)
                        })
                        .collect();
                    estimates.push(parabola_min(&prof).0.exp());
                }
                r.interval = realisation_interval(mb, r.interval_profile, &estimates);
                r.interval_seed_estimates = estimates;
            }
            r.accepted = true;
            missing = r.name.clone();
            pfinal = *p;
            fitted = vec![FittedParameter { name: "mu".into(), value: p.mu, interval: nan2, unit: "-".into() }];
            if stiffness_fit.is_some() {
                fitted.extend(stiffness_params(p.stiffness_scale, nan2));
            }
            fitted.push(FittedParameter {
                name: r.parameter.clone(),
                value: r.value,
                interval: r.interval,
                unit: r.unit.clone(),
            });
        }
    }
    let cands: Vec<CandidateResult> = results.iter().map(|r| r.0.clone()).collect();
    let also_consistent_with = also_consistent(&cands);
    // 4. Rate check.
    ctl.report(3.0 / total_steps, "rate check");
    let mut rate = None;
    if cfg.rate_check {
        let jobs: Vec<(usize, Params, u64)> =
            (0..n).map(|c| (c, Params { speed_factor: 0.5, ..pb }, cfg.seed)).collect();
        let slow = eng.batch(&jobs)?;
        let fv = |c: usize, x: &SimCurve| eng.feat(c, x);
        let f_base: Vec<[f64; NF]> = base_curves.iter().enumerate().map(|(c, x)| fv(c, x).values).collect();
        let f_slow: Vec<[f64; NF]> = slow.iter().enumerate().map(|(c, x)| fv(c, x).values).collect();
        let floor: [f64; NF] =
            std::array::from_fn(|j| if FEATURE_UNITS[j] == "mm" { 0.01 } else { 0.3 } / 12f64.sqrt());
        let (sd_real, nu) = crate::rate::pooled_realisation_sd(&real_mean, &real_var, ns as usize, &floor);
        let zb_ho = z_vec(&fv(holdout, &base_curves[holdout]), &rec[holdout].0, &sd[holdout]);
        let zs_ho = z_vec(&fv(holdout, &slow[holdout]), &rec[holdout].0, &sd[holdout]);
        rate = Some(crate::rate::rate_verdict(&f_base, &f_slow, &sd_real, nu, &zb_ho, &zs_ho));
    }
    // `rate` only where no candidate is accepted and the slower run both changes the simulation
    // beyond its realisation scatter and moves it toward the recording (see `crate::rate`)
    if missing == "none" && rate.map(|r| r.sensitive).unwrap_or(false) {
        missing = "rate".into();
    }
    // 5. Final residuals.
    let (_, zf_all, final_curves) =
        if pfinal == pb { (0.0, zb_all.clone(), base_curves.clone()) } else { loss_cases(&all, pfinal)? };
    let residuals = |zs: &[[f64; NF]]| -> Vec<RegionResidual> {
        let mut out = Vec::new();
        for c in 0..n {
            for j in 0..NF {
                let r = rec[c].0.values[j];
                let z = zs[c][j];
                let diff = z * sd[c][j];
                out.push(RegionResidual {
                    curve: cases[c].recording.name.clone(),
                    normal_stress_kpa: cases[c].recording.normal_stress_kpa,
                    fitted: c != holdout,
                    region: FEATURE_NAMES[j].into(),
                    unit: FEATURE_UNITS[j].into(),
                    recording: r,
                    simulation: r + diff,
                    difference: diff,
                    sd: sd[c][j],
                    z,
                });
            }
        }
        out
    };
    let residuals_before = residuals(&zb_all);
    let residuals_after = residuals(&zf_all);
    let mut mismatch = Vec::new();
    for j in 0..NF {
        let rows: Vec<(f64, f64, f64)> = (0..n)
            .map(|c| (cases[c].recording.normal_stress_kpa, zb_all[c][j] * sd[c][j], zb_all[c][j]))
            .filter(|r| r.2.is_finite())
            .collect();
        if rows.iter().any(|r| r.2.abs() > 2.0) {
            let (a, b) =
                (rows.first().map(|r| r.1.abs()).unwrap_or(0.0), rows.last().map(|r| r.1.abs()).unwrap_or(0.0));
            let trend = if b > 2.0 * a {
                "grows with normal stress"
            } else if a > 2.0 * b {
                "shrinks with normal stress"
            } else {
                "roughly constant"
            };
            mismatch.push(Mismatch {
                region: FEATURE_NAMES[j].into(),
                unit: FEATURE_UNITS[j].into(),
                by_normal_stress: rows,
                trend: trend.into(),
            });
        }
    }
    // 6. Rig notes: an intercept shared by the base simulation of the same rig is the rig's.
    let sig: Vec<f64> = cases.iter().map(|c| c.recording.normal_stress_kpa).collect();
    let peaks_rec: Vec<f64> = rec.iter().map(|r| r.0.values[1]).collect();
    let peaks_sim: Vec<f64> = base_curves.iter().enumerate().map(|(c, x)| eng.feat(c, x).values[1]).collect();
    let c_rec = rodbox_theory::linear_fit(&sig, &peaks_rec).map(|f| f.intercept).unwrap_or(f64::NAN);
    let c_sim = rodbox_theory::linear_fit(&sig, &peaks_sim).map(|f| f.intercept).unwrap_or(f64::NAN);
    let mut rig_notes = Vec::new();
    let mean_peak = peaks_rec.iter().sum::<f64>() / n as f64;
    if c_rec > 0.05 * mean_peak && c_sim > 0.3 * c_rec {
        rig_notes.push(format!(
            "the peaks' Mohr-Coulomb intercept of the recording, {c_rec:.1} kPa, appears in the base simulation of the \
             same rig too ({c_sim:.1} kPa, no particle cohesion): that share is the rig's (e.g. wedging of rods at the \
             split edges), not the particles'; only the excess {:.1} kPa could be cohesion",
            c_rec - c_sim
        ));
    }
    let n_failed = eng.failed.load(Ordering::Relaxed);
    if n_failed > 0 {
        rig_notes.push(format!(
            "{n_failed} simulation(s) stopped (a rod left the box or the state went non-finite); each counts as an \
             infinitely bad fit of its parameters (a magnitude the rig cannot carry), not as an error"
        ));
    }
    let pu_bad = zf_all.iter().filter(|z| z[2].abs() > 3.0).count();
    if pu_bad * 2 >= n {
        rig_notes.push(format!(
            "the peak displacement misses by more than 3 sd on {pu_bad} of {n} curves in the final model: where the peak \
             occurs is set by the rig (gap between the halves, shape of the split edges, platen freedom) more than by \
             contact physics; check the rig description against the recording's"
        ));
    }
    // every candidate on the list is modelled; those left out of `cfg.candidates` are listed
    let not_modelled = Candidate::all()
        .into_iter()
        .filter(|c| !cfg.candidates.contains(c))
        .map(|c| NotModelled { name: c.name().into(), reason: "not in this run's candidate list: not tested".into() })
        .collect();
    let errors = Errors {
        fitted_before: lb_fit,
        fitted_after: fit_idx.iter().map(|&c| loss_of(&zf_all[c])).sum(),
        heldout_before: lb_ho,
        heldout_after: loss_of(&zf_all[holdout]),
        n_fitted: nfit,
        n_heldout: nho,
    };
    let curves = (0..n)
        .map(|c| CurveSet {
            name: cases[c].recording.name.clone(),
            normal_stress_kpa: cases[c].recording.normal_stress_kpa,
            recording: rec[c].2.clone(),
            base: base_curves[c].clone(),
            improved: final_curves[c].clone(),
        })
        .collect();
    ctl.report(1.0, "done");
    Ok(Diagnosis {
        recordings: cases.iter().map(|c| c.recording.name.clone()).collect(),
        normal_stresses_kpa: sig,
        heldout: vec![cases[holdout].recording.name.clone()],
        base_mu: FittedParameter { name: "mu".into(), value: mu_b, interval: mu_int, unit: "-".into() },
        base_fitted,
        base_shift,
        mismatch,
        residuals_before,
        residuals_after,
        candidates: results.into_iter().map(|r| r.0).collect(),
        not_modelled,
        rate,
        intercept_kpa: [c_rec, c_sim],
        rig_notes,
        missing_physics: missing,
        also_consistent_with,
        fitted,
        errors,
        simulations: eng.count.load(Ordering::Relaxed),
        failed_simulations: n_failed,
        wall_s: t0.elapsed().as_secs_f64(),
        curves,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A simulation that stopped (lost rod) is an infinitely bad fit, not a perfect one: its loss is
    /// +∞ (aborting would lose the whole diagnosis; dropping the non-finite z would have scored
    /// it 0), and the μ parabola ignores it.
    #[test]
    fn a_failed_simulation_is_an_infinitely_bad_fit() {
        let rec = Features { values: [1.0; NF] };
        let sd = [0.5; NF];
        let failed = SimCurve { failed: true, ..SimCurve::default() };
        let z = z_vec(&feat(&failed), &rec, &sd);
        assert_eq!(loss_of(&z), f64::INFINITY);
        // a feature the curve does not have (NaN) is still left out
        let mut ok = Features { values: [1.5; NF] };
        ok.values[5] = f64::NAN;
        assert!((loss_of(&z_vec(&ok, &rec, &sd)) - (NF - 1) as f64).abs() < 1e-12);
        let f = |x: f64| 4.0 + 300.0 * (x - 0.41).powi(2);
        let (x, y) = parabola_min(&[(0.3, f(0.3)), (0.38, f(0.38)), (0.46, f(0.46)), (0.55, f64::INFINITY)]);
        assert!((x - 0.41).abs() < 1e-9 && (y - 4.0).abs() < 1e-9, "{x} {y}");
    }
}
