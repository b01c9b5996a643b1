//! The settings and inputs of the direct shear diagnosis.
//!
//! Kept below the stages (calibration, fits, acceptance) that read them, so that each stage can
//! take the configuration without depending on the module that runs them in order.

use crate::candidate::Candidate;
use crate::features::NF;
#[cfg(doc)]
use crate::features::{Instrument, FEATURE_NAMES};
#[cfg(doc)]
use crate::model_form::MODEL_FORM;
#[cfg(doc)]
use crate::optimise::realisation_interval;
use crate::recording::Recording;
use rodbox_core::Disk;
use rodbox_scenarios::direct_shear::DirectShearSpec;
use serde::{Deserialize, Serialize};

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
