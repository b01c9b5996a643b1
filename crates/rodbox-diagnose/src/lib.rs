//! # rodbox-diagnose
//!
//! Where does a simulation of a direct shear test differ from a recording of the same test, which
//! physical effect is missing from the model, and does adding it make the model better on data it
//! was not fitted to?
//!
//! ## Method
//! 1. **Read** the recordings ([`recording`]): CSV with unit-tagged headers (m/mm, Pa/kPa),
//!    overrides `quantity=HEADER`, normal stress given or from the file name `sigma_<Pa>.csv`.
//! 2. **Features** per curve ([`features`](mod@features)): initial slope, peak and its displacement (the first u
//!    within 1 % of the peak), post-peak softening, residual, largest and late dilation (means over the
//!    last third), early slope (the first 0.05 mm), computed on the recording and on the simulated curve
//!    as the recording's instrument would have recorded it ([`Instrument`]: its abscissae, averaging
//!    windows and quantum). Each is compared through a standardised
//!    residual `z = (sim − rec) / sd`, `sd² = sd_sim² + sd_rec² + (tol·scale)² + q²/12`: `sd_sim` from
//!    `scatter_seeds` simulations on packings jittered by `jitter_d` rod diameters (the failure of a
//!    crystal is chaotic), `sd_rec` from the recording's own scatter about its running mean, a
//!    model-form tolerance `tol` (2 % of the feature's mean magnitude) and the quantisation `q`.
//! 3. **Base calibration**: μ by golden-section search on `mu_range`, loss = Σ z² over the fitted
//!    curves; one normal stress (default the second highest) is held out. The interval is the range
//!    of evaluated μ where the loss is below min + Δ·max(1, χ²_min/dof), and the diagnosis reports
//!    how far the calibration moved μ (and kn, ks) from the scenario's values
//!    ([`diagnose::ParameterShift`]).
//! 4. **Candidates** the engine models ([`Candidate`]): cohesion (constant pull-off f0), rolling
//!    resistance (μ_r), wall friction, end friction of the rods on the side plates (μ_end·λ, the
//!    plate pressure λ·σ_n so the friction is proportional to the normal stress), Hertz-type
//!    contact (reference force F_ref at which the Hertz law has the scenario's kn, Mindlin
//!    tangential scaling) and size dispersion (δ: diameters `d·(1 − δu)`); each fitted on a grid of
//!    plausible magnitudes × factors on μ (μ refitted jointly: a parabola through the losses at the
//!    factors gives μ at each magnitude, and a magnitude whose best μ sits at an edge of the
//!    evaluated μ gets that side extended, since the base μ has absorbed part of the missing
//!    effect), the best magnitude refined by
//!    golden section in log space. The interval is where the profile loss is below
//!    `min + 4·max(1, χ²_min/dof)` (Δχ² = 4, 2 sd, scaled by the reduced chi-square), never narrower than
//!    the search's resolution (log-midpoints to the neighbours). Candidates are ranked by the
//!    fitted loss; the best is accepted only if the **held-out** loss improves by more than two
//!    standard errors **and** BIC (χ² + k ln n) improves (ΔL = Σ z²_base − z²_cand over the
//!    held-out regions; SE = 2·sqrt(Σ (z_base − z_cand)²), the change of ΔL under a 1-sd change of
//!    the data); otherwise `missing_physics = "none"`. Candidates whose total loss is within 2 SE of
//!    the best's are reported as indistinguishable, with the test that would separate them. The
//!    loading rate is diagnosed by rerunning the base model at half speed (not fitted): `rate` is
//!    named only when nothing else is accepted, the whole feature vector changes beyond the
//!    realisation scatter (a multiple-comparison-aware test) and the slower run improves the
//!    held-out loss by > 2 SE ([`rate`]). The accepted magnitude's interval also carries the
//!    realisation error, from refits on other packing seeds
//!    ([`diagnose::realisation_interval`]).
//! 5. **Rig**: an intercept of the peaks' Mohr-Coulomb line that the base simulation of the same rig
//!    also shows is attributed to the rig (e.g. wedging at the split edges), not to cohesion; a
//!    peak position that stays wrong is reported as a likely rig-description mismatch.
//! 6. **Report** ([`Diagnosis`]): JSON, Markdown, SVG overlays of recording, base and final model.
//!
//! The crate reads and writes no files: it takes the recordings' text (and parsed packings) and
//! returns the diagnosis with its report files ([`Diagnosis::report`],
//! [`WallDiagnosis::report`]); the `rodbox` binary reads the inputs and writes the outputs, as it
//! does for scenarios.
//!
//! **Retaining wall** ([`wall_diagnose`], [`wall_fit`]): each wall recording ([`wall_recording`])
//! is compared region by region (K0, mobilisation displacement, active plateau or passive peak,
//! residual) with the base model's packing realisations through the same standardised residuals,
//! with rig notes; given recordings on both branches, candidates are fitted to one and validated
//! on the other with the same acceptance rule (with one branch only, `missing_physics =
//! "not_diagnosed"`).
//!
//! [`prove::prove`] checks the whole chain on synthetic recordings with a concealed effect.
//!
//! ## Modules, by stage
//! Lower modules never use higher ones (no module cycles):
//! * readers: [`recording`], [`wall_recording`]; [`mod@features`] of a curve and their noise;
//! * [`candidate`]: the candidate physics as data (one row per candidate) and [`Params`];
//! * [`optimise`]: golden section, Nelder–Mead, the μ parabola, profile and realisation intervals;
//! * [`accept`]: the result types shared by both diagnoses and the held-out rule (BIC, SE);
//! * the direct shear stages (private): `config`, `evaluate` (memoised runs, losses),
//!   `calibrate` (scatter, base μ), `fit` (each candidate), then [`rate`] and [`diagnose()`], which
//!   runs them in order;
//! * the wall test: `wall_model` (its settings and runs), [`wall_fit`], [`wall_diagnose`];
//! * proofs: [`mod@prove`], [`foreign`].

pub mod accept;
mod calibrate;
pub mod candidate;
mod config;
pub mod diagnose;
mod error;
mod evaluate;
pub mod features;
mod fit;
pub mod foreign;
pub mod foreign_wall;
pub mod model_form;
pub mod optimise;
pub mod prove;
pub mod rate;
pub mod recording;
mod report;
pub mod wall_diagnose;
pub mod wall_fit;
mod wall_model;
pub mod wall_recording;

pub use candidate::{Candidate, Params};
pub use config::{CaseInput, DiagnoseConfig};
pub use diagnose::{diagnose, Diagnosis};
pub use error::DiagnoseError;
pub use features::{feature_sd, features, quantum, Features, Instrument, FEATURE_NAMES, FEATURE_UNITS, NF};
pub use foreign::{lammps_rig, prove_foreign, ForeignConfig, ForeignEffect};
pub use foreign_wall::{prove_foreign_wall, WallForeignConfig};
pub use prove::{prove, Hidden, ProveConfig, ProveReport};
pub use recording::{normal_stress_from_name, parse_recording, Recording, RecordingError};
pub use wall_diagnose::{
    diagnose_wall, infer_branch, scenario_norm, WallBranch, WallDiagnoseConfig, WallDiagnosis, WallHoldout,
    WallMismatch, WallRegionRow,
};
pub use wall_recording::{parse_wall_recording, wall_features, WallFeatures, WallNorm, WallRecording};
