//! The retaining-wall (lateral earth pressure) test, paper §3-4.
//!
//! A backfill of `layers × columns` rods of diameter `d` rests on a fixed floor between a fixed
//! left wall and the retaining wall on the right. It is settled under gravity (K0 is read there),
//! then the retaining wall translates at constant speed away from the soil (**active**) or into it
//! (**passive**). Both branches start from the same settled state (a copy of the world).
//!
//! `K_h = 2F/(γ·H²·t)`: F the horizontal wall force (N), γ the measured bulk unit weight
//! (total weight / (W·H·t), N/m³), H the backfill height, t the rod length. The wall is also cut
//! into height bins for the pressure profile, and the height of the resultant is reported.
//! Coulomb (Rankine when δ = 0) coefficients are computed for the direct-shear φ (45.9° in the
//! paper) or any φ the user gives, with δ = atan(μ_wall).

use crate::common::{check_disks, mean, Curve, QuasiStatic, RunControl, ScenarioError};
use crate::scenario::Scenario;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use rodbox_contact::DampingSpec;
use rodbox_core::{check_positive, check_range, Disk, InputError, Real, Vec2};
use rodbox_packing::{HexRows, RandomSpec};
use rodbox_sim::{Rect, SimSpec, Simulation};
use rodbox_walls::{Control as WallControl, WallContact, WallSpec};
use serde::{Deserialize, Serialize};

/// The initial arrangement of the backfill.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum BackfillPacking {
    /// Square lattice of spacing d (porosity 1 - π/4 = 21.5 % for equal rods, the ordered packing
    /// nearest the paper's 20.7 %). Real rods are not exact: the paper's were 6 mm "with a
    /// precision of 0.1 mm". With `diameter_spread_m > 0` each rod's diameter is drawn uniformly
    /// from [d − spread, d] and its centre is moved uniformly within its lattice cell (by at most
    /// (d − d_i)/2 each way, so no two rods overlap); 0 gives the exact lattice, a crystal whose
    /// columns carry no lateral stress at rest.
    Square {
        /// Spread of the rod diameters (m), default 0 (exact lattice).
        #[serde(default)]
        diameter_spread_m: Real,
        /// Seed of the imperfections.
        #[serde(default)]
        seed: u64,
    },
    /// Hexagonal lattice (porosity 9.3 %; rows of `columns` and `columns - 1` rods).
    Hexagonal,
    /// Random packing at a target porosity by radius expansion, then settled under gravity.
    Random {
        /// Target porosity of the packing box (default 0.207).
        #[serde(default = "default_porosity")]
        porosity: Real,
        /// Seed.
        #[serde(default)]
        seed: u64,
        /// Size dispersion ±fraction of d (default 0).
        #[serde(default)]
        dispersion: Real,
    },
    /// Gravity deposition: the rods start on a loose jittered grid (spacing 1.25 d, ±0.1 d) above
    /// the floor, at rest, and fall and settle under gravity with their friction, as rods poured
    /// into a box. The porosity is whatever the deposition gives (reported as `settled_porosity`).
    Deposited {
        /// Seed of the jitter and of the diameters.
        #[serde(default)]
        seed: u64,
        /// Size dispersion: diameters uniform in d·[1 − dispersion, 1] (default 0).
        #[serde(default)]
        dispersion: Real,
    },
    /// Disks given explicitly (e.g. read by the CLI from a CSV of imaged rods), SI units.
    Disks {
        /// The disks.
        disks: Vec<Disk>,
    },
}

fn default_porosity() -> Real {
    0.207
}

/// How the backfill comes to rest before the wall moves.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum SettleProtocol {
    /// A drag phase (the first fifth of `settle_max_time_s`, at least 0.03 s, with a global
    /// viscous drag of time constant 10 ms), then the model's own damping until the
    /// unbalanced-force ratio is below `settle_unbalanced_ratio` or `settle_max_time_s` has passed.
    #[default]
    UnbalancedRatio,
    /// A fixed protocol, as a script-driven code settles: `drag_steps` steps with a global viscous
    /// drag `drag_n_s_per_m` on every rod (LAMMPS `fix viscous`), then `free_steps` steps with
    /// the model's own damping. Nothing is judged on the way; the unbalanced-force ratio reached
    /// is reported. `../shared/peers/lammps/wall.in` is 13 000 drag steps at 10 N·s/m, then
    /// 10 400 free steps before its 2 600-step average at rest (`rest_window_steps`).
    FixedSteps {
        /// Global viscous drag per rod during the drag phase (N·s/m).
        drag_n_s_per_m: Real,
        /// Steps with the drag.
        drag_steps: u64,
        /// Steps after the drag, before the average at rest.
        free_steps: u64,
    },
}

impl SettleProtocol {
    /// True for the default protocol (left out of a spec's JSON).
    pub fn is_default(&self) -> bool {
        *self == SettleProtocol::UnbalancedRatio
    }

    fn validate(&self) -> Result<(), ScenarioError> {
        if let SettleProtocol::FixedSteps { drag_n_s_per_m, drag_steps, free_steps } = *self {
            check_range("settle.drag_n_s_per_m", drag_n_s_per_m, 0.0, 1e9, "N s/m")?;
            let steps = drag_steps.saturating_add(free_steps);
            check_range("settle.drag_steps + settle.free_steps", steps as Real, 1.0, 1e9, "steps")?;
        }
        Ok(())
    }
}

fn default_rest_window() -> u64 {
    500
}
fn is_default_rest_window(n: &u64) -> bool {
    *n == default_rest_window()
}

/// Which branches to run after settling.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum WallMode {
    /// Only settle and report K0.
    AtRest,
    /// Active branch.
    Active,
    /// Passive branch.
    Passive,
    /// Both branches from the same settled state.
    #[default]
    Both,
}

/// Theory inputs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TheorySpec {
    /// Macroscopic friction angle for Coulomb (deg); the paper's direct-shear fit: 45.9.
    #[serde(default = "default_phi")]
    pub phi_deg: Real,
}

fn default_phi() -> Real {
    45.9
}

impl Default for TheorySpec {
    fn default() -> Self {
        Self { phi_deg: default_phi() }
    }
}

/// The retaining-wall test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallTestSpec {
    /// Model (material, damping, gravity); default Table 1 with gravity and local damping 0.7.
    #[serde(default)]
    pub model: SimSpec,
    /// Rod diameter (m), default 0.006.
    #[serde(default = "default_diameter_m")]
    pub diameter: Real,
    /// Rods per layer, default 100.
    #[serde(default = "default_columns")]
    pub columns: usize,
    /// Layers, default 20.
    #[serde(default = "default_layers")]
    pub layers: usize,
    /// Initial packing.
    #[serde(default = "default_packing")]
    pub packing: BackfillPacking,
    /// Branches to run.
    #[serde(default)]
    pub mode: WallMode,
    /// Active wall speed (m/s), away from the soil.
    #[serde(default = "default_active_speed")]
    pub active_speed_m_per_s: Real,
    /// Passive wall speed (m/s), into the soil.
    #[serde(default = "default_passive_speed")]
    pub passive_speed_m_per_s: Real,
    /// Active branch ends at this dH/H.
    #[serde(default = "default_active_ratio")]
    pub active_max_ratio: Real,
    /// Passive branch ends at this dH/H.
    #[serde(default = "default_passive_ratio")]
    pub passive_max_ratio: Real,
    /// Local damping coefficient α of the loading branches (dimensionless, 0..1), default 0.
    /// Settling uses `model.local_damping` (PFC's 0.7 by default: fast to rest). While the wall
    /// moves, local damping acts as a drag on every rod that moves with the wall: with PFC's 0.7
    /// the passive K depended on the wall speed even at inertial numbers near 1e-4 (K_p peak 3.76
    /// / 2.46 / 1.76 at 5 / 2.5 / 1.25 mm/s, docs/validation.md), so the branches rely on the
    /// contact dashpots below instead.
    #[serde(default)]
    pub loading_local_damping: Real,
    /// Critical damping ratio of the contact dashpots, normal and tangential (dimensionless,
    /// 0..1), default 0.2, used when `model.material.contact.damping` is `none` (Table 1 gives no
    /// damping). Without dashpots the stiff contacts ring forever and the backfill never comes to
    /// rest (kinetic energy bursts of 1e-5 J, unbalanced-force ratio 1e-2 after settling); with
    /// them it does (1e-10 J, 5e-5), and the passive K no longer moves with the wall speed.
    #[serde(default = "default_contact_damping")]
    pub contact_damping_ratio: Real,
    /// Moves every rod of the initial packing by up to this distance (m) in x and y, seeded by
    /// `jitter_seed`; default 0. A jitter of 1e-6 d changes nothing physical but lets the chaotic
    /// failure of a granular assembly take another path: `certify` uses it to measure a run's own
    /// scatter.
    #[serde(default)]
    pub initial_jitter_m: Real,
    /// Seed of `initial_jitter_m`.
    #[serde(default)]
    pub jitter_seed: u64,
    /// Friction coefficient of the retaining wall (δ = atan μ); default 0 (smooth).
    #[serde(default)]
    pub wall_friction: Real,
    /// Height bins of the pressure profile.
    #[serde(default = "default_profile_bins")]
    pub profile_bins: usize,
    /// Settling ends when the unbalanced-force ratio drops below this.
    #[serde(default = "default_settle_ratio")]
    pub settle_unbalanced_ratio: Real,
    /// Settling time limit (s of simulated time).
    #[serde(default = "default_settle_time")]
    pub settle_max_time_s: Real,
    /// How the backfill is brought to rest: by default until the unbalanced-force ratio is below
    /// `settle_unbalanced_ratio`; `fixed_steps` replays a script's fixed protocol (a peer code's
    /// input file) step for step. Left out of the JSON when it is the default, so existing
    /// specs keep their text (and a study run its key).
    #[serde(default, skip_serializing_if = "SettleProtocol::is_default")]
    pub settle: SettleProtocol,
    /// Time steps over which the wall force at rest is averaged for K0, default 500.
    #[serde(default = "default_rest_window", skip_serializing_if = "is_default_rest_window")]
    pub rest_window_steps: u64,
    /// Number of K_h samples per branch.
    #[serde(default = "default_samples")]
    pub samples: usize,
    /// Theory inputs.
    #[serde(default)]
    pub theory: TheorySpec,
}

/// Rod diameter of the paper (m); shared by the backfill scenarios.
pub(crate) fn default_diameter_m() -> Real {
    0.006
}
fn default_columns() -> usize {
    100
}
fn default_layers() -> usize {
    20
}
/// The paper's random backfill at 20.7 %; shared by the backfill scenarios.
pub(crate) fn default_packing() -> BackfillPacking {
    BackfillPacking::Random { porosity: default_porosity(), seed: 0, dispersion: 0.0 }
}
fn default_active_speed() -> Real {
    0.001
}
fn default_passive_speed() -> Real {
    0.005
}
fn default_active_ratio() -> Real {
    0.01
}
fn default_passive_ratio() -> Real {
    0.10
}
/// Critical damping ratio of the contact dashpots; shared by the backfill scenarios.
pub(crate) fn default_contact_damping() -> Real {
    0.2
}
fn default_profile_bins() -> usize {
    10
}
fn default_settle_ratio() -> Real {
    2e-3
}
fn default_settle_time() -> Real {
    1.0
}
fn default_samples() -> usize {
    200
}

impl Default for WallTestSpec {
    /// The paper's wall test, as a scenario file that gives no field.
    fn default() -> Self {
        WallTestSpec {
            model: SimSpec::default(),
            diameter: default_diameter_m(),
            columns: default_columns(),
            layers: default_layers(),
            packing: default_packing(),
            mode: WallMode::default(),
            active_speed_m_per_s: default_active_speed(),
            passive_speed_m_per_s: default_passive_speed(),
            active_max_ratio: default_active_ratio(),
            passive_max_ratio: default_passive_ratio(),
            loading_local_damping: 0.0,
            contact_damping_ratio: default_contact_damping(),
            initial_jitter_m: 0.0,
            jitter_seed: 0,
            wall_friction: 0.0,
            profile_bins: default_profile_bins(),
            settle_unbalanced_ratio: default_settle_ratio(),
            settle_max_time_s: default_settle_time(),
            settle: SettleProtocol::default(),
            rest_window_steps: default_rest_window(),
            samples: default_samples(),
            theory: TheorySpec::default(),
        }
    }
}

impl WallTestSpec {
    /// Checks every field, naming it on error.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        self.model.validate()?;
        check_positive("diameter", self.diameter, "m")?;
        crate::common::count_in("columns", self.columns, 2, 100_000)?;
        crate::common::count_in("layers", self.layers, 2, 100_000)?;
        crate::limits::check_rods(&[("columns", self.columns), ("layers", self.layers)])?;
        check_positive("active_speed_m_per_s", self.active_speed_m_per_s, "m/s")?;
        check_positive("passive_speed_m_per_s", self.passive_speed_m_per_s, "m/s")?;
        check_range("active_max_ratio", self.active_max_ratio, 1e-5, 0.5, "")?;
        check_range("passive_max_ratio", self.passive_max_ratio, 1e-5, 0.5, "")?;
        check_range("wall_friction", self.wall_friction, 0.0, 10.0, "")?;
        check_range("loading_local_damping", self.loading_local_damping, 0.0, 1.0, "")?;
        check_range("contact_damping_ratio", self.contact_damping_ratio, 0.0, 1.0, "")?;
        check_range("initial_jitter_m", self.initial_jitter_m, 0.0, 0.01 * self.diameter, "m")?;
        check_range("profile_bins", self.profile_bins as Real, 1.0, 1000.0, "")?;
        check_range("samples", self.samples as Real, 10.0, 100_000.0, "")?;
        check_range("settle_unbalanced_ratio", self.settle_unbalanced_ratio, 1e-8, 1.0, "")?;
        check_positive("settle_max_time_s", self.settle_max_time_s, "s")?;
        crate::limits::check_duration("settle_max_time_s", "settle_max_time_s", self.settle_max_time_s)?;
        self.settle.validate()?;
        check_range("rest_window_steps", self.rest_window_steps as Real, 1.0, 1e7, "steps")?;
        let h = self.layers as Real * self.diameter;
        for (name, ratio, speed) in [
            ("active", self.active_max_ratio, self.active_speed_m_per_s),
            ("passive", self.passive_max_ratio, self.passive_speed_m_per_s),
        ] {
            crate::limits::check_duration(
                &format!("{name}_speed_m_per_s"),
                &format!(
                    "{name}_max_ratio × H / {name}_speed_m_per_s (H ≈ layers × diameter) = {ratio} × {h:.4} m / {speed} m/s"
                ),
                ratio * h / speed,
            )?;
        }
        check_range("theory.phi_deg", self.theory.phi_deg, 1.0, 89.0, "deg")?;
        if self.model.gravity.y >= 0.0 {
            return Err(InputError::Invalid {
                field: "model.gravity".into(),
                message: "the wall test needs gravity pointing down (negative y)".into(),
            }
            .into());
        }
        self.packing.validate(self.diameter)?;
        if let BackfillPacking::Disks { disks } = &self.packing {
            check_disks_in_box(disks, self.columns as Real * self.diameter)?;
        }
        Ok(())
    }
}

impl BackfillPacking {
    /// Checks the packing's own fields for rods of diameter `diameter` (m), naming the field on
    /// error (`packing.porosity`, …); shared by every scenario that builds a backfill.
    pub fn validate(&self, diameter: Real) -> Result<(), InputError> {
        match self {
            BackfillPacking::Square { diameter_spread_m, .. } => {
                check_range("packing.diameter_spread_m", *diameter_spread_m, 0.0, 0.2 * diameter, "m")?;
            }
            BackfillPacking::Deposited { dispersion, .. } => {
                check_range("packing.dispersion", *dispersion, 0.0, 0.5, "")?;
            }
            BackfillPacking::Random { porosity, dispersion, .. } => {
                check_range("packing.porosity", *porosity, 0.12, 0.6, "")?;
                check_range("packing.dispersion", *dispersion, 0.0, 0.5, "")?;
            }
            BackfillPacking::Disks { disks } => {
                if disks.is_empty() {
                    return Err(InputError::Invalid { field: "packing.disks".into(), message: "no disks".into() });
                }
            }
            BackfillPacking::Hexagonal => {}
        }
        Ok(())
    }
}

/// Refuses given disks that [`check_disks`] refuses or that lie outside the box `0 ≤ x ≤ width`,
/// `y ≥ 0` (the box is `columns × diameter` wide). A rod may touch a wall by up to a quarter of its
/// radius, as a settled rod pressed against it does.
fn check_disks_in_box(disks: &[Disk], width: Real) -> Result<(), ScenarioError> {
    check_disks("packing.disks", disks)?;
    for (k, d) in disks.iter().enumerate() {
        let slack = 0.25 * d.radius;
        let inside =
            d.pos.x - d.radius >= -slack && d.pos.x + d.radius <= width + slack && d.pos.y - d.radius >= -slack;
        if !inside {
            return Err(InputError::Invalid {
                field: format!("packing.disks[{k}] (rod {} in file order)", k + 1),
                message: format!(
                    "the rod at x = {:.6} m, y = {:.6} m (radius {:.6} m) lies outside the box 0 ≤ x ≤ {width:.6} m \
                     (columns × diameter), y ≥ 0 m",
                    d.pos.x, d.pos.y, d.radius
                ),
            }
            .into());
        }
    }
    Ok(())
}

/// One loading branch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Branch {
    /// `active` or `passive`.
    pub direction: String,
    /// Wall speed (m/s).
    pub speed_m_per_s: Real,
    /// Columns `displacement_ratio` (dH/H, +: away from soil), `k_h`, `wall_force_n`,
    /// `resultant_height_ratio` (height of the resultant / H at the sample instant; 0 when no
    /// rod touches the wall then), `wall_vertical_force_n` (the backfill's vertical force on the
    /// wall, + up, averaged like `wall_force_n`: what wall friction carries, 0 on a frictionless
    /// wall; a two-axis load cell records it).
    pub curve: Curve,
    /// Limit value: active = mean K_h over the last quarter of the displacement; passive = the
    /// same (the residual).
    pub k_large_displacement: Real,
    /// Extreme of the smoothed curve: min for active, max for passive.
    pub k_extreme: Real,
    /// dH/H at which the smoothed extreme occurs.
    pub ratio_at_extreme: Real,
    /// Largest single sample (passive: the raw peak, saw-tooth included).
    pub k_raw_extreme: Real,
    /// Pressure profile at the end: columns `depth_m`, `sigma_h_kpa`.
    pub profile: Curve,
    /// Inertial number of the branch.
    pub quasi_static: QuasiStatic,
    /// Steps run.
    pub steps: u64,
    /// Wall-clock seconds.
    pub wall_s: Real,
    /// The engine error that ended the branch early (NaN, lost particle), if any.
    #[serde(default)]
    pub stopped_by: Option<String>,
}

/// Result of the wall test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WallTestResult {
    /// The spec with defaults filled in.
    pub spec: WallTestSpec,
    /// Particles.
    pub particles: usize,
    /// Backfill height H (m) after settling.
    pub height_m: Real,
    /// Box width W (m).
    pub width_m: Real,
    /// Bulk unit weight γ (N/m³).
    pub unit_weight_n_per_m3: Real,
    /// Porosity of the packing before settling and how it is defined.
    pub packing_porosity: Real,
    /// Definition of `packing_porosity`.
    pub packing_porosity_definition: String,
    /// Porosity of the settled backfill in an interior window (2 d from the walls and the top).
    pub settled_porosity: Real,
    /// At-rest coefficient after settling.
    pub k0: Real,
    /// At-rest pressure profile (`depth_m`, `sigma_h_kpa`).
    pub k0_profile: Curve,
    /// Unbalanced-force ratio at the end of settling.
    pub settle_unbalanced_ratio: Real,
    /// Settling simulated time (s).
    pub settle_time_s: Real,
    /// Active limit K_a (large displacement), if run.
    pub ka: Option<Real>,
    /// Passive peak (smoothed), if run.
    pub kp_peak: Option<Real>,
    /// Passive value at large displacement, if run.
    pub kp_residual: Option<Real>,
    /// Wall friction angle δ (deg).
    pub delta_deg: Real,
    /// Coulomb K_a for theory.phi_deg and δ.
    pub coulomb_ka: Option<Real>,
    /// Coulomb K_p for theory.phi_deg and δ (None where the planar-wedge formula breaks down).
    pub coulomb_kp: Option<Real>,
    /// Rankine K_a.
    pub rankine_ka: Real,
    /// Rankine K_p.
    pub rankine_kp: Real,
    /// Jaky K0 = 1 - sin φ.
    pub jaky_k0: Real,
    /// The branches run.
    pub branches: Vec<Branch>,
    /// True when the run was cancelled before the end.
    pub partial: bool,
    /// Time step (s).
    pub dt_s: Real,
    /// Wall-clock seconds of the whole run.
    pub wall_s: Real,
    /// Notes on anything a reader must know (flags, fallbacks).
    pub notes: Vec<String>,
}

const RIGHT: &str = "retaining_wall";

/// A seeded offset with each component uniform in [-a, a] (x drawn first).
pub fn uniform_offset(rng: &mut Pcg64, a: Real) -> Vec2 {
    let x = a * (2.0 * rng.gen::<Real>() - 1.0);
    Vec2::new(x, a * (2.0 * rng.gen::<Real>() - 1.0))
}

/// The initial disks of `spec.packing` for `spec.columns × spec.layers` rods of `spec.diameter`
/// (lower-left corner at the origin), with the packing porosity and its definition. Only the
/// packing, geometry and `model` fields are read (the biaxial test reuses it).
pub fn build_disks(spec: &WallTestSpec) -> Result<(Vec<Disk>, Real, String), ScenarioError> {
    let d = spec.diameter;
    Ok(match &spec.packing {
        BackfillPacking::Square { diameter_spread_m, seed } => {
            let p = rodbox_packing::square(spec.columns, spec.layers, d, Vec2::ZERO);
            if *diameter_spread_m > 0.0 {
                let mut rng = Pcg64::seed_from_u64(*seed);
                let mut disks = p.disks;
                let mut solid = 0.0;
                for k in &mut disks {
                    let di = d - diameter_spread_m * rng.gen::<Real>();
                    k.radius = 0.5 * di;
                    k.pos += uniform_offset(&mut rng, 0.5 * (d - di));
                    solid += std::f64::consts::PI * k.radius * k.radius;
                }
                let box_area = spec.columns as Real * spec.layers as Real * d * d;
                (
                    disks,
                    1.0 - solid / box_area,
                    "1 - (rod area) / (columns·d × layers·d), the lattice box; rods of diameters in [d - spread, d]"
                        .into(),
                )
            } else {
                (p.disks, p.porosity, p.porosity_definition)
            }
        }
        BackfillPacking::Hexagonal => {
            let p = rodbox_packing::hexagonal(spec.columns, spec.layers, d, HexRows::Alternating, Vec2::ZERO);
            (p.disks, p.porosity, p.porosity_definition)
        }
        BackfillPacking::Random { porosity, seed, dispersion } => {
            let rs = RandomSpec {
                n: spec.columns * spec.layers,
                diameter: d,
                dispersion: *dispersion,
                porosity: *porosity,
                width: spec.columns as Real * d,
                seed: *seed,
                // frictionless growth: the box porosity is then reached without jamming stresses;
                // the backfill gets its friction when it settles under gravity
                friction: Some(0.0),
            };
            let mut m = spec.model;
            m.dt = None;
            let p = rodbox_packing::random(&rs, &m)?;
            (p.disks, p.porosity, p.porosity_definition)
        }
        BackfillPacking::Deposited { seed, dispersion } => {
            let mut rng = Pcg64::seed_from_u64(*seed);
            let n = spec.columns * spec.layers;
            let sp = 1.25 * d;
            let per_row = ((spec.columns as Real * d - d) / sp).floor() as usize + 1;
            let mut disks = Vec::with_capacity(n);
            let mut solid = 0.0;
            for k in 0..n {
                let (i, j) = (k % per_row, k / per_row);
                let di = d * (1.0 - dispersion * rng.gen::<Real>());
                let jit = uniform_offset(&mut rng, 0.1 * d);
                let pos =
                    Vec2::new(0.5 * d + 0.1 * d + i as Real * sp + jit.x, 0.5 * d + 0.1 * d + j as Real * sp + jit.y);
                solid += std::f64::consts::PI * 0.25 * di * di;
                disks.push(Disk::at_rest(pos, 0.5 * di));
            }
            let rows = n.div_ceil(per_row) as Real;
            let box_area = spec.columns as Real * d * (rows * sp + 0.2 * d);
            (
                disks,
                1.0 - solid / box_area,
                "1 - (rod area) / (width × height of the loose grid before deposition)".into(),
            )
        }
        BackfillPacking::Disks { disks } => (disks.clone(), Real::NAN, "not computed for given disks".into()),
    })
}

fn walls(width: Real, height: Real, wall_mu: Real) -> Vec<WallSpec> {
    let top = 3.0 * height;
    let mut right = WallSpec::fixed(RIGHT, Vec2::new(width, 0.0), Vec2::new(width, top));
    right.contact = WallContact { kn: None, ks: None, mu: wall_mu };
    vec![
        WallSpec::fixed("floor", Vec2::new(-0.05 * width, 0.0), Vec2::new(1.6 * width, 0.0)),
        WallSpec::fixed("left", Vec2::new(0.0, 0.0), Vec2::new(0.0, top)),
        right,
    ]
}

/// Backfill height: mean over `bins` column strips of the highest disk top.
fn backfill_height(w: &Simulation, x0: Real, x1: Real, bins: usize) -> Real {
    let mut top = vec![0.0_f64; bins];
    for i in 0..w.len() {
        let x = w.p.x[i];
        if x < x0 || x > x1 {
            continue;
        }
        let b = (((x - x0) / (x1 - x0)) * bins as Real) as usize;
        let b = b.min(bins - 1);
        top[b] = top[b].max(w.p.y[i] + w.p.radius[i]);
    }
    mean(&top)
}

/// Horizontal pressure profile on the wall: `depth_m`, `sigma_h_kpa`.
fn profile(w: &Simulation, wall: usize, height: Real, bins: usize) -> Curve {
    let mut f = vec![0.0; bins];
    for c in w.wall_contacts(wall) {
        let z = height - c.point.y;
        let b = ((z / height) * bins as Real).floor();
        let b = (b.max(0.0) as usize).min(bins - 1);
        f[b] += c.force.x.abs();
    }
    let dz = height / bins as Real;
    let t = w.spec.material.thickness;
    let mut curve = Curve::new("pressure_profile", &["depth_m", "sigma_h_kpa"]);
    for (k, fk) in f.iter().enumerate() {
        curve.push(vec![(k as Real + 0.5) * dz, fk / (dz * t) / 1e3]);
    }
    curve
}

fn resultant_height(w: &Simulation, wall: usize) -> Real {
    let cs = w.wall_contacts(wall);
    let f: Real = cs.iter().map(|c| c.force.x.abs()).sum();
    if f > 0.0 {
        cs.iter().map(|c| c.force.x.abs() * c.point.y).sum::<Real>() / f
    } else {
        0.0 // no wall contact at that instant (JSON has no NaN; documented in the curve columns)
    }
}

struct Geometry {
    width: Real,
    height: Real,
    weight: Real,
}

impl Geometry {
    fn k_of(&self, force: Real, t: Real) -> Real {
        let gamma = self.weight / (self.width * self.height * t);
        2.0 * force / (gamma * self.height * self.height * t)
    }
}

fn run_branch(
    base: &Simulation,
    spec: &WallTestSpec,
    g: &Geometry,
    active: bool,
    ctl: &RunControl,
    progress: (Real, Real),
) -> Result<(Branch, bool), ScenarioError> {
    let t0 = std::time::Instant::now();
    let mut w = base.clone();
    let wall = w.wall_index(RIGHT).expect("retaining wall");
    let speed = if active { spec.active_speed_m_per_s } else { spec.passive_speed_m_per_s };
    let max_ratio = if active { spec.active_max_ratio } else { spec.passive_max_ratio };
    let sign = if active { 1.0 } else { -1.0 };
    w.set_wall_control(wall, WallControl::Velocity { velocity: Vec2::new(sign * speed, 0.0), omega: 0.0 });
    w.set_local_damping(spec.loading_local_damping);
    let travel = max_ratio * g.height;
    let total_steps = (travel / speed / w.dt).ceil() as u64;
    let per_sample = (total_steps / spec.samples as u64).max(1);
    let th = w.spec.material.thickness;
    let mut curve = Curve::new(
        if active { "active" } else { "passive" },
        &["displacement_ratio", "k_h", "wall_force_n", "resultant_height_ratio", "wall_vertical_force_n"],
    );
    let x0 = w.walls[wall].center.x;
    let mut done = 0u64;
    let mut cancelled = false;
    let mut stopped_by = None;
    'outer: while done < total_steps {
        let (mut fsum, mut fvsum) = (0.0, 0.0);
        let n = per_sample.min(total_steps - done);
        for _ in 0..n {
            if let Err(e) = w.step() {
                // keep everything recorded so far: the branch ends here, marked partial
                stopped_by = Some(e.to_string());
                cancelled = true;
                break 'outer;
            }
            fsum += w.walls[wall].force.x;
            fvsum += w.walls[wall].force.y;
        }
        done += n;
        let f = fsum / n as Real;
        let ratio = (w.walls[wall].center.x - x0) / g.height;
        curve.push(vec![ratio, g.k_of(f, th), f, resultant_height(&w, wall) / g.height, fvsum / n as Real]);
        ctl.observe(
            &w,
            if active { "active" } else { "passive" },
            curve.rows.len() - 1,
            total_steps.div_ceil(per_sample) as usize,
        );
        ctl.report(
            progress.0 + progress.1 * done as Real / total_steps as Real,
            if active { "active" } else { "passive" },
        );
        if ctl.cancelled() {
            cancelled = true;
            break;
        }
    }
    let k = curve.column("k_h").unwrap_or_default();
    let r = curve.column("displacement_ratio").unwrap_or_default();
    let q = k.len().saturating_sub((k.len() / 4).max(1));
    let k_large = if k.is_empty() { 0.0 } else { mean(&k[q..]) };
    let s = rodbox_theory::moving_average(&k, (spec.samples / 50).max(1));
    let (mut ie, mut ke) = (0, if active { Real::INFINITY } else { Real::NEG_INFINITY });
    for (i, &v) in s.iter().enumerate() {
        if (active && v < ke) || (!active && v > ke) {
            ke = v;
            ie = i;
        }
    }
    let raw = if active {
        k.iter().copied().fold(Real::INFINITY, Real::min)
    } else {
        k.iter().copied().fold(Real::NEG_INFINITY, Real::max)
    };
    // quasi-static: shear rate ~ v/H, pressure ~ mean vertical stress γH/2 (passive: K_p·γH/2)
    let p_mean = 0.5 * g.weight / (g.width * th) * if active { 1.0 } else { ke.max(1.0) };
    let qs = QuasiStatic::new(speed / g.height, spec.diameter, p_mean, w.spec.material.density);
    let prof = profile(&w, wall, g.height, spec.profile_bins);
    Ok((
        Branch {
            direction: if active { "active".into() } else { "passive".into() },
            speed_m_per_s: speed,
            k_large_displacement: k_large,
            k_extreme: ke,
            ratio_at_extreme: r.get(ie).copied().unwrap_or(Real::NAN),
            k_raw_extreme: raw,
            profile: prof,
            quasi_static: qs,
            steps: done,
            wall_s: t0.elapsed().as_secs_f64(),
            stopped_by,
            curve,
        },
        cancelled,
    ))
}

/// The wall test's Verlet skin when the model sets none, in rod diameters (the engine's
/// default is 0.1). The backfill moves far less than a skin between list builds in every phase,
/// so a thinner skin only drops far candidates: the results are the same bits (a candidate that
/// does not touch gives zeros and restarts its history, see `ContactModel::force`), and the
/// paper-size test runs in ~0.92x the time (docs/performance.md).
const WALL_SKIN_D: Real = 0.05;

/// The backfill (jittered if asked) in its box, the box width, and the packing's porosity with its
/// definition.
fn build_world(spec: &WallTestSpec) -> Result<(Simulation, Real, Real, String), ScenarioError> {
    let (mut disks, packing_porosity, packing_def) = build_disks(spec)?;
    if spec.initial_jitter_m > 0.0 {
        let mut rng = Pcg64::seed_from_u64(spec.jitter_seed);
        for d in &mut disks {
            d.pos += uniform_offset(&mut rng, spec.initial_jitter_m);
        }
    }
    let width = spec.columns as Real * spec.diameter;
    let h0 = disks.iter().map(|d| d.pos.y + d.radius).fold(0.0, Real::max);
    let mut model = spec.model;
    model.skin = model.skin.or(Some(WALL_SKIN_D * spec.diameter));
    if model.material.contact.damping == DampingSpec::None && spec.contact_damping_ratio > 0.0 {
        let r = spec.contact_damping_ratio;
        model.material.contact.damping = DampingSpec::CriticalRatio { normal: r, tangential: r };
    }
    if matches!(spec.packing, BackfillPacking::Random { .. }) {
        // a generated random packing is relaxed by the engine but may be pre-stressed (overlaps of
        // 1-5 % of r in small boxes); the drag phase of settling below dissipates that energy
        model.initial_overlap_tolerance = model.initial_overlap_tolerance.max(0.2);
    }
    let w = Simulation::new(model, &disks, &walls(width, h0, spec.wall_friction))?;
    Ok((w, width, packing_porosity, packing_def))
}

/// Settles under gravity by `spec.settle`: (settled, cancelled). A fixed protocol counts as
/// settled when it has run its steps.
fn settle(w: &mut Simulation, spec: &WallTestSpec, ctl: &RunControl) -> Result<(bool, bool), ScenarioError> {
    ctl.report(0.02, "settling");
    match spec.settle {
        SettleProtocol::UnbalancedRatio => settle_to_ratio(w, spec, ctl),
        SettleProtocol::FixedSteps { drag_n_s_per_m, drag_steps, free_steps } => {
            let total = (drag_steps + free_steps).max(1) as Real;
            for (drag, steps) in [(drag_n_s_per_m, drag_steps), (spec.model.viscous_drag, free_steps)] {
                w.set_viscous_drag(drag);
                let mut left = steps;
                while left > 0 {
                    let n = left.min(2000);
                    w.run(n)?;
                    left -= n;
                    ctl.report(0.02 + 0.13 * w.steps as Real / total, "settling");
                    if ctl.cancelled() {
                        return Ok((false, true));
                    }
                }
            }
            Ok((true, false))
        }
    }
}

/// Settles under gravity until the unbalanced-force ratio is small: (settled, cancelled).
fn settle_to_ratio(w: &mut Simulation, spec: &WallTestSpec, ctl: &RunControl) -> Result<(bool, bool), ScenarioError> {
    let max_steps = (spec.settle_max_time_s / w.dt) as u64;
    let chunk = 2000;
    // the first fifth of settling (at least 0.03 s) runs with a global viscous drag of time
    // constant 10 ms, which dissipates the small pre-stress of a generated random packing
    let mean_mass = w.p.mass.iter().sum::<Real>() / w.len().max(1) as Real;
    let drag_steps = ((0.2 * spec.settle_max_time_s).max(0.03) / w.dt) as u64;
    w.set_viscous_drag(mean_mass / 0.01);
    while w.steps < max_steps {
        w.run(chunk)?;
        if w.steps >= drag_steps {
            w.set_viscous_drag(spec.model.viscous_drag);
        }
        if w.steps > drag_steps + 10 * chunk && w.unbalanced_force_ratio() < spec.settle_unbalanced_ratio {
            return Ok((true, false));
        }
        ctl.report(0.02 + 0.13 * w.steps as Real / max_steps as Real, "settling");
        if ctl.cancelled() {
            return Ok((false, true));
        }
    }
    Ok((false, false))
}

/// The settled state: K0 from the mean wall force over a short window at rest, its pressure
/// profile, the porosity of an interior window, and the theory for `theory.phi_deg`. The branches
/// are left to [`run_branches`].
fn at_rest(
    w: &mut Simulation,
    spec: &WallTestSpec,
    width: Real,
    packing: (Real, String),
    (partial, mut notes): (bool, Vec<String>),
    ctl: &RunControl,
) -> Result<(WallTestResult, Geometry), ScenarioError> {
    let ubr = w.unbalanced_force_ratio();
    let settle_time = w.time;
    let height = backfill_height(w, 0.0, width, (spec.columns / 5).max(1));
    let weight: Real = w.p.mass.iter().sum::<Real>() * w.spec.gravity.length();
    let g = Geometry { width, height, weight };
    let th = w.spec.material.thickness;
    let wall = w.wall_index(RIGHT).expect("retaining wall");
    let mut f0 = 0.0;
    let nwin = spec.rest_window_steps;
    for _ in 0..nwin {
        w.step()?;
        f0 += w.walls[wall].force.x;
    }
    let k0 = g.k_of(f0 / nwin as Real, th);
    ctl.observe(w, "at_rest", 0, 1);
    let k0_profile = profile(w, wall, height, spec.profile_bins);
    let d = spec.diameter;
    let window = Rect::new(Vec2::new(2.0 * d, 2.0 * d), Vec2::new(width - 2.0 * d, (height - 2.0 * d).max(3.0 * d)));
    let settled_porosity = w.porosity(&window);
    let phi = spec.theory.phi_deg;
    let delta = spec.wall_friction.atan().to_degrees();
    let theory_err = |e: rodbox_theory::TheoryError| ScenarioError::Theory(e.to_string());
    let coulomb_ka = rodbox_theory::coulomb_ka(phi, delta.min(phi)).ok();
    let coulomb_kp = match rodbox_theory::coulomb_kp(phi, delta.min(phi)) {
        Ok(v) => Some(v),
        Err(e) => {
            notes.push(format!("Coulomb K_p not available: {e}"));
            None
        }
    };
    let result = WallTestResult {
        spec: spec.clone(),
        particles: w.len(),
        height_m: height,
        width_m: width,
        unit_weight_n_per_m3: weight / (width * height * th),
        packing_porosity: packing.0,
        packing_porosity_definition: packing.1,
        settled_porosity,
        k0,
        k0_profile,
        settle_unbalanced_ratio: ubr,
        settle_time_s: settle_time,
        ka: None,
        kp_peak: None,
        kp_residual: None,
        delta_deg: delta,
        coulomb_ka,
        coulomb_kp,
        rankine_ka: rodbox_theory::rankine_ka(phi).map_err(theory_err)?,
        rankine_kp: rodbox_theory::rankine_kp(phi).map_err(theory_err)?,
        jaky_k0: rodbox_theory::jaky_k0(phi).map_err(theory_err)?,
        branches: Vec::new(),
        partial,
        dt_s: w.dt,
        wall_s: 0.0,
        notes,
    };
    Ok((result, g))
}

/// Runs the branches of `spec.mode` (active, then passive), each from the settled world `w`,
/// into `result`.
fn run_branches(
    w: &Simulation,
    spec: &WallTestSpec,
    g: &Geometry,
    result: &mut WallTestResult,
    ctl: &RunControl,
) -> Result<(), ScenarioError> {
    let mut dirs = Vec::new();
    if matches!(spec.mode, WallMode::Active | WallMode::Both) {
        dirs.push(true);
    }
    if matches!(spec.mode, WallMode::Passive | WallMode::Both) {
        dirs.push(false);
    }
    // progress weights by planned travel time
    let times: Vec<Real> = dirs
        .iter()
        .map(|&a| {
            if a {
                spec.active_max_ratio / spec.active_speed_m_per_s
            } else {
                spec.passive_max_ratio / spec.passive_speed_m_per_s
            }
        })
        .collect();
    let tsum: Real = times.iter().sum();
    let mut start = 0.15;
    for (k, &active) in dirs.iter().enumerate() {
        if result.partial {
            break;
        }
        let share = 0.85 * times[k] / tsum;
        let (b, cancelled) = run_branch(w, spec, g, active, ctl, (start, share))?;
        start += share;
        if active {
            result.ka = Some(b.k_large_displacement);
        } else {
            result.kp_peak = Some(b.k_extreme);
            result.kp_residual = Some(b.k_large_displacement);
        }
        if b.quasi_static.flagged {
            result.notes.push(format!(
                "{} branch: inertial number {:.2e} exceeds {:.0e}; the result may depend on the wall speed",
                b.direction,
                b.quasi_static.inertial_number,
                QuasiStatic::LIMIT
            ));
        }
        if let Some(e) = &b.stopped_by {
            result.notes.push(format!("{} branch stopped early: {e}", b.direction));
        }
        result.branches.push(b);
        result.partial |= cancelled;
    }
    Ok(())
}

/// Runs the wall test.
pub fn run(spec: &WallTestSpec, ctl: &RunControl) -> Result<WallTestResult, ScenarioError> {
    spec.validate()?;
    let t0 = std::time::Instant::now();
    let mut notes = Vec::new();
    ctl.report(0.0, "packing");
    let (mut w, width, packing_porosity, packing_def) = build_world(spec)?;
    let (settled, partial) = settle(&mut w, spec, ctl)?;
    if !settled && !partial {
        notes.push(format!(
            "settling stopped at the time limit {} s with unbalanced-force ratio {:.2e} (target {:.1e})",
            spec.settle_max_time_s,
            w.unbalanced_force_ratio(),
            spec.settle_unbalanced_ratio
        ));
    }
    let (mut result, g) = at_rest(&mut w, spec, width, (packing_porosity, packing_def), (partial, notes), ctl)?;
    run_branches(&w, spec, &g, &mut result, ctl)?;
    result.wall_s = t0.elapsed().as_secs_f64();
    ctl.report(1.0, "done");
    Ok(result)
}

impl Scenario for WallTestSpec {
    type Outcome = WallTestResult;
    fn validate(&self) -> Result<(), ScenarioError> {
        WallTestSpec::validate(self)
    }
    fn run(&self, ctl: &RunControl) -> Result<WallTestResult, ScenarioError> {
        run(self, ctl)
    }
    /// Both wall speeds.
    fn at_speed(&self, factor: Real) -> Self {
        let mut s = self.clone();
        s.active_speed_m_per_s *= factor;
        s.passive_speed_m_per_s *= factor;
        s
    }
    fn jittered(&self, k: u64) -> Option<Self> {
        let mut s = self.clone();
        s.initial_jitter_m = 1e-6 * self.diameter;
        s.jitter_seed = self.jitter_seed.wrapping_add(k);
        Some(s)
    }
}
