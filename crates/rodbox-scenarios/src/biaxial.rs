//! The biaxial compression test: an element test of the backfill material.
//!
//! ## Why
//! The retaining-wall test ([`crate::wall`]) measures K_a ≈ 0.65–0.67 and K_p ≈ 1.2–1.4 for the
//! paper's random backfill, i.e. a mobilised friction angle of only ≈ 12° (Rankine), where the
//! paper reports values near Coulomb with φ = 45.9°. Either the material is that weak (2D assemblies
//! of frictional disks without rolling resistance have a low macroscopic friction) or the wall test
//! measures it wrongly. This test measures the material's friction angle directly, with the same
//! rods, packing generator, contact law and damping conventions as the wall test.
//!
//! ## The rig
//! * **Specimen**: `columns × layers` rods of diameter `d` made by the wall test's own packing
//!   generator ([`wall::build_disks`], the same [`BackfillPacking`] options; default random at
//!   20.7 % porosity, seed 0). A gravity deposition is refused: the specimen is weightless by
//!   default (`model.gravity = [0, 0]`; [`SimSpec`]'s own default is (0, −9.81), so a scenario
//!   file that writes a `model` object should give `gravity` explicitly).
//! * **Walls**: four rigid frictionless walls at the bounding box of the packing, each extended by
//!   the specimen's size beyond the corners so that no rod escapes while the walls move (up to the
//!   largest allowed axial strain, 0.5). The stresses are wall force / (current specimen side ×
//!   rod length t), the specimen side being the distance between the opposite walls (not the
//!   longer wall segment).
//! * **Stress control**: a stress-controlled wall is a free rigid platen that translates along
//!   its normal only ([`rodbox_walls::Control::Platen`], no rotation), pushed into the specimen by
//!   the constant force σ3 × (current specimen side) × t (updated every record interval), with the
//!   mass of the rods along that side by default. PFC's stress servo
//!   ([`rodbox_walls::Control::StressServo`], gain `α·A/(kn·N_c·Δt)`) was tried first and does
//!   not work at these stresses: at 1.25 kPa a contact overlaps by only ~5e-8 m, about what a wall
//!   moving at a few mm/s travels in one step, so the servo rings (16 × 16 rods, α = 0.5, speed cap
//!   0.05 m/s: wall stresses 2.2–3.9 kPa and unbalanced-force ratio 0.3 after 1 s of
//!   consolidation; α = 0.05 with a 5 mm/s cap: still 3 % off after 0.5 s, and a cap that low
//!   cannot follow the side walls' motion while shearing). A platen needs no gain: its force is
//!   the target and Newton's law does the rest.
//! * **Consolidation**: all four walls stress-controlled at σ3, with local damping
//!   `model.local_damping` (0.7), until every wall stress (mean over a record interval of 500
//!   steps) is within `consolidation_tolerance` (1 %) of σ3 and the unbalanced-force ratio is below
//!   `consolidation_unbalanced_ratio` (2e-3, the wall test's settling target).
//! * **Shear**: the bottom wall is fixed, the top wall moves down at constant speed
//!   (`axial_strain_rate × H0`, or `axial_speed_m_per_s`), the side walls keep σ3, to the axial
//!   strain `max_axial_strain`; local damping `loading_local_damping` (0, as the wall test's
//!   branches) and contact dashpots of critical ratio `contact_damping_ratio` (0.2) where the model
//!   has none — the wall test's conventions.
//!
//! ## Measurements (one [`Curve`], `shear`)
//! Columns: `axial_strain` (ε1 = (H0 − H)/H0, compression positive), `sigma1_kpa` (top wall),
//! `sigma1_bottom_kpa` (bottom wall: equal to the top in quasi-static equilibrium),
//! `sigma3_kpa` (mean of the side walls), `stress_ratio` σ1/σ3, `phi_mob_deg` =
//! asin((σ1 − σ3)/(σ1 + σ3)), `volumetric_strain` (ε_v = 1 − W·H/(W0·H0), compression positive,
//! so dilation is negative), `lateral_strain` (ε3 = (W0 − W)/W0) and `porosity` (of the rectangle
//! between the walls). Forces are means over every step of the record interval, positions those at
//! its end. The first row is the consolidated state.
//!
//! Headline numbers: φ_peak (largest value of φ_mob smoothed over ±`samples/50` records) and the
//! axial strain there, φ_residual (mean φ_mob over the last quarter of the records), the
//! dilatancy angle at the peak, `sin ψ = −(dε_v/dε1)/(2 − dε_v/dε1)` with the slope fitted over
//! ±`samples/20` records around the peak, and the Rankine K_a = (1 − sin φ)/(1 + sin φ),
//! K_p = 1/K_a and Jaky K0 = 1 − sin φ_peak those angles imply.
//!
//! The inertial number uses the axial strain rate, the rod diameter and the confining stress σ3
//! (the smallest stress of the test, so the largest I).

use crate::common::{count_in, mean, Curve, QuasiStatic, RunControl, ScenarioError};
use crate::scenario::Scenario;
use crate::wall::{self, BackfillPacking, WallTestSpec};
use rand::SeedableRng;
use rand_pcg::Pcg64;
use rodbox_contact::DampingSpec;
use rodbox_core::{check_positive, check_range, InputError, Real, Vec2};
use rodbox_sim::{Rect, SimSpec, Simulation};
use rodbox_walls::{Control as WallControl, WallSpec};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// The biaxial test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BiaxialSpec {
    /// Model (material, damping, time step); default Table 1, no gravity, local damping 0.7.
    /// Rolling resistance: `model.material.contact.rolling = {"model": "linear", "mu_r": 0.1}`.
    #[serde(default = "default_model")]
    pub model: SimSpec,
    /// Rod diameter (m), default 0.006.
    #[serde(default = "crate::wall::default_diameter_m")]
    pub diameter: Real,
    /// Rods per layer, default 40.
    #[serde(default = "default_rods_per_side")]
    pub columns: usize,
    /// Layers, default 40.
    #[serde(default = "default_rods_per_side")]
    pub layers: usize,
    /// Initial packing (the wall test's options; default random at 20.7 %, seed 0).
    #[serde(default = "crate::wall::default_packing")]
    pub packing: BackfillPacking,
    /// Confining stress σ3 (Pa), default 1250: the mid-depth vertical stress γH/2 of the wall
    /// test's backfill (γ ≈ 21.0 kN/m³, H ≈ 0.119 m).
    #[serde(default = "default_confining_stress_pa")]
    pub confining_stress_pa: Real,
    /// Axial strain rate of the shear phase (1/s), default 0.05 (I ≈ 4e-4 at 1.25 kPa).
    #[serde(default = "default_axial_strain_rate")]
    pub axial_strain_rate: Real,
    /// Top wall speed (m/s); when given it replaces `axial_strain_rate × H0`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axial_speed_m_per_s: Option<Real>,
    /// The shear phase ends at this axial strain (dimensionless), default 0.15.
    #[serde(default = "default_max_strain")]
    pub max_axial_strain: Real,
    /// Local damping coefficient α of the shear phase (dimensionless, 0..1), default 0 (the wall
    /// test's `loading_local_damping`; consolidation uses `model.local_damping`).
    #[serde(default)]
    pub loading_local_damping: Real,
    /// Critical damping ratio of the contact dashpots (0..1), default 0.2, used when
    /// `model.material.contact.damping` is `none` (as the wall test).
    #[serde(default = "crate::wall::default_contact_damping")]
    pub contact_damping_ratio: Real,
    /// Moves every rod of the initial packing by up to this distance (m) in x and y (default 0);
    /// `certify` uses 1e-6 d to measure a run's own chaotic scatter.
    #[serde(default)]
    pub initial_jitter_m: Real,
    /// Seed of `initial_jitter_m`.
    #[serde(default)]
    pub jitter_seed: u64,
    /// Mass of each stress-controlled wall (kg); default: the mass of the rods along that side
    /// (`layers` rods for a side wall, `columns` for the top and bottom).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub platen_mass_kg: Option<Real>,
    /// Consolidation ends when every wall stress is within this fraction of σ3 (default 0.01)...
    #[serde(default = "default_consolidation_tolerance")]
    pub consolidation_tolerance: Real,
    /// ... and the unbalanced-force ratio is below this (default 2e-3, the wall test's settling).
    #[serde(default = "default_consolidation_unbalanced_ratio")]
    pub consolidation_unbalanced_ratio: Real,
    /// Consolidation time limit (s of simulated time), default 1.
    #[serde(default = "default_consolidation_time")]
    pub consolidation_max_time_s: Real,
    /// Records of the shear phase, default 300.
    #[serde(default = "default_samples")]
    pub samples: usize,
}

/// The default model: Table 1, PFC local damping 0.7, no gravity.
pub fn default_model() -> SimSpec {
    SimSpec { gravity: Vec2::ZERO, ..SimSpec::default() }
}
fn default_rods_per_side() -> usize {
    40
}
fn default_confining_stress_pa() -> Real {
    1250.0
}
fn default_axial_strain_rate() -> Real {
    0.05
}
fn default_max_strain() -> Real {
    0.15
}
fn default_consolidation_tolerance() -> Real {
    0.01
}
fn default_consolidation_unbalanced_ratio() -> Real {
    2e-3
}
fn default_consolidation_time() -> Real {
    1.0
}
fn default_samples() -> usize {
    300
}

impl Default for BiaxialSpec {
    /// The biaxial test of the wall test's backfill, as a scenario file that gives no field.
    fn default() -> Self {
        BiaxialSpec {
            model: default_model(),
            diameter: wall::default_diameter_m(),
            columns: default_rods_per_side(),
            layers: default_rods_per_side(),
            packing: wall::default_packing(),
            confining_stress_pa: default_confining_stress_pa(),
            axial_strain_rate: default_axial_strain_rate(),
            axial_speed_m_per_s: None,
            max_axial_strain: default_max_strain(),
            loading_local_damping: 0.0,
            contact_damping_ratio: wall::default_contact_damping(),
            initial_jitter_m: 0.0,
            jitter_seed: 0,
            platen_mass_kg: None,
            consolidation_tolerance: default_consolidation_tolerance(),
            consolidation_unbalanced_ratio: default_consolidation_unbalanced_ratio(),
            consolidation_max_time_s: default_consolidation_time(),
            samples: default_samples(),
        }
    }
}

impl BiaxialSpec {
    /// Checks every field, naming it on error.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        self.model.validate()?;
        check_positive("diameter", self.diameter, "m")?;
        count_in("columns", self.columns, 3, 100_000)?;
        count_in("layers", self.layers, 3, 100_000)?;
        crate::limits::check_rods(&[("columns", self.columns), ("layers", self.layers)])?;
        check_range("confining_stress_pa", self.confining_stress_pa, 1e-3, 1e9, "Pa")?;
        check_range("axial_strain_rate", self.axial_strain_rate, 1e-9, 100.0, "1/s")?;
        if let Some(v) = self.axial_speed_m_per_s {
            check_range("axial_speed_m_per_s", v, 1e-12, 100.0, "m/s")?;
        }
        check_range("max_axial_strain", self.max_axial_strain, 1e-4, 0.5, "")?;
        check_range("loading_local_damping", self.loading_local_damping, 0.0, 1.0, "")?;
        check_range("contact_damping_ratio", self.contact_damping_ratio, 0.0, 1.0, "")?;
        check_range("initial_jitter_m", self.initial_jitter_m, 0.0, 0.01 * self.diameter, "m")?;
        if let Some(m) = self.platen_mass_kg {
            check_range("platen_mass_kg", m, 1e-9, 1e6, "kg")?;
        }
        check_range("consolidation_tolerance", self.consolidation_tolerance, 1e-4, 0.5, "")?;
        check_range("consolidation_unbalanced_ratio", self.consolidation_unbalanced_ratio, 1e-8, 1.0, "")?;
        check_positive("consolidation_max_time_s", self.consolidation_max_time_s, "s")?;
        crate::limits::check_duration(
            "consolidation_max_time_s",
            "consolidation_max_time_s",
            self.consolidation_max_time_s,
        )?;
        let h = self.layers as Real * self.diameter;
        let (field, what, t) = match self.axial_speed_m_per_s {
            Some(v) => (
                "axial_speed_m_per_s",
                format!(
                    "max_axial_strain × H / axial_speed_m_per_s (H ≈ layers × diameter) = {} × {h:.4} m / {v} m/s",
                    self.max_axial_strain
                ),
                self.max_axial_strain * h / v,
            ),
            None => (
                "axial_strain_rate",
                format!(
                    "max_axial_strain / axial_strain_rate = {} / {} 1/s",
                    self.max_axial_strain, self.axial_strain_rate
                ),
                self.max_axial_strain / self.axial_strain_rate,
            ),
        };
        crate::limits::check_duration(field, &what, t)?;
        count_in("samples", self.samples, 10, 100_000)?;
        self.packing.validate(self.diameter)?;
        match &self.packing {
            BackfillPacking::Deposited { .. } => {
                return Err(InputError::Invalid {
                    field: "packing.type".into(),
                    message: "a gravity deposition is not available in the biaxial test (use random, square, \
                              hexagonal or disks)"
                        .into(),
                }
                .into());
            }
            BackfillPacking::Disks { disks } if disks.len() < 3 => {
                return Err(InputError::Invalid {
                    field: "packing.disks".into(),
                    message: format!("{} disks; the biaxial test needs at least 3", disks.len()),
                }
                .into());
            }
            _ => {}
        }
        Ok(())
    }
}

/// The consolidated state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Consolidation {
    /// True when the stresses and the unbalanced force met their targets before the time limit.
    pub converged: bool,
    /// Simulated time of the consolidation (s).
    pub time_s: Real,
    /// Steps of the consolidation.
    pub steps: u64,
    /// Unbalanced-force ratio at the end.
    pub unbalanced_ratio: Real,
    /// Mean wall stresses over the last record interval (kPa).
    pub sigma_left_kpa: Real,
    /// Right wall (kPa).
    pub sigma_right_kpa: Real,
    /// Bottom wall (kPa).
    pub sigma_bottom_kpa: Real,
    /// Top wall (kPa).
    pub sigma_top_kpa: Real,
    /// Largest |σ_wall/σ3 − 1| of the four walls.
    pub max_stress_error: Real,
    /// Porosity of the rectangle between the walls.
    pub porosity: Real,
    /// Coordination number (contacts per rod, walls included).
    pub coordination_number: Real,
}

/// Result of the biaxial test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BiaxialResult {
    /// The spec with defaults filled in.
    pub spec: BiaxialSpec,
    /// Rods.
    pub particles: usize,
    /// Porosity of the generated packing.
    pub packing_porosity: Real,
    /// Definition of `packing_porosity`.
    pub packing_porosity_definition: String,
    /// Specimen width W0 after consolidation (m).
    pub width_m: Real,
    /// Specimen height H0 after consolidation (m).
    pub height_m: Real,
    /// The consolidated state.
    pub consolidation: Consolidation,
    /// Top wall speed of the shear phase (m/s).
    pub axial_speed_m_per_s: Real,
    /// Axial strain rate of the shear phase (1/s).
    pub axial_strain_rate_per_s: Real,
    /// The shear curve (see the module docs for the columns).
    pub curve: Curve,
    /// Peak mobilised friction angle, smoothed (deg).
    pub phi_peak_deg: Real,
    /// Largest single record of φ_mob (deg).
    pub phi_raw_peak_deg: Real,
    /// Axial strain at the smoothed peak.
    pub axial_strain_at_peak: Real,
    /// Mean φ_mob over the last quarter of the records (deg).
    pub phi_residual_deg: Real,
    /// Peak stress ratio σ1/σ3 (smoothed).
    pub stress_ratio_peak: Real,
    /// Dilatancy angle at the peak (deg), + for dilation.
    pub dilatancy_angle_at_peak_deg: Real,
    /// Volumetric strain at the end (compression positive).
    pub volumetric_strain_end: Real,
    /// Porosity at the end (rectangle between the walls).
    pub porosity_end: Real,
    /// Rankine K_a = (1 − sin φ_peak)/(1 + sin φ_peak) (None when φ_peak is outside (0°, 90°)).
    pub rankine_ka_peak: Option<Real>,
    /// Rankine K_p = 1/K_a for φ_peak.
    pub rankine_kp_peak: Option<Real>,
    /// Rankine K_a for φ_residual.
    pub rankine_ka_residual: Option<Real>,
    /// Rankine K_p for φ_residual.
    pub rankine_kp_residual: Option<Real>,
    /// Jaky K0 = 1 − sin φ_peak.
    pub jaky_k0_peak: Option<Real>,
    /// Inertial number of the shear phase.
    pub quasi_static: QuasiStatic,
    /// Steps of the shear phase.
    pub shear_steps: u64,
    /// Time step (s).
    pub dt_s: Real,
    /// Wall-clock seconds of the shear phase.
    pub shear_wall_s: Real,
    /// Wall-clock seconds of the whole run.
    pub wall_s: Real,
    /// True when the run was cancelled (or stopped by the engine) before the end.
    pub partial: bool,
    /// The engine error that ended the run early, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stopped_by: Option<String>,
    /// Notes on anything a reader must know (flags, fallbacks).
    pub notes: Vec<String>,
}

const LEFT: &str = "left";
const RIGHT: &str = "right";
const BOTTOM: &str = "bottom";
const TOP: &str = "top";

/// Wall indices and segment lengths.
struct Rig {
    left: usize,
    right: usize,
    bottom: usize,
    top: usize,
    /// Mass of a side wall (kg).
    mass_v: Real,
    /// Mass of the top or bottom wall (kg).
    mass_h: Real,
    thickness: Real,
}

impl Rig {
    /// Current specimen width and height (m): distances between opposite walls.
    fn size(&self, w: &Simulation) -> (Real, Real) {
        (
            w.walls[self.right].center.x - w.walls[self.left].center.x,
            w.walls[self.top].center.y - w.walls[self.bottom].center.y,
        )
    }
    /// Compressive force on each wall, `[left, right, bottom, top]` (N).
    fn forces(&self, w: &Simulation) -> [Real; 4] {
        [
            -w.walls[self.left].force.x,
            w.walls[self.right].force.x,
            -w.walls[self.bottom].force.y,
            w.walls[self.top].force.y,
        ]
    }
    /// Stresses `[left, right, bottom, top]` (Pa) from forces `f` and the current size.
    fn stresses(&self, w: &Simulation, f: &[Real; 4]) -> [Real; 4] {
        let (wd, ht) = self.size(w);
        let t = self.thickness;
        [f[0] / (ht * t), f[1] / (ht * t), f[2] / (wd * t), f[3] / (wd * t)]
    }
    /// Stress control of wall `k`: a free rigid platen along its normal, pushed into the
    /// specimen by the constant force `sigma × (current specimen side) × t`.
    fn platen(&self, w: &Simulation, k: usize, sigma: Real) -> WallControl {
        let (wd, ht) = self.size(w);
        let (side, dir, mass) = if k == self.left {
            (ht, Vec2::X, self.mass_v)
        } else if k == self.right {
            (ht, -Vec2::X, self.mass_v)
        } else if k == self.bottom {
            (wd, Vec2::Y, self.mass_h)
        } else {
            (wd, -Vec2::Y, self.mass_h)
        };
        let horizontal = dir.x != 0.0;
        WallControl::Platen {
            mass,
            force: sigma * side * self.thickness * dir,
            free_x: horizontal,
            free_y: !horizontal,
            rotate: false,
        }
    }
}

fn rig_walls(lo: Vec2, hi: Vec2) -> Vec<WallSpec> {
    let size = hi - lo;
    // at the largest allowed axial strain (0.5) a specimen of constant volume is twice as wide:
    // walls extended by the specimen's size keep every rod inside
    let e = size.max_element();
    let (x0, x1, y0, y1) = (lo.x, hi.x, lo.y, hi.y);
    let walls = vec![
        WallSpec::fixed(LEFT, Vec2::new(x0, y0 - e), Vec2::new(x0, y1 + e)),
        WallSpec::fixed(RIGHT, Vec2::new(x1, y0 - e), Vec2::new(x1, y1 + e)),
        WallSpec::fixed(BOTTOM, Vec2::new(x0 - e, y0), Vec2::new(x1 + e, y0)),
        WallSpec::fixed(TOP, Vec2::new(x0 - e, y1), Vec2::new(x1 + e, y1)),
    ];
    walls
}

/// Mobilised friction angle (deg) of principal stresses σ1, σ3.
pub fn phi_mob_deg(s1: Real, s3: Real) -> Real {
    if s1 + s3 > 0.0 {
        ((s1 - s3) / (s1 + s3)).clamp(-1.0, 1.0).asin().to_degrees()
    } else {
        0.0
    }
}

/// Dilatancy angle (deg) of plane strain from the slope `s = dε_v/dε1` (compression positive):
/// `sin ψ = −s/(2 − s)`.
pub fn dilatancy_angle_deg(s: Real) -> Real {
    if (2.0 - s).abs() > 1e-12 {
        (-s / (2.0 - s)).clamp(-1.0, 1.0).asin().to_degrees()
    } else {
        0.0
    }
}

/// Least-squares slope of y on x (0 when x does not vary).
fn slope(x: &[Real], y: &[Real]) -> Real {
    let (mx, my) = (mean(x), mean(y));
    let sxx: Real = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    let sxy: Real = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    if sxx > 0.0 && sxy.is_finite() {
        sxy / sxx
    } else {
        0.0
    }
}

const COLUMNS: [&str; 9] = [
    "axial_strain",
    "sigma1_kpa",
    "sigma1_bottom_kpa",
    "sigma3_kpa",
    "stress_ratio",
    "phi_mob_deg",
    "volumetric_strain",
    "lateral_strain",
    "porosity",
];

/// One record from mean wall forces `f` and the reference size.
fn record(w: &Simulation, rig: &Rig, f: &[Real; 4], w0: Real, h0: Real) -> Vec<Real> {
    let s = rig.stresses(w, f);
    let (wd, ht) = rig.size(w);
    let s1 = s[3];
    let s3 = 0.5 * (s[0] + s[1]);
    let ratio = if s3 > 0.0 { s1 / s3 } else { 0.0 };
    let rect = Rect::new(
        Vec2::new(w.walls[rig.left].center.x, w.walls[rig.bottom].center.y),
        Vec2::new(w.walls[rig.right].center.x, w.walls[rig.top].center.y),
    );
    vec![
        (h0 - ht) / h0,
        s1 / 1e3,
        s[2] / 1e3,
        s3 / 1e3,
        ratio,
        phi_mob_deg(s1, s3),
        1.0 - wd * ht / (w0 * h0),
        (w0 - wd) / w0,
        w.porosity(&rect),
    ]
}

/// Runs `n` steps, returning the mean compressive wall forces.
fn steps_mean(w: &mut Simulation, rig: &Rig, n: u64) -> Result<[Real; 4], rodbox_sim::SimError> {
    let mut acc = [0.0; 4];
    for _ in 0..n {
        w.step()?;
        for (a, f) in acc.iter_mut().zip(rig.forces(w)) {
            *a += f;
        }
    }
    Ok(acc.map(|a| a / n.max(1) as Real))
}

/// How a phase of the run ended: `partial` when cancelled or stopped by the engine
/// (`stopped_by` then names the engine error).
#[derive(Default)]
struct PhaseEnd {
    partial: bool,
    stopped_by: Option<String>,
}

/// The specimen (the wall test's packing generator, jittered if asked) inside its four walls, and
/// the packing's porosity with its definition.
fn build_rig(spec: &BiaxialSpec) -> Result<(Simulation, Rig, Real, String), ScenarioError> {
    let ws = WallTestSpec {
        model: spec.model,
        diameter: spec.diameter,
        columns: spec.columns,
        layers: spec.layers,
        packing: spec.packing.clone(),
        ..WallTestSpec::default()
    };
    let (mut disks, packing_porosity, packing_def) = wall::build_disks(&ws)?;
    if spec.initial_jitter_m > 0.0 {
        let mut rng = Pcg64::seed_from_u64(spec.jitter_seed);
        for d in &mut disks {
            d.pos += wall::uniform_offset(&mut rng, spec.initial_jitter_m);
        }
    }
    let mut lo = Vec2::splat(Real::INFINITY);
    let mut hi = Vec2::splat(Real::NEG_INFINITY);
    for d in &disks {
        lo = lo.min(d.pos - d.radius);
        hi = hi.max(d.pos + d.radius);
    }
    let mut model = spec.model;
    if model.material.contact.damping == DampingSpec::None && spec.contact_damping_ratio > 0.0 {
        let r = spec.contact_damping_ratio;
        model.material.contact.damping = DampingSpec::CriticalRatio { normal: r, tangential: r };
    }
    if matches!(spec.packing, BackfillPacking::Random { .. }) {
        // as the wall test: a generated random packing may carry small overlaps (1-5 % of r)
        model.initial_overlap_tolerance = model.initial_overlap_tolerance.max(0.2);
    }
    let w = Simulation::new(model, &disks, &rig_walls(lo, hi))?;
    let m_rod = w.p.mass.iter().sum::<Real>() / w.len().max(1) as Real;
    let rig = Rig {
        left: w.wall_index(LEFT).expect("left wall"),
        right: w.wall_index(RIGHT).expect("right wall"),
        bottom: w.wall_index(BOTTOM).expect("bottom wall"),
        top: w.wall_index(TOP).expect("top wall"),
        mass_v: spec.platen_mass_kg.unwrap_or(spec.layers as Real * m_rod),
        mass_h: spec.platen_mass_kg.unwrap_or(spec.columns as Real * m_rod),
        thickness: w.spec.material.thickness,
    };
    Ok((w, rig, packing_porosity, packing_def))
}

/// Consolidation: four stress-controlled platens at σ3 until the wall stresses and the
/// unbalanced force meet their targets or the time runs out. Returns the mean wall forces of the
/// last record interval, whether it converged, and how it ended.
fn consolidate(w: &mut Simulation, rig: &Rig, spec: &BiaxialSpec, ctl: &RunControl) -> ([Real; 4], bool, PhaseEnd) {
    let sigma3 = spec.confining_stress_pa;
    let all = [rig.left, rig.right, rig.bottom, rig.top];
    ctl.report(0.02, "consolidation");
    let max_steps = ((spec.consolidation_max_time_s / w.dt).ceil() as u64).max(1);
    let chunk = 500u64;
    let mut end = PhaseEnd::default();
    let mut converged = false;
    let mut f = [0.0; 4];
    while w.steps < max_steps {
        for &k in &all {
            let c = rig.platen(w, k, sigma3);
            w.set_wall_control(k, c);
        }
        f = match steps_mean(w, rig, chunk) {
            Ok(f) => f,
            Err(e) => {
                end.stopped_by = Some(e.to_string());
                end.partial = true;
                break;
            }
        };
        let s = rig.stresses(w, &f);
        let err = s.iter().map(|v| (v / sigma3 - 1.0).abs()).fold(0.0, Real::max);
        if w.steps >= 4 * chunk
            && err < spec.consolidation_tolerance
            && w.unbalanced_force_ratio() < spec.consolidation_unbalanced_ratio
        {
            converged = true;
            break;
        }
        ctl.report(0.02 + 0.13 * w.steps as Real / max_steps as Real, "consolidation");
        if ctl.cancelled() {
            end.partial = true;
            break;
        }
    }
    (f, converged, end)
}

/// The consolidated state from the mean wall forces `f` of the last record interval.
fn consolidated_state(w: &Simulation, rig: &Rig, f: &[Real; 4], converged: bool, sigma3: Real) -> Consolidation {
    let s = rig.stresses(w, f);
    let rect0 = Rect::new(
        Vec2::new(w.walls[rig.left].center.x, w.walls[rig.bottom].center.y),
        Vec2::new(w.walls[rig.right].center.x, w.walls[rig.top].center.y),
    );
    Consolidation {
        converged,
        time_s: w.time,
        steps: w.steps,
        unbalanced_ratio: w.unbalanced_force_ratio(),
        sigma_left_kpa: s[0] / 1e3,
        sigma_right_kpa: s[1] / 1e3,
        sigma_bottom_kpa: s[2] / 1e3,
        sigma_top_kpa: s[3] / 1e3,
        max_stress_error: s.iter().map(|v| (v / sigma3 - 1.0).abs()).fold(0.0, Real::max),
        porosity: w.porosity(&rect0),
        coordination_number: w.coordination_number(),
    }
}

/// Shear: the top wall down at `speed`, the bottom fixed, the sides stress-controlled, in
/// `samples` records of equal length reaching at least `max_axial_strain`; each record is pushed
/// onto `curve`. Returns the shear steps done.
fn shear(
    w: &mut Simulation,
    rig: &Rig,
    spec: &BiaxialSpec,
    (w0, h0, speed): (Real, Real, Real),
    curve: &mut Curve,
    end: &mut PhaseEnd,
    ctl: &RunControl,
) -> u64 {
    let needed = ((spec.max_axial_strain * h0 / speed / w.dt).ceil() as u64).max(1);
    let per_sample = needed.div_ceil(spec.samples as u64);
    let n_samples = spec.samples;
    let total_steps = per_sample * n_samples as u64;
    let mut done = 0u64;
    if end.partial {
        return done;
    }
    w.set_local_damping(spec.loading_local_damping);
    w.set_wall_control(rig.bottom, WallControl::Fixed);
    w.set_wall_control(rig.top, WallControl::Velocity { velocity: Vec2::new(0.0, -speed), omega: 0.0 });
    while done < total_steps {
        for k in [rig.left, rig.right] {
            let c = rig.platen(w, k, spec.confining_stress_pa);
            w.set_wall_control(k, c);
        }
        let n = per_sample.min(total_steps - done);
        match steps_mean(w, rig, n) {
            Ok(f) => curve.push(record(w, rig, &f, w0, h0)),
            Err(e) => {
                end.stopped_by = Some(e.to_string());
                end.partial = true;
                break;
            }
        }
        done += n;
        ctl.observe(w, "shear", curve.rows.len() - 2, n_samples);
        ctl.report(0.15 + 0.85 * done as Real / total_steps as Real, "shear");
        if ctl.cancelled() {
            end.partial = true;
            break;
        }
    }
    done
}

/// The headline numbers of the shear curve.
struct Headline {
    phi_peak: Real,
    phi_raw_peak: Real,
    strain_at_peak: Real,
    phi_residual: Real,
    stress_ratio_peak: Real,
    dilatancy_deg: Real,
    volumetric_strain_end: Real,
}

/// φ_peak (smoothed) and the strain there, φ_residual (last quarter), the dilatancy angle at the
/// peak (see the module docs).
fn headline(curve: &Curve, samples: usize) -> Headline {
    let col = |name: &str| curve.column(name).unwrap_or_default();
    let (eps, phi, ev, ratio) =
        (col("axial_strain"), col("phi_mob_deg"), col("volumetric_strain"), col("stress_ratio"));
    let sm = rodbox_theory::moving_average(&phi, (samples / 50).max(1));
    let sr = rodbox_theory::moving_average(&ratio, (samples / 50).max(1));
    let mut ie = 0;
    for (i, &v) in sm.iter().enumerate() {
        if v > sm[ie] {
            ie = i;
        }
    }
    let q = phi.len().saturating_sub((phi.len() / 4).max(1));
    let kw = (samples / 20).max(2);
    let (a, b) = (ie.saturating_sub(kw), (ie + kw + 1).min(eps.len()));
    Headline {
        phi_peak: sm.get(ie).copied().unwrap_or(0.0),
        phi_raw_peak: phi.iter().copied().fold(0.0, Real::max),
        strain_at_peak: eps.get(ie).copied().unwrap_or(0.0),
        phi_residual: if phi.is_empty() { 0.0 } else { mean(&phi[q..]) },
        stress_ratio_peak: sr.iter().copied().fold(0.0, Real::max),
        dilatancy_deg: dilatancy_angle_deg(slope(&eps[a..b], &ev[a..b])),
        volumetric_strain_end: ev.last().copied().unwrap_or(0.0),
    }
}

/// Runs the biaxial test.
pub fn run(spec: &BiaxialSpec, ctl: &RunControl) -> Result<BiaxialResult, ScenarioError> {
    spec.validate()?;
    let t0 = Instant::now();
    let mut notes = Vec::new();
    ctl.report(0.0, "packing");
    let (mut w, rig, packing_porosity, packing_def) = build_rig(spec)?;
    let sigma3 = spec.confining_stress_pa;
    let (f, converged, mut end) = consolidate(&mut w, &rig, spec, ctl);
    let (w0, h0) = rig.size(&w);
    let consolidation = consolidated_state(&w, &rig, &f, converged, sigma3);
    if !converged && !end.partial {
        notes.push(format!(
            "consolidation stopped at the time limit {} s: largest wall stress error {:.2} % (target {:.2} %), \
             unbalanced-force ratio {:.2e} (target {:.1e})",
            spec.consolidation_max_time_s,
            100.0 * consolidation.max_stress_error,
            100.0 * spec.consolidation_tolerance,
            consolidation.unbalanced_ratio,
            spec.consolidation_unbalanced_ratio
        ));
    }
    ctl.observe(&w, "consolidated", 0, 1);

    let speed = spec.axial_speed_m_per_s.unwrap_or(spec.axial_strain_rate * h0);
    let rate = speed / h0;
    let mut curve = Curve::new("shear", &COLUMNS);
    curve.push(record(&w, &rig, &f, w0, h0));
    let ts = Instant::now();
    let done = shear(&mut w, &rig, spec, (w0, h0, speed), &mut curve, &mut end, ctl);
    if let Some(e) = &end.stopped_by {
        notes.push(format!("the run stopped early: {e}"));
    }

    let h = headline(&curve, spec.samples);
    let porosity_end = curve.rows.last().map_or(consolidation.porosity, |r| r[8]);
    let qs = QuasiStatic::new(rate, spec.diameter, sigma3, w.spec.material.density);
    if qs.flagged {
        notes.push(format!(
            "shear: inertial number {:.2e} exceeds {:.0e}; the result may depend on the loading rate",
            qs.inertial_number,
            QuasiStatic::LIMIT
        ));
    }
    let rk = |p: Real| rodbox_theory::rankine_ka(p).ok();
    let rp = |p: Real| rodbox_theory::rankine_kp(p).ok();
    ctl.report(1.0, "done");
    Ok(BiaxialResult {
        spec: spec.clone(),
        particles: w.len(),
        packing_porosity,
        packing_porosity_definition: packing_def,
        width_m: w0,
        height_m: h0,
        consolidation,
        axial_speed_m_per_s: speed,
        axial_strain_rate_per_s: rate,
        phi_peak_deg: h.phi_peak,
        phi_raw_peak_deg: h.phi_raw_peak,
        axial_strain_at_peak: h.strain_at_peak,
        phi_residual_deg: h.phi_residual,
        stress_ratio_peak: h.stress_ratio_peak,
        dilatancy_angle_at_peak_deg: h.dilatancy_deg,
        volumetric_strain_end: h.volumetric_strain_end,
        porosity_end,
        rankine_ka_peak: rk(h.phi_peak),
        rankine_kp_peak: rp(h.phi_peak),
        rankine_ka_residual: rk(h.phi_residual),
        rankine_kp_residual: rp(h.phi_residual),
        jaky_k0_peak: rodbox_theory::jaky_k0(h.phi_peak).ok(),
        quasi_static: qs,
        shear_steps: done,
        dt_s: w.dt,
        shear_wall_s: ts.elapsed().as_secs_f64(),
        wall_s: t0.elapsed().as_secs_f64(),
        partial: end.partial,
        stopped_by: end.stopped_by,
        notes,
        curve,
    })
}

impl Scenario for BiaxialSpec {
    type Outcome = BiaxialResult;
    fn validate(&self) -> Result<(), ScenarioError> {
        BiaxialSpec::validate(self)
    }
    fn run(&self, ctl: &RunControl) -> Result<BiaxialResult, ScenarioError> {
        run(self, ctl)
    }
    /// The axial strain rate (and the axial speed, when given).
    fn at_speed(&self, factor: Real) -> Self {
        let mut s = self.clone();
        s.axial_strain_rate *= factor;
        s.axial_speed_m_per_s = self.axial_speed_m_per_s.map(|v| factor * v);
        s
    }
    fn jittered(&self, k: u64) -> Option<Self> {
        let mut s = self.clone();
        s.initial_jitter_m = 1e-6 * self.diameter;
        s.jitter_seed = self.jitter_seed.wrapping_add(k);
        Some(s)
    }
}
