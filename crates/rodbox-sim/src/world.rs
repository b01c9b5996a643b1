//! The world: particles, walls, contact lists and the time step.

use crate::spec::SimSpec;
use rayon::prelude::*;
use rodbox_contact::{ContactInput, ContactLawSpec, ContactModel, History};
use rodbox_core::grid::{CellGrid, PairList};
use rodbox_core::{Disk, InputError, Particles, Real, Vec2};
use rodbox_walls::{closest_point, Wall, WallSpec};

/// Particles per parallel chunk of the particle passes.
const PCHUNK: usize = 512;
/// Pairs per parallel chunk of the pair pass.
const KCHUNK: usize = 1024;

/// A run that cannot go on.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// Invalid input (at construction).
    #[error(transparent)]
    Input(#[from] InputError),
    /// A position or velocity became NaN or infinite.
    #[error("particle {particle} has a non-finite position or velocity at step {step} (t = {time:.6e} s); the run was stopped")]
    NonFinite {
        /// Step number.
        step: u64,
        /// Simulated time (s).
        time: Real,
        /// Particle index.
        particle: usize,
    },
    /// A particle left the domain (the walls' bounding box, generously enlarged).
    #[error("particle {particle} left the domain at step {step} (t = {time:.6e} s), at ({x:.4}, {y:.4}) m; the run was stopped")]
    Lost {
        /// Step number.
        step: u64,
        /// Simulated time (s).
        time: Real,
        /// Particle index.
        particle: usize,
        /// Position x (m).
        x: Real,
        /// Position y (m).
        y: Real,
    },
}

/// One particle-wall contact, for pressure profiles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallContactRecord {
    /// Particle index.
    pub particle: usize,
    /// Contact point on the wall (m).
    pub point: Vec2,
    /// Force of the particle on the wall (N).
    pub force: Vec2,
}

/// A DEM world advanced with contact model `M`.
#[derive(Debug, Clone)]
pub struct World<M: ContactModel> {
    /// The model description (validated).
    pub spec: SimSpec,
    /// Particle store.
    pub p: Particles,
    /// Walls.
    pub walls: Vec<Wall>,
    /// Time step (s).
    pub dt: Real,
    /// Simulated time (s).
    pub time: Real,
    /// Steps done.
    pub steps: u64,
    /// Verlet skin (m).
    pub skin: Real,
    /// Number of neighbour-list builds so far.
    pub rebuilds: u64,
    law: M,
    wall_law: Vec<M>,
    wall_kn: Vec<Real>,
    domain: (Vec2, Vec2),
    // particle pairs
    pairs: PairList,
    hist: Vec<History>,
    pfx: Vec<Real>,
    pfy: Vec<Real>,
    pti: Vec<Real>,
    ptj: Vec<Real>,
    jstart: Vec<u32>,
    jlist: Vec<u32>,
    // particle-wall candidates, sorted by (particle, global segment)
    seg_wall: Vec<u32>,
    seg_a: Vec<Vec2>,
    seg_b: Vec<Vec2>,
    wc_p: Vec<u32>,
    wc_s: Vec<u32>,
    wc_hist: Vec<History>,
    wc_f: Vec<Vec2>,
    wc_t: Vec<Real>,
    wc_q: Vec<Vec2>,
    wstart: Vec<u32>,
    // rebuild bookkeeping
    xref: Vec<Real>,
    yref: Vec<Real>,
    wall_ref: Vec<(Vec2, Real)>,
    grid: CellGrid,
    scratch_pairs: PairList,
}

#[inline(always)]
fn sgn(v: Real) -> Real {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

fn wall_law_spec(base: &ContactLawSpec, w: &WallSpec) -> ContactLawSpec {
    let mut s = *base;
    s.set_kn_ks_mu(w.contact.kn.unwrap_or(base.kn()), w.contact.ks.unwrap_or(base.ks()), w.contact.mu);
    s
}

impl<M: ContactModel> World<M> {
    /// Builds a world, refusing bad input: invalid numbers, overlaps beyond the tolerance,
    /// a time step above the stable limit.
    pub fn new(spec: SimSpec, disks: &[Disk], walls: &[WallSpec]) -> Result<Self, SimError> {
        spec.validate()?;
        for (k, d) in disks.iter().enumerate() {
            rodbox_core::check_positive(&format!("particles[{k}].radius"), d.radius, "m")?;
            if !(d.pos.is_finite() && d.vel.is_finite() && d.omega.is_finite()) {
                return Err(InputError::Invalid {
                    field: format!("particles[{k}]"),
                    message: "position and velocity must be finite".into(),
                }
                .into());
            }
        }
        let mut wall_law = Vec::new();
        let mut wall_kn = Vec::new();
        for (k, w) in walls.iter().enumerate() {
            w.validate(&format!("walls[{k}]"))?;
            let s = wall_law_spec(&spec.material.contact, w);
            s.validate(&format!("walls[{k}].contact"))?;
            wall_law.push(M::from_spec(&s));
            wall_kn.push(s.kn());
        }
        let p = Particles::from_disks(disks, spec.material.density, spec.material.thickness);
        let mean_d = if disks.is_empty() { 1.0 } else { 2.0 * p.radius.iter().sum::<Real>() / p.len() as Real };
        let skin = spec.skin.unwrap_or(0.1 * mean_d);
        let walls: Vec<Wall> = walls.iter().map(Wall::from_spec).collect();
        // domain: bounding box of everything, enlarged by its size on every side
        let mut lo = Vec2::splat(Real::INFINITY);
        let mut hi = Vec2::splat(Real::NEG_INFINITY);
        for d in disks {
            lo = lo.min(d.pos - d.radius);
            hi = hi.max(d.pos + d.radius);
        }
        for w in &walls {
            for k in 0..w.local.len() {
                let (a, b) = w.segment(k);
                lo = lo.min(a.min(b));
                hi = hi.max(a.max(b));
            }
        }
        let size = (hi - lo).max_element().max(mean_d);
        let domain = (lo - Vec2::splat(size), hi + Vec2::splat(size));
        let mut seg_wall = Vec::new();
        for (wi, w) in walls.iter().enumerate() {
            for _ in 0..w.local.len() {
                seg_wall.push(wi as u32);
            }
        }
        let nseg = seg_wall.len();
        let law = M::from_spec(&spec.material.contact);
        let n = p.len();
        let mut world = World {
            spec,
            p,
            walls,
            dt: 0.0,
            time: 0.0,
            steps: 0,
            skin,
            rebuilds: 0,
            law,
            wall_law,
            wall_kn,
            domain,
            pairs: PairList::default(),
            hist: Vec::new(),
            pfx: Vec::new(),
            pfy: Vec::new(),
            pti: Vec::new(),
            ptj: Vec::new(),
            jstart: vec![0; n + 1],
            jlist: Vec::new(),
            seg_wall,
            seg_a: vec![Vec2::ZERO; nseg],
            seg_b: vec![Vec2::ZERO; nseg],
            wc_p: Vec::new(),
            wc_s: Vec::new(),
            wc_hist: Vec::new(),
            wc_f: Vec::new(),
            wc_t: Vec::new(),
            wc_q: Vec::new(),
            wstart: vec![0; n + 1],
            xref: Vec::new(),
            yref: Vec::new(),
            wall_ref: Vec::new(),
            grid: CellGrid::new(),
            scratch_pairs: PairList::default(),
        };
        let limit = world.critical_dt();
        world.dt = match world.spec.dt {
            Some(dt) if dt > limit => return Err(InputError::UnstableTimeStep { dt, limit }.into()),
            Some(dt) => dt,
            None => world.spec.dt_safety * limit,
        };
        world.update_segments();
        world.rebuild();
        world.check_initial_overlaps()?;
        world.compute_forces();
        Ok(world)
    }

    /// Conservative estimate of the stable time step (s).
    ///
    /// A Gershgorin bound on the largest eigenfrequency of a particle with `z = 6` contacts (the
    /// most a disk of equal neighbours can have) of the stiffest law in the run:
    /// `ω² <= max(2z(kn + ks)/m, 4z·ks·r²/I)`, and `Δt_crit = 2/ω` (velocity Verlet).
    pub fn critical_dt(&self) -> Real {
        let z = 6.0;
        let mut kn = self.law.normal_stiffness();
        let mut ks = self.law.shear_stiffness();
        for w in &self.wall_law {
            kn = kn.max(w.normal_stiffness());
            ks = ks.max(w.shear_stiffness());
        }
        let mut w2: Real = 0.0;
        for i in 0..self.p.len() {
            let im = self.p.inv_mass[i];
            let ii = self.p.inv_inertia[i];
            let r = self.p.radius[i];
            w2 = w2.max(2.0 * z * (kn + ks) * im).max(4.0 * z * ks * r * r * ii);
        }
        if w2 > 0.0 {
            2.0 / w2.sqrt()
        } else {
            Real::INFINITY
        }
    }

    /// The particle-particle contact model.
    pub fn law(&self) -> &M {
        &self.law
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.p.len()
    }

    /// True when the world has no particles.
    pub fn is_empty(&self) -> bool {
        self.p.is_empty()
    }

    /// Number of candidate pairs in the current Verlet list.
    pub fn candidate_pairs(&self) -> usize {
        self.pairs.len()
    }

    fn check_initial_overlaps(&self) -> Result<(), SimError> {
        let tol = self.spec.initial_overlap_tolerance;
        let p = &self.p;
        for k in 0..self.pairs.len() {
            let (i, j) = (self.pairs.i[k] as usize, self.pairs.j[k] as usize);
            let d = (p.pos(j) - p.pos(i)).length();
            let ov = p.radius[i] + p.radius[j] - d;
            let allowed = tol * p.radius[i].min(p.radius[j]);
            if ov > allowed {
                return Err(InputError::InitialOverlap { i, j, overlap: ov, tolerance: allowed }.into());
            }
        }
        for c in 0..self.wc_p.len() {
            let i = self.wc_p[c] as usize;
            let s = self.wc_s[c] as usize;
            let (_, d2) = closest_point(self.seg_a[s], self.seg_b[s], p.pos(i));
            let ov = p.radius[i] - d2.sqrt();
            let allowed = tol * p.radius[i];
            if ov > allowed {
                return Err(InputError::WallOverlap {
                    particle: i,
                    wall: self.walls[self.seg_wall[s] as usize].name.clone(),
                    overlap: ov,
                    tolerance: allowed,
                }
                .into());
            }
        }
        Ok(())
    }

    fn update_segments(&mut self) {
        let mut g = 0;
        for w in &self.walls {
            for k in 0..w.local.len() {
                let (a, b) = w.segment(k);
                self.seg_a[g] = a;
                self.seg_b[g] = b;
                g += 1;
            }
        }
    }

    /// Rebuilds the Verlet lists, carrying contact history over.
    fn rebuild(&mut self) {
        self.rebuilds += 1;
        let n = self.p.len();
        let mut new = std::mem::take(&mut self.scratch_pairs);
        self.grid.build(&self.p.x, &self.p.y, &self.p.radius, self.skin, &mut new);
        // merge history: both lists are sorted by (i, j)
        let mut hist = vec![History::default(); new.len()];
        let (mut a, mut b) = (0usize, 0usize);
        while a < self.pairs.len() && b < new.len() {
            let ka = (self.pairs.i[a], self.pairs.j[a]);
            let kb = (new.i[b], new.j[b]);
            match ka.cmp(&kb) {
                std::cmp::Ordering::Less => a += 1,
                std::cmp::Ordering::Greater => b += 1,
                std::cmp::Ordering::Equal => {
                    hist[b] = self.hist[a];
                    a += 1;
                    b += 1;
                }
            }
        }
        self.scratch_pairs = std::mem::replace(&mut self.pairs, new);
        self.hist = hist;
        let m = self.pairs.len();
        self.pfx.resize(m, 0.0);
        self.pfy.resize(m, 0.0);
        self.pti.resize(m, 0.0);
        self.ptj.resize(m, 0.0);
        // j-role CSR, pair indices ascending within each row
        self.jstart.clear();
        self.jstart.resize(n + 1, 0);
        for &j in &self.pairs.j {
            self.jstart[j as usize + 1] += 1;
        }
        for i in 0..n {
            self.jstart[i + 1] += self.jstart[i];
        }
        self.jlist.clear();
        self.jlist.resize(m, 0);
        let mut fill: Vec<u32> = self.jstart[..n].to_vec();
        for k in 0..m {
            let j = self.pairs.j[k] as usize;
            self.jlist[fill[j] as usize] = k as u32;
            fill[j] += 1;
        }
        // wall candidates, sorted by (particle, segment)
        let mut wp = Vec::new();
        let mut ws = Vec::new();
        let mut wstart = Vec::with_capacity(n + 1);
        wstart.push(0u32);
        for i in 0..n {
            let pos = self.p.pos(i);
            let cut = self.p.radius[i] + self.skin;
            for s in 0..self.seg_a.len() {
                let (_, d2) = closest_point(self.seg_a[s], self.seg_b[s], pos);
                if d2 <= cut * cut {
                    wp.push(i as u32);
                    ws.push(s as u32);
                }
            }
            wstart.push(wp.len() as u32);
        }
        let mut wh = vec![History::default(); wp.len()];
        let (mut a, mut b) = (0usize, 0usize);
        while a < self.wc_p.len() && b < wp.len() {
            let ka = (self.wc_p[a], self.wc_s[a]);
            let kb = (wp[b], ws[b]);
            match ka.cmp(&kb) {
                std::cmp::Ordering::Less => a += 1,
                std::cmp::Ordering::Greater => b += 1,
                std::cmp::Ordering::Equal => {
                    wh[b] = self.wc_hist[a];
                    a += 1;
                    b += 1;
                }
            }
        }
        let nw = wp.len();
        self.wc_p = wp;
        self.wc_s = ws;
        self.wc_hist = wh;
        self.wstart = wstart;
        self.wc_f.resize(nw, Vec2::ZERO);
        self.wc_t.resize(nw, 0.0);
        self.wc_q.resize(nw, Vec2::ZERO);
        self.xref.clone_from(&self.p.x);
        self.yref.clone_from(&self.p.y);
        self.wall_ref = self.walls.iter().map(|w| (w.center, w.angle)).collect();
    }

    /// Advances `n` steps.
    pub fn run(&mut self, n: u64) -> Result<(), SimError> {
        for _ in 0..n {
            self.step()?;
        }
        Ok(())
    }

    /// One velocity-Verlet step.
    pub fn step(&mut self) -> Result<(), SimError> {
        let dt = self.dt;
        let h = 0.5 * dt;
        for w in &mut self.walls {
            w.kick(h);
            w.drift(dt);
        }
        let maxd2 = self.kick_drift(h, dt);
        self.steps += 1;
        self.time += dt;
        if !maxd2.is_finite() {
            return Err(self.find_bad());
        }
        let mut wall_move: Real = 0.0;
        for (w, r) in self.walls.iter().zip(&self.wall_ref) {
            wall_move = wall_move.max((w.center - r.0).length() + (w.angle - r.1).abs() * w.extent);
        }
        let maxd = maxd2.sqrt();
        self.update_segments();
        if 2.0 * maxd > self.skin || maxd + wall_move > self.skin {
            self.check_domain()?;
            self.rebuild();
        }
        self.compute_forces_and_kick(h);
        for (w, kn) in self.walls.iter_mut().zip(&self.wall_kn) {
            w.kick(h);
            w.update_kinematic(dt, *kn, self.spec.material.thickness);
        }
        Ok(())
    }

    fn find_bad(&self) -> SimError {
        let p = &self.p;
        let particle = (0..p.len())
            .find(|&i| !(p.x[i].is_finite() && p.y[i].is_finite() && p.vx[i].is_finite() && p.vy[i].is_finite()))
            .unwrap_or(0);
        SimError::NonFinite { step: self.steps, time: self.time, particle }
    }

    fn check_domain(&self) -> Result<(), SimError> {
        let (lo, hi) = self.domain;
        for i in 0..self.p.len() {
            let (x, y) = (self.p.x[i], self.p.y[i]);
            if x < lo.x || x > hi.x || y < lo.y || y > hi.y {
                return Err(SimError::Lost { step: self.steps, time: self.time, particle: i, x, y });
            }
        }
        Ok(())
    }

    /// First half kick and drift; returns the largest squared displacement since the last
    /// rebuild (NaN-poisoned: any non-finite position gives a non-finite result).
    fn kick_drift(&mut self, h: Real, dt: Real) -> Real {
        let p = &mut self.p;
        let (xref, yref) = (&self.xref, &self.yref);
        let chunk = |c: usize,
                     x: &mut [Real],
                     y: &mut [Real],
                     vx: &mut [Real],
                     vy: &mut [Real],
                     om: &mut [Real],
                     th: &mut [Real],
                     fx: &[Real],
                     fy: &[Real],
                     tq: &[Real],
                     im: &[Real],
                     ii: &[Real]|
         -> Real {
            let base = c * PCHUNK;
            let mut m: Real = 0.0;
            let mut bad = false;
            for k in 0..x.len() {
                vx[k] += h * fx[k] * im[k];
                vy[k] += h * fy[k] * im[k];
                om[k] += h * tq[k] * ii[k];
                x[k] += dt * vx[k];
                y[k] += dt * vy[k];
                th[k] += dt * om[k];
                let dx = x[k] - xref[base + k];
                let dy = y[k] - yref[base + k];
                let d2 = dx * dx + dy * dy;
                bad |= !d2.is_finite() || !om[k].is_finite();
                m = m.max(d2);
            }
            if bad {
                Real::NAN
            } else {
                m
            }
        };
        let combine = |a: Real, b: Real| if a.is_nan() || b.is_nan() { Real::NAN } else { a.max(b) };
        if rayon::current_num_threads() > 1 && p.len() > PCHUNK {
            p.x.par_chunks_mut(PCHUNK)
                .zip(p.y.par_chunks_mut(PCHUNK))
                .zip(p.vx.par_chunks_mut(PCHUNK))
                .zip(p.vy.par_chunks_mut(PCHUNK))
                .zip(p.omega.par_chunks_mut(PCHUNK))
                .zip(p.theta.par_chunks_mut(PCHUNK))
                .enumerate()
                .map(|(c, (((((x, y), vx), vy), om), th))| {
                    let r = c * PCHUNK..(c * PCHUNK + x.len());
                    chunk(
                        c,
                        x,
                        y,
                        vx,
                        vy,
                        om,
                        th,
                        &p.fx[r.clone()],
                        &p.fy[r.clone()],
                        &p.torque[r.clone()],
                        &p.inv_mass[r.clone()],
                        &p.inv_inertia[r],
                    )
                })
                .reduce(|| 0.0, combine)
        } else {
            let n = p.len();
            chunk(
                0,
                &mut p.x,
                &mut p.y,
                &mut p.vx,
                &mut p.vy,
                &mut p.omega,
                &mut p.theta,
                &p.fx[..n],
                &p.fy,
                &p.torque,
                &p.inv_mass,
                &p.inv_inertia,
            )
        }
    }

    /// Forces at the current state without changing velocities (used at construction).
    /// Like LAMMPS' set-up force evaluation, it does not advance the shear history.
    fn compute_forces(&mut self) {
        self.pair_pass(0.0);
        self.wall_pass(0.0);
        self.gather_kick(0.0);
    }

    fn compute_forces_and_kick(&mut self, h: Real) {
        self.pair_pass(self.dt);
        self.wall_pass(self.dt);
        self.gather_kick(h);
    }

    fn pair_pass(&mut self, dt: Real) {
        let p = &self.p;
        let law = self.law;
        let (pi, pj) = (&self.pairs.i, &self.pairs.j);
        let kernel =
            |base: usize, hist: &mut [History], fx: &mut [Real], fy: &mut [Real], ti: &mut [Real], tj: &mut [Real]| {
                for k in 0..hist.len() {
                    let i = pi[base + k] as usize;
                    let j = pj[base + k] as usize;
                    let dx = p.x[j] - p.x[i];
                    let dy = p.y[j] - p.y[i];
                    let d2 = dx * dx + dy * dy;
                    let (ri, rj) = (p.radius[i], p.radius[j]);
                    let rs = ri + rj;
                    if d2 >= rs * rs {
                        hist[k] = History::default();
                        fx[k] = 0.0;
                        fy[k] = 0.0;
                        ti[k] = 0.0;
                        tj[k] = 0.0;
                        continue;
                    }
                    let d = d2.sqrt();
                    let inv = 1.0 / d;
                    let (nx, ny) = (dx * inv, dy * inv);
                    let (tx, ty) = (-ny, nx);
                    let dvx = p.vx[j] - p.vx[i];
                    let dvy = p.vy[j] - p.vy[i];
                    let (wi, wj) = (p.omega[i], p.omega[j]);
                    let c = ContactInput {
                        overlap: rs - d,
                        vn: dvx * nx + dvy * ny,
                        vt: dvx * tx + dvy * ty - (wi * ri + wj * rj),
                        w_rel: wj - wi,
                        m_eff: 1.0 / (p.inv_mass[i] + p.inv_mass[j]),
                        r_eff: ri * rj / rs,
                    };
                    let o = law.force(&c, &mut hist[k], dt);
                    fx[k] = o.fnorm * nx + o.ft * tx;
                    fy[k] = o.fnorm * ny + o.ft * ty;
                    ti[k] = -ri * o.ft - o.mroll;
                    tj[k] = -rj * o.ft + o.mroll;
                }
            };
        let m = self.hist.len();
        if rayon::current_num_threads() > 1 && m > KCHUNK {
            self.hist
                .par_chunks_mut(KCHUNK)
                .zip(self.pfx.par_chunks_mut(KCHUNK))
                .zip(self.pfy.par_chunks_mut(KCHUNK))
                .zip(self.pti.par_chunks_mut(KCHUNK))
                .zip(self.ptj.par_chunks_mut(KCHUNK))
                .enumerate()
                .for_each(|(c, ((((h, fx), fy), ti), tj))| kernel(c * KCHUNK, h, fx, fy, ti, tj));
        } else {
            kernel(0, &mut self.hist, &mut self.pfx, &mut self.pfy, &mut self.pti, &mut self.ptj);
        }
    }

    fn wall_pass(&mut self, dt: Real) {
        let p = &self.p;
        for w in &mut self.walls {
            w.force = Vec2::ZERO;
            w.moment = 0.0;
            w.n_contacts = 0;
            for f in &mut w.seg_force {
                *f = Vec2::ZERO;
            }
        }
        let mut seg_first = Vec::with_capacity(self.walls.len());
        let mut g = 0u32;
        for w in &self.walls {
            seg_first.push(g);
            g += w.local.len() as u32;
        }
        for c in 0..self.wc_p.len() {
            let i = self.wc_p[c] as usize;
            let s = self.wc_s[c] as usize;
            let wi = self.seg_wall[s] as usize;
            let pos = p.pos(i);
            let r = p.radius[i];
            let (a, b) = (self.seg_a[s], self.seg_b[s]);
            let (q, d2) = closest_point(a, b, pos);
            if d2 >= r * r {
                self.wc_hist[c] = History::default();
                self.wc_f[c] = Vec2::ZERO;
                self.wc_t[c] = 0.0;
                continue;
            }
            let d = d2.sqrt();
            let n = if d > 0.0 { (pos - q) / d } else { rodbox_core::math::perp(b - a).normalize() };
            let t = rodbox_core::math::perp(n);
            let wall = &self.walls[wi];
            let dv = p.vel(i) - wall.point_velocity(q);
            let ci = ContactInput {
                overlap: r - d,
                vn: dv.dot(n),
                vt: dv.dot(t) - p.omega[i] * r,
                w_rel: p.omega[i] - wall.omega,
                m_eff: p.mass[i],
                r_eff: r,
            };
            let o = self.wall_law[wi].force(&ci, &mut self.wc_hist[c], dt);
            let f = o.fnorm * n + o.ft * t;
            self.wc_f[c] = f;
            self.wc_t[c] = -r * o.ft + o.mroll;
            self.wc_q[c] = q;
            let wall = &mut self.walls[wi];
            wall.force -= f;
            wall.moment += (q - wall.center).perp_dot(-f) - o.mroll;
            wall.seg_force[s - seg_first[wi] as usize] -= f;
            wall.n_contacts += 1;
        }
    }

    fn gather_kick(&mut self, h: Real) {
        let p = &mut self.p;
        let g = self.spec.gravity;
        let alpha = self.spec.local_damping;
        let drag = self.spec.viscous_drag;
        let (start, jstart, jlist) = (&self.pairs.start, &self.jstart, &self.jlist);
        let (pfx, pfy, pti, ptj) = (&self.pfx, &self.pfy, &self.pti, &self.ptj);
        let (wstart, wc_f, wc_t) = (&self.wstart, &self.wc_f, &self.wc_t);
        let (mass, im, ii) = (&p.mass, &p.inv_mass, &p.inv_inertia);
        let chunk = |c: usize,
                     fxo: &mut [Real],
                     fyo: &mut [Real],
                     tqo: &mut [Real],
                     vx: &mut [Real],
                     vy: &mut [Real],
                     om: &mut [Real]| {
            let base = c * PCHUNK;
            for k in 0..fxo.len() {
                let i = base + k;
                let mut fx = mass[i] * g.x;
                let mut fy = mass[i] * g.y;
                let mut tq = 0.0;
                for q in start[i] as usize..start[i + 1] as usize {
                    fx -= pfx[q];
                    fy -= pfy[q];
                    tq += pti[q];
                }
                for &q in &jlist[jstart[i] as usize..jstart[i + 1] as usize] {
                    let q = q as usize;
                    fx += pfx[q];
                    fy += pfy[q];
                    tq += ptj[q];
                }
                for q in wstart[i] as usize..wstart[i + 1] as usize {
                    fx += wc_f[q].x;
                    fy += wc_f[q].y;
                    tq += wc_t[q];
                }
                fx -= drag * vx[k];
                fy -= drag * vy[k];
                fx -= alpha * fx.abs() * sgn(vx[k]);
                fy -= alpha * fy.abs() * sgn(vy[k]);
                tq -= alpha * tq.abs() * sgn(om[k]);
                fxo[k] = fx;
                fyo[k] = fy;
                tqo[k] = tq;
                vx[k] += h * fx * im[i];
                vy[k] += h * fy * im[i];
                om[k] += h * tq * ii[i];
            }
        };
        if rayon::current_num_threads() > 1 && p.x.len() > PCHUNK {
            p.fx.par_chunks_mut(PCHUNK)
                .zip(p.fy.par_chunks_mut(PCHUNK))
                .zip(p.torque.par_chunks_mut(PCHUNK))
                .zip(p.vx.par_chunks_mut(PCHUNK))
                .zip(p.vy.par_chunks_mut(PCHUNK))
                .zip(p.omega.par_chunks_mut(PCHUNK))
                .enumerate()
                .for_each(|(c, (((((fx, fy), tq), vx), vy), om))| chunk(c, fx, fy, tq, vx, vy, om));
        } else {
            chunk(0, &mut p.fx, &mut p.fy, &mut p.torque, &mut p.vx, &mut p.vy, &mut p.omega);
        }
    }

    /// Pair forces on particle j of every candidate pair: `(i, j, force on j)`; zero when apart.
    pub fn pair_forces(&self) -> impl Iterator<Item = (usize, usize, Vec2)> + '_ {
        (0..self.pairs.len())
            .map(|k| (self.pairs.i[k] as usize, self.pairs.j[k] as usize, Vec2::new(self.pfx[k], self.pfy[k])))
    }

    /// Touching particle-wall contacts of wall `w` with their force on the wall.
    pub fn wall_contacts(&self, w: usize) -> Vec<WallContactRecord> {
        (0..self.wc_p.len())
            .filter(|&c| self.seg_wall[self.wc_s[c] as usize] as usize == w && self.wc_f[c] != Vec2::ZERO)
            .map(|c| WallContactRecord { particle: self.wc_p[c] as usize, point: self.wc_q[c], force: -self.wc_f[c] })
            .collect()
    }

    /// Contact histories and overlaps for energy bookkeeping: `(overlap, history, law)`.
    pub(crate) fn contact_states(&self) -> Vec<(Real, History, M)> {
        let p = &self.p;
        let mut v = Vec::new();
        for k in 0..self.pairs.len() {
            let (i, j) = (self.pairs.i[k] as usize, self.pairs.j[k] as usize);
            let ov = p.radius[i] + p.radius[j] - (p.pos(j) - p.pos(i)).length();
            v.push((ov, self.hist[k], self.law));
        }
        for c in 0..self.wc_p.len() {
            let i = self.wc_p[c] as usize;
            let s = self.wc_s[c] as usize;
            let (_, d2) = closest_point(self.seg_a[s], self.seg_b[s], p.pos(i));
            v.push((p.radius[i] - d2.sqrt(), self.wc_hist[c], self.wall_law[self.seg_wall[s] as usize]));
        }
        v
    }

    /// Per-particle contact force sums without damping or gravity, and the per-contact
    /// branch vectors, for measurements: `(particle, branch vector centre→contact, force on particle)`.
    pub(crate) fn contact_branches(&self) -> Vec<(usize, Vec2, Vec2)> {
        let p = &self.p;
        let mut v = Vec::new();
        for k in 0..self.pairs.len() {
            let f = Vec2::new(self.pfx[k], self.pfy[k]);
            if f == Vec2::ZERO {
                continue;
            }
            let (i, j) = (self.pairs.i[k] as usize, self.pairs.j[k] as usize);
            let n = (p.pos(j) - p.pos(i)).normalize();
            v.push((j, -p.radius[j] * n, f));
            v.push((i, p.radius[i] * n, -f));
        }
        for c in 0..self.wc_p.len() {
            let f = self.wc_f[c];
            if f == Vec2::ZERO {
                continue;
            }
            let i = self.wc_p[c] as usize;
            v.push((i, self.wc_q[c] - p.pos(i), f));
        }
        v
    }

    /// Freezes the rotation of particle `i` (infinite moment of inertia).
    pub fn freeze_rotation(&mut self, i: usize) {
        self.p.inv_inertia[i] = 0.0;
        self.p.omega[i] = 0.0;
    }

    /// Sets the global viscous drag (N·s/m per particle), e.g. during consolidation.
    pub fn set_viscous_drag(&mut self, drag: Real) {
        self.spec.viscous_drag = drag;
    }

    /// Sets the local damping coefficient.
    pub fn set_local_damping(&mut self, alpha: Real) {
        self.spec.local_damping = alpha;
    }

    /// Sets the gravity vector (m/s²).
    pub fn set_gravity(&mut self, g: Vec2) {
        self.spec.gravity = g;
    }

    /// Index of the wall named `name`.
    pub fn wall_index(&self, name: &str) -> Option<usize> {
        self.walls.iter().position(|w| w.name == name)
    }

    /// Removes all particles for which `keep` is false (e.g. above a trim height), resetting the
    /// contact lists.
    pub fn retain_particles(&mut self, keep: impl Fn(&Disk) -> bool) {
        let disks: Vec<Disk> = self.p.to_disks().into_iter().filter(|d| keep(d)).collect();
        let th = self.spec.material.thickness;
        self.p = Particles::from_disks(&disks, self.spec.material.density, th);
        let n = self.p.len();
        self.pairs = PairList::default();
        self.hist.clear();
        self.wc_p.clear();
        self.wc_s.clear();
        self.wc_hist.clear();
        self.jstart = vec![0; n + 1];
        self.wstart = vec![0; n + 1];
        self.rebuild();
        self.compute_forces();
    }

    /// Replaces a wall's control (e.g. start moving the retaining wall).
    pub fn set_wall_control(&mut self, w: usize, control: rodbox_walls::Control) {
        self.walls[w].control = control;
        let kn = self.wall_kn[w];
        self.walls[w].update_kinematic(self.dt, kn, self.spec.material.thickness);
    }
}
