//! Shared pieces of the scenario drivers: progress and cancel, curves with units, quasi-static
//! bookkeeping, errors.

use rodbox_core::{check_positive, Disk, InputError, Real};
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Errors of a scenario run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ScenarioError {
    /// Bad input.
    #[error(transparent)]
    Input(#[from] InputError),
    /// The engine stopped.
    #[error(transparent)]
    Sim(#[from] rodbox_sim::SimError),
    /// Packing generation failed.
    #[error(transparent)]
    Packing(#[from] rodbox_packing::PackingError),
    /// Theory could not be evaluated.
    #[error("theory: {0}")]
    Theory(String),
}

/// A progress callback: (fraction done 0..1, phase name).
pub type ProgressFn = Arc<dyn Fn(Real, &str) + Send + Sync>;

/// A state observer: (the world, phase name, sample index in the phase, samples in the phase).
/// Drivers call it at every recorded sample (and once at the end of settling); the caller decides
/// what to keep (e.g. the CLI writes a few VTK snapshots per phase). Drivers never write files.
pub type ObserveFn = Arc<dyn Fn(&rodbox_sim::Simulation, &str, usize, usize) + Send + Sync>;

/// Progress reporting, cancellation and the observer hook of one run, shared with the caller (CLI,
/// study runner). Not to be confused with [`rodbox_walls::Control`], how a wall moves.
#[derive(Clone, Default)]
pub struct RunControl {
    /// Set to true to stop the run early; the driver then returns its partial result.
    pub cancel: Arc<AtomicBool>,
    /// Called with (fraction done 0..1, phase name).
    pub progress: Option<ProgressFn>,
    /// Called with the world at each recorded sample, if set.
    pub observer: Option<ObserveFn>,
}

impl std::fmt::Debug for RunControl {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunControl").field("cancelled", &self.cancelled()).finish()
    }
}

impl RunControl {
    /// True once cancellation was requested.
    pub fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }
    /// Shows the world to the observer, if any: sample `k` of `n` of `phase`.
    pub fn observe(&self, w: &rodbox_sim::Simulation, phase: &str, k: usize, n: usize) {
        if let Some(o) = &self.observer {
            o(w, phase, k, n);
        }
    }
    /// Reports progress.
    pub fn report(&self, frac: Real, phase: &str) {
        if let Some(p) = &self.progress {
            p(frac.clamp(0.0, 1.0), phase);
        }
    }
}

/// A table of samples with unit-tagged column names (e.g. `shear_displacement_mm`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Curve {
    /// Name of the curve (e.g. `sigma_27.24kPa`).
    pub name: String,
    /// Column names with units.
    pub columns: Vec<String>,
    /// Rows.
    pub rows: Vec<Vec<Real>>,
}

impl Curve {
    /// An empty curve with the given columns.
    pub fn new(name: impl Into<String>, columns: &[&str]) -> Self {
        Self { name: name.into(), columns: columns.iter().map(|s| s.to_string()).collect(), rows: Vec::new() }
    }
    /// Appends a row (must have one value per column).
    pub fn push(&mut self, row: Vec<Real>) {
        debug_assert_eq!(row.len(), self.columns.len());
        self.rows.push(row);
    }
    /// One column by name.
    pub fn column(&self, name: &str) -> Option<Vec<Real>> {
        let k = self.columns.iter().position(|c| c == name)?;
        Some(self.rows.iter().map(|r| r[k]).collect())
    }
    /// CSV text with the header.
    pub fn to_csv(&self) -> String {
        let mut s = self.columns.join(",");
        s.push('\n');
        for r in &self.rows {
            let line: Vec<String> = r.iter().map(|v| format!("{v:.6e}")).collect();
            s.push_str(&line.join(","));
            s.push('\n');
        }
        s
    }
}

/// Quasi-static bookkeeping of one loading phase.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct QuasiStatic {
    /// Inertial number `I = γ̇·d/sqrt(p/ρ)` of the loading.
    pub inertial_number: Real,
    /// The limit above which the run is flagged.
    pub limit: Real,
    /// True when `inertial_number > limit`: the result may depend on the loading rate.
    pub flagged: bool,
}

impl QuasiStatic {
    /// Limit used by rodbox (1e-3).
    pub const LIMIT: Real = 1e-3;
    /// Computes I and the flag.
    pub fn new(shear_rate: Real, d: Real, pressure: Real, density: Real) -> Self {
        let i = rodbox_theory::inertial_number(shear_rate, d, pressure.max(1e-12), density);
        Self { inertial_number: i, limit: Self::LIMIT, flagged: i.is_nan() || i > Self::LIMIT }
    }
}

/// Mean of a slice (NaN when empty).
pub fn mean(v: &[Real]) -> Real {
    if v.is_empty() {
        Real::NAN
    } else {
        v.iter().sum::<Real>() / v.len() as Real
    }
}

/// Refuses an empty, oversized or non-finite list of given disks (radius > 0, finite position),
/// naming `field[k]`.
/// A count (rods per side, layers) inside `[lo, hi]`, naming the field otherwise.
pub(crate) fn count_in(field: &str, v: usize, lo: usize, hi: usize) -> Result<(), InputError> {
    if v < lo || v > hi {
        return Err(InputError::OutOfRange { field: field.into(), value: v as Real, allowed: format!("[{lo}, {hi}]") });
    }
    Ok(())
}

pub(crate) fn check_disks(field: &str, d: &[Disk]) -> Result<(), ScenarioError> {
    if d.is_empty() {
        return Err(InputError::Invalid { field: field.into(), message: "no disks".into() }.into());
    }
    crate::limits::check_rods(&[(field, d.len())])?;
    for (k, disk) in d.iter().enumerate() {
        check_positive(&format!("{field}[{k}].radius"), disk.radius, "m")?;
        if !disk.pos.is_finite() {
            return Err(
                InputError::Invalid { field: format!("{field}[{k}].pos"), message: "must be finite".into() }.into()
            );
        }
    }
    Ok(())
}
