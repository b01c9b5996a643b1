//! VTK snapshots of a run for ParaView: particles, contact forces and walls.
//!
//! Legacy ASCII VTK (`# vtk DataFile Version 3.0`, POLYDATA), which ParaView, VisIt and the `vtk`
//! Python package read without plugins. For each snapshot three files are written:
//!
//! * `<phase>_particles_<k>.vtk`: one vertex per rod at (x, y, 0) m, with point data `radius_m`,
//!   `velocity_m_per_s` (vector), `omega_rad_per_s`, `id`. In ParaView: *Glyph* with a *Sphere*
//!   (or 2D *Glyph Type: Circle*), *Scale Array* `radius_m`, *Scale Factor* 2 (glyphs are sized by
//!   diameter).
//! * `<phase>_contacts_<k>.vtk`: one line between the two centres of every touching pair (and from
//!   a rod to its wall contact point), with cell data `force_n` (magnitude, N),
//!   `normal_force_n` (the part along the centre line, N) and `force_n_per_m` (per metre of rod,
//!   N/m). *Tube* with *Vary Radius* by `force_n` shows the force chains.
//! * `<phase>_walls_<k>.vtk`: the wall segments as lines, with cell data `wall_id`.
//!
//! A `<phase>.pvd` collection per phase lists the snapshots with their simulated time, so that
//! ParaView opens each phase as one time series.

use rodbox_core::Real;
use rodbox_sim::Simulation;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Text of the particles file.
pub fn particles_vtk(w: &Simulation, title: &str) -> String {
    let n = w.len();
    let mut s = String::with_capacity(120 * n + 512);
    header(&mut s, title);
    let _ = writeln!(s, "POINTS {n} double");
    for i in 0..n {
        let _ = writeln!(s, "{:.9e} {:.9e} 0", w.p.x[i], w.p.y[i]);
    }
    let _ = writeln!(s, "VERTICES {n} {}", 2 * n);
    for i in 0..n {
        let _ = writeln!(s, "1 {i}");
    }
    let _ = writeln!(s, "POINT_DATA {n}");
    scalars(&mut s, "radius_m", (0..n).map(|i| w.p.radius[i]));
    let _ = writeln!(s, "VECTORS velocity_m_per_s double");
    for i in 0..n {
        let _ = writeln!(s, "{:.6e} {:.6e} 0", w.p.vx[i], w.p.vy[i]);
    }
    scalars(&mut s, "omega_rad_per_s", (0..n).map(|i| w.p.omega[i]));
    let _ = writeln!(s, "SCALARS id int 1\nLOOKUP_TABLE default");
    for i in 0..n {
        let _ = writeln!(s, "{i}");
    }
    s
}

/// Text of the contacts file: touching pairs and wall contacts as lines with their forces.
pub fn contacts_vtk(w: &Simulation, title: &str) -> String {
    // (a, b, |F|, F·n) with a, b the line's end points
    let mut lines: Vec<([Real; 2], [Real; 2], Real, Real)> = Vec::new();
    for (i, j, f) in w.pair_forces() {
        if f.x == 0.0 && f.y == 0.0 {
            continue;
        }
        let a = [w.p.x[i], w.p.y[i]];
        let b = [w.p.x[j], w.p.y[j]];
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let d = (dx * dx + dy * dy).sqrt().max(Real::MIN_POSITIVE);
        // force on j along n (i → j): positive = repulsion
        lines.push((a, b, (f.x * f.x + f.y * f.y).sqrt(), (f.x * dx + f.y * dy) / d));
    }
    for wi in 0..w.walls.len() {
        for c in w.wall_contacts(wi) {
            let i = c.particle;
            let a = [w.p.x[i], w.p.y[i]];
            let b = [c.point.x, c.point.y];
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let d = (dx * dx + dy * dy).sqrt().max(Real::MIN_POSITIVE);
            // c.force is the particle's force on the wall, along a → b when compressive
            lines.push((a, b, c.force.length(), (c.force.x * dx + c.force.y * dy) / d));
        }
    }
    let m = lines.len();
    let mut s = String::with_capacity(160 * m + 512);
    header(&mut s, title);
    let _ = writeln!(s, "POINTS {} double", 2 * m);
    for (a, b, _, _) in &lines {
        let _ = writeln!(s, "{:.9e} {:.9e} 0\n{:.9e} {:.9e} 0", a[0], a[1], b[0], b[1]);
    }
    let _ = writeln!(s, "LINES {m} {}", 3 * m);
    for k in 0..m {
        let _ = writeln!(s, "2 {} {}", 2 * k, 2 * k + 1);
    }
    let _ = writeln!(s, "CELL_DATA {m}");
    let t = w.spec.material.thickness;
    scalars(&mut s, "force_n", lines.iter().map(|l| l.2));
    scalars(&mut s, "normal_force_n", lines.iter().map(|l| l.3));
    scalars(&mut s, "force_n_per_m", lines.iter().map(|l| l.2 / t));
    s
}

/// Text of the walls file.
pub fn walls_vtk(w: &Simulation, title: &str) -> String {
    let mut segs = Vec::new();
    for (wi, wall) in w.walls.iter().enumerate() {
        for k in 0..wall.local.len() {
            segs.push((wall.segment(k), wi));
        }
    }
    let m = segs.len();
    let mut s = String::new();
    header(&mut s, title);
    let _ = writeln!(s, "POINTS {} double", 2 * m);
    for ((a, b), _) in &segs {
        let _ = writeln!(s, "{:.9e} {:.9e} 0\n{:.9e} {:.9e} 0", a.x, a.y, b.x, b.y);
    }
    let _ = writeln!(s, "LINES {m} {}", 3 * m);
    for k in 0..m {
        let _ = writeln!(s, "2 {} {}", 2 * k, 2 * k + 1);
    }
    let _ = writeln!(s, "CELL_DATA {m}\nSCALARS wall_id int 1\nLOOKUP_TABLE default");
    for (_, wi) in &segs {
        let _ = writeln!(s, "{wi}");
    }
    s
}

fn header(s: &mut String, title: &str) {
    // the title line must be one line of at most 256 characters
    let t: String = title.chars().filter(|c| *c != '\n').take(255).collect();
    let _ = write!(s, "# vtk DataFile Version 3.0\n{t}\nASCII\nDATASET POLYDATA\n");
}

fn scalars(s: &mut String, name: &str, v: impl Iterator<Item = Real>) {
    let _ = writeln!(s, "SCALARS {name} double 1\nLOOKUP_TABLE default");
    for x in v {
        // VTK readers accept no NaN/inf in ASCII reliably: write 0 for a non-finite value
        let _ = writeln!(s, "{:.6e}", if x.is_finite() { x } else { 0.0 });
    }
}

/// Writes snapshots of a run into a folder, `per_phase` of them spread evenly over each phase.
#[derive(Debug)]
pub struct VtkWriter {
    dir: PathBuf,
    per_phase: usize,
    /// Per phase: (file stem index, simulated time) of the snapshots written.
    written: std::collections::BTreeMap<String, Vec<(usize, Real)>>,
}

impl VtkWriter {
    /// A writer into `dir` (created on the first snapshot).
    pub fn new(dir: &Path, per_phase: usize) -> Self {
        Self { dir: dir.to_path_buf(), per_phase: per_phase.max(1), written: Default::default() }
    }

    /// Called for sample `k` of `n` of `phase`: writes a snapshot when `k` is one of the
    /// `per_phase` evenly spaced samples (always the last one).
    pub fn observe(&mut self, w: &Simulation, phase: &str, k: usize, n: usize) -> std::io::Result<()> {
        let n = n.max(1);
        let every = n.div_ceil(self.per_phase).max(1);
        let on_grid = (k + 1) / every * every == k + 1;
        if !(k + 1 == n || on_grid) {
            return Ok(());
        }
        let phase: String = phase.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).collect();
        std::fs::create_dir_all(&self.dir)?;
        let list = self.written.entry(phase.clone()).or_default();
        let idx = list.len();
        let title = format!("rodbox {phase} sample {} of {n}, t = {:.6e} s", k + 1, w.time);
        std::fs::write(self.dir.join(format!("{phase}_particles_{idx:04}.vtk")), particles_vtk(w, &title))?;
        std::fs::write(self.dir.join(format!("{phase}_contacts_{idx:04}.vtk")), contacts_vtk(w, &title))?;
        std::fs::write(self.dir.join(format!("{phase}_walls_{idx:04}.vtk")), walls_vtk(w, &title))?;
        list.push((idx, w.time));
        let mut pvd =
            String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n");
        for (i, t) in list.iter() {
            for (part, kind) in [("particles", 0), ("contacts", 1), ("walls", 2)] {
                let _ = writeln!(
                    pvd,
                    "<DataSet timestep=\"{t:.9e}\" group=\"\" part=\"{kind}\" file=\"{phase}_{part}_{i:04}.vtk\"/>"
                );
            }
        }
        pvd.push_str("</Collection>\n</VTKFile>\n");
        std::fs::write(self.dir.join(format!("{phase}.pvd")), pvd)?;
        Ok(())
    }

    /// Number of snapshots written so far (all phases).
    pub fn count(&self) -> usize {
        self.written.values().map(|v| v.len()).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rodbox_core::{Disk, Vec2};
    use rodbox_sim::SimSpec;
    use rodbox_walls::WallSpec;

    fn world() -> Simulation {
        // two rods pressed together on a floor, so that there are pair and wall contacts
        let r = 0.003;
        let disks = [
            Disk { pos: Vec2::new(0.01, r * 0.999), radius: r, vel: Vec2::new(0.1, 0.0), omega: 2.0 },
            Disk { pos: Vec2::new(0.01 + 2.0 * r * 0.999, r * 0.999), radius: r, vel: Vec2::ZERO, omega: 0.0 },
        ];
        let walls = [WallSpec::fixed("floor", Vec2::new(-0.1, 0.0), Vec2::new(0.1, 0.0))];
        let mut s = SimSpec::default();
        s.initial_overlap_tolerance = 0.01;
        Simulation::new(s, &disks, &walls).unwrap()
    }

    /// Parses the counts and the data arrays back and checks them against the world.
    #[test]
    fn files_are_consistent_legacy_vtk() {
        let w = world();
        let p = particles_vtk(&w, "t");
        let lines: Vec<&str> = p.lines().collect();
        assert_eq!(lines[0], "# vtk DataFile Version 3.0");
        assert_eq!(lines[3], "DATASET POLYDATA");
        assert_eq!(lines[4], "POINTS 2 double");
        let x1: f64 = lines[6].split_whitespace().next().unwrap().parse().unwrap();
        assert!((x1 - w.p.x[1]).abs() < 1e-12);
        let k = lines.iter().position(|l| l.starts_with("SCALARS radius_m")).unwrap();
        let r0: f64 = lines[k + 2].parse().unwrap();
        assert!((r0 - 0.003).abs() < 1e-9);
        let c = contacts_vtk(&w, "t");
        // one pair contact and two floor contacts
        assert!(c.contains("POINTS 6 double"), "{c}");
        assert!(c.contains("LINES 3 9"));
        let cl: Vec<&str> = c.lines().collect();
        let k = cl.iter().position(|l| l.starts_with("SCALARS normal_force_n")).unwrap();
        let fpair: f64 = cl[k + 2].parse().unwrap();
        let expect = w.spec.material.contact.kn() * (2.0 * 0.003 - (w.p.x[1] - w.p.x[0]));
        assert!((fpair - expect).abs() < 1e-6 * expect, "pair normal force {fpair} vs kn·overlap {expect}");
        let ffloor: f64 = cl[k + 3].parse().unwrap();
        assert!(ffloor > 0.0, "a wall contact pushes the wall: {ffloor}");
        let wv = walls_vtk(&w, "t");
        assert!(wv.contains("LINES 1 3"));
    }

    #[test]
    fn writer_spreads_snapshots_and_lists_them() {
        let w = world();
        let dir = std::env::temp_dir().join(format!("rodbox-vtk-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut v = VtkWriter::new(&dir, 4);
        for k in 0..200 {
            v.observe(&w, "passive", k, 200).unwrap();
        }
        v.observe(&w, "at rest", 0, 1).unwrap();
        assert_eq!(v.count(), 5);
        assert!(dir.join("passive_particles_0003.vtk").exists());
        assert!(dir.join("at_rest_contacts_0000.vtk").exists());
        let pvd = std::fs::read_to_string(dir.join("passive.pvd")).unwrap();
        assert_eq!(pvd.matches("<DataSet").count(), 12);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
