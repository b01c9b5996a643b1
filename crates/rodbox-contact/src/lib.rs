//! # rodbox-contact
//!
//! Contact laws between two disks, or a disk and a wall, as in LAMMPS' `granular` and YADE:
//! geometry (overlap, normal, relative velocity) is computed once per contact by the solver, then
//! fixed slots are evaluated in order: **normal → damping → tangential (Coulomb) → rolling**, with an
//! optional **cohesion** term. The whole law is chosen once per run from a serde-tagged
//! [`ContactLawSpec`]; the solver is generic over [`ContactModel`] and so the hot loop is
//! monomorphised for the chosen law and contains no per-contact dispatch.
//!
//! ## The paper's law (default, [`LinearModel`])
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

    /// Normal stiffness (N/m).
    pub fn kn(&self) -> Real {
        match self.normal {
            NormalSpec::Linear { kn } => kn,
        }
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

    /// Sets the stiffnesses and friction, keeping the other slots.
    pub fn set_kn_ks_mu(&mut self, kn: Real, ks: Real, mu: Real) {
        self.normal = NormalSpec::Linear { kn };
        self.tangential = TangentialSpec::LinearCoulomb { ks, mu };
    }

    /// Checks every number; `field` is the path of this law in the input (e.g. `material.contact`).
    pub fn validate(&self, field: &str) -> Result<(), InputError> {
        match self.normal {
            NormalSpec::Linear { kn } => check_positive(&format!("{field}.normal.kn"), kn, "N/m")?,
        }
        match self.tangential {
            TangentialSpec::LinearCoulomb { ks, mu } => {
                check_positive(&format!("{field}.tangential.ks"), ks, "N/m")?;
                check_range(&format!("{field}.tangential.mu"), mu, 0.0, 10.0, "")?;
            }
        }
        match self.damping {
            DampingSpec::None => {}
            DampingSpec::CriticalRatio { normal, tangential } => {
                check_range(&format!("{field}.damping.normal"), normal, 0.0, 1.0, "")?;
                check_range(&format!("{field}.damping.tangential"), tangential, 0.0, 1.0, "")?;
            }
            DampingSpec::MassVelocity { gamma_n, gamma_t } => {
                check_range(&format!("{field}.damping.gamma_n"), gamma_n, 0.0, 1e9, "1/s")?;
                check_range(&format!("{field}.damping.gamma_t"), gamma_t, 0.0, 1e9, "1/s")?;
            }
        }
        match self.rolling {
            RollingSpec::None => {}
            RollingSpec::Linear { mu_r } => check_range(&format!("{field}.rolling.mu_r"), mu_r, 0.0, 1.0, "")?,
        }
        match self.cohesion {
            CohesionSpec::None => {}
            CohesionSpec::ConstantPull { f0 } => check_range(&format!("{field}.cohesion.f0"), f0, 0.0, 1e9, "N")?,
        }
        Ok(())
    }

    /// Builds the hot-loop model. Callers validate first.
    pub fn build(&self) -> LinearModel {
        LinearModel::new(self)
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
pub trait ContactModel: Copy + Send + Sync + 'static {
    /// Builds the model from a validated spec.
    fn from_spec(spec: &ContactLawSpec) -> Self;
    /// Evaluates the law; updates `h`. Must return all zeros and reset `h` when `c.overlap <= 0`.
    fn force(&self, c: &ContactInput, h: &mut History, dt: Real) -> ContactOutput;
    /// Elastic energy stored in the contact (J).
    fn elastic_energy(&self, overlap: Real, h: &History) -> Real;
    /// Normal stiffness used for the time-step estimate (N/m).
    fn normal_stiffness(&self) -> Real;
    /// Shear stiffness used for the time-step estimate (N/m).
    fn shear_stiffness(&self) -> Real;
}

/// The linear law with every slot folded into a few constants (see the crate docs). The fields
/// are public so that specialised kernels (the engine's vectorised pair loop) use exactly these
/// constants instead of folding the spec a second time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearModel {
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
    /// Rolling-resistance coefficient (0 = off).
    pub mu_r: Real,
    /// Cohesive pull-off force (N, 0 = off).
    pub f0: Real,
}

impl LinearModel {
    /// Dashpot coefficients `(c_n, c_t)` (N·s/m) of a contact of effective mass `m_eff` (kg).
    #[inline(always)]
    pub fn damping_coefficients(&self, m_eff: Real) -> (Real, Real) {
        let sq = m_eff.sqrt();
        (self.an * sq + self.bn * m_eff, self.at * sq + self.bt * m_eff)
    }

    /// True when the rolling slot is active.
    pub fn has_rolling(&self) -> bool {
        self.mu_r > 0.0
    }

    /// Folds a spec into constants.
    pub fn new(spec: &ContactLawSpec) -> Self {
        let (kn, ks, mu) = (spec.kn(), spec.ks(), spec.mu());
        let (an, bn, at, bt) = match spec.damping {
            DampingSpec::None => (0.0, 0.0, 0.0, 0.0),
            DampingSpec::CriticalRatio { normal, tangential } => {
                (2.0 * normal * kn.sqrt(), 0.0, 2.0 * tangential * ks.sqrt(), 0.0)
            }
            DampingSpec::MassVelocity { gamma_n, gamma_t } => (0.0, gamma_n, 0.0, gamma_t),
        };
        let mu_r = match spec.rolling {
            RollingSpec::None => 0.0,
            RollingSpec::Linear { mu_r } => mu_r,
        };
        let f0 = match spec.cohesion {
            CohesionSpec::None => 0.0,
            CohesionSpec::ConstantPull { f0 } => f0,
        };
        let cap_total = if spec.coulomb_cap == CoulombCap::Total { 1.0 } else { 0.0 };
        Self { kn, ks, mu, an, bn, at, bt, cap_total, mu_r, f0 }
    }
}

impl ContactModel for LinearModel {
    fn from_spec(spec: &ContactLawSpec) -> Self {
        Self::new(spec)
    }

    #[inline(always)]
    fn force(&self, c: &ContactInput, h: &mut History, dt: Real) -> ContactOutput {
        if c.overlap <= 0.0 {
            *h = History::default();
            return ContactOutput::default();
        }
        let sq = c.m_eff.sqrt();
        let cn = self.an * sq + self.bn * c.m_eff;
        let ct = self.at * sq + self.bt * c.m_eff;
        let fe = self.kn * c.overlap;
        let fd = -cn * c.vn;
        let fnorm = fe + fd - self.f0;
        // Coulomb limit: on the elastic force (PFC) or the total compressive force (LAMMPS);
        // cohesion adds its pull-off force to the limit.
        let cap = self.mu * ((fe + self.cap_total * fd).abs() + self.f0);
        let mut fs = h.fs - self.ks * c.vt * dt;
        let mut ft = fs - ct * c.vt;
        if ft.abs() > cap {
            ft = cap.copysign(ft);
            fs = ft + ct * c.vt;
        }
        h.fs = fs;
        // Rolling resistance: k_r = ks·R̄², |M| <= μ_r·R̄·Fn_elastic.
        let mut mroll = 0.0;
        if self.mu_r > 0.0 {
            let kr = self.ks * c.r_eff * c.r_eff;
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
        0.5 * self.kn * overlap * overlap + 0.5 * h.fs * h.fs / self.ks
    }

    fn normal_stiffness(&self) -> Real {
        self.kn
    }

    fn shear_stiffness(&self) -> Real {
        self.ks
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

    proptest! {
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
                    prop_assert!(o.ft.abs() <= mu * fcap * (1.0 + 1e-12) + 1e-300);
                }
            }
        }
    }
}
