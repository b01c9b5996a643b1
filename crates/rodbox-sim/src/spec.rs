//! Serde descriptions of a model (material, damping, time step).

use rodbox_contact::ContactLawSpec;
use rodbox_core::{check_positive, check_range, InputError, Real, Vec2};
use serde::{Deserialize, Serialize};

/// Particle material (SI units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    /// Density (kg/m³); Table 1: 2702 (aluminium).
    #[serde(default = "default_density")]
    pub density: Real,
    /// Out-of-plane thickness, the rod length (m); default 0.06.
    #[serde(default = "default_thickness")]
    pub thickness: Real,
    /// Particle-particle contact law; default Table 1 (kn = 10.35 MN/m, ks = 1.95 MN/m, φ = 20.9°).
    #[serde(default)]
    pub contact: ContactLawSpec,
}

fn default_density() -> Real {
    2702.0
}
fn default_thickness() -> Real {
    0.06
}

impl Default for MaterialSpec {
    fn default() -> Self {
        Self { density: default_density(), thickness: default_thickness(), contact: ContactLawSpec::default() }
    }
}

/// Everything about a run that is not geometry.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimSpec {
    /// Material.
    #[serde(default)]
    pub material: MaterialSpec,
    /// Gravity (m/s²); default (0, -9.81).
    #[serde(default = "default_gravity")]
    pub gravity: Vec2,
    /// PFC local damping coefficient α (0..1); default 0.7.
    #[serde(default = "default_local_damping")]
    pub local_damping: Real,
    /// Global viscous drag per particle (N·s/m); default 0.
    #[serde(default)]
    pub viscous_drag: Real,
    /// Time step (s); `None` = `dt_safety` × the estimated critical step.
    #[serde(default)]
    pub dt: Option<Real>,
    /// Fraction of the critical step used when `dt` is not given; default 0.5.
    #[serde(default = "default_safety")]
    pub dt_safety: Real,
    /// Verlet skin (m); `None` = 0.1 × the mean diameter (the retaining-wall test sets 0.05 × the
    /// rod diameter). The skin picks the candidate pairs only, never the results.
    #[serde(default)]
    pub skin: Option<Real>,
    /// Overlap allowed at the start, as a fraction of the smaller radius; default 0.01.
    #[serde(default = "default_overlap_tol")]
    pub initial_overlap_tolerance: Real,
    /// Friction of the rod ends on the side plates of a rig (off by default).
    #[serde(default)]
    pub end_friction: EndFriction,
}

/// Coulomb friction of the rod ends on the rig's side plates (glass or acrylic sheets that hold
/// the rods of an analog soil in their plane).
///
/// Each rod is pressed on the plates with `pressure_pa` over both end faces (area `2πr²`), so it
/// feels a friction force of at most `F = mu·pressure_pa·2πr²` against its in-plane velocity and a
/// friction torque of at most `(2/3)·F·r` against its spin (a uniformly pressed disk face).
/// A scenario sets `pressure_pa` from its loading, e.g. a lateral coefficient times the normal
/// stress of a direct shear test, which makes the end friction proportional to the normal stress.
/// Stick is exact: the friction is applied as an implicit velocity projection at each half kick
/// (`v ← v·max(0, 1 − h·F/(m|v|))`), which never reverses a velocity and holds a particle at rest
/// while the other forces on it stay below `F`. The friction is not part of the stored forces.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct EndFriction {
    /// Friction coefficient of rod end on plate μ_end (dimensionless, 0..10); 0 = off.
    #[serde(default)]
    pub mu: Real,
    /// Pressure of the rod ends on the plates (Pa).
    #[serde(default)]
    pub pressure_pa: Real,
}

impl EndFriction {
    /// Largest friction force on a rod of radius `r` (N): `mu·pressure·2πr²`.
    pub fn force_cap(&self, r: Real) -> Real {
        self.mu * self.pressure_pa * 2.0 * std::f64::consts::PI * r * r
    }
    /// True when the friction acts.
    pub fn is_on(&self) -> bool {
        self.mu > 0.0 && self.pressure_pa > 0.0
    }
}

fn default_gravity() -> Vec2 {
    Vec2::new(0.0, -9.81)
}
fn default_local_damping() -> Real {
    0.7
}
fn default_safety() -> Real {
    0.5
}
fn default_overlap_tol() -> Real {
    0.01
}

impl Default for SimSpec {
    fn default() -> Self {
        Self {
            material: MaterialSpec::default(),
            gravity: default_gravity(),
            local_damping: default_local_damping(),
            viscous_drag: 0.0,
            dt: None,
            dt_safety: default_safety(),
            skin: None,
            initial_overlap_tolerance: default_overlap_tol(),
            end_friction: EndFriction::default(),
        }
    }
}

impl SimSpec {
    /// Checks every number, naming the field on error.
    pub fn validate(&self) -> Result<(), InputError> {
        check_positive("material.density", self.material.density, "kg/m^3")?;
        check_positive("material.thickness", self.material.thickness, "m")?;
        self.material.contact.validate("material.contact")?;
        if !self.gravity.is_finite() {
            return Err(InputError::Invalid { field: "gravity".into(), message: "must be finite".into() });
        }
        check_range("local_damping", self.local_damping, 0.0, 1.0, "")?;
        check_range("viscous_drag", self.viscous_drag, 0.0, 1e9, "N s/m")?;
        if let Some(dt) = self.dt {
            check_positive("dt", dt, "s")?;
        }
        check_range("dt_safety", self.dt_safety, 1e-6, 1.0, "")?;
        if let Some(s) = self.skin {
            check_positive("skin", s, "m")?;
        }
        check_range("initial_overlap_tolerance", self.initial_overlap_tolerance, 0.0, 0.5, "(fraction of radius)")?;
        check_range("end_friction.mu", self.end_friction.mu, 0.0, 10.0, "")?;
        check_range("end_friction.pressure_pa", self.end_friction.pressure_pa, 0.0, 1e9, "Pa")?;
        Ok(())
    }
}
