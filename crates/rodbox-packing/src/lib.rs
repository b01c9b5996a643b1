//! # rodbox-packing
//!
//! Initial particle arrangements, reproducible from a seed:
//!
//! * exact lattices: [`hexagonal`] (interior porosity `1 - π/(2√3)` = 9.31 %, the paper's dense
//!   direct-shear specimen) and [`square`] (`1 - π/4` = 21.46 %, the ordered packing nearest the
//!   paper's 20.7 % backfill);
//! * [`random`]: a random packing at a target porosity by radius expansion in a rigid box, using
//!   the rodbox engine itself to relax overlaps (so the packing is in contact equilibrium with the
//!   same law the run will use);
//! * [`parse_csv`]: positions and radii imaged from real rods (`x_m,y_m,radius_m`, or with an `id`
//!   column, or in mm by header), refusing non-finite numbers, non-positive radii and rods that
//!   overlap by more than 10 % of a radius, each refusal naming the CSV line ([`csv_io`]); the
//!   CSV syntax layer ([`csv_table`]) is shared with the recording readers of rodbox-diagnose.
//!
//! Porosity is always reported with its definition: for lattices the exact value of the infinite
//! lattice, for random packings `1 - Σπr²/A_box` of the packing box.
#![warn(missing_docs)]

pub mod csv_io;
pub mod csv_table;

pub use csv_io::{parse_csv, read_packing_csv, PackingCsv, PackingCsvError, MAX_OVERLAP_FRACTION};

use rand::{Rng, SeedableRng};
use rodbox_core::{check_positive, check_range, Disk, InputError, Real, Vec2};
use rodbox_sim::{Rect, SimSpec, Simulation};
use rodbox_walls::WallSpec;
use serde::{Deserialize, Serialize};

/// Errors of packing generation.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PackingError {
    /// Bad numbers.
    #[error(transparent)]
    Input(#[from] InputError),
    /// The engine failed while relaxing the packing.
    #[error("packing relaxation failed: {0}")]
    Sim(#[from] rodbox_sim::SimError),
    /// A packing CSV is refused.
    #[error(transparent)]
    Csv(#[from] PackingCsvError),
}

/// Exact interior porosity of the hexagonal (triangular) lattice of touching equal disks.
pub fn hex_porosity() -> Real {
    1.0 - std::f64::consts::PI / (2.0 * 3.0_f64.sqrt())
}

/// Exact interior porosity of the square lattice of touching equal disks.
pub fn square_porosity() -> Real {
    1.0 - std::f64::consts::PI / 4.0
}

/// A generated packing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Packing {
    /// The disks.
    pub disks: Vec<Disk>,
    /// Porosity (dimensionless, 0..1).
    pub porosity: Real,
    /// How `porosity` is defined.
    pub porosity_definition: String,
    /// Bounding box of the disks (m).
    pub bounds: Rect,
}

fn bounds(disks: &[Disk]) -> Rect {
    let mut lo = Vec2::splat(Real::INFINITY);
    let mut hi = Vec2::splat(Real::NEG_INFINITY);
    for d in disks {
        lo = lo.min(d.pos - d.radius);
        hi = hi.max(d.pos + d.radius);
    }
    Rect::new(lo, hi)
}

/// How the rows of a hexagonal lattice end.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum HexRows {
    /// `nx` and `nx - 1` disks in alternate rows, every even row touching both sides of a box of
    /// width `nx·d` (the paper's 10/9/10/... specimen).
    #[default]
    Alternating,
    /// `nx` disks in every row, odd rows shifted by `d/2` (needs a box of width `(nx + ½)·d`).
    Full,
}

/// A hexagonal lattice of touching disks of diameter `d`, rows `y_j = r + j·d·√3/2` above
/// `origin` (the lower-left corner of the box), even rows `x_i = r + i·d`.
pub fn hexagonal(nx: usize, ny: usize, d: Real, rows: HexRows, origin: Vec2) -> Packing {
    let r = 0.5 * d;
    let dy = d * 3.0_f64.sqrt() / 2.0;
    let mut disks = Vec::new();
    for j in 0..ny {
        let odd = j % 2 == 1;
        let count = if odd && rows == HexRows::Alternating { nx.saturating_sub(1) } else { nx };
        for i in 0..count {
            let x = r + i as Real * d + if odd { r } else { 0.0 };
            disks.push(Disk::at_rest(origin + Vec2::new(x, r + j as Real * dy), r));
        }
    }
    let b = bounds(&disks);
    Packing {
        disks,
        porosity: hex_porosity(),
        porosity_definition: "exact interior porosity of the infinite hexagonal lattice, 1 - pi/(2 sqrt 3)".into(),
        bounds: b,
    }
}

/// A square lattice of touching disks of diameter `d` above `origin`.
pub fn square(nx: usize, ny: usize, d: Real, origin: Vec2) -> Packing {
    let r = 0.5 * d;
    let mut disks = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            disks.push(Disk::at_rest(origin + Vec2::new(r + i as Real * d, r + j as Real * d), r));
        }
    }
    let b = bounds(&disks);
    Packing {
        disks,
        porosity: square_porosity(),
        porosity_definition: "exact interior porosity of the infinite square lattice, 1 - pi/4".into(),
        bounds: b,
    }
}

/// The LAMMPS peer bed (`shared/peers/lammps/bed.in`): disks of diameter `diameter` on a hexagonal
/// lattice of spacing `spacing`, rows at `y = k·spacing·√3/2` (k = 1, 2, …), odd k with `nx` disks
/// at `x = spacing/2 + i·spacing`, even k with `nx - 1` at `x = (i + 1)·spacing`; `ny + 1` rows.
pub fn lammps_bed(nx: usize, ny: usize, spacing: Real, diameter: Real) -> Vec<Disk> {
    let dy = spacing * 3.0_f64.sqrt() / 2.0;
    let h = ny as Real * spacing * 0.866_025_4 + spacing;
    let mut disks = Vec::new();
    let mut k = 1;
    while k as Real * dy <= h {
        let odd = k % 2 == 1;
        let count = if odd { nx } else { nx - 1 };
        for i in 0..count {
            let x = if odd { 0.5 * spacing + i as Real * spacing } else { (i + 1) as Real * spacing };
            disks.push(Disk::at_rest(Vec2::new(x, k as Real * dy), 0.5 * diameter));
        }
        k += 1;
    }
    disks
}

/// A random packing request.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomSpec {
    /// Number of disks.
    pub n: usize,
    /// Mean diameter (m).
    pub diameter: Real,
    /// Uniform size dispersion: diameters in `d·(1 ± dispersion)` (0 = monodisperse).
    #[serde(default)]
    pub dispersion: Real,
    /// Target porosity of the box (0..1); the paper's random backfill: 0.207.
    pub porosity: Real,
    /// Box width (m); the height follows from the porosity.
    pub width: Real,
    /// Seed of the PCG64 generator.
    #[serde(default)]
    pub seed: u64,
    /// Friction during relaxation (default: the run's law friction).
    #[serde(default)]
    pub friction: Option<Real>,
}

impl RandomSpec {
    /// Checks numbers.
    pub fn validate(&self, field: &str) -> Result<(), InputError> {
        if self.n == 0 {
            return Err(InputError::Invalid {
                field: format!("{field}.n"),
                message: "need at least one particle".into(),
            });
        }
        check_positive(&format!("{field}.diameter"), self.diameter, "m")?;
        check_range(&format!("{field}.dispersion"), self.dispersion, 0.0, 0.5, "")?;
        check_range(&format!("{field}.porosity"), self.porosity, 0.12, 0.6, "")?;
        check_positive(&format!("{field}.width"), self.width, "m")?;
        if let Some(mu) = self.friction {
            check_range(&format!("{field}.friction"), mu, 0.0, 10.0, "")?;
        }
        Ok(())
    }
}

/// A random packing at the target porosity in a box `[0, width] × [0, height]`, with `height`
/// chosen so that `1 - Σπr²/(width·height) = porosity` exactly. Disks start at half size at
/// random non-overlapping positions, grow in 40 stages to full size while the engine (no gravity,
/// strong local damping) relaxes them, then relax until still. Achieved porosity is measured in the
/// box after relaxation (overlaps reduce the solid area slightly).
pub fn random(spec: &RandomSpec, sim: &SimSpec) -> Result<Packing, PackingError> {
    spec.validate("packing")?;
    sim.validate()?;
    let mut rng = rand_pcg::Pcg64::seed_from_u64(spec.seed);
    let radii: Vec<Real> = (0..spec.n)
        .map(|_| {
            0.5 * spec.diameter
                * (1.0 + if spec.dispersion > 0.0 { rng.gen_range(-spec.dispersion..=spec.dispersion) } else { 0.0 })
        })
        .collect();
    let solid: Real = radii.iter().map(|r| std::f64::consts::PI * r * r).sum();
    let w = spec.width;
    let h = solid / (w * (1.0 - spec.porosity));
    // random sequential insertion at half size, with a coarse grid to test overlaps
    let s0 = 0.5;
    let mut disks: Vec<Disk> = Vec::with_capacity(spec.n);
    let cell = spec.diameter * (1.0 + spec.dispersion);
    let gx = (w / cell) as usize + 1;
    let gy = (h / cell) as usize + 1;
    let mut grid: Vec<Vec<u32>> = vec![Vec::new(); gx * gy];
    for (k, &r) in radii.iter().enumerate() {
        let rs = r * s0;
        let mut tries = 0;
        loop {
            tries += 1;
            if tries > 100_000 {
                return Err(InputError::Invalid {
                    field: "packing.porosity".into(),
                    message: format!("could not place particle {k}: the box is too full"),
                }
                .into());
            }
            let p = Vec2::new(rng.gen_range(rs..w - rs), rng.gen_range(rs..h - rs));
            let (cx, cy) = (((p.x / cell) as usize).min(gx - 1), ((p.y / cell) as usize).min(gy - 1));
            let mut ok = true;
            'outer: for yy in cy.saturating_sub(1)..=(cy + 1).min(gy - 1) {
                for xx in cx.saturating_sub(1)..=(cx + 1).min(gx - 1) {
                    for &o in &grid[yy * gx + xx] {
                        let od = &disks[o as usize];
                        if (od.pos - p).length() < od.radius + rs {
                            ok = false;
                            break 'outer;
                        }
                    }
                }
            }
            if ok {
                grid[cy * gx + cx].push(disks.len() as u32);
                disks.push(Disk::at_rest(p, rs));
                break;
            }
        }
    }
    let walls = box_walls(w, h);
    let mut s = *sim;
    s.gravity = Vec2::ZERO;
    s.local_damping = 0.7;
    s.dt = None;
    s.material.contact.set_kn_ks_mu(
        sim.material.contact.kn(),
        sim.material.contact.ks(),
        spec.friction.unwrap_or(sim.material.contact.mu()),
    );
    // masses from full radii: build at full size for dt, then shrink
    let stages = 40;
    for stage in 1..=stages {
        let f = s0 + (1.0 - s0) * stage as Real / stages as Real;
        for (d, &r) in disks.iter_mut().zip(&radii) {
            d.radius = r * f;
            d.vel = Vec2::ZERO;
            d.omega = 0.0;
        }
        s.initial_overlap_tolerance = 0.5;
        let mut world = Simulation::new(s, &disks, &walls)?;
        world.run(if stage == stages { 3000 } else { 150 })?;
        let out = world.p.to_disks();
        for (d, o) in disks.iter_mut().zip(out) {
            d.pos = o.pos;
        }
    }
    for d in &mut disks {
        d.vel = Vec2::ZERO;
        d.omega = 0.0;
    }
    let rect = Rect::new(Vec2::ZERO, Vec2::new(w, h));
    let achieved = 1.0 - disks.iter().map(|d| rodbox_sim_area(d, &rect)).sum::<Real>() / rect.area();
    Ok(Packing {
        disks,
        porosity: achieved,
        porosity_definition: format!("1 - (area of disks inside the packing box)/(box area), box {w:.4} m x {h:.4} m"),
        bounds: rect,
    })
}

fn rodbox_sim_area(d: &Disk, rect: &Rect) -> Real {
    rodbox_sim::disk_rect_area(d.pos, d.radius, rect)
}

/// Four fixed frictionless walls around `[0, w] × [0, h]`.
pub fn box_walls(w: Real, h: Real) -> Vec<WallSpec> {
    vec![
        WallSpec::fixed("floor", Vec2::new(0.0, 0.0), Vec2::new(w, 0.0)),
        WallSpec::fixed("left", Vec2::new(0.0, 0.0), Vec2::new(0.0, h)),
        WallSpec::fixed("right", Vec2::new(w, 0.0), Vec2::new(w, h)),
        WallSpec::fixed("lid", Vec2::new(0.0, h), Vec2::new(w, h)),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn porosity_constants() {
        assert!((hex_porosity() - 0.093_100_3).abs() < 1e-6);
        assert!((square_porosity() - 0.214_601_8).abs() < 1e-6);
    }

    #[test]
    fn hexagonal_counts_and_spacing() {
        let p = hexagonal(10, 6, 0.006, HexRows::Alternating, Vec2::ZERO);
        assert_eq!(p.disks.len(), 57);
        // nearest neighbours touch exactly
        let a = p.disks[0].pos;
        let b = p.disks[10].pos; // first disk of the second row
        assert!(((b - a).length() - 0.006).abs() < 1e-15);
        assert!((p.bounds.max.x - 0.06).abs() < 1e-15);
    }

    #[test]
    fn lammps_bed_has_2090_disks() {
        assert_eq!(lammps_bed(100, 20, 0.006, 0.00598).len(), 2090);
    }

    #[test]
    fn csv_reads_units_and_refuses_bad_columns() {
        let d = parse_csv("id,x_m,y_m,radius_m\n1,0.003,0.003,0.003\n").unwrap();
        assert_eq!(d.len(), 1);
        let d = parse_csv("x_mm,y_mm,diameter_mm\n3,3,6\n").unwrap();
        assert!((d[0].radius - 0.003).abs() < 1e-15 && (d[0].pos.x - 0.003).abs() < 1e-15);
        let e = parse_csv("a,b,c\n1,2,3\n").unwrap_err().to_string();
        assert!(e.contains("`x`"), "{e}");
        let e = parse_csv("x,y,r\n1,zz,3\n").unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("zz"), "{e}");
    }
}
