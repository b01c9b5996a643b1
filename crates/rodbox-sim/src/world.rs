//! The world: particles, walls, contact lists and the time step.

use crate::fast::{fast_pairs, PairData};
use crate::spec::SimSpec;
use rodbox_contact::{ContactInput, ContactLawSpec, ContactModel, History, LinearKernel};
use rodbox_core::grid::{CellGrid, PairList};
use rodbox_core::{Disk, InputError, Particles, Real, Vec2};
use rodbox_walls::{closest_point, Wall, WallSpec};

/// Fewest particles per parallel chunk of the particle passes (below: one sequential chunk).
const PMIN: usize = 64;
/// Fewest pairs per parallel chunk of the pair pass.
const KMIN: usize = 128;

/// Chunk length splitting `n` items into one chunk per rayon thread (a multiple of 8), or `n`
/// (one sequential chunk) when the pool has one thread or the chunks would be shorter than `min`.
/// Chunking never changes results: every output slot is written by exactly one chunk and every
/// sum runs in a fixed order inside one slot.
fn chunk_len(n: usize, min: usize) -> usize {
    let t = rayon::current_num_threads();
    if t <= 1 || n < 2 * min {
        return n.max(1);
    }
    let parts = t.min(n / min).max(1);
    n.div_ceil(parts).div_ceil(8) * 8
}

/// The constants of the vectorised pair kernel, which mirrors `ContactLaw::force` on the linear
/// spring operation by operation (checked bitwise in the tests). A run takes this kernel when its
/// law's [`ContactModel::linear_kernel`] says so; other laws (Hertz, rolling resistance, any new
/// law) take the generic path.
type FastLinear = LinearKernel;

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
    /// Contact history of each candidate pair (generic kernel; empty with the fast kernel).
    hist: Vec<History>,
    /// The fast kernel's history: the shear force `fs` alone, 8 bytes per pair (empty with
    /// the generic kernel).
    hfs: Vec<Real>,
    /// Effective mass of each candidate pair (constant between rebuilds).
    pmeff: Vec<Real>,
    /// Damping coefficients `c_n`, `c_t` of each pair (fast kernel only).
    pcn: Vec<Real>,
    pct: Vec<Real>,
    /// Radii of the two particles of each pair (fast kernel only): sequential loads instead
    /// of two gathers per pair in the gather-bound kernel.
    pri: Vec<Real>,
    prj: Vec<Real>,
    /// The fast kernel's law, when the run's law is the built-in linear one.
    fast: Option<FastLinear>,
    /// Each particle's `[x, y, vx, vy]` packed into one 32-byte row, and its `ω·r`: what the
    /// fast kernel reads of a particle, so that a pair loads two rows with plain vector loads
    /// and subtracts them, instead of gathering ten scattered fields. Written by the particle
    /// pass after the drift (and by [`World::pack_state`] before a force pass outside `run`).
    st: Vec<[Real; 4]>,
    wr: Vec<Real>,
    seg_first: Vec<u32>,
    /// Force records `[fx, fy, t_i, t_j]`: record `k < m` is pair k's force on its particle j and
    /// the torques on i and j, record `m + c` wall contact c's force on its particle and torque
    /// (twice), and the last one stays zero. Particle i sums, in this order, its i-role pairs
    /// (records `pairs.start[i]..pairs.start[i + 1]`, contiguous: minus the force, torque
    /// `t_i`), its j-role pairs (records `nslot[nstart[i]..nstart[i + 1]]`: the force, torque
    /// `t_j`) and its wall contacts (records `m + wstart[i]..m + wstart[i + 1]`, contiguous).
    /// Only the j-role pairs need an index; the gather only loads and adds or subtracts.
    sf: Vec<[Real; 4]>,
    /// Rows of j-role pair indices, ascending: `nslot[nstart[i]..nstart[i + 1]]`.
    nstart: Vec<u32>,
    nslot: Vec<u32>,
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
    /// Rolling moment of each wall contact, and whether it touches (for the wall sums).
    wc_mr: Vec<Real>,
    wc_on: Vec<bool>,
    wstart: Vec<u32>,
    // parallel chunks (see `chunk_plan`), planned for `chunks_for` threads
    pbounds: Vec<usize>,
    kbounds: Vec<usize>,
    cbounds: Vec<usize>,
    chunks_for: usize,
    // rebuild bookkeeping
    xref: Vec<Real>,
    yref: Vec<Real>,
    wall_ref: Vec<(Vec2, Real)>,
    grid: CellGrid,
    scratch_pairs: PairList,
}

/// Sign of `v` (1, -1, or 0 at zero and NaN), branch-free.
#[inline(always)]
fn sgn(v: Real) -> Real {
    ((v > 0.0) as i32 - (v < 0.0) as i32) as Real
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
            hfs: Vec::new(),
            pmeff: Vec::new(),
            pcn: Vec::new(),
            pct: Vec::new(),
            pri: Vec::new(),
            prj: Vec::new(),
            fast: None,
            st: Vec::new(),
            wr: Vec::new(),
            seg_first: Vec::new(),
            sf: Vec::new(),
            nstart: vec![0; n + 1],
            nslot: Vec::new(),
            seg_wall,
            seg_a: vec![Vec2::ZERO; nseg],
            seg_b: vec![Vec2::ZERO; nseg],
            wc_p: Vec::new(),
            wc_s: Vec::new(),
            wc_hist: Vec::new(),
            wc_f: Vec::new(),
            wc_t: Vec::new(),
            wc_q: Vec::new(),
            wc_mr: Vec::new(),
            wc_on: Vec::new(),
            wstart: vec![0; n + 1],
            pbounds: Vec::new(),
            kbounds: Vec::new(),
            cbounds: Vec::new(),
            chunks_for: 0,
            xref: Vec::new(),
            yref: Vec::new(),
            wall_ref: Vec::new(),
            grid: CellGrid::new(),
            scratch_pairs: PairList::default(),
        };
        world.fast = world.law.linear_kernel();
        let mut g = 0u32;
        for w in &world.walls {
            world.seg_first.push(g);
            g += w.local.len() as u32;
        }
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

    /// Chunk lengths `(particles, pairs)` the passes use in the current rayon pool (the longest
    /// chunk of each pass); a length below [`World::len`] (or [`World::candidate_pairs`]) means
    /// that pass runs in parallel. For tests of the parallel path; chunking never changes results.
    pub fn chunk_lengths(&self) -> (usize, usize) {
        let (pb, kb, _) = self.chunk_plan();
        let longest = |b: &[usize]| b.windows(2).map(|w| w[1] - w[0]).max().unwrap_or(0);
        (longest(&pb), longest(&kb))
    }

    /// True when the pair pass uses the vectorised kernel of the built-in linear law.
    pub fn uses_fast_kernel(&self) -> bool {
        self.fast.is_some()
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
        let fast = self.fast.is_some();
        let mut hist = if fast { Vec::new() } else { vec![History::default(); new.len()] };
        let mut hfs = if fast { vec![0.0; new.len()] } else { Vec::new() };
        let (mut a, mut b) = (0usize, 0usize);
        while a < self.pairs.len() && b < new.len() {
            let ka = (self.pairs.i[a], self.pairs.j[a]);
            let kb = (new.i[b], new.j[b]);
            match ka.cmp(&kb) {
                std::cmp::Ordering::Less => a += 1,
                std::cmp::Ordering::Greater => b += 1,
                std::cmp::Ordering::Equal => {
                    if fast {
                        hfs[b] = self.hfs[a];
                    } else {
                        hist[b] = self.hist[a];
                    }
                    a += 1;
                    b += 1;
                }
            }
        }
        self.scratch_pairs = std::mem::replace(&mut self.pairs, new);
        self.hist = hist;
        self.hfs = hfs;
        let m = self.pairs.len();
        {
            let im = &self.p.inv_mass;
            self.pmeff.clear();
            self.pmeff
                .extend(self.pairs.i.iter().zip(&self.pairs.j).map(|(&i, &j)| 1.0 / (im[i as usize] + im[j as usize])));
            self.pcn.clear();
            self.pct.clear();
            self.pri.clear();
            self.prj.clear();
            if let Some(f) = self.fast {
                for &me in &self.pmeff {
                    let (cn, ct) = f.damping_coefficients(me);
                    self.pcn.push(cn);
                    self.pct.push(ct);
                }
                let rad = &self.p.radius;
                self.pri.extend(self.pairs.i.iter().map(|&i| rad[i as usize]));
                self.prj.extend(self.pairs.j.iter().map(|&j| rad[j as usize]));
            }
        }
        // j-role CSR, pair indices ascending within each row
        let mut jstart = vec![0u32; n + 1];
        for &j in &self.pairs.j {
            jstart[j as usize + 1] += 1;
        }
        for i in 0..n {
            jstart[i + 1] += jstart[i];
        }
        let mut jlist = vec![0u32; m];
        let mut fill: Vec<u32> = jstart[..n].to_vec();
        for k in 0..m {
            let j = self.pairs.j[k] as usize;
            jlist[fill[j] as usize] = k as u32;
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
        // force slots and per-particle slot rows
        self.sf.clear();
        self.sf.resize(m + nw + 1, [0.0; 4]);
        self.nstart = jstart;
        self.nslot = jlist;
        self.wc_q.resize(nw, Vec2::ZERO);
        self.wc_mr.resize(nw, 0.0);
        self.wc_on.resize(nw, false);
        self.xref.clone_from(&self.p.x);
        self.yref.clone_from(&self.p.y);
        self.wall_ref = self.walls.iter().map(|w| (w.center, w.angle)).collect();
        self.plan_chunks();
    }

    /// Advances `n` steps.
    ///
    /// Bitwise the same as `n` calls of [`World::step`], but faster: the last half kick of a
    /// step and the first half kick and drift of the next are consecutive operations on each
    /// particle (only the walls' own kick and drift, which depend on the wall forces alone, sit
    /// between them), so they run in one pass over the particles, and a step has two parallel
    /// regions (forces; gather + kick + kick + drift) instead of three.
    pub fn run(&mut self, n: u64) -> Result<(), SimError> {
        if n == 0 {
            return Ok(());
        }
        if rayon::current_thread_index().is_none() && rayon::current_num_threads() > 1 {
            // run the whole loop on a worker of the global pool: the fork-joins of every step
            // are then cheap (a join inside a worker) instead of a blocking cross-thread call
            return rayon::scope(|_| self.run_steps(n));
        }
        self.run_steps(n)
    }

    /// One velocity-Verlet step.
    pub fn step(&mut self) -> Result<(), SimError> {
        self.run(1)
    }

    fn run_steps(&mut self, n: u64) -> Result<(), SimError> {
        if self.chunks_for != rayon::current_num_threads() {
            self.plan_chunks();
        }
        let h = 0.5 * self.dt;
        self.begin_walls();
        let maxd2 = self.particle_pass(None, true);
        self.after_drift(maxd2)?;
        for _ in 1..n {
            self.end_walls();
            self.begin_walls();
            let maxd2 = self.particle_pass(Some(h), true);
            self.after_drift(maxd2)?;
        }
        self.particle_pass(Some(h), false);
        self.end_walls();
        Ok(())
    }

    /// The walls' half kick and drift at the start of a step.
    fn begin_walls(&mut self) {
        let (dt, h) = (self.dt, 0.5 * self.dt);
        for w in &mut self.walls {
            w.kick(h);
            w.drift(dt);
        }
    }

    /// The walls' half kick and kinematic update at the end of a step.
    fn end_walls(&mut self) {
        let (dt, h) = (self.dt, 0.5 * self.dt);
        for (w, kn) in self.walls.iter_mut().zip(&self.wall_kn) {
            w.kick(h);
            w.update_kinematic(dt, *kn, self.spec.material.thickness);
        }
    }

    /// After the drift of a step: step count, checks, neighbour-list rebuild when needed, and
    /// the forces at the new positions.
    fn after_drift(&mut self, maxd2: Real) -> Result<(), SimError> {
        self.steps += 1;
        self.time += self.dt;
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
        self.force_pass(self.dt);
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

    /// Forces at the current state without changing velocities (used at construction).
    /// Like LAMMPS' set-up force evaluation, it does not advance the shear history.
    fn compute_forces(&mut self) {
        if self.chunks_for != rayon::current_num_threads() {
            self.plan_chunks();
        }
        self.pack_state();
        self.force_pass(0.0);
        self.particle_pass(Some(0.0), false);
    }

    /// Packs the particles' state for the fast kernel (see [`World::st`]); the particle pass
    /// does the same for its chunk after each drift.
    fn pack_state(&mut self) {
        let p = &self.p;
        self.st.clear();
        self.st.extend((0..p.len()).map(|i| [p.x[i], p.y[i], p.vx[i], p.vy[i]]));
        self.wr.clear();
        self.wr.extend(p.omega.iter().zip(&p.radius).map(|(&w, &r)| w * r));
    }

    /// Chunk boundaries of the parallel passes for the current rayon pool. The force pass's
    /// chunks are cut at particle boundaries balanced on its cost (pairs whose first particle is
    /// in the chunk, plus wall contacts of its particles, weighted by [`WALL_COST`]) and given
    /// as pair and wall-contact index boundaries; the particle pass's chunks are balanced on its
    /// own cost (particles, weighted by [`PARTICLE_COST`], plus the records they sum): the
    /// force pass balances i-role pairs, which can leave one chunk more particles and j-role
    /// records to sum (7 % and 15 % at the 2090-disk bed). Equal
    /// particle chunks when the pairs are too few to split. See [`balanced_bounds`] for the
    /// head start of the first chunk.
    fn chunk_plan(&self) -> (Vec<usize>, Vec<usize>, Vec<usize>) {
        let n = self.p.len();
        let cl = chunk_len(n, PMIN);
        let mut pb: Vec<usize> = (0..n.div_ceil(cl)).map(|c| c * cl).collect();
        pb.push(n);
        if pb.len() < 2 {
            pb = vec![0, n];
        }
        let m = self.pairs.len();
        let nw = self.wc_p.len();
        let t = rayon::current_num_threads();
        let (mut kb, mut cb) = (vec![0], vec![0]);
        if t > 1 && m >= 2 * KMIN && self.pairs.start.len() == n + 1 && self.wstart.len() == n + 1 {
            let parts = t.min(m / KMIN).max(1);
            let (ps, ws, ns) = (&self.pairs.start, &self.wstart, &self.nstart);
            let force = balanced_bounds(n, parts, FORCE_LEAD, |i| ps[i] as usize + WALL_COST * ws[i] as usize);
            for &b in &force[1..force.len() - 1] {
                kb.push(ps[b] as usize);
                cb.push(ws[b] as usize);
            }
            if ns.len() == n + 1 {
                let cost = |i: usize| PARTICLE_COST * i + (ps[i] + ns[i] + ws[i]) as usize;
                let part = balanced_bounds(n, parts, PARTICLE_LEAD, cost);
                if part.len() > 2 {
                    pb = part;
                }
            }
        }
        kb.push(m);
        cb.push(nw);
        (pb, kb, cb)
    }

    fn plan_chunks(&mut self) {
        let (pb, kb, cb) = self.chunk_plan();
        self.pbounds = pb;
        self.kbounds = kb;
        self.cbounds = cb;
        self.chunks_for = rayon::current_num_threads();
    }

    /// The particle pass. With `end = Some(h)`: the gather of the force records into each
    /// particle's force and torque (plus gravity and damping) and the closing half kick `h`
    /// (`h = 0` at construction). With `drift`: then the opening half kick and the drift of
    /// the next step, returning the largest squared displacement since the last rebuild
    /// (NaN-poisoned: any non-finite position or spin gives a non-finite result); 0 without.
    fn particle_pass(&mut self, end: Option<Real>, drift: bool) -> Real {
        let (dt, hd) = (self.dt, 0.5 * self.dt);
        let p = &mut self.p;
        if self.st.len() != p.len() {
            self.st.resize(p.len(), [0.0; 4]);
            self.wr.resize(p.len(), 0.0);
        }
        let g = self.spec.gravity;
        let alpha = self.spec.local_damping;
        let drag = self.spec.viscous_drag;
        let (nstart, nslot, sf) = (&self.nstart, &self.nslot, &self.sf);
        let (pstart, wstart, m) = (&self.pairs.start, &self.wstart, self.pairs.len());
        let (mass, im_all, ii_all, rad_all) = (&p.mass, &p.inv_mass, &p.inv_inertia, &p.radius);
        let (xref, yref) = (&self.xref, &self.yref);
        let ef = self.spec.end_friction;
        let damped = alpha != 0.0 || drag != 0.0;
        let chunk = |c: PartMut<'_>| -> Real {
            let PartMut { base, fx: fxo, fy: fyo, tq: tqo, vx, vy, om, x, y, th, st, wr } = c;
            let len = fxo.len();
            let (fyo, tqo, vx, vy, om) =
                (&mut fyo[..len], &mut tqo[..len], &mut vx[..len], &mut vy[..len], &mut om[..len]);
            let (x, y, th, st, wr) = (&mut x[..len], &mut y[..len], &mut th[..len], &mut st[..len], &mut wr[..len]);
            let r = base..base + len;
            let (mass, im, ii, rad) = (&mass[r.clone()], &im_all[r.clone()], &ii_all[r.clone()], &rad_all[r.clone()]);
            if let Some(h) = end {
                // each particle sums its records in a fixed order: i-role pairs (contiguous,
                // minus the force: x - y == x + (-1)·y), j-role pairs (indexed), walls
                // (contiguous), into registers
                let sf = &sf[..];
                for k in 0..len {
                    let i = base + k;
                    let (mut ax, mut ay, mut at) = (mass[k] * g.x, mass[k] * g.y, 0.0);
                    for r in &sf[pstart[i] as usize..pstart[i + 1] as usize] {
                        ax -= r[0];
                        ay -= r[1];
                        at += r[2];
                    }
                    for &q in &nslot[nstart[i] as usize..nstart[i + 1] as usize] {
                        let r = &sf[q as usize];
                        ax += r[0];
                        ay += r[1];
                        at += r[3];
                    }
                    for r in &sf[m + wstart[i] as usize..m + wstart[i + 1] as usize] {
                        ax += r[0];
                        ay += r[1];
                        at += r[3];
                    }
                    (fxo[k], fyo[k], tqo[k]) = (ax, ay, at);
                }
                if damped && ef.is_on() && h > 0.0 {
                    // local damping must see the end friction of a sliding rod too (`kick`
                    // applies it as a velocity projection, outside the stored forces): damp
                    // F + F_end, then take F_end out again for the projection to put back.
                    // Without this a sliding rod needed 1/(1 - α) times the friction cap.
                    for k in 0..len {
                        let (mut fx, mut fy, tq) = (fxo[k], fyo[k], tqo[k]);
                        fx -= drag * vx[k];
                        fy -= drag * vy[k];
                        let cap = ef.force_cap(rad[k]);
                        let s = (vx[k] * vx[k] + vy[k] * vy[k]).sqrt();
                        let (ex, ey) = if s > 0.0 { (-cap * vx[k] / s, -cap * vy[k] / s) } else { (0.0, 0.0) };
                        let et = -(2.0 / 3.0) * cap * rad[k] * sgn(om[k]);
                        let (gx, gy, gt) = (fx + ex, fy + ey, tq + et);
                        fxo[k] = gx - alpha * gx.abs() * sgn(vx[k]) - ex;
                        fyo[k] = gy - alpha * gy.abs() * sgn(vy[k]) - ey;
                        tqo[k] = gt - alpha * gt.abs() * sgn(om[k]) - et;
                    }
                } else if damped {
                    for k in 0..len {
                        let (mut fx, mut fy, mut tq) = (fxo[k], fyo[k], tqo[k]);
                        fx -= drag * vx[k];
                        fy -= drag * vy[k];
                        fx -= alpha * fx.abs() * sgn(vx[k]);
                        fy -= alpha * fy.abs() * sgn(vy[k]);
                        tq -= alpha * tq.abs() * sgn(om[k]);
                        fxo[k] = fx;
                        fyo[k] = fy;
                        tqo[k] = tq;
                    }
                }
                kick(&ef, h, fxo, fyo, tqo, im, ii, rad, vx, vy, om);
            }
            if !drift {
                return 0.0;
            }
            kick(&ef, hd, fxo, fyo, tqo, im, ii, rad, vx, vy, om);
            for k in 0..len {
                x[k] += dt * vx[k];
                y[k] += dt * vy[k];
                th[k] += dt * om[k];
                st[k] = [x[k], y[k], vx[k], vy[k]];
                wr[k] = om[k] * rad[k];
            }
            max_displacement2(x, y, om, &xref[r.clone()], &yref[r])
        };
        let whole = PartMut {
            base: 0,
            fx: &mut p.fx,
            fy: &mut p.fy,
            tq: &mut p.torque,
            vx: &mut p.vx,
            vy: &mut p.vy,
            om: &mut p.omega,
            x: &mut p.x,
            y: &mut p.y,
            th: &mut p.theta,
            st: &mut self.st,
            wr: &mut self.wr,
        };
        let pb = &self.pbounds;
        let combine = |a: Real, b: Real| if a.is_nan() || b.is_nan() { Real::NAN } else { a.max(b) };
        for_chunks(
            0,
            pb.len() - 1,
            whole,
            &|s: PartMut<'_>, mid| {
                let k = pb[mid] - s.base;
                s.split_at(k)
            },
            &chunk,
            &combine,
        )
    }

    /// The force pass: every candidate pair and every particle-wall candidate writes its force
    /// record (in parallel: chunks of pairs and wall contacts cut at the same particle
    /// boundaries), then the wall force sums in contact order.
    fn force_pass(&mut self, dt: Real) {
        let p = &self.p;
        let m = self.pairs.len();
        let nw = self.wc_p.len();
        let (pi, pj, pmeff, pcn, pct) = (&self.pairs.i, &self.pairs.j, &self.pmeff, &self.pcn, &self.pct);
        let (pri, prj, st, wr) = (&self.pri, &self.prj, &self.st, &self.wr);
        let law = self.law;
        let fast = self.fast;
        let (wc_p, wc_s, seg_a, seg_b, seg_wall) = (&self.wc_p, &self.wc_s, &self.seg_a, &self.seg_b, &self.seg_wall);
        let (walls, wall_law) = (&self.walls, &self.wall_law);
        let chunk = |c: ForceMut<'_>| {
            let ForceMut { k0, c0, hist, hfs, sf, wh, wf, wt, wq, wmr, won, wsf } = c;
            let r = k0..k0 + sf.len();
            match fast {
                Some(f) => {
                    let d = PairData {
                        i: &pi[r.clone()],
                        j: &pj[r.clone()],
                        cn: &pcn[r.clone()],
                        ct: &pct[r.clone()],
                        ri: &pri[r.clone()],
                        rj: &prj[r],
                    };
                    fast_pairs(&f, st, wr, d, dt, hfs, sf)
                }
                None => generic_pairs(&law, p, &pi[r.clone()], &pj[r.clone()], &pmeff[r], dt, hist, sf),
            }
            for k in 0..wh.len() {
                let c = c0 + k;
                let i = wc_p[c] as usize;
                let s = wc_s[c] as usize;
                let wi = seg_wall[s] as usize;
                let pos = p.pos(i);
                let r = p.radius[i];
                let (a, b) = (seg_a[s], seg_b[s]);
                let (q, d2) = closest_point(a, b, pos);
                if d2 >= r * r {
                    wh[k] = History::default();
                    wf[k] = Vec2::ZERO;
                    wt[k] = 0.0;
                    wmr[k] = 0.0;
                    won[k] = false;
                    wsf[k] = [0.0; 4];
                    continue;
                }
                let d = d2.sqrt();
                let n = if d > 0.0 { (pos - q) / d } else { rodbox_core::math::perp(b - a).normalize() };
                let t = rodbox_core::math::perp(n);
                let wall = &walls[wi];
                let dv = p.vel(i) - wall.point_velocity(q);
                let ci = ContactInput {
                    overlap: r - d,
                    vn: dv.dot(n),
                    vt: dv.dot(t) - p.omega[i] * r,
                    w_rel: p.omega[i] - wall.omega,
                    m_eff: p.mass[i],
                    r_eff: r,
                };
                let o = wall_law[wi].force(&ci, &mut wh[k], dt);
                let f = o.fnorm * n + o.ft * t;
                wf[k] = f;
                wt[k] = -r * o.ft + o.mroll;
                wsf[k] = [f.x, f.y, wt[k], wt[k]];
                wq[k] = q;
                wmr[k] = o.mroll;
                won[k] = true;
            }
        };
        let (sfp, sfw) = self.sf.split_at_mut(m);
        let whole = ForceMut {
            k0: 0,
            c0: 0,
            hist: &mut self.hist,
            hfs: &mut self.hfs,
            sf: sfp,
            wh: &mut self.wc_hist,
            wf: &mut self.wc_f,
            wt: &mut self.wc_t,
            wq: &mut self.wc_q,
            wmr: &mut self.wc_mr,
            won: &mut self.wc_on,
            wsf: &mut sfw[..nw],
        };
        let (kb, cb) = (&self.kbounds, &self.cbounds);
        for_chunks(
            0,
            kb.len() - 1,
            whole,
            &|s: ForceMut<'_>, mid| {
                let (dk, dc) = (kb[mid] - s.k0, cb[mid] - s.c0);
                s.split_at(dk, dc)
            },
            &chunk,
            &|_, _| (),
        );
        // wall sums, in contact order
        for w in &mut self.walls {
            w.force = Vec2::ZERO;
            w.moment = 0.0;
            w.n_contacts = 0;
            for f in &mut w.seg_force {
                *f = Vec2::ZERO;
            }
        }
        for c in 0..nw {
            if !self.wc_on[c] {
                continue;
            }
            let s = self.wc_s[c] as usize;
            let wi = self.seg_wall[s] as usize;
            let (f, q) = (self.wc_f[c], self.wc_q[c]);
            let wall = &mut self.walls[wi];
            wall.force -= f;
            wall.moment += (q - wall.center).perp_dot(-f) - self.wc_mr[c];
            wall.seg_force[s - self.seg_first[wi] as usize] -= f;
            wall.n_contacts += 1;
        }
    }

    /// Pair forces on particle j of every candidate pair: `(i, j, force on j)`; zero when apart.
    pub fn pair_forces(&self) -> impl Iterator<Item = (usize, usize, Vec2)> + '_ {
        (0..self.pairs.len())
            .map(|k| (self.pairs.i[k] as usize, self.pairs.j[k] as usize, Vec2::new(self.sf[k][0], self.sf[k][1])))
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
            let h = if self.fast.is_some() { History { fs: self.hfs[k], mr: 0.0 } } else { self.hist[k] };
            v.push((ov, h, self.law));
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
            let f = Vec2::new(self.sf[k][0], self.sf[k][1]);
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
        self.hfs.clear();
        self.wc_p.clear();
        self.wc_s.clear();
        self.wc_hist.clear();
        self.nstart = vec![0; n + 1];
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

/// End friction over a half step `h` as an implicit velocity projection (see
/// [`crate::EndFriction`]): the speed is reduced by at most `h·F/m` and never reversed, the spin
/// by at most `h·(2/3)·F·r/I`.
#[inline]
fn end_friction_kick(
    ef: &crate::EndFriction,
    h: Real,
    r: Real,
    im: Real,
    ii: Real,
    vx: &mut Real,
    vy: &mut Real,
    om: &mut Real,
) {
    let f = ef.force_cap(r);
    let s = (*vx * *vx + *vy * *vy).sqrt();
    let dv = h * f * im;
    let k = if s > dv { 1.0 - dv / s } else { 0.0 };
    *vx *= k;
    *vy *= k;
    let dw = h * f * r * (2.0 / 3.0) * ii;
    let w = om.abs();
    *om *= if w > dw { 1.0 - dw / w } else { 0.0 };
}

/// Cost of a particle-wall contact in the force pass relative to a particle pair, for the
/// balance of its chunks (a scalar generic-law evaluation against a vectorised pair).
const WALL_COST: usize = 4;

/// Cost of a particle in the particle pass relative to one force record it sums (its two half
/// kicks, drift, packed row and displacement check against a load and two adds).
const PARTICLE_COST: usize = 4;

/// Head start of the first chunk of the force pass, in its cost units (pairs), and of the
/// particle pass, in its units (records): about 2 µs of work on this machine. See
/// [`balanced_bounds`].
const FORCE_LEAD: usize = 256;
const PARTICLE_LEAD: usize = 1024;

/// Particle boundaries `0 = b_0 < ... < b_parts = n` (inner ones multiples of 8, the particle
/// pass's lanes) splitting the non-decreasing cumulative cost `cost(0) = 0 ..= cost(n)` into
/// `parts` chunks, the first of which gets `lead` more than the others (fewer than `parts`
/// chunks when `n` is too short). The first chunk runs on the thread that forks the pass and
/// starts at once; each other one starts when an idle worker steals it, about a microsecond
/// later. With the head start the stolen chunks end first and the forking thread finds them
/// done instead of waiting for a worker's next poll, which is what a balanced split costs at a
/// few thousand particles. The boundaries only decide which thread writes which slots, never
/// a result.
fn balanced_bounds(n: usize, parts: usize, lead: usize, cost: impl Fn(usize) -> usize) -> Vec<usize> {
    let total = cost(n);
    let lead = lead.min(total / parts.max(1));
    let mut b = vec![0];
    let mut i = 0;
    for c in 1..parts {
        let target = lead + (total - lead) * c / parts;
        while i < n && cost(i) < target {
            i += 1;
        }
        let x = (i / 8 * 8).max(b[b.len() - 1] + 8);
        if x >= n {
            break;
        }
        b.push(x);
    }
    b.push(n);
    b
}

/// Runs `f` on chunks `lo..hi` of `s` and combines the results: `split(s, mid)` cuts `s` at
/// the start of chunk `mid`, and the halves run under `rayon::join` (chunk `lo` on the calling
/// thread). The chunks and the combination order are fixed, whatever the threads do.
fn for_chunks<S: Send, R: Send>(
    lo: usize,
    hi: usize,
    s: S,
    split: &(impl Fn(S, usize) -> (S, S) + Sync),
    f: &(impl Fn(S) -> R + Sync),
    combine: &(impl Fn(R, R) -> R + Sync),
) -> R {
    if hi - lo <= 1 {
        return f(s);
    }
    let mid = (lo + hi) / 2;
    let (a, b) = split(s, mid);
    let (ra, rb) =
        rayon::join(|| for_chunks(lo, mid, a, split, f, combine), || for_chunks(mid, hi, b, split, f, combine));
    combine(ra, rb)
}

/// The particle arrays one chunk of the particle pass writes, from particle `base` on.
struct PartMut<'a> {
    base: usize,
    fx: &'a mut [Real],
    fy: &'a mut [Real],
    tq: &'a mut [Real],
    vx: &'a mut [Real],
    vy: &'a mut [Real],
    om: &'a mut [Real],
    x: &'a mut [Real],
    y: &'a mut [Real],
    th: &'a mut [Real],
    st: &'a mut [[Real; 4]],
    wr: &'a mut [Real],
}

impl<'a> PartMut<'a> {
    fn split_at(self, k: usize) -> (Self, Self) {
        let (fx0, fx1) = self.fx.split_at_mut(k);
        let (fy0, fy1) = self.fy.split_at_mut(k);
        let (tq0, tq1) = self.tq.split_at_mut(k);
        let (vx0, vx1) = self.vx.split_at_mut(k);
        let (vy0, vy1) = self.vy.split_at_mut(k);
        let (om0, om1) = self.om.split_at_mut(k);
        let (x0, x1) = self.x.split_at_mut(k);
        let (y0, y1) = self.y.split_at_mut(k);
        let (th0, th1) = self.th.split_at_mut(k);
        let (st0, st1) = self.st.split_at_mut(k);
        let (wr0, wr1) = self.wr.split_at_mut(k);
        (
            PartMut {
                base: self.base,
                fx: fx0,
                fy: fy0,
                tq: tq0,
                vx: vx0,
                vy: vy0,
                om: om0,
                x: x0,
                y: y0,
                th: th0,
                st: st0,
                wr: wr0,
            },
            PartMut {
                base: self.base + k,
                fx: fx1,
                fy: fy1,
                tq: tq1,
                vx: vx1,
                vy: vy1,
                om: om1,
                x: x1,
                y: y1,
                th: th1,
                st: st1,
                wr: wr1,
            },
        )
    }
}

/// The records one chunk of the force pass writes: pairs from `k0`, wall contacts from `c0`.
struct ForceMut<'a> {
    k0: usize,
    c0: usize,
    hist: &'a mut [History],
    hfs: &'a mut [Real],
    sf: &'a mut [[Real; 4]],
    wh: &'a mut [History],
    wf: &'a mut [Vec2],
    wt: &'a mut [Real],
    wq: &'a mut [Vec2],
    wmr: &'a mut [Real],
    won: &'a mut [bool],
    wsf: &'a mut [[Real; 4]],
}

impl<'a> ForceMut<'a> {
    fn split_at(self, dk: usize, dc: usize) -> (Self, Self) {
        // one of the two histories is empty (see `World::hfs`)
        let (h0, h1) = self.hist.split_at_mut(dk.min(self.hist.len()));
        let (f0, f1) = self.hfs.split_at_mut(dk.min(self.hfs.len()));
        let (s0, s1) = self.sf.split_at_mut(dk);
        let (wh0, wh1) = self.wh.split_at_mut(dc);
        let (wf0, wf1) = self.wf.split_at_mut(dc);
        let (wt0, wt1) = self.wt.split_at_mut(dc);
        let (wq0, wq1) = self.wq.split_at_mut(dc);
        let (wm0, wm1) = self.wmr.split_at_mut(dc);
        let (wo0, wo1) = self.won.split_at_mut(dc);
        let (ws0, ws1) = self.wsf.split_at_mut(dc);
        (
            ForceMut {
                k0: self.k0,
                c0: self.c0,
                hist: h0,
                hfs: f0,
                sf: s0,
                wh: wh0,
                wf: wf0,
                wt: wt0,
                wq: wq0,
                wmr: wm0,
                won: wo0,
                wsf: ws0,
            },
            ForceMut {
                k0: self.k0 + dk,
                c0: self.c0 + dc,
                hist: h1,
                hfs: f1,
                sf: s1,
                wh: wh1,
                wf: wf1,
                wt: wt1,
                wq: wq1,
                wmr: wm1,
                won: wo1,
                wsf: ws1,
            },
        )
    }
}

/// Half kick `h` of a chunk's velocities by its forces, then the end friction when it acts.
#[inline(always)]
fn kick(
    ef: &crate::EndFriction,
    h: Real,
    fx: &[Real],
    fy: &[Real],
    tq: &[Real],
    im: &[Real],
    ii: &[Real],
    rad: &[Real],
    vx: &mut [Real],
    vy: &mut [Real],
    om: &mut [Real],
) {
    let len = vx.len();
    let (fx, fy, tq, im, ii, rad, vy, om) =
        (&fx[..len], &fy[..len], &tq[..len], &im[..len], &ii[..len], &rad[..len], &mut vy[..len], &mut om[..len]);
    if ef.is_on() && h > 0.0 {
        for k in 0..len {
            vx[k] += h * fx[k] * im[k];
            vy[k] += h * fy[k] * im[k];
            om[k] += h * tq[k] * ii[k];
            end_friction_kick(ef, h, rad[k], im[k], ii[k], &mut vx[k], &mut vy[k], &mut om[k]);
        }
    } else {
        for k in 0..len {
            vx[k] += h * fx[k] * im[k];
            vy[k] += h * fy[k] * im[k];
            om[k] += h * tq[k] * ii[k];
        }
    }
}

/// The largest squared displacement of a chunk since the last rebuild, NaN-poisoned: eight
/// independent lanes so that the max and the finiteness check vectorise; a non-finite d2 or
/// omega poisons the check sum (0·inf = NaN).
fn max_displacement2(x: &[Real], y: &[Real], om: &[Real], xr: &[Real], yr: &[Real]) -> Real {
    let len = x.len();
    let (y, om, xr, yr) = (&y[..len], &om[..len], &xr[..len], &yr[..len]);
    let mut m = [0.0 as Real; 8];
    let mut chk = [0.0 as Real; 8];
    let lane = |m: &mut [Real; 8], chk: &mut [Real; 8], l: usize, x: Real, xr: Real, y: Real, yr: Real, om: Real| {
        let (dx, dy) = (x - xr, y - yr);
        let d2 = dx * dx + dy * dy;
        chk[l] += 0.0 * (d2 + om);
        m[l] = if d2 > m[l] { d2 } else { m[l] };
    };
    let n8 = len / 8 * 8;
    for ((((xc, xrc), yc), yrc), oc) in x[..n8]
        .chunks_exact(8)
        .zip(xr[..n8].chunks_exact(8))
        .zip(y[..n8].chunks_exact(8))
        .zip(yr[..n8].chunks_exact(8))
        .zip(om[..n8].chunks_exact(8))
    {
        for l in 0..8 {
            lane(&mut m, &mut chk, l, xc[l], xrc[l], yc[l], yrc[l], oc[l]);
        }
    }
    for k in n8..len {
        lane(&mut m, &mut chk, 0, x[k], xr[k], y[k], yr[k], om[k]);
    }
    if chk.iter().sum::<Real>().is_nan() {
        Real::NAN
    } else {
        m.iter().fold(0.0, |a: Real, &b| a.max(b))
    }
}

/// The pair kernel for any law: one candidate pair at a time.
fn generic_pairs<M: ContactModel>(
    law: &M,
    p: &Particles,
    pi: &[u32],
    pj: &[u32],
    meff: &[Real],
    dt: Real,
    hist: &mut [History],
    sf: &mut [[Real; 4]],
) {
    for k in 0..hist.len() {
        let i = pi[k] as usize;
        let j = pj[k] as usize;
        let dx = p.x[j] - p.x[i];
        let dy = p.y[j] - p.y[i];
        let d2 = dx * dx + dy * dy;
        let (ri, rj) = (p.radius[i], p.radius[j]);
        let rs = ri + rj;
        if d2 >= rs * rs {
            hist[k] = History::default();
            sf[k] = [0.0; 4];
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
            m_eff: meff[k],
            r_eff: ri * rj / rs,
        };
        let o = law.force(&c, &mut hist[k], dt);
        let fx = o.fnorm * nx + o.ft * tx;
        let fy = o.fnorm * ny + o.ft * ty;
        sf[k] = [fx, fy, -ri * o.ft - o.mroll, -rj * o.ft + o.mroll];
    }
}

/// The two pair kernels on a frozen copy of a world's pair list, for the criterion bench
/// (`benches/contact_kernel.rs`): the vectorised kernel and the generic one on the same pairs,
/// positions and velocities. Not part of the engine's interface.
#[doc(hidden)]
pub struct PairKernels<M: ContactModel> {
    p: Particles,
    pi: Vec<u32>,
    pj: Vec<u32>,
    meff: Vec<Real>,
    cn: Vec<Real>,
    ct: Vec<Real>,
    ri: Vec<Real>,
    rj: Vec<Real>,
    st: Vec<[Real; 4]>,
    wr: Vec<Real>,
    hist: Vec<History>,
    hfs: Vec<Real>,
    sf: Vec<[Real; 4]>,
    law: M,
    fast: Option<FastLinear>,
}

impl<M: ContactModel> PairKernels<M> {
    /// A copy of `w`'s current pair list, particles and shear histories.
    pub fn of(w: &World<M>) -> Self {
        let p = w.p.clone();
        let m = w.pairs.len();
        let n = p.len();
        let (pi, pj) = (w.pairs.i.clone(), w.pairs.j.clone());
        let ri: Vec<Real> = pi.iter().map(|&i| p.radius[i as usize]).collect();
        let rj: Vec<Real> = pj.iter().map(|&j| p.radius[j as usize]).collect();
        let fs = |k: usize| w.hfs.get(k).copied().or(w.hist.get(k).map(|h| h.fs)).unwrap_or(0.0);
        let (cn, ct) = if w.pcn.len() == m { (w.pcn.clone(), w.pct.clone()) } else { (vec![0.0; m], vec![0.0; m]) };
        PairKernels {
            st: (0..n).map(|i| [p.x[i], p.y[i], p.vx[i], p.vy[i]]).collect(),
            wr: (0..n).map(|i| p.omega[i] * p.radius[i]).collect(),
            hist: (0..m).map(|k| History { fs: fs(k), mr: 0.0 }).collect(),
            hfs: (0..m).map(fs).collect(),
            sf: vec![[0.0; 4]; m],
            meff: w.pmeff.clone(),
            p,
            pi,
            pj,
            cn,
            ct,
            ri,
            rj,
            law: w.law,
            fast: w.fast,
        }
    }

    /// Candidate pairs.
    pub fn len(&self) -> usize {
        self.pi.len()
    }

    /// True without pairs.
    pub fn is_empty(&self) -> bool {
        self.pi.is_empty()
    }

    /// One sweep of the vectorised kernel over all pairs; false (and nothing done) when the
    /// world's law has none.
    pub fn fast(&mut self, dt: Real) -> bool {
        let Some(f) = self.fast else { return false };
        let d = PairData { i: &self.pi, j: &self.pj, cn: &self.cn, ct: &self.ct, ri: &self.ri, rj: &self.rj };
        fast_pairs(&f, &self.st, &self.wr, d, dt, &mut self.hfs, &mut self.sf);
        true
    }

    /// One sweep of the generic kernel (`ContactModel::force` per pair) over all pairs.
    pub fn generic(&mut self, dt: Real) {
        generic_pairs(&self.law, &self.p, &self.pi, &self.pj, &self.meff, dt, &mut self.hist, &mut self.sf);
    }

    /// The force records of the last sweep, `[fx, fy, t_i, t_j]` per pair.
    pub fn records(&self) -> &[[Real; 4]] {
        &self.sf
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use rodbox_contact::{CohesionSpec, ContactLaw, CoulombCap, DampingSpec, RollingSpec};

    fn laws() -> Vec<ContactLawSpec> {
        let mut v = Vec::new();
        for damping in [
            DampingSpec::None,
            DampingSpec::MassVelocity { gamma_n: 200.0, gamma_t: 100.0 },
            DampingSpec::CriticalRatio { normal: 0.3, tangential: 0.1 },
        ] {
            for cap in [CoulombCap::Elastic, CoulombCap::Total] {
                for cohesion in [CohesionSpec::None, CohesionSpec::ConstantPull { f0: 0.5 }] {
                    let mut l = ContactLawSpec::linear(10.35e6, 1.95e6, 0.382).with_damping(damping);
                    l.coulomb_cap = cap;
                    l.cohesion = cohesion;
                    v.push(l);
                }
            }
        }
        v
    }

    proptest! {
        /// The vectorised kernel gives the same bits as the generic kernel with `ContactLaw`.
        #[test]
        fn fast_kernel_equals_generic_bitwise(
            pts in proptest::collection::vec((-4e-3f64..4e-3, -4e-3f64..4e-3, -1.0f64..1.0, -1.0f64..1.0, -100.0f64..100.0, 2e-3f64..4e-3), 2..12),
            fs in -5.0f64..5.0, dt in prop_oneof![Just(0.0), Just(5e-6)],
        ) {
            let disks: Vec<Disk> = pts.iter().map(|&(x, y, vx, vy, w, r)| Disk { pos: Vec2::new(x, y), radius: r, vel: Vec2::new(vx, vy), omega: w }).collect();
            let p = Particles::from_disks(&disks, 2702.0, 1.0);
            let n = p.len();
            let (mut pi, mut pj) = (Vec::new(), Vec::new());
            for i in 0..n { for j in i + 1..n { pi.push(i as u32); pj.push(j as u32); } }
            let m = pi.len();
            let meff: Vec<Real> = (0..m).map(|k| 1.0 / (p.inv_mass[pi[k] as usize] + p.inv_mass[pj[k] as usize])).collect();
            for spec in laws() {
                let f = ContactLaw::new(&spec).linear_kernel().expect("fast law");
                let law = ContactLaw::new(&spec);
                let (cn, ct): (Vec<Real>, Vec<Real>) = meff.iter().map(|&me| f.damping_coefficients(me)).unzip();
                let h0: Vec<History> = (0..m).map(|k| History { fs: fs * (k as Real - 2.0), mr: 0.0 }).collect();
                let mut ha = h0.clone();
                let mut hb: Vec<Real> = h0.iter().map(|h| h.fs).collect();
                let (mut sa, mut sb) = (vec![[0.0; 4]; m], vec![[7.0; 4]; m]);
                generic_pairs(&law, &p, &pi, &pj, &meff, dt, &mut ha, &mut sa);
                let ri: Vec<Real> = pi.iter().map(|&i| p.radius[i as usize]).collect();
                let rj: Vec<Real> = pj.iter().map(|&j| p.radius[j as usize]).collect();
                let d = PairData { i: &pi, j: &pj, cn: &cn, ct: &ct, ri: &ri, rj: &rj };
                let st: Vec<[Real; 4]> = (0..n).map(|i| [p.x[i], p.y[i], p.vx[i], p.vy[i]]).collect();
                let wr: Vec<Real> = (0..n).map(|i| p.omega[i] * p.radius[i]).collect();
                fast_pairs(&f, &st, &wr, d, dt, &mut hb, &mut sb);
                for k in 0..m {
                    prop_assert_eq!(ha[k].fs.to_bits(), hb[k].to_bits(), "history of pair {}", k);
                    for c in 0..4 {
                        // +0 and -0 are the same force
                        prop_assert!(sa[k][c] == sb[k][c], "pair {} lane {}: {} vs {}", k, c, sa[k][c], sb[k][c]);
                    }
                }
            }
        }
    }

    proptest! {
        /// Chunk boundaries start at 0, end at `n`, make at most `parts` chunks, and the inner
        /// ones rise by at least 8 in multiples of 8.
        #[test]
        fn balanced_bounds_are_valid_chunks(w in proptest::collection::vec(0usize..20, 1..600), parts in 1usize..5, lead in 0usize..300) {
            let cum: Vec<usize> = std::iter::once(0).chain(w.iter().scan(0, |a, &x| { *a += x; Some(*a) })).collect();
            let n = w.len();
            let b = balanced_bounds(n, parts, lead, |i| cum[i]);
            prop_assert_eq!(b[0], 0);
            prop_assert_eq!(b[b.len() - 1], n);
            prop_assert!(b.len() <= parts + 1);
            for k in 1..b.len() - 1 {
                prop_assert!(b[k] % 8 == 0 && b[k] >= b[k - 1] + 8 && b[k] < n, "{:?}", b);
            }
        }
    }

    #[test]
    fn hertz_and_rolling_resistance_take_the_generic_path() {
        let mut l = ContactLawSpec::default();
        l.rolling = RollingSpec::Linear { mu_r: 0.1 };
        assert!(ContactLaw::new(&l).linear_kernel().is_none());
        assert!(ContactLaw::new(&ContactLawSpec::default()).linear_kernel().is_some());
        let mut hertz = ContactLawSpec::default();
        hertz.normal = rodbox_contact::NormalSpec::hertz(10.35e6, 1e-4);
        assert!(ContactLaw::new(&hertz).linear_kernel().is_none());
    }
}
