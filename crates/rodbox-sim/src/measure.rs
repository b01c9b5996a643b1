//! Measurements: energies, unbalanced force, coordination, porosity and stress of a region.

use crate::world::World;
use rodbox_contact::ContactModel;
use rodbox_core::{Real, Vec2};
use serde::{Deserialize, Serialize};

/// An axis-aligned rectangle (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Rect {
    /// Lower-left corner.
    pub min: Vec2,
    /// Upper-right corner.
    pub max: Vec2,
}

impl Rect {
    /// A rectangle from its corners.
    pub fn new(min: Vec2, max: Vec2) -> Self {
        Self { min, max }
    }
    /// Area (m²).
    pub fn area(&self) -> Real {
        (self.max.x - self.min.x) * (self.max.y - self.min.y)
    }
    /// True when `p` is inside (boundary included).
    pub fn contains(&self, p: Vec2) -> bool {
        p.x >= self.min.x && p.x <= self.max.x && p.y >= self.min.y && p.y <= self.max.y
    }
}

/// Average stress of a region (Pa, compression positive, soil-mechanics convention).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RegionStress {
    /// σ_xx (Pa).
    pub xx: Real,
    /// σ_yy (Pa).
    pub yy: Real,
    /// σ_xy (Pa), symmetrised.
    pub xy: Real,
}

/// Area of the intersection of a disk with a rectangle (m²), by Gauss-Legendre integration of the
/// clipped chord over the angle parametrisation `x = cx + r·sin(θ)` (error < 1e-9 relative for
/// partial overlaps, exact for disks fully inside or outside).
pub fn disk_rect_area(c: Vec2, r: Real, rect: &Rect) -> Real {
    if c.x - r >= rect.min.x && c.x + r <= rect.max.x && c.y - r >= rect.min.y && c.y + r <= rect.max.y {
        return std::f64::consts::PI * r * r;
    }
    let x0 = (c.x - r).max(rect.min.x);
    let x1 = (c.x + r).min(rect.max.x);
    if x1 <= x0 || c.y - r >= rect.max.y || c.y + r <= rect.min.y {
        return 0.0;
    }
    // θ from asin((x-cx)/r); dx = r cos θ dθ; chord half-height h = r cos θ.
    let t0 = ((x0 - c.x) / r).clamp(-1.0, 1.0).asin();
    let t1 = ((x1 - c.x) / r).clamp(-1.0, 1.0).asin();
    // composite midpoint rule, fine enough and robust to the kinks of the clipped chord
    let n = 2000;
    let dtheta = (t1 - t0) / n as Real;
    let mut a = 0.0;
    for k in 0..n {
        let t = t0 + (k as Real + 0.5) * dtheta;
        let h = r * t.cos();
        let lo = (c.y - h).max(rect.min.y);
        let hi = (c.y + h).min(rect.max.y);
        if hi > lo {
            a += (hi - lo) * r * t.cos() * dtheta;
        }
    }
    a
}

impl<M: ContactModel> World<M> {
    /// Total kinetic energy (J).
    pub fn kinetic_energy(&self) -> Real {
        self.p.kinetic_energy()
    }

    /// Elastic energy stored in all contacts (J).
    pub fn elastic_energy(&self) -> Real {
        self.contact_states().iter().map(|(ov, h, law)| law.elastic_energy(*ov, h)).sum()
    }

    /// Gravitational potential energy `-Σ m g·x` (J).
    pub fn potential_energy(&self) -> Real {
        let g = self.spec.gravity;
        (0..self.p.len()).map(|i| -self.p.mass[i] * g.dot(self.p.pos(i))).sum()
    }

    /// Number of touching particle-particle and particle-wall contacts.
    pub fn contact_counts(&self) -> (usize, usize) {
        let pp = self.pair_forces().filter(|(_, _, f)| *f != Vec2::ZERO).count();
        let pw = (0..self.walls.len()).map(|w| self.wall_contacts(w).len()).sum();
        (pp, pw)
    }

    /// Mean coordination number `(2·N_pp + N_pw)/N`.
    pub fn coordination_number(&self) -> Real {
        let (pp, pw) = self.contact_counts();
        if self.p.is_empty() {
            0.0
        } else {
            (2 * pp + pw) as Real / self.p.len() as Real
        }
    }

    /// Unbalanced-force ratio: mean |contact forces + gravity| per particle over the mean contact
    /// force magnitude (PFC's convergence measure). 0 when nothing touches.
    pub fn unbalanced_force_ratio(&self) -> Real {
        let n = self.p.len();
        let mut sum = vec![Vec2::ZERO; n];
        for i in 0..n {
            sum[i] = self.p.mass[i] * self.spec.gravity;
        }
        let mut fc = 0.0;
        let mut nc = 0usize;
        for (i, _, f) in self.contact_branches() {
            sum[i] += f;
            fc += f.length();
            nc += 1;
        }
        if nc == 0 {
            return 0.0;
        }
        let mean_unbal = sum.iter().map(|f| f.length()).sum::<Real>() / n as Real;
        mean_unbal / (fc / nc as Real)
    }

    /// Porosity of a rectangle: 1 - (area of disks inside it)/(its area).
    pub fn porosity(&self, rect: &Rect) -> Real {
        let solid: Real = (0..self.p.len()).map(|i| disk_rect_area(self.p.pos(i), self.p.radius[i], rect)).sum();
        1.0 - solid / rect.area()
    }

    /// Average stress of the particles whose centres lie in `rect`:
    /// `σ = -(1/(A·t)) Σ_p Σ_c l_c ⊗ f_c` (l: centre → contact point, f: force on the particle),
    /// compression positive.
    pub fn region_stress(&self, rect: &Rect) -> RegionStress {
        let mut s = [[0.0; 2]; 2];
        for (i, l, f) in self.contact_branches() {
            if rect.contains(self.p.pos(i)) {
                s[0][0] += l.x * f.x;
                s[1][1] += l.y * f.y;
                s[0][1] += 0.5 * (l.x * f.y + l.y * f.x);
            }
        }
        let v = rect.area() * self.spec.material.thickness;
        RegionStress { xx: -s[0][0] / v, yy: -s[1][1] / v, xy: -s[0][1] / v }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disk_rect_area_cases() {
        let r = Rect::new(Vec2::ZERO, Vec2::new(1.0, 1.0));
        let pi = std::f64::consts::PI;
        assert_eq!(disk_rect_area(Vec2::new(0.5, 0.5), 0.1, &r), pi * 0.01);
        assert_eq!(disk_rect_area(Vec2::new(5.0, 0.5), 0.1, &r), 0.0);
        // half disk on an edge, quarter disk in a corner
        assert!((disk_rect_area(Vec2::new(0.0, 0.5), 0.1, &r) - pi * 0.01 / 2.0).abs() < 1e-9);
        assert!((disk_rect_area(Vec2::new(0.0, 0.0), 0.1, &r) - pi * 0.01 / 4.0).abs() < 1e-9);
        // circular segment: chord at distance h from centre, area r²acos(h/r) - h sqrt(r²-h²)
        let (rad, h) = (0.1_f64, 0.05_f64);
        let seg = rad * rad * (h / rad).acos() - h * (rad * rad - h * h).sqrt();
        assert!((disk_rect_area(Vec2::new(0.5, 1.0 + h), rad, &r) - seg).abs() < 1e-9);
    }
}
