//! The particle store: disks of radius r and out-of-plane thickness t.
//!
//! A rod of length `t` seen end-on is a disk: mass `m = rho·π·r²·t` and moment of inertia about its
//! axis `I = m·r²/2` (a solid cylinder). One `Vec` per field keeps the integrator and the gather
//! loops streaming through memory.

use crate::{math::disk_area, Real, Vec2};
use serde::{Deserialize, Serialize};

/// One disk as users see it (input and output), SI units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Disk {
    /// Centre position (m).
    pub pos: Vec2,
    /// Radius (m).
    pub radius: Real,
    /// Velocity (m/s).
    #[serde(default)]
    pub vel: Vec2,
    /// Angular velocity about the out-of-plane axis (rad/s, counter-clockwise positive).
    #[serde(default)]
    pub omega: Real,
}

impl Disk {
    /// A disk at rest.
    pub fn at_rest(pos: Vec2, radius: Real) -> Self {
        Self { pos, radius, vel: Vec2::ZERO, omega: 0.0 }
    }
}

/// Structure-of-arrays particle store.
#[derive(Debug, Clone, Default)]
pub struct Particles {
    /// x positions (m).
    pub x: Vec<Real>,
    /// y positions (m).
    pub y: Vec<Real>,
    /// x velocities (m/s).
    pub vx: Vec<Real>,
    /// y velocities (m/s).
    pub vy: Vec<Real>,
    /// Angular velocities (rad/s).
    pub omega: Vec<Real>,
    /// Rotation angles since the start (rad).
    pub theta: Vec<Real>,
    /// Net x force of the last evaluation (N), damping included.
    pub fx: Vec<Real>,
    /// Net y force of the last evaluation (N), damping included.
    pub fy: Vec<Real>,
    /// Net torque of the last evaluation (N·m), damping included.
    pub torque: Vec<Real>,
    /// Radii (m).
    pub radius: Vec<Real>,
    /// Masses (kg).
    pub mass: Vec<Real>,
    /// Inverse masses (1/kg); 0 for a fixed particle.
    pub inv_mass: Vec<Real>,
    /// Inverse moments of inertia (1/(kg·m²)); 0 for a fixed particle.
    pub inv_inertia: Vec<Real>,
}

impl Particles {
    /// Builds the store from disks of density `density` (kg/m³) and thickness `thickness` (m).
    pub fn from_disks(disks: &[Disk], density: Real, thickness: Real) -> Self {
        let n = disks.len();
        let mut p = Particles {
            x: Vec::with_capacity(n),
            y: Vec::with_capacity(n),
            vx: Vec::with_capacity(n),
            vy: Vec::with_capacity(n),
            omega: Vec::with_capacity(n),
            theta: vec![0.0; n],
            fx: vec![0.0; n],
            fy: vec![0.0; n],
            torque: vec![0.0; n],
            radius: Vec::with_capacity(n),
            mass: Vec::with_capacity(n),
            inv_mass: Vec::with_capacity(n),
            inv_inertia: Vec::with_capacity(n),
        };
        for d in disks {
            let m = density * disk_area(d.radius) * thickness;
            let inertia = 0.5 * m * d.radius * d.radius;
            p.x.push(d.pos.x);
            p.y.push(d.pos.y);
            p.vx.push(d.vel.x);
            p.vy.push(d.vel.y);
            p.omega.push(d.omega);
            p.radius.push(d.radius);
            p.mass.push(m);
            p.inv_mass.push(1.0 / m);
            p.inv_inertia.push(1.0 / inertia);
        }
        p
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Position of particle `i`.
    #[inline]
    pub fn pos(&self, i: usize) -> Vec2 {
        Vec2::new(self.x[i], self.y[i])
    }

    /// Velocity of particle `i`.
    #[inline]
    pub fn vel(&self, i: usize) -> Vec2 {
        Vec2::new(self.vx[i], self.vy[i])
    }

    /// Moment of inertia of particle `i` (kg·m²).
    pub fn inertia(&self, i: usize) -> Real {
        if self.inv_inertia[i] > 0.0 {
            1.0 / self.inv_inertia[i]
        } else {
            Real::INFINITY
        }
    }

    /// The particles back as user-facing disks.
    pub fn to_disks(&self) -> Vec<Disk> {
        (0..self.len())
            .map(|i| Disk { pos: self.pos(i), radius: self.radius[i], vel: self.vel(i), omega: self.omega[i] })
            .collect()
    }

    /// Total kinetic energy, translational plus rotational (J), summed in index order.
    pub fn kinetic_energy(&self) -> Real {
        let mut e = 0.0;
        for i in 0..self.len() {
            let m = self.mass[i];
            e += 0.5 * m * (self.vx[i] * self.vx[i] + self.vy[i] * self.vy[i]);
            if self.inv_inertia[i] > 0.0 {
                e += 0.5 * self.omega[i] * self.omega[i] / self.inv_inertia[i];
            }
        }
        e
    }

    /// Reorders every field by `order` (new index k holds old particle `order[k]`).
    pub fn permute(&mut self, order: &[u32]) {
        fn apply(v: &mut Vec<Real>, order: &[u32]) {
            let old = std::mem::take(v);
            *v = order.iter().map(|&k| old[k as usize]).collect();
        }
        for v in [
            &mut self.x,
            &mut self.y,
            &mut self.vx,
            &mut self.vy,
            &mut self.omega,
            &mut self.theta,
            &mut self.fx,
            &mut self.fy,
            &mut self.torque,
            &mut self.radius,
            &mut self.mass,
            &mut self.inv_mass,
            &mut self.inv_inertia,
        ] {
            apply(v, order);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rod_mass_and_inertia() {
        let d = Disk::at_rest(Vec2::ZERO, 0.003);
        let p = Particles::from_disks(&[d], 2702.0, 0.06);
        let m = 2702.0 * std::f64::consts::PI * 0.003 * 0.003 * 0.06;
        assert!((p.mass[0] - m).abs() < 1e-15);
        assert!((p.inertia(0) - 0.5 * m * 0.003 * 0.003).abs() < 1e-20);
        // the worked example's numbers (meta.json): m = 4.584e-3 kg, I = 2.063e-8 kg m^2
        assert!((p.mass[0] - 4.583835e-3).abs() < 1e-8);
        assert!((p.inertia(0) - 2.0627e-8).abs() < 1e-11);
    }

    #[test]
    fn permute_moves_all_fields() {
        let disks: Vec<Disk> = (0..3).map(|i| Disk::at_rest(Vec2::new(i as f64, 0.0), 0.1 * (i + 1) as f64)).collect();
        let mut p = Particles::from_disks(&disks, 1000.0, 1.0);
        p.permute(&[2, 0, 1]);
        assert_eq!(p.x, vec![2.0, 0.0, 1.0]);
        assert!((p.radius[0] - 0.3).abs() < 1e-15);
        assert!(p.mass[0] > p.mass[1]);
    }
}
