//! # rodbox-walls
//!
//! Rigid walls made of straight segments. A wall is one rigid body (all its segments move
//! together) so that a shear-box half (floor plus two side walls) or a tilting platen is one
//! object with one force and moment record. Segments end in sharp corners: a disk near an end
//! touches the corner point, with the normal from the corner to its centre, which is how real
//! split boxes wedge rods at the split.
//!
//! Walls use the particle contact law with the wall's radius taken as infinite
//! (`m_eff = m`, `R̄ = r`), the convention of LAMMPS and PFC; their stiffness and friction may differ
//! from the particles' (default: frictionless, particle stiffness).
//!
//! Control modes ([`Control`]): fixed; prescribed velocity; a stress servo that holds a target
//! *stress* (force per wall length per out-of-plane thickness) with PFC's gain rule; and a rigid
//! platen body (translation along chosen axes and optional rotation, so it can tilt) loaded by a
//! constant force. This crate holds the geometry and the control laws; the time loop lives in
//! `rodbox-sim`.
#![warn(missing_docs)]

use rodbox_core::{check_positive, check_range, InputError, Real, Vec2};
use serde::{Deserialize, Serialize};

/// How a wall moves.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Control {
    /// Never moves.
    #[default]
    Fixed,
    /// Prescribed translation velocity (m/s) and angular velocity (rad/s).
    Velocity {
        /// Velocity (m/s).
        velocity: Vec2,
        /// Angular velocity about the wall's reference point (rad/s).
        #[serde(default)]
        omega: Real,
    },
    /// Holds a compressive stress `target_pa` on the wall by moving along `direction` (the unit
    /// direction that pushes into the material), with the PFC gain
    /// `v = α·L·t/(kn·N_c·Δt)·(σ_target - σ)`, capped at `max_speed`.
    StressServo {
        /// Target compressive stress (Pa).
        target_pa: Real,
        /// Direction of motion into the material (normalised internally).
        direction: Vec2,
        /// Relaxation factor α (0..1), default 0.5.
        #[serde(default = "half")]
        alpha: Real,
        /// Speed cap (m/s).
        max_speed: Real,
    },
    /// A free rigid body (e.g. the direct-shear platen) loaded by a constant force at its
    /// reference point.
    Platen {
        /// Mass (kg).
        mass: Real,
        /// Constant applied force (N), e.g. `(0, -σ·L·t)`.
        force: Vec2,
        /// May translate along x.
        #[serde(default)]
        free_x: bool,
        /// May translate along y.
        #[serde(default = "yes")]
        free_y: bool,
        /// May rotate (tilt).
        #[serde(default)]
        rotate: bool,
    },
}

fn half() -> Real {
    0.5
}
fn yes() -> bool {
    true
}

/// Contact properties of a wall; `None` stiffness means "same as the particles".
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct WallContact {
    /// Normal stiffness (N/m).
    #[serde(default)]
    pub kn: Option<Real>,
    /// Shear stiffness (N/m).
    #[serde(default)]
    pub ks: Option<Real>,
    /// Friction coefficient (default 0: frictionless).
    #[serde(default)]
    pub mu: Real,
}

/// A wall as described in input (world coordinates at the start).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallSpec {
    /// Name used in records and errors.
    pub name: String,
    /// Segments `[[x0, y0], [x1, y1]]` (m).
    pub segments: Vec<[Vec2; 2]>,
    /// Motion.
    #[serde(default)]
    pub control: Control,
    /// Contact properties.
    #[serde(default)]
    pub contact: WallContact,
}

impl WallSpec {
    /// A fixed one-segment wall.
    pub fn fixed(name: &str, a: Vec2, b: Vec2) -> Self {
        Self { name: name.into(), segments: vec![[a, b]], control: Control::Fixed, contact: WallContact::default() }
    }

    /// Checks geometry and control numbers; `field` is the path, e.g. `walls[2]`.
    pub fn validate(&self, field: &str) -> Result<(), InputError> {
        if self.segments.is_empty() {
            return Err(InputError::Invalid {
                field: format!("{field}.segments"),
                message: "a wall needs at least one segment".into(),
            });
        }
        for (k, s) in self.segments.iter().enumerate() {
            let f = format!("{field}.segments[{k}]");
            if !(s[0].is_finite() && s[1].is_finite()) {
                return Err(InputError::Invalid { field: f, message: "coordinates must be finite".into() });
            }
            if (s[1] - s[0]).length() <= 0.0 {
                return Err(InputError::Invalid { field: f, message: "segment has zero length".into() });
            }
        }
        if let Some(kn) = self.contact.kn {
            check_positive(&format!("{field}.contact.kn"), kn, "N/m")?;
        }
        if let Some(ks) = self.contact.ks {
            check_positive(&format!("{field}.contact.ks"), ks, "N/m")?;
        }
        check_range(&format!("{field}.contact.mu"), self.contact.mu, 0.0, 10.0, "")?;
        match self.control {
            Control::Fixed => {}
            Control::Velocity { velocity, omega } => {
                if !velocity.is_finite() || !omega.is_finite() {
                    return Err(InputError::Invalid {
                        field: format!("{field}.control"),
                        message: "velocity must be finite".into(),
                    });
                }
            }
            Control::StressServo { target_pa, direction, alpha, max_speed } => {
                check_positive(&format!("{field}.control.target_pa"), target_pa, "Pa")?;
                check_range(&format!("{field}.control.alpha"), alpha, 1e-6, 1.0, "")?;
                check_positive(&format!("{field}.control.max_speed"), max_speed, "m/s")?;
                if !(direction.is_finite() && direction.length() > 0.0) {
                    return Err(InputError::Invalid {
                        field: format!("{field}.control.direction"),
                        message: "must be a non-zero vector".into(),
                    });
                }
            }
            Control::Platen { mass, force, .. } => {
                check_positive(&format!("{field}.control.mass"), mass, "kg")?;
                if !force.is_finite() {
                    return Err(InputError::Invalid {
                        field: format!("{field}.control.force"),
                        message: "must be finite".into(),
                    });
                }
            }
        }
        Ok(())
    }
}

/// A wall during a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Wall {
    /// Name.
    pub name: String,
    /// Segment endpoints relative to the reference point, at angle 0.
    pub local: Vec<[Vec2; 2]>,
    /// Reference point (the mean of the segment midpoints at the start) (m).
    pub center: Vec2,
    /// Reference point at the start (m).
    pub center0: Vec2,
    /// Rotation since the start (rad).
    pub angle: Real,
    /// Velocity (m/s).
    pub vel: Vec2,
    /// Angular velocity (rad/s).
    pub omega: Real,
    /// Motion.
    pub control: Control,
    /// Contact properties (resolved by the solver).
    pub contact: WallContact,
    /// Force exerted by the particles on the wall in the last evaluation (N).
    pub force: Vec2,
    /// Moment of that force about `center` (N·m).
    pub moment: Real,
    /// The force on each segment (N), for pressure profiles.
    pub seg_force: Vec<Vec2>,
    /// Number of touching particles in the last evaluation.
    pub n_contacts: usize,
    /// Largest distance of any segment point from `center` (m).
    pub extent: Real,
    /// Moment of inertia of a platen (kg·m²), a thin rod of the wall's span.
    pub inertia: Real,
}

impl Wall {
    /// Builds the run-time wall from its spec.
    pub fn from_spec(spec: &WallSpec) -> Self {
        let n = spec.segments.len() as Real;
        let center = spec.segments.iter().map(|s| 0.5 * (s[0] + s[1])).sum::<Vec2>() / n;
        let local: Vec<[Vec2; 2]> = spec.segments.iter().map(|s| [s[0] - center, s[1] - center]).collect();
        let extent = local.iter().flat_map(|s| s.iter()).map(|p| p.length()).fold(0.0, Real::max);
        let inertia = match spec.control {
            Control::Platen { mass, .. } => mass * (2.0 * extent) * (2.0 * extent) / 12.0,
            _ => 0.0,
        };
        let vel = match spec.control {
            Control::Velocity { velocity, .. } => velocity,
            _ => Vec2::ZERO,
        };
        let omega = match spec.control {
            Control::Velocity { omega, .. } => omega,
            _ => 0.0,
        };
        Self {
            name: spec.name.clone(),
            seg_force: vec![Vec2::ZERO; local.len()],
            local,
            center,
            center0: center,
            angle: 0.0,
            vel,
            omega,
            control: spec.control,
            contact: spec.contact,
            force: Vec2::ZERO,
            moment: 0.0,
            n_contacts: 0,
            extent,
            inertia,
        }
    }

    /// World endpoints of segment `k`.
    #[inline]
    pub fn segment(&self, k: usize) -> (Vec2, Vec2) {
        let rot = Vec2::from_angle(self.angle);
        let s = self.local[k];
        (self.center + rot.rotate(s[0]), self.center + rot.rotate(s[1]))
    }

    /// Velocity of the wall material at world point `q` (m/s).
    #[inline]
    pub fn point_velocity(&self, q: Vec2) -> Vec2 {
        self.vel + self.omega * rodbox_core::math::perp(q - self.center)
    }

    /// Displacement of the reference point since the start (m).
    pub fn displacement(&self) -> Vec2 {
        self.center - self.center0
    }

    /// Total length of the wall's segments (m).
    pub fn length(&self) -> Real {
        self.local.iter().map(|s| (s[1] - s[0]).length()).sum()
    }

    /// True for walls whose motion is integrated from forces.
    pub fn is_dynamic(&self) -> bool {
        matches!(self.control, Control::Platen { .. })
    }

    /// Sets the velocity of kinematic and servo walls for the coming step, from the forces of the
    /// last evaluation. `kn` is the wall stiffness, `thickness` the out-of-plane thickness (m).
    pub fn update_kinematic(&mut self, dt: Real, kn: Real, thickness: Real) {
        match self.control {
            Control::Fixed => {
                self.vel = Vec2::ZERO;
                self.omega = 0.0;
            }
            Control::Velocity { velocity, omega } => {
                self.vel = velocity;
                self.omega = omega;
            }
            Control::StressServo { target_pa, direction, alpha, max_speed } => {
                let d = direction.normalize();
                let area = self.length() * thickness;
                // compressive stress: the particles push the wall against `direction`
                let sigma = -self.force.dot(d) / area;
                let nc = self.n_contacts.max(1) as Real;
                let gain = alpha * area / (kn * nc * dt);
                let v = (gain * (target_pa - sigma)).clamp(-max_speed, max_speed);
                self.vel = v * d;
                self.omega = 0.0;
            }
            Control::Platen { .. } => {}
        }
    }

    /// Half-step velocity update of a platen ("kick") from the last forces.
    pub fn kick(&mut self, half_dt: Real) {
        if let Control::Platen { mass, force, free_x, free_y, rotate } = self.control {
            let f = self.force + force;
            if free_x {
                self.vel.x += half_dt * f.x / mass;
            } else {
                self.vel.x = 0.0;
            }
            if free_y {
                self.vel.y += half_dt * f.y / mass;
            } else {
                self.vel.y = 0.0;
            }
            if rotate && self.inertia > 0.0 {
                self.omega += half_dt * self.moment / self.inertia;
            } else {
                self.omega = 0.0;
            }
        }
    }

    /// Moves the wall by its velocity over `dt`.
    pub fn drift(&mut self, dt: Real) {
        self.center += self.vel * dt;
        self.angle += self.omega * dt;
    }
}

/// Closest point of segment `(a, b)` to `p`, and the squared distance.
#[inline(always)]
pub fn closest_point(a: Vec2, b: Vec2, p: Vec2) -> (Vec2, Real) {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
    let q = a + t * ab;
    (q, (p - q).length_squared())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_point_interior_and_corner() {
        let (q, d2) = closest_point(Vec2::ZERO, Vec2::X, Vec2::new(0.5, 2.0));
        assert_eq!(q, Vec2::new(0.5, 0.0));
        assert!((d2 - 4.0).abs() < 1e-15);
        let (q, d2) = closest_point(Vec2::ZERO, Vec2::X, Vec2::new(2.0, 1.0));
        assert_eq!(q, Vec2::X);
        assert!((d2 - 2.0).abs() < 1e-15);
    }

    #[test]
    fn rotating_wall_geometry_and_velocity() {
        let spec = WallSpec::fixed("w", Vec2::new(-1.0, 0.0), Vec2::new(1.0, 0.0));
        let mut w = Wall::from_spec(&spec);
        w.omega = 1.0;
        w.drift(std::f64::consts::FRAC_PI_2);
        let (a, b) = w.segment(0);
        assert!((a - Vec2::new(0.0, -1.0)).length() < 1e-12);
        assert!((b - Vec2::new(0.0, 1.0)).length() < 1e-12);
        assert!((w.point_velocity(Vec2::new(1.0, 0.0)) - Vec2::new(0.0, 1.0)).length() < 1e-12);
        assert!((w.length() - 2.0).abs() < 1e-12);
    }

    #[test]
    fn servo_moves_towards_target() {
        let spec = WallSpec {
            control: Control::StressServo {
                target_pa: 1000.0,
                direction: Vec2::new(0.0, -1.0),
                alpha: 0.5,
                max_speed: 1.0,
            },
            ..WallSpec::fixed("top", Vec2::new(0.0, 1.0), Vec2::new(1.0, 1.0))
        };
        let mut w = Wall::from_spec(&spec);
        w.force = Vec2::ZERO; // no stress yet -> move down (into the material)
        w.update_kinematic(1e-5, 1e6, 0.1);
        assert!(w.vel.y < 0.0);
        w.force = Vec2::new(0.0, 1000.0); // particles push up with 1000 N on 0.1 m² = 10 kPa -> back off
        w.update_kinematic(1e-5, 1e6, 0.1);
        assert!(w.vel.y > 0.0);
    }

    #[test]
    fn validation_names_fields() {
        let mut s = WallSpec::fixed("w", Vec2::ZERO, Vec2::ZERO);
        assert!(s.validate("walls[0]").unwrap_err().to_string().contains("walls[0].segments[0]"));
        s.segments = vec![[Vec2::ZERO, Vec2::X]];
        s.contact.mu = -0.1;
        assert!(s.validate("walls[0]").unwrap_err().to_string().contains("walls[0].contact.mu"));
    }
}
