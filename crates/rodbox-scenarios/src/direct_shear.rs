//! The direct shear test of the rod assembly (paper §2, Figure 2b, Figure 3, eq. 4).
//!
//! ## The rig
//! * **Specimen**: by default the paper's dense packing, an exact hexagonal lattice of 6 layers of
//!   rods of d = 6 mm, alternately 10 and 9 rods (57 rods; porosity of the lattice 9.31 %, the
//!   paper's 9.32 %), rows at `y_j = r + j·d·√3/2` above the floor, even rows touching both side
//!   walls. Or any packing read from a CSV file (`x_m,y_m,radius_m`, box coordinates: floor at
//!   `y = 0`, left wall at `x = 0`), see [`DsPacking::Csv`] and
//!   [`DirectShearSpec::packing_disks`].
//! * **Box**: two rigid halves, each one rigid body of sharp-ended segments. The lower half is the
//!   floor plus the side walls `x = 0` and `x = W` up to the split height; the upper half is the
//!   side walls from `split + gap` upwards. Default split midway between rows 2 and 3
//!   (`r + 2.5·d·√3/2` = 15.99 mm), default gap 0. During shearing the lower half translates at
//!   constant speed in +x from rest (no ramp); the upper half never moves. Walls are frictionless
//!   by default (`wall_friction`), with the particles' stiffness.
//! * **Platen**: a rigid flat segment across the full width, `platen_initial_gap_m` above the top
//!   rod, mass `platen_mass_kg`, loaded from t = 0 by the constant force `σ_n·W·t` (t = rod
//!   length); it translates vertically and, when `platen_rotate` (default, as the paper: "allowed to
//!   tilt"), rotates. It never moves horizontally.
//! * **Consolidation**: under the constant normal force, first `drag_duration_s` with a global
//!   viscous drag of `viscous_drag_n_s_per_m` per particle on top of the model's damping, then
//!   `settle_duration_s` free (model damping only), then the reference platen height is the mean
//!   over `reference_duration_s`.
//!
//! ## Units of the normal stresses
//! The paper prints the four normal stresses as "27.24, 54.48, 108.96 and 217.93 kg/cm²". Those
//! would be 2.7 to 21 MPa, absurd for an aluminium-rod box loaded by weights (and inconsistent
//! with its Figure 3 axes); rodbox takes them as **kPa** (`normal_stresses_kpa`).
//!
//! ## Measurements (one [`Curve`] per normal stress)
//! * `shear_displacement_mm`: displacement of the lower half;
//! * `shear_stress_kpa`: the horizontal force that the assembly exerts on the **fixed upper half**,
//!   divided by `W·t` (W box width, t rod length), mean over every step of the record interval;
//! * `vertical_displacement_mm`: platen centre height minus its reference height at the end of
//!   consolidation, + up (dilation), mean over the record interval;
//! * extra columns: `shear_stress_lower_kpa` (minus the horizontal force on the moving lower half
//!   over `W·t`; equal to the upper-half value in equilibrium, the difference is the inertia of
//!   the rods) and `platen_tilt_deg` (counter-clockwise positive).
//!
//! The first row is the state at the end of consolidation (u = 0). Peak = largest recorded
//! shear stress; residual = mean shear stress over the last third of the shear displacement
//! (4 to 6 mm for the default 6 mm); the Mohr-Coulomb envelope is fitted to the peaks (least
//! squares, and through the origin). The inertial number uses the shear rate `v/(2d)` (a shear
//! band two rods thick), the pressure `σ_n` and the rod density.
//!
//! ## Gravity
//! Off by default (`model.gravity = [0, 0]`): the paper's stresses are the applied platen stresses
//! and the rods' own weight (57 rods: 2.6 N against 98 N at 27.24 kPa) would add an unreported
//! 1 kPa gradient over the specimen height. Switch it on through `model.gravity`; the platen
//! force is then still `σ_n·W·t` in all (the platen's own weight is counted as part of σ_n).
//! Note that [`SimSpec`]'s own default gravity is (0, -9.81): a scenario file that writes a
//! `model` object should give `gravity` explicitly.
//!
//! ## End friction (off by default)
//! The rods of an analog soil stand between two side plates (glass or acrylic) that hold them in
//! their plane; their ends rub on the plates. [`DsEndFriction`] `{ mu, lateral_ratio }` presses the
//! rod ends on the plates with `lateral_ratio·σ_n` (the side plates carry a lateral stress that the
//! normal stress induces, as a K-type ratio), so the engine's [`rodbox_sim::EndFriction`] acts with
//! `mu` and `pressure_pa = lateral_ratio·σ_n` at each normal stress: a Coulomb force of at most
//! `mu·lateral_ratio·σ_n·2πr²` per rod, proportional to the normal stress. It is not part of the
//! contact forces, so the shear stress measured on the upper half does not include what the plates
//! carry (as in a lab rig whose load cell acts on the box halves only); the plates' share shows as
//! `shear_stress_lower_kpa − shear_stress_kpa`. PFC local damping sees the end friction too (it
//! damps the net force including the plates' pull), so a sliding rod needs the end friction and
//! no more, at any α: measured 17.6 kPa at α = 0 and 17.7 kPa at α = 0.7 for a 24.4 kPa cap (test
//! `end_friction_is_carried_by_the_plates_and_bounded_by_the_cap`; before that engine fix the lower
//! half had to push 1/(1 − α) times harder, 61 kPa at α = 0.7).
//!
//! ## Damping
//! PFC's local damping α = 0.7 throughout (`model.local_damping`, the paper used PFC2D and its
//! default), no contact dashpots by default; the platen itself is undamped.

use crate::common::{check_disks, mean, Curve, QuasiStatic, RunControl, ScenarioError};
use crate::scenario::Scenario;
use rodbox_core::{check_positive, check_range, Disk, InputError, Real, Vec2};
use rodbox_packing::{hexagonal, HexRows};
use rodbox_sim::{SimSpec, Simulation};
use rodbox_walls::{Control as WallControl, WallContact, WallSpec};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Shear band thickness used for the inertial number, in rod diameters.
pub const SHEAR_BAND_DIAMETERS: Real = 2.0;

/// Column names of every curve.
pub const COLUMNS: [&str; 5] = [
    "shear_displacement_mm",
    "shear_stress_kpa",
    "vertical_displacement_mm",
    "shear_stress_lower_kpa",
    "platen_tilt_deg",
];

/// The initial packing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum DsPacking {
    /// Exact hexagonal lattice, rows alternately `rods_per_layer` and `rods_per_layer - 1` rods,
    /// the first row touching both side walls of a box `rods_per_layer·d` wide.
    Hexagonal {
        /// Rod diameter (m); default 0.006.
        #[serde(default = "default_rod_diameter_m")]
        diameter_m: Real,
        /// Rods in the first (full) layer; default 10.
        #[serde(default = "default_rods_per_layer")]
        rods_per_layer: usize,
        /// Number of layers; default 6.
        #[serde(default = "default_layers")]
        layers: usize,
    },
    /// Rods read from a CSV file (`x_m,y_m,radius_m`, optional `id`; or `_mm` units), in box
    /// coordinates (floor `y = 0`, left wall `x = 0`). The library reads no files: the caller (the
    /// CLI) parses `path` with `rodbox_packing::parse_csv` and puts the disks in
    /// [`DirectShearSpec::packing_disks`].
    Csv {
        /// Path of the CSV file, relative to the scenario file.
        path: String,
    },
    /// Rods given in full (what the `rodbox` CLI turns a `csv` packing into after reading the
    /// file), box coordinates as for `csv`.
    Disks {
        /// The rods.
        disks: Vec<Disk>,
    },
}

impl Default for DsPacking {
    fn default() -> Self {
        DsPacking::Hexagonal {
            diameter_m: default_rod_diameter_m(),
            rods_per_layer: default_rods_per_layer(),
            layers: default_layers(),
        }
    }
}

/// The consolidation procedure under the constant normal force.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Consolidation {
    /// Global viscous drag per particle during the first stage (N·s/m); default 2.0.
    #[serde(default = "default_consolidation_drag")]
    pub viscous_drag_n_s_per_m: Real,
    /// Duration of the drag stage (s); default 0.16.
    #[serde(default = "default_drag_duration_s")]
    pub drag_duration_s: Real,
    /// Duration of the free settling stage, model damping only (s); default 0.08.
    #[serde(default = "default_settle_duration_s")]
    pub settle_duration_s: Real,
    /// Window over which the reference platen height is averaged (s); default 0.016.
    #[serde(default = "default_reference_duration_s")]
    pub reference_duration_s: Real,
}

impl Default for Consolidation {
    fn default() -> Self {
        Self {
            viscous_drag_n_s_per_m: default_consolidation_drag(),
            drag_duration_s: default_drag_duration_s(),
            settle_duration_s: default_settle_duration_s(),
            reference_duration_s: default_reference_duration_s(),
        }
    }
}

/// Direct shear test description (all lengths m, stresses kPa as the key names say).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DirectShearSpec {
    /// Normal stresses (kPa), one test each; default the paper's 27.24, 54.48, 108.96, 217.93
    /// (printed as kg/cm² in the paper, read as kPa: see the module docs).
    #[serde(default = "paper_normal_stresses_kpa")]
    pub normal_stresses_kpa: Vec<Real>,
    /// Initial packing; default the paper's 6 × 10 hexagonal specimen of 6 mm rods.
    #[serde(default)]
    pub packing: DsPacking,
    /// Already parsed disks, used instead of `packing` when present (a caller that reads the
    /// `packing.path` CSV itself may put the disks here; the `rodbox` CLI instead replaces a `csv`
    /// packing by a [`DsPacking::Disks`] one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub packing_disks: Option<Vec<Disk>>,
    /// Inner box width (m); default `rods_per_layer·d` for a lattice, `max(x + r)` for given disks.
    #[serde(default)]
    pub box_width_m: Option<Real>,
    /// Height of the split above the floor (m); default midway between rows `layers/2 - 1` and
    /// `layers/2` of a lattice (15.99 mm for the paper), half the specimen height for given disks.
    #[serde(default)]
    pub split_height_m: Option<Real>,
    /// Vertical gap between the top of the lower half and the sharp lower edges of the upper half
    /// (m); default 0 (the upper half's walls start at `split_height_m + gap_m`).
    #[serde(default)]
    pub gap_m: Real,
    /// Platen mass (kg); default 0.5.
    #[serde(default = "default_platen_mass_kg")]
    pub platen_mass_kg: Real,
    /// Whether the platen may tilt; default true (paper: "allowed to tilt").
    #[serde(default = "default_platen_rotate")]
    pub platen_rotate: bool,
    /// Initial gap between the top rod and the platen (m); default 0.2 mm.
    #[serde(default = "default_platen_initial_gap_m")]
    pub platen_initial_gap_m: Real,
    /// Friction coefficient of the box walls and the platen; default 0 (frictionless).
    #[serde(default)]
    pub wall_friction: Real,
    /// Speed of the lower half (m/s); default 0.005 (I <= 7.9e-4 at 27.24 kPa).
    #[serde(default = "default_shear_speed_m_per_s")]
    pub shear_speed_m_per_s: Real,
    /// Shear displacement to reach (m); default 0.006.
    #[serde(default = "default_shear_displacement_m")]
    pub shear_displacement_m: Real,
    /// Shear displacement between records (m); default 1e-5.
    #[serde(default = "default_record_interval_m")]
    pub record_interval_m: Real,
    /// Consolidation procedure.
    #[serde(default)]
    pub consolidation: Consolidation,
    /// Shear displacements (mm) at which the rod positions are stored in the result
    /// ([`ShearTest::snapshots`]); default none. The settled positions are always stored.
    #[serde(default)]
    pub snapshot_displacements_mm: Vec<Real>,
    /// Friction of the rod ends on the side plates, proportional to the normal stress; default off.
    /// When given, it replaces `model.end_friction` at each normal stress.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub end_friction: Option<DsEndFriction>,
    /// Material, damping and time step; default Table 1 (2702 kg/m³, t = 0.06 m,
    /// kn = 10.35 MN/m, ks = 1.95 MN/m, μ = tan 20.9°), local damping 0.7, **no gravity**.
    #[serde(default = "default_model")]
    pub model: SimSpec,
}

/// Rod-end friction on the side plates of the box (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DsEndFriction {
    /// Friction coefficient of rod end on plate μ_end (dimensionless, 0..10).
    pub mu: Real,
    /// Pressure of the rod ends on the plates as a fraction of the normal stress (0..10).
    pub lateral_ratio: Real,
}

impl DsEndFriction {
    /// The engine's end friction at normal stress `sigma_kpa`: pressure `lateral_ratio·σ_n`.
    pub fn at(&self, sigma_kpa: Real) -> rodbox_sim::EndFriction {
        rodbox_sim::EndFriction { mu: self.mu, pressure_pa: self.lateral_ratio * sigma_kpa * 1e3 }
    }
}

fn paper_normal_stresses_kpa() -> Vec<Real> {
    vec![27.24, 54.48, 108.96, 217.93]
}
fn default_rod_diameter_m() -> Real {
    0.006
}
fn default_rods_per_layer() -> usize {
    10
}
fn default_layers() -> usize {
    6
}
fn default_consolidation_drag() -> Real {
    2.0
}
fn default_drag_duration_s() -> Real {
    0.16
}
fn default_settle_duration_s() -> Real {
    0.08
}
fn default_reference_duration_s() -> Real {
    0.016
}
fn default_platen_mass_kg() -> Real {
    0.5
}
fn default_platen_rotate() -> bool {
    true
}
fn default_platen_initial_gap_m() -> Real {
    2e-4
}
fn default_shear_speed_m_per_s() -> Real {
    0.005
}
fn default_shear_displacement_m() -> Real {
    0.006
}
fn default_record_interval_m() -> Real {
    1e-5
}

/// The default model of the direct shear test: Table 1, local damping 0.7, gravity off.
pub fn default_model() -> SimSpec {
    SimSpec { gravity: Vec2::ZERO, ..SimSpec::default() }
}

impl Default for DirectShearSpec {
    fn default() -> Self {
        Self {
            normal_stresses_kpa: paper_normal_stresses_kpa(),
            packing: DsPacking::default(),
            packing_disks: None,
            box_width_m: None,
            split_height_m: None,
            gap_m: 0.0,
            platen_mass_kg: default_platen_mass_kg(),
            platen_rotate: true,
            platen_initial_gap_m: default_platen_initial_gap_m(),
            wall_friction: 0.0,
            shear_speed_m_per_s: default_shear_speed_m_per_s(),
            shear_displacement_m: default_shear_displacement_m(),
            record_interval_m: default_record_interval_m(),
            consolidation: Consolidation::default(),
            snapshot_displacements_mm: Vec::new(),
            end_friction: None,
            model: default_model(),
        }
    }
}

/// Mohr-Coulomb envelope `τ = σ tan φ + c` of a set of points (kPa).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MohrCoulombSummary {
    /// Friction angle (degrees).
    pub phi_deg: Real,
    /// Cohesive intercept (kPa).
    pub c_kpa: Real,
    /// Coefficient of determination (NaN → null with fewer than 3 distinct points).
    pub r_squared: Real,
    /// Standard error of φ (degrees; NaN with 2 points).
    pub phi_std_err_deg: Real,
}

/// The state at the end of consolidation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ConsolidationState {
    /// Reference platen height (m).
    pub platen_height_m: Real,
    /// Kinetic energy of the rods at the end (J).
    pub kinetic_energy_j: Real,
    /// Unbalanced-force ratio at the end.
    pub unbalanced_force_ratio: Real,
    /// Vertical stress measured on the platen over the reference window (kPa).
    pub platen_stress_kpa: Real,
}

/// Rod positions at one shear displacement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    /// Shear displacement (mm).
    pub shear_displacement_mm: Real,
    /// Platen rise (mm).
    pub vertical_displacement_mm: Real,
    /// Rods `[x_m, y_m, radius_m]`.
    pub rods: Vec<[Real; 3]>,
}

fn snapshot(world: &Simulation, u_mm: Real, v_mm: Real) -> Snapshot {
    let rods = (0..world.len()).map(|i| [world.p.x[i], world.p.y[i], world.p.radius[i]]).collect();
    Snapshot { shear_displacement_mm: u_mm, vertical_displacement_mm: v_mm, rods }
}

/// One test at one normal stress.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShearTest {
    /// Applied normal stress (kPa).
    pub normal_stress_kpa: Real,
    /// The curve, columns [`COLUMNS`].
    pub curve: Curve,
    /// Peak shear stress (kPa).
    pub peak_stress_kpa: Real,
    /// Shear displacement at the peak (mm).
    pub peak_displacement_mm: Real,
    /// Mean shear stress over the last third of the shear displacement (kPa).
    pub residual_stress_kpa: Real,
    /// The window of the residual, [from, to] (mm).
    pub residual_window_mm: [Real; 2],
    /// Largest platen rise (mm).
    pub max_dilation_mm: Real,
    /// Platen rise at the end (mm).
    pub final_dilation_mm: Real,
    /// Largest |platen tilt| (degrees).
    pub max_tilt_deg: Real,
    /// Mean vertical stress on the platen during shearing (kPa), a check of the load.
    pub mean_platen_stress_kpa: Real,
    /// State at the end of consolidation.
    pub consolidation: ConsolidationState,
    /// Rod positions at the end of consolidation (u = 0), then at `snapshot_displacements_mm`.
    pub snapshots: Vec<Snapshot>,
    /// Inertial number of the shearing.
    pub quasi_static: QuasiStatic,
    /// Time step (s).
    pub dt_s: Real,
    /// Steps done (consolidation and shearing).
    pub steps: u64,
    /// True when the test reached the full shear displacement.
    pub complete: bool,
}

/// Direct shear result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct DirectShearResult {
    /// One entry per normal stress run (in spec order; fewer when cancelled).
    pub tests: Vec<ShearTest>,
    /// Envelope of the peaks (needs two complete tests).
    pub mohr_coulomb: Option<MohrCoulombSummary>,
    /// Envelope of the peaks through the origin, φ (degrees).
    pub phi_origin_deg: Option<Real>,
    /// Envelope of the residuals, for information.
    pub mohr_coulomb_residual: Option<MohrCoulombSummary>,
    /// Box width used (m).
    pub box_width_m: Real,
    /// Split height used (m).
    pub split_height_m: Real,
    /// Number of rods.
    pub n_particles: usize,
    /// Wall-clock time of the whole run (s).
    pub wall_s: Real,
    /// True when the run was cancelled and the result is incomplete.
    pub partial: bool,
}

fn with_prefix(e: InputError, prefix: &str) -> InputError {
    match e {
        InputError::OutOfRange { field, value, allowed } => {
            InputError::OutOfRange { field: format!("{prefix}{field}"), value, allowed }
        }
        InputError::Invalid { field, message } => InputError::Invalid { field: format!("{prefix}{field}"), message },
        other => other,
    }
}

fn invalid(field: &str, message: impl Into<String>) -> ScenarioError {
    ScenarioError::Input(InputError::Invalid { field: field.into(), message: message.into() })
}

/// The most records one shear curve may hold (each a row of a few numbers; 10⁶ rows are ~40 MB
/// for the four stresses).
const MAX_RECORDS: Real = 1e6;

impl DirectShearSpec {
    /// Checks the spec, naming the field on error.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        if self.normal_stresses_kpa.is_empty() {
            return Err(invalid("normal_stresses_kpa", "give at least one normal stress"));
        }
        for (k, s) in self.normal_stresses_kpa.iter().enumerate() {
            check_range(&format!("normal_stresses_kpa[{k}]"), *s, 1e-6, 1e7, "kPa")?;
        }
        match &self.packing {
            DsPacking::Hexagonal { diameter_m, rods_per_layer, layers } => {
                check_range("packing.diameter_m", *diameter_m, 1e-6, 1.0, "m")?;
                if *rods_per_layer < 2 {
                    return Err(invalid("packing.rods_per_layer", "need at least 2 rods per layer"));
                }
                if *layers < 2 {
                    return Err(invalid("packing.layers", "need at least 2 layers (one in each half)"));
                }
                crate::limits::check_rods(&[("packing.rods_per_layer", *rods_per_layer), ("packing.layers", *layers)])?;
            }
            DsPacking::Csv { path } => {
                if path.trim().is_empty() {
                    return Err(invalid("packing.path", "empty path"));
                }
            }
            DsPacking::Disks { disks } => check_disks("packing.disks", disks)?,
        }
        if let Some(d) = &self.packing_disks {
            check_disks("packing_disks", d)?;
        }
        if let Some(w) = self.box_width_m {
            check_positive("box_width_m", w, "m")?;
        }
        if let Some(s) = self.split_height_m {
            check_positive("split_height_m", s, "m")?;
        }
        check_range("gap_m", self.gap_m, 0.0, 0.1, "m")?;
        check_positive("platen_mass_kg", self.platen_mass_kg, "kg")?;
        check_range("platen_initial_gap_m", self.platen_initial_gap_m, 0.0, 0.01, "m")?;
        check_range("wall_friction", self.wall_friction, 0.0, 10.0, "")?;
        check_range("shear_speed_m_per_s", self.shear_speed_m_per_s, 1e-9, 10.0, "m/s")?;
        check_range("shear_displacement_m", self.shear_displacement_m, 1e-9, 1.0, "m")?;
        check_range("record_interval_m", self.record_interval_m, 1e-9, self.shear_displacement_m, "m")?;
        crate::limits::check_duration(
            "shear_speed_m_per_s",
            &format!(
                "shear_displacement_m / shear_speed_m_per_s = {} m / {} m/s",
                self.shear_displacement_m, self.shear_speed_m_per_s
            ),
            self.shear_displacement_m / self.shear_speed_m_per_s,
        )?;
        let records = (self.shear_displacement_m / self.record_interval_m).ceil();
        if records > MAX_RECORDS {
            return Err(invalid(
                "shear_displacement_m / record_interval_m",
                format!(
                    "{} m / {} m = {records:.0} records per stress; allowed at most {MAX_RECORDS:.0} (raise record_interval_m)",
                    self.shear_displacement_m, self.record_interval_m
                ),
            ));
        }
        let c = &self.consolidation;
        check_range("consolidation.viscous_drag_n_s_per_m", c.viscous_drag_n_s_per_m, 0.0, 1e6, "N s/m")?;
        check_range("consolidation.drag_duration_s", c.drag_duration_s, 0.0, 100.0, "s")?;
        check_range("consolidation.settle_duration_s", c.settle_duration_s, 0.0, 100.0, "s")?;
        check_range("consolidation.reference_duration_s", c.reference_duration_s, 0.0, 100.0, "s")?;
        if let Some(e) = &self.end_friction {
            check_range("end_friction.mu", e.mu, 0.0, 10.0, "")?;
            check_range("end_friction.lateral_ratio", e.lateral_ratio, 0.0, 10.0, "")?;
        }
        self.model.validate().map_err(|e| with_prefix(e, "model."))?;
        Ok(())
    }

    /// The rods, box width and split height this spec describes.
    pub fn geometry(&self) -> Result<(Vec<Disk>, Real, Real), ScenarioError> {
        let (disks, w_default, split_default) = match (&self.packing_disks, &self.packing) {
            (Some(d), _) => {
                let w = d.iter().map(|d| d.pos.x + d.radius).fold(Real::NEG_INFINITY, Real::max);
                let h = d.iter().map(|d| d.pos.y + d.radius).fold(Real::NEG_INFINITY, Real::max);
                (d.clone(), w, 0.5 * h)
            }
            (None, DsPacking::Hexagonal { diameter_m, rods_per_layer, layers }) => {
                let p = hexagonal(*rods_per_layer, *layers, *diameter_m, HexRows::Alternating, Vec2::ZERO);
                let dy = diameter_m * 3.0_f64.sqrt() / 2.0;
                let k = (*layers / 2) as Real;
                (p.disks, *rods_per_layer as Real * diameter_m, 0.5 * diameter_m + (k - 0.5) * dy)
            }
            (None, DsPacking::Disks { disks }) => {
                let w = disks.iter().map(|d| d.pos.x + d.radius).fold(Real::NEG_INFINITY, Real::max);
                let h = disks.iter().map(|d| d.pos.y + d.radius).fold(Real::NEG_INFINITY, Real::max);
                (disks.clone(), w, 0.5 * h)
            }
            (None, DsPacking::Csv { path }) => {
                return Err(invalid(
                    "packing_disks",
                    format!(
                        "the packing is read from `{path}`, but the library reads no files: parse it with \
                         rodbox_packing::parse_csv and set packing_disks (the rodbox CLI does this)"
                    ),
                ))
            }
        };
        let w = self.box_width_m.unwrap_or(w_default);
        let split = self.split_height_m.unwrap_or(split_default);
        let top = disks.iter().map(|d| d.pos.y + d.radius).fold(Real::NEG_INFINITY, Real::max);
        if split >= top {
            return Err(ScenarioError::Input(InputError::OutOfRange {
                field: "split_height_m".into(),
                value: split,
                allowed: format!("below the top of the specimen, {top:.5} m"),
            }));
        }
        for (k, d) in disks.iter().enumerate() {
            let tol = 0.05 * d.radius;
            if d.pos.x - d.radius < -tol || d.pos.x + d.radius > w + tol || d.pos.y - d.radius < -tol {
                return Err(invalid(
                    &format!("packing_disks[{k}]"),
                    format!("rod at ({:.5}, {:.5}) m is outside the box [0, {w:.5}] x [0, ..) m", d.pos.x, d.pos.y),
                ));
            }
        }
        Ok((disks, w, split))
    }
}

const LOWER: usize = 0;
const UPPER: usize = 1;
const PLATEN: usize = 2;

fn walls(spec: &DirectShearSpec, w: Real, split: Real, top: Real, d: Real, force: Real) -> Vec<WallSpec> {
    let contact = WallContact { kn: None, ks: None, mu: spec.wall_friction };
    let p = |x: Real, y: Real| Vec2::new(x, y);
    let y_platen = top + spec.platen_initial_gap_m;
    let y_box = top + 4.0 * d;
    let upper_from = split + spec.gap_m;
    vec![
        WallSpec {
            name: "lower_half".into(),
            segments: vec![[p(0.0, split), p(0.0, 0.0)], [p(0.0, 0.0), p(w, 0.0)], [p(w, 0.0), p(w, split)]],
            control: WallControl::Fixed,
            contact,
        },
        WallSpec {
            name: "upper_half".into(),
            segments: vec![[p(0.0, upper_from), p(0.0, y_box)], [p(w, upper_from), p(w, y_box)]],
            control: WallControl::Fixed,
            contact,
        },
        WallSpec {
            name: "platen".into(),
            segments: vec![[p(0.0, y_platen), p(w, y_platen)]],
            control: WallControl::Platen {
                mass: spec.platen_mass_kg,
                force: Vec2::new(0.0, -force),
                free_x: false,
                free_y: true,
                rotate: spec.platen_rotate,
            },
            contact,
        },
    ]
}

/// Running sums over one record interval.
#[derive(Default)]
struct Acc {
    n: usize,
    upper: Real,
    lower: Real,
    platen_y: Real,
    platen_f: Real,
    tilt: Real,
}

impl Acc {
    fn add(&mut self, world: &Simulation) {
        self.n += 1;
        self.upper += world.walls[UPPER].force.x;
        self.lower += world.walls[LOWER].force.x;
        self.platen_y += world.walls[PLATEN].center.y;
        self.platen_f += world.walls[PLATEN].force.y;
        self.tilt += world.walls[PLATEN].angle;
    }
}

fn summarize(points: &[(Real, Real)]) -> Option<MohrCoulombSummary> {
    if points.len() < 2 {
        return None;
    }
    let f = rodbox_theory::fit_mohr_coulomb(points).ok()?;
    Some(MohrCoulombSummary {
        phi_deg: f.phi_deg,
        c_kpa: f.c,
        r_squared: f.r_squared,
        phi_std_err_deg: f.phi_std_err_deg,
    })
}

/// Runs the test: every normal stress in turn (sequentially; studies parallelise), each from a
/// fresh specimen. A cancelled run returns what it has with `partial = true`.
pub fn run(spec: &DirectShearSpec, ctl: &RunControl) -> Result<DirectShearResult, ScenarioError> {
    let t0 = Instant::now();
    spec.validate()?;
    let (disks, w, split) = spec.geometry()?;
    let n_stress = spec.normal_stresses_kpa.len();
    let mut result =
        DirectShearResult { box_width_m: w, split_height_m: split, n_particles: disks.len(), ..Default::default() };
    for (k, &sigma_kpa) in spec.normal_stresses_kpa.iter().enumerate() {
        let progress = |f: Real, phase: &str| {
            ctl.report((k as Real + f) / n_stress as Real, &format!("{phase} at {sigma_kpa} kPa"));
        };
        let (test, cancelled) = run_one(spec, &disks, w, split, sigma_kpa, ctl, &progress)?;
        if let Some(t) = test {
            result.tests.push(t);
        }
        if cancelled {
            result.partial = true;
            break;
        }
    }
    let complete: Vec<&ShearTest> = result.tests.iter().filter(|t| t.complete).collect();
    let peaks: Vec<(Real, Real)> = complete.iter().map(|t| (t.normal_stress_kpa, t.peak_stress_kpa)).collect();
    let resid: Vec<(Real, Real)> = complete.iter().map(|t| (t.normal_stress_kpa, t.residual_stress_kpa)).collect();
    result.mohr_coulomb = summarize(&peaks);
    result.mohr_coulomb_residual = summarize(&resid);
    result.phi_origin_deg = rodbox_theory::fit_through_origin(&peaks).ok().map(|f| f.phi_deg);
    result.wall_s = t0.elapsed().as_secs_f64();
    if !result.partial {
        ctl.report(1.0, "done");
    }
    Ok(result)
}

/// One test's world at its normal stress and the step counts of its phases.
struct TestRig {
    world: Simulation,
    /// Box width × rod length (m²).
    area: Real,
    d_mean: Real,
    n_drag: u64,
    n_settle: u64,
    n_ref: u64,
    per_record: u64,
    n_records: u64,
    /// Steps of all phases.
    total: Real,
}

/// Builds the box at `sigma_kpa` and refuses a platen too light for the time step.
fn build_test(
    spec: &DirectShearSpec,
    disks: &[Disk],
    w: Real,
    split: Real,
    sigma_kpa: Real,
) -> Result<TestRig, ScenarioError> {
    let thickness = spec.model.material.thickness;
    let area = w * thickness;
    let force = sigma_kpa * 1e3 * area;
    let top = disks.iter().map(|d| d.pos.y + d.radius).fold(Real::NEG_INFINITY, Real::max);
    let d_mean = 2.0 * disks.iter().map(|d| d.radius).sum::<Real>() / disks.len() as Real;
    let walls = walls(spec, w, split, top, d_mean, force);
    let mut model = spec.model;
    if let Some(e) = &spec.end_friction {
        model.end_friction = e.at(sigma_kpa);
    }
    let world = Simulation::new(model, disks, &walls)?;
    let dt = world.dt;
    // the platen on the top row is a mass on springs; refuse a platen too light for the time step
    // (with the stiffest tangent stiffness of the law: kn, or a Hertz law's bound)
    let kn = spec.model.material.contact.max_normal_stiffness();
    let top_rods = disks.iter().filter(|d| d.pos.y + d.radius > top - d_mean).count().max(1) as Real;
    let omega_p = (top_rods * kn / spec.platen_mass_kg).sqrt();
    if dt * omega_p > 1.0 {
        return Err(ScenarioError::Input(InputError::OutOfRange {
            field: "platen_mass_kg".into(),
            value: spec.platen_mass_kg,
            allowed: format!(">= {:.3e} kg for the time step {dt:.3e} s", top_rods * kn * dt * dt),
        }));
    }
    let c = &spec.consolidation;
    let n_drag = (c.drag_duration_s / dt).round() as u64;
    let n_settle = (c.settle_duration_s / dt).round() as u64;
    let n_ref = ((c.reference_duration_s / dt).round() as u64).max(1);
    let v = spec.shear_speed_m_per_s;
    let per_record = ((spec.record_interval_m / (v * dt)).round() as u64).max(1);
    let n_records = (spec.shear_displacement_m / (per_record as Real * v * dt)).ceil() as u64;
    let n_shear = per_record * n_records;
    let total = (n_drag + n_settle + n_ref + n_shear) as Real;
    Ok(TestRig { world, area, d_mean, n_drag, n_settle, n_ref, per_record, n_records, total })
}

/// Consolidation under viscous drag, settling, then the reference window whose sums are
/// returned; `None` when cancelled. `done` counts the steps.
fn consolidate(
    rig: &mut TestRig,
    spec: &DirectShearSpec,
    ctl: &RunControl,
    progress: &dyn Fn(Real, &str),
    done: &mut u64,
) -> Result<Option<(Acc, ConsolidationState)>, ScenarioError> {
    const CHUNK: u64 = 2000;
    let c = &spec.consolidation;
    let world = &mut rig.world;
    let base_drag = world.spec.viscous_drag;
    for (stage, n, drag) in
        [("consolidating", rig.n_drag, c.viscous_drag_n_s_per_m + base_drag), ("settling", rig.n_settle, base_drag)]
    {
        world.set_viscous_drag(drag);
        let mut left = n;
        while left > 0 {
            if ctl.cancelled() {
                return Ok(None);
            }
            let m = left.min(CHUNK);
            world.run(m)?;
            left -= m;
            *done += m;
            progress(*done as Real / rig.total, stage);
        }
    }
    let mut acc = Acc::default();
    for _ in 0..rig.n_ref {
        world.step()?;
        acc.add(world);
    }
    *done += rig.n_ref;
    let nn = acc.n as Real;
    let cons = ConsolidationState {
        platen_height_m: acc.platen_y / nn,
        kinetic_energy_j: world.kinetic_energy(),
        unbalanced_force_ratio: world.unbalanced_force_ratio(),
        platen_stress_kpa: acc.platen_f / nn / rig.area * 1e-3,
    };
    Ok(Some((acc, cons)))
}

/// What the shear phase leaves besides its curve.
struct Sheared {
    snapshots: Vec<Snapshot>,
    cancelled: bool,
    platen_f_sum: Real,
    platen_f_n: usize,
}

/// Shearing: the lower half moves at the shear speed; one curve row per record interval, and the
/// snapshots asked for.
fn shear(
    rig: &mut TestRig,
    spec: &DirectShearSpec,
    (phase, y_ref): (&str, Real),
    curve: &mut Curve,
    ctl: &RunControl,
    progress: &dyn Fn(Real, &str),
    done: &mut u64,
) -> Result<Sheared, ScenarioError> {
    let (area, world) = (rig.area, &mut rig.world);
    let mut snapshots = vec![snapshot(world, 0.0, 0.0)];
    let mut snap_at: Vec<Real> = spec.snapshot_displacements_mm.clone();
    snap_at.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    let mut snap_next = 0;
    let v = spec.shear_speed_m_per_s;
    world.set_wall_control(LOWER, WallControl::Velocity { velocity: Vec2::new(v, 0.0), omega: 0.0 });
    let x0 = world.walls[LOWER].center.x;
    let mut s = Sheared { snapshots: Vec::new(), cancelled: false, platen_f_sum: 0.0, platen_f_n: 0 };
    for r in 0..rig.n_records {
        if ctl.cancelled() {
            s.cancelled = true;
            break;
        }
        let mut a = Acc::default();
        for _ in 0..rig.per_record {
            world.step()?;
            a.add(world);
        }
        *done += rig.per_record;
        let n = a.n as Real;
        let u = world.walls[LOWER].center.x - x0;
        curve.push(vec![
            u * 1e3,
            a.upper / n / area * 1e-3,
            (a.platen_y / n - y_ref) * 1e3,
            -a.lower / n / area * 1e-3,
            (a.tilt / n).to_degrees(),
        ]);
        ctl.observe(world, phase, r as usize, rig.n_records as usize);
        while snap_next < snap_at.len() && u * 1e3 >= snap_at[snap_next] - 1e-9 {
            snapshots.push(snapshot(world, u * 1e3, (world.walls[PLATEN].center.y - y_ref) * 1e3));
            snap_next += 1;
        }
        s.platen_f_sum += a.platen_f;
        s.platen_f_n += a.n;
        if r % 20 == 0 {
            progress(*done as Real / rig.total, "shearing");
        }
    }
    s.snapshots = snapshots;
    Ok(s)
}

/// The test's numbers from its curve: peak, residual (last third), dilation, tilt.
fn shear_test(
    spec: &DirectShearSpec,
    rig: &TestRig,
    sigma_kpa: Real,
    cons: ConsolidationState,
    sheared: Sheared,
    curve: Curve,
) -> ShearTest {
    let col = |name: &str| curve.column(name).unwrap_or_default();
    let u = col(COLUMNS[0]);
    let tau = col(COLUMNS[1]);
    let vert = col(COLUMNS[2]);
    let tilt = col(COLUMNS[4]);
    let (ipk, &peak) = tau
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.partial_cmp(b.1).unwrap_or(std::cmp::Ordering::Equal))
        .unwrap_or((0, &Real::NAN));
    let u_end = *u.last().unwrap_or(&0.0);
    let from = u_end * 2.0 / 3.0;
    let resid: Vec<Real> = u.iter().zip(&tau).filter(|(x, _)| **x >= from).map(|(_, t)| *t).collect();
    ShearTest {
        normal_stress_kpa: sigma_kpa,
        peak_stress_kpa: peak,
        peak_displacement_mm: u[ipk],
        residual_stress_kpa: mean(&resid),
        residual_window_mm: [from, u_end],
        max_dilation_mm: vert.iter().copied().fold(Real::NEG_INFINITY, Real::max),
        final_dilation_mm: *vert.last().unwrap_or(&0.0),
        max_tilt_deg: tilt.iter().map(|t| t.abs()).fold(0.0, Real::max),
        mean_platen_stress_kpa: if sheared.platen_f_n > 0 {
            sheared.platen_f_sum / sheared.platen_f_n as Real / rig.area * 1e-3
        } else {
            Real::NAN
        },
        consolidation: cons,
        snapshots: sheared.snapshots,
        quasi_static: QuasiStatic::new(
            spec.shear_speed_m_per_s / (SHEAR_BAND_DIAMETERS * rig.d_mean),
            rig.d_mean,
            sigma_kpa * 1e3,
            spec.model.material.density,
        ),
        dt_s: rig.world.dt,
        steps: rig.world.steps,
        complete: !sheared.cancelled,
        curve,
    }
}

/// One test at `sigma_kpa` from a fresh specimen: (the test, `None` when cancelled before
/// shearing; whether it was cancelled).
fn run_one(
    spec: &DirectShearSpec,
    disks: &[Disk],
    w: Real,
    split: Real,
    sigma_kpa: Real,
    ctl: &RunControl,
    progress: &dyn Fn(Real, &str),
) -> Result<(Option<ShearTest>, bool), ScenarioError> {
    let mut rig = build_test(spec, disks, w, split, sigma_kpa)?;
    let mut done: u64 = 0;
    let Some((acc, cons)) = consolidate(&mut rig, spec, ctl, progress, &mut done)? else {
        return Ok((None, true));
    };
    let (nn, area) = (acc.n as Real, rig.area);
    let y_ref = cons.platen_height_m;
    let phase = format!("sigma_{sigma_kpa}kPa");
    ctl.observe(&rig.world, &format!("{phase}_consolidated"), 0, 1);
    let mut curve = Curve::new(format!("sigma_{sigma_kpa}kPa"), &COLUMNS);
    curve.push(vec![
        0.0,
        acc.upper / nn / area * 1e-3,
        0.0,
        -acc.lower / nn / area * 1e-3,
        (acc.tilt / nn).to_degrees(),
    ]);
    let sheared = shear(&mut rig, spec, (&phase, y_ref), &mut curve, ctl, progress, &mut done)?;
    let cancelled = sheared.cancelled;
    Ok((Some(shear_test(spec, &rig, sigma_kpa, cons, sheared, curve)), cancelled))
}

impl Scenario for DirectShearSpec {
    type Outcome = DirectShearResult;
    fn validate(&self) -> Result<(), ScenarioError> {
        DirectShearSpec::validate(self)
    }
    fn run(&self, ctl: &RunControl) -> Result<DirectShearResult, ScenarioError> {
        run(self, ctl)
    }
    /// The shear speed.
    fn at_speed(&self, factor: Real) -> Self {
        let mut s = self.clone();
        s.shear_speed_m_per_s *= factor;
        s
    }
    /// The direct shear test has no jitter option (its default packing is a lattice).
    fn jittered(&self, _k: u64) -> Option<Self> {
        None
    }
}
