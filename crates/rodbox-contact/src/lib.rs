//! # rodbox-contact
//!
//! Contact laws between two disks, or a disk and a wall, as in LAMMPS' `granular` and YADE:
//! geometry (overlap, normal, relative velocity) is computed once per contact by the solver, then
//! fixed slots are evaluated in order: **normal → damping → tangential (Coulomb) → rolling**, with an
//! optional **cohesion** term. The whole law is chosen once per run from a serde-tagged
//! [`ContactLawSpec`]; the solver is generic over [`ContactModel`] and so the hot loop is
//! monomorphised for the chosen law and contains no per-contact dispatch.
//!
//! ## The paper's law (default, [`ContactLaw`])
//! With overlap `Un > 0`, normal `n` (from particle i to particle j) and tangent `t = perp(n)`:
//!
//! * normal: `Fn = kn·Un` (no tension from the spring: out of contact every force is zero);
//! * damping: a dashpot `-c_n·v_n` (and `-c_t·v_t`), with `c = 2β·sqrt(m_eff·k)` for a critical
//!   damping ratio β, or `c = γ·m_eff` for LAMMPS' `mass_velocity` form;
//! * tangential: incremental, `ΔFs = -ks·v_t·Δt`, stored as a scalar in the contact frame, so it
//!   rotates with the contact; Coulomb slip `|Fs| <= μ·Fn` with `μ = tan(φ_interior)`;
//! * rolling (off by default): a PFC `rrlinear`-type moment, `ΔM = -k_r·ω_rel·Δt`,
//!   `k_r = ks·R̄²`, `|M| <= μ_r·R̄·Fn`;
//! * cohesion (off by default): a constant pull-off force `F0` along `-n` while in contact
//!   (DMT-like), which also raises the Coulomb limit to `μ·(Fn + F0)`.
//!
//! ## Hertz-type normal law (off by default, [`NormalSpec::Hertz`])
//! `Fn = k_h·Un^1.5` with `k_h = kn/sqrt(U_ref)`: the law is given by the stiffness `kn` it has
//! (as a secant, `Fn/Un`) at a reference overlap `U_ref`, so that it can be compared with Table 1's
//! kn at the overlaps of a test (choose `U_ref` = the typical overlap, `F_ref/kn`). Softer than the
//! linear spring below `U_ref`, stiffer above. With `mindlin` (default) the tangential stiffness
//! scales like the contact width of a Hertz contact, `ks_eff = ks·sqrt(Un/U_ref)` (Mindlin:
//! `k_t ∝ a ∝ sqrt(Un)`, so the ratio of tangential to normal tangent stiffness stays constant);
//! the history then stores the tangential spring's force *at the reference stiffness* (`ks·ξ`,
//! ξ the elastic tangential displacement), so the force `ks_eff·ξ` shrinks as the contact unloads
//! (Mindlin-Deresiewicz' "rescale"), and never grows out of a spring that was not loaded.
//!
//! **Time step.** Beyond `U_max` (default `4·U_ref`) the force continues linearly with the tangent
//! stiffness it has at `U_max` (C¹), and the tangential stiffness stops growing there. Hence
//! [`ContactModel::normal_stiffness`] = `1.5·k_h·sqrt(U_max)` and
//! [`ContactModel::shear_stiffness`] = `ks·sqrt(U_max/U_ref)` bound the tangent stiffnesses at
//! **every** overlap, and the engine's Gershgorin time-step bound stays safe whatever overlaps
//! occur (tested: `hertz_stiffness_bounds_every_overlap`). The law is exactly Hertz only while
//! overlaps stay below `U_max`: pick `U_max` above the largest overlap expected (a dense test at
//! σ_n has overlaps of order `σ_n·d·t/kn`).
//!
//! Forces returned are those acting **on particle j** in the (n, t) frame; the solver applies the
//! opposite to particle i.
#![warn(missing_docs)]

use rodbox_core::{check_positive, check_range, InputError, Real};
use serde::{Deserialize, Serialize};

/// The normal slot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
#[non_exhaustive]
pub enum NormalSpec {
    /// `Fn = kn·Un` (N), kn in N/m.
    Linear {
        /// Normal stiffness (N/m).
        kn: Real,
    },
    /// Hertz-type `Fn = k_h·Un^1.5`, `k_h = kn/sqrt(overlap_ref)` (N/m^1.5), continued linearly
    /// beyond `overlap_max` (see the crate docs). Walls use the same law (no radius dependence).
    Hertz {
        /// Secant stiffness `Fn/Un` at the reference overlap (N/m), comparable with Table 1's kn.
        kn: Real,
        /// Reference overlap `U_ref` (m), in (0, 1e-2].
        overlap_ref: Real,
        /// Overlap beyond which the force continues linearly (m); default `4·overlap_ref`; must be
        /// in [overlap_ref, 1].
        #[serde(default, skip_serializing_if = "Option::is_none")]
        overlap_max: Option<Real>,
        /// Mindlin-like tangential stiffness `ks·sqrt(Un/overlap_ref)` (default true); false keeps
        /// the constant ks.
        #[serde(default = "yes")]
        mindlin: bool,
    },
}

fn yes() -> bool {
    true
}

/// Default `overlap_max` of the Hertz law, in units of `overlap_ref`.
pub const HERTZ_DEFAULT_MAX_FACTOR: Real = 4.0;

impl NormalSpec {
    /// The Hertz law with the default `overlap_max` and Mindlin tangential scaling.
    pub fn hertz(kn: Real, overlap_ref: Real) -> Self {
        NormalSpec::Hertz { kn, overlap_ref, overlap_max: None, mindlin: true }
    }
}

/// The damping slot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
#[non_exhaustive]
pub enum DampingSpec {
    /// No contact damping.
    None,
    /// Viscous dashpots given as critical damping ratios: `c = 2β·sqrt(m_eff·k)`.
    CriticalRatio {
        /// Normal ratio β_n (dimensionless, 0..1).
        normal: Real,
        /// Tangential ratio β_t (dimensionless, 0..1).
        #[serde(default)]
        tangential: Real,
    },
    /// LAMMPS `mass_velocity` form: `c = γ·m_eff` (γ in 1/s).
    MassVelocity {
        /// Normal γ_n (1/s).
        gamma_n: Real,
        /// Tangential γ_t (1/s).
        #[serde(default)]
        gamma_t: Real,
    },
}

/// The tangential slot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
#[non_exhaustive]
pub enum TangentialSpec {
    /// Incremental linear spring with a Coulomb cap.
    LinearCoulomb {
        /// Shear stiffness (N/m).
        ks: Real,
        /// Friction coefficient μ = tan(φ) (dimensionless, 0..10).
        mu: Real,
    },
}

/// The rolling-resistance slot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
#[non_exhaustive]
pub enum RollingSpec {
    /// No rolling resistance.
    #[default]
    None,
    /// PFC `rrlinear`-type: `k_r = ks·R̄²`, `|M| <= mu_r·R̄·Fn`.
    Linear {
        /// Rolling-resistance coefficient μ_r (dimensionless, 0..1).
        mu_r: Real,
    },
}

/// The cohesion slot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
#[non_exhaustive]
pub enum CohesionSpec {
    /// Cohesionless.
    #[default]
    None,
    /// Constant pull-off force while in contact (DMT-like).
    ConstantPull {
        /// Pull-off force per contact (N).
        f0: Real,
    },
}

/// Which normal force caps the tangential force.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CoulombCap {
    /// `|Fs| <= μ·kn·Un` (PFC: the dashpot is a separate element).
    #[default]
    Elastic,
    /// `|Fs| <= μ·|kn·Un - c_n·v_n|` (LAMMPS `gran/hooke/history`).
    Total,
}

/// A complete contact law, chosen once per run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactLawSpec {
    /// Normal slot.
    pub normal: NormalSpec,
    /// Damping slot.
    #[serde(default = "default_damping")]
    pub damping: DampingSpec,
    /// Tangential slot.
    pub tangential: TangentialSpec,
    /// Rolling slot.
    #[serde(default)]
    pub rolling: RollingSpec,
    /// Cohesion slot.
    #[serde(default)]
    pub cohesion: CohesionSpec,
    /// Coulomb cap convention.
    #[serde(default)]
    pub coulomb_cap: CoulombCap,
}

fn default_damping() -> DampingSpec {
    DampingSpec::None
}

/// Table 1 of the paper: kn = 10.35 MN/m, ks = 1.95 MN/m, φ_interior = 20.9°.
pub const TABLE1_KN: Real = 10.35e6;
/// Table 1 shear stiffness (N/m).
pub const TABLE1_KS: Real = 1.95e6;
/// Table 1 inter-rod friction angle (degrees).
pub const TABLE1_PHI_DEG: Real = 20.9;

impl Default for ContactLawSpec {
    fn default() -> Self {
        Self::linear(TABLE1_KN, TABLE1_KS, TABLE1_PHI_DEG.to_radians().tan())
    }
}

impl ContactLawSpec {
    /// The paper's linear law without damping.
    pub fn linear(kn: Real, ks: Real, mu: Real) -> Self {
        Self {
            normal: NormalSpec::Linear { kn },
            damping: DampingSpec::None,
            tangential: TangentialSpec::LinearCoulomb { ks, mu },
            rolling: RollingSpec::None,
            cohesion: CohesionSpec::None,
            coulomb_cap: CoulombCap::Elastic,
        }
    }

    /// Same law with another damping slot.
    pub fn with_damping(mut self, d: DampingSpec) -> Self {
        self.damping = d;
        self
    }

    /// Normal stiffness (N/m): the linear kn, or the Hertz law's secant stiffness at its
    /// reference overlap.
    pub fn kn(&self) -> Real {
        match self.normal {
            NormalSpec::Linear { kn } | NormalSpec::Hertz { kn, .. } => kn,
        }
    }

    /// The stiffest tangent normal stiffness of the law at any overlap (N/m): kn for the linear
    /// spring, `1.5·k_h·sqrt(U_max)` for Hertz (what the time-step bound and a platen check need).
    pub fn max_normal_stiffness(&self) -> Real {
        self.build().normal_stiffness()
    }

    /// Shear stiffness (N/m).
    pub fn ks(&self) -> Real {
        match self.tangential {
            TangentialSpec::LinearCoulomb { ks, .. } => ks,
        }
    }

    /// Friction coefficient.
    pub fn mu(&self) -> Real {
        match self.tangential {
            TangentialSpec::LinearCoulomb { mu, .. } => mu,
        }
    }

    /// Sets the stiffnesses and friction, keeping the other slots and the kind of normal law
    /// (a Hertz law keeps its reference and largest overlaps; `kn` is then its reference secant
    /// stiffness).
    pub fn set_kn_ks_mu(&mut self, kn: Real, ks: Real, mu: Real) {
        self.normal = match self.normal {
            NormalSpec::Linear { .. } => NormalSpec::Linear { kn },
            NormalSpec::Hertz { overlap_ref, overlap_max, mindlin, .. } => {
                NormalSpec::Hertz { kn, overlap_ref, overlap_max, mindlin }
            }
        };
        self.tangential = TangentialSpec::LinearCoulomb { ks, mu };
    }

    /// Checks every number; `field` is the path of this law in the input (e.g. `material.contact`).
    pub fn validate(&self, field: &str) -> Result<(), InputError> {
        self.normal.validate(&format!("{field}.normal"))?;
        self.tangential.validate(&format!("{field}.tangential"))?;
        self.damping.validate(&format!("{field}.damping"))?;
        self.rolling.validate(&format!("{field}.rolling"))?;
        self.cohesion.validate(&format!("{field}.cohesion"))
    }

    /// Builds the hot-loop model. Callers validate first.
    pub fn build(&self) -> ContactLaw {
        ContactLaw::new(self)
    }
}

// Each slot checks its own numbers (`field` is the slot's path) and folds itself: a new variant
// is one arm in each of these matches, and the compiler lists them.

impl NormalSpec {
    fn validate(&self, field: &str) -> Result<(), InputError> {
        match *self {
            NormalSpec::Linear { kn } => check_positive(&format!("{field}.kn"), kn, "N/m"),
            NormalSpec::Hertz { kn, overlap_ref, overlap_max, .. } => {
                check_positive(&format!("{field}.kn"), kn, "N/m")?;
                check_range(&format!("{field}.overlap_ref"), overlap_ref, Real::MIN_POSITIVE, 1e-2, "m")?;
                match overlap_max {
                    Some(m) => check_range(&format!("{field}.overlap_max"), m, overlap_ref, 1.0, "m"),
                    None => Ok(()),
                }
            }
        }
    }

    /// The folded spring.
    fn law(&self) -> NormalLaw {
        match *self {
            NormalSpec::Linear { .. } => NormalLaw::Linear,
            NormalSpec::Hertz { kn, overlap_ref, overlap_max, mindlin } => NormalLaw::Hertz(HertzLaw {
                kh: kn / overlap_ref.sqrt(),
                u_max: overlap_max.unwrap_or(HERTZ_DEFAULT_MAX_FACTOR * overlap_ref),
                inv_uref: 1.0 / overlap_ref,
                mindlin,
            }),
        }
    }
}

impl TangentialSpec {
    fn validate(&self, field: &str) -> Result<(), InputError> {
        match *self {
            TangentialSpec::LinearCoulomb { ks, mu } => {
                check_positive(&format!("{field}.ks"), ks, "N/m")?;
                check_range(&format!("{field}.mu"), mu, 0.0, 10.0, "")
            }
        }
    }
}

impl DampingSpec {
    fn validate(&self, field: &str) -> Result<(), InputError> {
        match *self {
            DampingSpec::None => Ok(()),
            DampingSpec::CriticalRatio { normal, tangential } => {
                check_range(&format!("{field}.normal"), normal, 0.0, 1.0, "")?;
                check_range(&format!("{field}.tangential"), tangential, 0.0, 1.0, "")
            }
            DampingSpec::MassVelocity { gamma_n, gamma_t } => {
                check_range(&format!("{field}.gamma_n"), gamma_n, 0.0, 1e9, "1/s")?;
                check_range(&format!("{field}.gamma_t"), gamma_t, 0.0, 1e9, "1/s")
            }
        }
    }

    /// `(an, bn, at, bt)` of the dashpots `c = a·sqrt(m_eff) + b·m_eff` for stiffnesses kn, ks.
    fn coefficients(&self, kn: Real, ks: Real) -> (Real, Real, Real, Real) {
        match *self {
            DampingSpec::None => (0.0, 0.0, 0.0, 0.0),
            DampingSpec::CriticalRatio { normal, tangential } => {
                (2.0 * normal * kn.sqrt(), 0.0, 2.0 * tangential * ks.sqrt(), 0.0)
            }
            DampingSpec::MassVelocity { gamma_n, gamma_t } => (0.0, gamma_n, 0.0, gamma_t),
        }
    }
}

impl RollingSpec {
    fn validate(&self, field: &str) -> Result<(), InputError> {
        match *self {
            RollingSpec::None => Ok(()),
            RollingSpec::Linear { mu_r } => check_range(&format!("{field}.mu_r"), mu_r, 0.0, 1.0, ""),
        }
    }
}

impl CohesionSpec {
    fn validate(&self, field: &str) -> Result<(), InputError> {
        match *self {
            CohesionSpec::None => Ok(()),
            CohesionSpec::ConstantPull { f0 } => check_range(&format!("{field}.f0"), f0, 0.0, 1e9, "N"),
        }
    }
}

/// What the solver knows about one contact at one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactInput {
    /// Overlap `r_i + r_j - distance` (m); `<= 0` means no contact.
    pub overlap: Real,
    /// Normal relative velocity of j with respect to i (m/s, negative when approaching).
    pub vn: Real,
    /// Tangential relative velocity of j's contact point with respect to i's (m/s, along t).
    pub vt: Real,
    /// Relative angular velocity `ω_j - ω_i` (rad/s).
    pub w_rel: Real,
    /// Effective mass `m_i·m_j/(m_i + m_j)` (kg); the particle mass against a wall.
    pub m_eff: Real,
    /// Effective radius `r_i·r_j/(r_i + r_j)` (m); the particle radius against a wall.
    pub r_eff: Real,
}

/// Per-contact state carried from step to step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct History {
    /// Elastic tangential force on j along t (N).
    pub fs: Real,
    /// Rolling moment on j (N·m).
    pub mr: Real,
}

/// Force and moment on particle j, in the contact frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactOutput {
    /// Normal force on j along n (N); positive pushes j away from i.
    pub fnorm: Real,
    /// Tangential force on j along t (N).
    pub ft: Real,
    /// Rolling moment on j (N·m); i gets the opposite.
    pub mroll: Real,
}

/// A contact law ready for the hot loop.
///
/// Every method that the engine relies on for correctness is required, so a new law cannot
/// compile without its elastic energy and the stiffness bounds of the time step.
pub trait ContactModel: Copy + Send + Sync + 'static {
    /// Builds the model from a validated spec.
    fn from_spec(spec: &ContactLawSpec) -> Self;
    /// Evaluates the law; updates `h`. Must return all zeros and reset `h` when `c.overlap <= 0`.
    fn force(&self, c: &ContactInput, h: &mut History, dt: Real) -> ContactOutput;
    /// Elastic energy stored in the contact (J).
    fn elastic_energy(&self, overlap: Real, h: &History) -> Real;
    /// An upper bound of the tangent normal stiffness at every overlap (N/m): the critical time
    /// step is computed from it.
    fn normal_stiffness(&self) -> Real;
    /// An upper bound of the tangential stiffness at every overlap (N/m).
    fn shear_stiffness(&self) -> Real;
    /// The constants of the engine's vectorised linear pair kernel when that kernel computes
    /// this law bit for bit (the linear spring, any damping, either Coulomb cap, constant
    /// cohesion, no rolling resistance); `None` sends the run to the generic kernel, which calls
    /// [`ContactModel::force`]. Every law answers explicitly: a law that returns `Some`
    /// promises that the kernel's arithmetic (`rodbox-sim`'s `fast_pairs`) is its own.
    fn linear_kernel(&self) -> Option<LinearKernel>;
}

/// What the engine's vectorised pair kernel computes: the linear spring `Fn = kn·Un`, dashpots,
/// the incremental Coulomb spring and a constant cohesive pull, and nothing else. The fields are
/// public so that the kernel uses exactly these constants instead of folding the spec a second
/// time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearKernel {
    /// Normal stiffness (N/m).
    pub kn: Real,
    /// Shear stiffness (N/m).
    pub ks: Real,
    /// Friction coefficient.
    pub mu: Real,
    /// Normal dashpot `c_n = an·sqrt(m_eff) + bn·m_eff`: the critical-ratio part.
    pub an: Real,
    /// Normal dashpot: the mass-velocity part.
    pub bn: Real,
    /// Tangential dashpot `c_t = at·sqrt(m_eff) + bt·m_eff`: the critical-ratio part.
    pub at: Real,
    /// Tangential dashpot: the mass-velocity part.
    pub bt: Real,
    /// 1 when the Coulomb cap includes the dashpot, else 0.
    pub cap_total: Real,
    /// Cohesive pull-off force (N, 0 = off).
    pub f0: Real,
}

impl LinearKernel {
    /// Dashpot coefficients `(c_n, c_t)` (N·s/m) of a contact of effective mass `m_eff` (kg).
    #[inline(always)]
    pub fn damping_coefficients(&self, m_eff: Real) -> (Real, Real) {
        let sq = m_eff.sqrt();
        (self.an * sq + self.bn * m_eff, self.at * sq + self.bt * m_eff)
    }
}

/// The normal slot folded into constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NormalLaw {
    /// `Fn = kn·Un`, kn in [`LinearKernel::kn`].
    Linear,
    /// The Hertz-type spring.
    Hertz(HertzLaw),
}

/// The Hertz-type normal spring `Fn = k_h·Un^1.5`, continued linearly beyond `u_max`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HertzLaw {
    /// `k_h = kn/sqrt(U_ref)` (N/m^1.5).
    pub kh: Real,
    /// Overlap beyond which the force continues linearly (m).
    pub u_max: Real,
    /// `1/U_ref` (1/m).
    pub inv_uref: Real,
    /// Whether the tangential stiffness scales as `sqrt(Un/U_ref)` (Mindlin).
    pub mindlin: bool,
}

impl HertzLaw {
    /// At overlap `u > 0`: `(Fn elastic, tangent stiffness dFn/dUn, tangential scale ks_eff/ks)`.
    #[inline]
    pub fn at(&self, u: Real) -> (Real, Real, Real) {
        let ue = u.min(self.u_max);
        let sq = ue.sqrt();
        let kt = 1.5 * self.kh * sq;
        let fe = self.kh * ue * sq + kt * (u - ue);
        let s = if self.mindlin { (ue * self.inv_uref).sqrt() } else { 1.0 };
        (fe, kt, s)
    }

    /// `∫ Fn dUn` from 0 to `overlap > 0` (J), the linear continuation included.
    fn normal_energy(&self, overlap: Real) -> Real {
        let ue = overlap.min(self.u_max);
        let sq = ue.sqrt();
        let x = overlap - ue;
        0.4 * self.kh * ue * ue * sq + self.kh * ue * sq * x + 0.75 * self.kh * sq * x * x
    }

    /// The largest tangent stiffness, reached at `u_max` and kept beyond it (N/m).
    fn stiffness_bound(&self) -> Real {
        1.5 * self.kh * self.u_max.sqrt()
    }

    /// The largest tangential scale `ks_eff/ks`.
    fn shear_scale_bound(&self) -> Real {
        if self.mindlin {
            (self.u_max * self.inv_uref).sqrt()
        } else {
            1.0
        }
    }
}

/// The paper's contact law and its extensions, every slot folded into constants (see the crate
/// docs): the normal spring ([`NormalLaw`]: linear or Hertz-type), the dashpots, the incremental
/// Coulomb spring, rolling resistance and cohesion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactLaw {
    /// The linear spring's constants (the Hertz law's secant kn at its reference overlap), the
    /// dashpots, the Coulomb spring and cap, and cohesion: what the vectorised kernel computes.
    pub linear: LinearKernel,
    /// Rolling-resistance coefficient (0 = off).
    pub mu_r: Real,
    /// The normal spring.
    pub normal: NormalLaw,
}

impl ContactLaw {
    /// True when the rolling slot is active.
    pub fn has_rolling(&self) -> bool {
        self.mu_r > 0.0
    }

    /// Folds a spec into constants.
    pub fn new(spec: &ContactLawSpec) -> Self {
        let (kn, ks, mu) = (spec.kn(), spec.ks(), spec.mu());
        let (an, bn, at, bt) = spec.damping.coefficients(kn, ks);
        let mu_r = match spec.rolling {
            RollingSpec::None => 0.0,
            RollingSpec::Linear { mu_r } => mu_r,
        };
        let f0 = match spec.cohesion {
            CohesionSpec::None => 0.0,
            CohesionSpec::ConstantPull { f0 } => f0,
        };
        let cap_total = match spec.coulomb_cap {
            CoulombCap::Total => 1.0,
            CoulombCap::Elastic => 0.0,
        };
        let linear = LinearKernel { kn, ks, mu, an, bn, at, bt, cap_total, f0 };
        Self { linear, mu_r, normal: spec.normal.law() }
    }

    /// The Hertz spring, when the normal slot is one.
    pub fn hertz(&self) -> Option<&HertzLaw> {
        match &self.normal {
            NormalLaw::Hertz(h) => Some(h),
            NormalLaw::Linear => None,
        }
    }
}

impl ContactModel for ContactLaw {
    fn from_spec(spec: &ContactLawSpec) -> Self {
        Self::new(spec)
    }

    fn linear_kernel(&self) -> Option<LinearKernel> {
        // the kernel has the linear spring only (s = 1) and no rolling slot
        let linear = match self.normal {
            NormalLaw::Linear => true,
            NormalLaw::Hertz(_) => false,
        };
        (linear && !self.has_rolling()).then_some(self.linear)
    }

    #[inline(always)]
    fn force(&self, c: &ContactInput, h: &mut History, dt: Real) -> ContactOutput {
        if c.overlap <= 0.0 {
            *h = History::default();
            return ContactOutput::default();
        }
        let sq = c.m_eff.sqrt();
        let mut cn = self.linear.an * sq + self.linear.bn * c.m_eff;
        let mut ct = self.linear.at * sq + self.linear.bt * c.m_eff;
        let (fe, s) = match self.normal {
            NormalLaw::Hertz(hz) => {
                // Hertz: critical-ratio dashpots follow the local tangent stiffnesses.
                let (fe, kt, s) = hz.at(c.overlap);
                cn = self.linear.an * sq * (kt / self.linear.kn).sqrt() + self.linear.bn * c.m_eff;
                ct = self.linear.at * sq * s.sqrt() + self.linear.bt * c.m_eff;
                (fe, s)
            }
            NormalLaw::Linear => (self.linear.kn * c.overlap, 1.0),
        };
        let fd = -cn * c.vn;
        let fnorm = fe + fd - self.linear.f0;
        // Coulomb limit: on the elastic force (PFC) or the total compressive force (LAMMPS);
        // cohesion adds its pull-off force to the limit.
        let cap = self.linear.mu * ((fe + self.linear.cap_total * fd).abs() + self.linear.f0);
        // h.fs is the spring force at the reference stiffness ks; the force is s·h.fs (s = 1 for
        // the linear law, so these products are exact there).
        let mut fs = h.fs - self.linear.ks * c.vt * dt;
        let mut ft = s * fs - ct * c.vt;
        if ft.abs() > cap {
            ft = cap.copysign(ft);
            fs = (ft + ct * c.vt) / s;
        }
        h.fs = fs;
        // Rolling resistance: k_r = ks_eff·R̄², |M| <= μ_r·R̄·Fn_elastic.
        let mut mroll = 0.0;
        if self.mu_r > 0.0 {
            let kr = s * self.linear.ks * c.r_eff * c.r_eff;
            let mcap = self.mu_r * c.r_eff * fe;
            let mut m = h.mr - kr * c.w_rel * dt;
            if m.abs() > mcap {
                m = mcap.copysign(m);
            }
            h.mr = m;
            mroll = m;
        }
        ContactOutput { fnorm, ft, mroll }
    }

    fn elastic_energy(&self, overlap: Real, h: &History) -> Real {
        if overlap <= 0.0 {
            return 0.0;
        }
        match self.normal {
            // ∫ Fn dUn of the Hertz law (and its linear continuation), plus ½·ks_eff·ξ².
            NormalLaw::Hertz(hz) => {
                let (_, _, s) = hz.at(overlap);
                hz.normal_energy(overlap) + 0.5 * s * h.fs * h.fs / self.linear.ks
            }
            NormalLaw::Linear => 0.5 * self.linear.kn * overlap * overlap + 0.5 * h.fs * h.fs / self.linear.ks,
        }
    }

    /// The largest tangent normal stiffness at any overlap: kn, or `1.5·k_h·sqrt(U_max)` for Hertz.
    fn normal_stiffness(&self) -> Real {
        match self.normal {
            NormalLaw::Hertz(hz) => hz.stiffness_bound(),
            NormalLaw::Linear => self.linear.kn,
        }
    }

    /// The largest tangential stiffness at any overlap: ks, or `ks·sqrt(U_max/U_ref)` (Mindlin).
    fn shear_stiffness(&self) -> Real {
        match self.normal {
            NormalLaw::Hertz(hz) if hz.mindlin => self.linear.ks * hz.shear_scale_bound(),
            NormalLaw::Hertz(_) | NormalLaw::Linear => self.linear.ks,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn input(overlap: Real, vn: Real, vt: Real) -> ContactInput {
        ContactInput { overlap, vn, vt, w_rel: 0.0, m_eff: 0.002, r_eff: 0.0015 }
    }

    #[test]
    fn table1_defaults() {
        let s = ContactLawSpec::default();
        assert_eq!(s.kn(), 10.35e6);
        assert_eq!(s.ks(), 1.95e6);
        assert!((s.mu() - 0.38186).abs() < 1e-4);
        s.validate("material").unwrap();
    }

    #[test]
    fn bad_values_name_the_field() {
        let mut s = ContactLawSpec::default();
        s.set_kn_ks_mu(-1.0, 1.0, 0.3);
        let e = s.validate("material.contact").unwrap_err().to_string();
        assert!(e.contains("material.contact.normal.kn") && e.contains("-1"), "{e}");
        s.set_kn_ks_mu(1.0, 1.0, 11.0);
        assert!(s.validate("m").unwrap_err().to_string().contains("m.tangential.mu"));
        s.set_kn_ks_mu(1.0, Real::NAN, 0.1);
        assert!(s.validate("m").is_err());
    }

    #[test]
    fn normal_spring_is_linear_and_tensionless() {
        let m = ContactLawSpec::default().build();
        let mut h = History::default();
        let out = m.force(&input(1e-6, 0.0, 0.0), &mut h, 1e-6);
        assert!((out.fnorm - 10.35).abs() < 1e-9);
        let out = m.force(&input(-1e-6, -1.0, 1.0), &mut h, 1e-6);
        assert_eq!(out, ContactOutput::default());
    }

    #[test]
    fn shear_force_accumulates_then_slips() {
        let m = ContactLawSpec::linear(1e7, 2e6, 0.5).build();
        let mut h = History::default();
        let dt = 1e-6;
        let o = m.force(&input(1e-5, 0.0, 1e-2), &mut h, dt);
        assert!((o.ft + 2e6 * 1e-2 * dt).abs() < 1e-12);
        for _ in 0..10_000 {
            m.force(&input(1e-5, 0.0, 1e-2), &mut h, dt);
        }
        // capped at mu·Fn = 0.5 · 100 N
        assert!((h.fs + 50.0).abs() < 1e-9, "{}", h.fs);
    }

    #[test]
    fn critical_damping_ratio_coefficient() {
        let s = ContactLawSpec::linear(1e7, 2e6, 0.5)
            .with_damping(DampingSpec::CriticalRatio { normal: 0.3, tangential: 0.0 });
        let m = s.build();
        let mut h = History::default();
        let c = input(1e-9, -1.0, 0.0);
        let o = m.force(&c, &mut h, 1e-6);
        let cn = 2.0 * 0.3 * (c.m_eff * 1e7_f64).sqrt();
        assert!((o.fnorm - (1e7 * 1e-9 + cn)).abs() < 1e-9);
    }

    /// Two equal disks colliding head on, integrated by velocity Verlet with the law itself:
    /// returns (contact time, |restitution|, largest relative energy drift during the contact).
    fn collide(law: &ContactLaw, v: Real) -> (Real, Real, Real) {
        let (m, r) = (4.58e-3, 3e-3);
        let m_eff = 0.5 * m;
        let hz = *law.hertz().expect("a Hertz law");
        let (kh, u_max) = (hz.kh, hz.u_max);
        // analytic Hertz contact time, for the step
        let dmax = (1.25 * m_eff * v * v / kh).powf(0.4);
        assert!(dmax < u_max, "the test must stay in the Hertz range");
        let dt = 2.943 * dmax / v / 4000.0;
        let (mut x1, mut x2, mut v1, mut v2) = (0.0, 2.0 * r + 1e-7, 0.5 * v, -0.5 * v);
        let mut h = History::default();
        let force = |x1: Real, x2: Real, v1: Real, v2: Real, h: &mut History| {
            let c =
                ContactInput { overlap: 2.0 * r - (x2 - x1), vn: v2 - v1, vt: 0.0, w_rel: 0.0, m_eff, r_eff: 0.5 * r };
            (law.force(&c, h, dt).fnorm, c.overlap)
        };
        let e0 = 0.5 * m * (v1 * v1 + v2 * v2);
        let (mut f, mut ov) = force(x1, x2, v1, v2, &mut h);
        let (mut t, mut t_in, mut t_out, mut drift) = (0.0, None, None, 0.0f64);
        let mut ov_prev = ov;
        for _ in 0..200_000 {
            v1 -= 0.5 * dt * f / m;
            v2 += 0.5 * dt * f / m;
            x1 += dt * v1;
            x2 += dt * v2;
            (f, ov) = force(x1, x2, v1, v2, &mut h);
            v1 -= 0.5 * dt * f / m;
            v2 += 0.5 * dt * f / m;
            t += dt;
            if ov > 0.0 && ov_prev <= 0.0 {
                t_in = Some(t - dt * ov / (ov - ov_prev));
            }
            if ov <= 0.0 && ov_prev > 0.0 {
                t_out = Some(t - dt * ov / (ov - ov_prev));
                break;
            }
            if ov > 0.0 {
                let e = 0.5 * m * (v1 * v1 + v2 * v2) + law.elastic_energy(ov, &h);
                drift = drift.max((e - e0).abs() / e0);
            }
            ov_prev = ov;
        }
        let tc = t_out.expect("separated") - t_in.expect("touched");
        (tc, (v2 - v1).abs() / v, drift)
    }

    #[test]
    fn hertz_collision_time_restitution_and_energy() {
        let law = ContactLawSpec { normal: NormalSpec::hertz(10.35e6, 5e-6), ..ContactLawSpec::default() }.build();
        let m_eff = 0.5 * 4.58e-3;
        let mut times = Vec::new();
        for v in [0.05, 0.2, 0.8] {
            let (tc, e, drift) = collide(&law, v);
            // t_c = 2·δmax/v·∫0^1 (1 − x^2.5)^-1/2 dx = 2.9432·δmax/v, δmax = (5 m v²/(4 k_h))^0.4
            let analytic = 2.94325 * (1.25 * m_eff * v * v / law.hertz().expect("a Hertz law").kh).powf(0.4) / v;
            assert!((tc / analytic - 1.0).abs() < 2e-3, "v {v}: t_c {tc:.4e} vs {analytic:.4e}");
            assert!((e - 1.0).abs() < 1e-4, "restitution {e} at v {v}");
            assert!(drift < 1e-5, "energy drift {drift:.2e} at v {v}");
            times.push((v, tc));
        }
        // t_c ∝ v^(-1/5): over a factor 16 of speed the time drops by 16^0.2 = 1.741
        let slope = (times[2].1 / times[0].1).ln() / (times[2].0 / times[0].0).ln();
        assert!((slope + 0.2).abs() < 2e-3, "exponent {slope}");
    }

    #[test]
    fn hertz_secant_at_reference_and_linear_continuation() {
        let s = ContactLawSpec { normal: NormalSpec::hertz(1e7, 1e-5), ..ContactLawSpec::default() };
        let m = s.build();
        let (fe, kt, sc) = m.hertz().expect("a Hertz law").at(1e-5);
        assert!((fe / 1e-5 - 1e7).abs() < 1e-3, "secant {}", fe / 1e-5);
        assert!((kt - 1.5e7).abs() < 1e-3 && (sc - 1.0).abs() < 1e-12);
        // half the reference overlap: force (1/2)^1.5 of the reference force
        let (fh, _, sh) = m.hertz().expect("a Hertz law").at(5e-6);
        assert!((fh / 100.0 - 0.5f64.powf(1.5)).abs() < 1e-12 && (sh - 0.5f64.sqrt()).abs() < 1e-12);
        // beyond U_max = 4e-5 the force grows linearly with the tangent stiffness at U_max
        let (f1, k1, _) = m.hertz().expect("a Hertz law").at(4e-5);
        let (f2, k2, s2) = m.hertz().expect("a Hertz law").at(6e-5);
        assert!((k1 - k2).abs() < 1e-6 && ((f2 - f1) / 2e-5 - k1).abs() < 1e-3 * k1 && (s2 - 2.0).abs() < 1e-12);
        assert_eq!(s.kn(), 1e7);
        assert!((s.max_normal_stiffness() - 3e7).abs() < 1e-3);
    }

    #[test]
    fn hertz_stiffness_bounds_every_overlap() {
        for (uref, umax, mindlin) in [(1e-6, None, true), (5e-6, Some(2e-5), false), (2e-6, Some(2e-6), true)] {
            let s = ContactLawSpec {
                normal: NormalSpec::Hertz { kn: 1e7, overlap_ref: uref, overlap_max: umax, mindlin },
                ..ContactLawSpec::default()
            };
            let m = s.build();
            let (kn_max, ks_max) = (m.normal_stiffness(), m.shear_stiffness());
            let mut u: Real = 1e-10;
            while u < 1e-3 {
                let du = u * 1e-6;
                let k = (m.hertz().expect("a Hertz law").at(u + du).0 - m.hertz().expect("a Hertz law").at(u).0) / du;
                assert!(k <= kn_max * (1.0 + 1e-5), "tangent {k:.4e} > bound {kn_max:.4e} at {u:.2e}");
                assert!(m.linear.ks * m.hertz().expect("a Hertz law").at(u).2 <= ks_max * (1.0 + 1e-12));
                u *= 1.05;
            }
        }
    }

    #[test]
    fn hertz_mindlin_tangential_scales_and_unloads() {
        let s = ContactLawSpec { normal: NormalSpec::hertz(1e7, 1e-5), ..ContactLawSpec::linear(1e7, 2e6, 0.5) };
        let m = s.build();
        let dt = 1e-6;
        // same tangential displacement at a quarter of the reference overlap: half the force
        let (mut h1, mut h2) = (History::default(), History::default());
        let a = m.force(&input(1e-5, 0.0, 1e-3), &mut h1, dt).ft;
        let b = m.force(&input(2.5e-6, 0.0, 1e-3), &mut h2, dt).ft;
        assert!((b / a - 0.5).abs() < 1e-12, "{a} {b}");
        assert!((a + 2e6 * 1e-3 * dt).abs() < 1e-12);
        // unloading the normal overlap with no tangential motion lowers the tangential force
        let c = m.force(&input(2.5e-6, 0.0, 0.0), &mut h1, dt).ft;
        assert!((c / a - 0.5).abs() < 1e-12);
        // the friction cone holds
        let mut h = History::default();
        for _ in 0..10_000 {
            let o = m.force(&input(2.5e-6, 0.0, 1e-1), &mut h, dt);
            assert!(o.ft.abs() <= 0.5 * m.hertz().expect("a Hertz law").at(2.5e-6).0 * (1.0 + 1e-12));
        }
    }

    #[test]
    fn hertz_spec_serde_round_trip_and_defaults() {
        let s = ContactLawSpec {
            normal: NormalSpec::Hertz { kn: 1e7, overlap_ref: 4e-6, overlap_max: Some(3e-5), mindlin: false },
            ..ContactLawSpec::default()
        };
        let j = serde_json::to_string(&s).unwrap();
        assert_eq!(serde_json::from_str::<ContactLawSpec>(&j).unwrap(), s);
        let t: ContactLawSpec = serde_json::from_str(
            r#"{"normal": {"model": "hertz", "kn": 1e7, "overlap_ref": 5e-6},
                "tangential": {"model": "linear_coulomb", "ks": 2e6, "mu": 0.4}}"#,
        )
        .unwrap();
        assert_eq!(t.normal, NormalSpec::hertz(1e7, 5e-6));
        assert!(serde_json::from_str::<ContactLawSpec>(
            r#"{"normal": {"model": "hertz", "kn": 1e7, "overlap": 5e-6}, "tangential": {"model": "linear_coulomb", "ks": 2e6, "mu": 0.4}}"#
        )
        .is_err());
        // stiffness changes keep the Hertz law and its overlaps
        let mut u = s;
        u.set_kn_ks_mu(2e7, 1e6, 0.3);
        assert_eq!(u.normal, NormalSpec::Hertz { kn: 2e7, overlap_ref: 4e-6, overlap_max: Some(3e-5), mindlin: false });
    }

    #[test]
    fn hertz_bad_values_name_field_value_and_range() {
        let bad = |normal: NormalSpec| {
            ContactLawSpec { normal, ..ContactLawSpec::default() }.validate("material.contact").unwrap_err().to_string()
        };
        let e = bad(NormalSpec::hertz(1e7, -1e-6));
        assert!(
            e.contains("material.contact.normal.overlap_ref") && e.contains("-0.000001") && e.contains("0.01"),
            "{e}"
        );
        let e = bad(NormalSpec::hertz(0.0, 1e-6));
        assert!(e.contains("material.contact.normal.kn") && e.contains("> 0"), "{e}");
        let e = bad(NormalSpec::Hertz { kn: 1e7, overlap_ref: 1e-5, overlap_max: Some(1e-6), mindlin: true });
        assert!(e.contains("material.contact.normal.overlap_max") && e.contains("0.00001"), "{e}");
        assert!(bad(NormalSpec::hertz(1e7, Real::NAN)).contains("overlap_ref"));
    }

    proptest! {
        #[test]
        fn hertz_friction_cone_and_zero_out_of_contact(
            steps in proptest::collection::vec((-2e-5f64..6e-5, -1.0f64..1.0, -1.0f64..1.0), 1..200),
            mu in 0.0f64..2.0, beta in 0.0f64..1.0, total in any::<bool>(), mindlin in any::<bool>(),
        ) {
            let mut s = ContactLawSpec::linear(1e7, 2e6, mu).with_damping(DampingSpec::CriticalRatio { normal: beta, tangential: beta });
            s.normal = NormalSpec::Hertz { kn: 1e7, overlap_ref: 1e-5, overlap_max: None, mindlin };
            if total { s.coulomb_cap = CoulombCap::Total; }
            let m = s.build();
            let mut h = History::default();
            for (ov, vn, vt) in steps {
                let c = input(ov, vn, vt);
                let o = m.force(&c, &mut h, 1e-6);
                if ov <= 0.0 {
                    prop_assert_eq!(o, ContactOutput::default());
                    prop_assert_eq!(h, History::default());
                } else {
                    let (fe, kt, _) = m.hertz().expect("a Hertz law").at(ov);
                    let fd = -2.0 * beta * (c.m_eff * kt).sqrt() * vn;
                    let fcap = if total { (fe + fd).abs() } else { fe };
                    prop_assert!(o.ft.abs() <= mu * (fcap * (1.0 + 1e-9) + 1e-12 * (fe.abs() + fd.abs())) + 1e-300);
                    prop_assert!(h.fs.is_finite());
                }
            }
        }

        #[test]
        fn friction_cone_and_zero_out_of_contact(
            steps in proptest::collection::vec((-2e-5f64..2e-5, -1.0f64..1.0, -1.0f64..1.0), 1..200),
            mu in 0.0f64..2.0, beta in 0.0f64..1.0, total in any::<bool>(),
        ) {
            let mut s = ContactLawSpec::linear(1e7, 2e6, mu).with_damping(DampingSpec::CriticalRatio { normal: beta, tangential: beta });
            if total { s.coulomb_cap = CoulombCap::Total; }
            let m = s.build();
            let mut h = History::default();
            for (ov, vn, vt) in steps {
                let c = input(ov, vn, vt);
                let o = m.force(&c, &mut h, 1e-6);
                if ov <= 0.0 {
                    prop_assert_eq!(o, ContactOutput::default());
                    prop_assert_eq!(h, History::default());
                } else {
                    let fe = 1e7 * ov;
                    let fd = -2.0 * beta * (c.m_eff * 1e7).sqrt() * vn;
                    let fcap = if total { (fe + fd).abs() } else { fe };
                    // rounding is relative to the terms of fe + fd, not to their sum: with total,
                    // fe + fd can cancel to almost nothing (a CI run found such a case)
                    prop_assert!(o.ft.abs() <= mu * (fcap + 1e-12 * (fe.abs() + fd.abs())) + 1e-300);
                }
            }
        }
    }
}
