//! Running the direct shear model and scoring it: the single-stress specs, the memoised
//! simulations, the simulated curve as the recording's instrument would have recorded it, and the
//! standardised residuals and losses.
//!
//! Why one place: every stage of the diagnosis (scatter, calibration, candidate fits, acceptance,
//! rate check) asks the same question — the loss of a parameter point on a set of recordings —
//! and a simulation is deterministic, so the [`Engine`] runs each (case, seed, parameters) once
//! and the [`Scorer`] turns curves into z against the recordings' features and sd.

use crate::candidate::{apply_contact, apply_shear_rig, Params};
use crate::config::{CaseInput, DiagnoseConfig};
use crate::error::DiagnoseError;
use crate::features::{features, Features, Instrument, NF};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use rayon::prelude::*;
use rodbox_core::{Disk, Vec2};
use rodbox_scenarios::direct_shear::{self, DirectShearSpec};
use rodbox_scenarios::{Control, ScenarioError};
use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// A simulated curve (mm, kPa).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SimCurve {
    /// Shear displacement (mm).
    pub u_mm: Vec<f64>,
    /// Shear stress (kPa).
    pub tau_kpa: Vec<f64>,
    /// Platen rise (mm).
    pub v_mm: Vec<f64>,
    /// The simulation stopped (a rod left the box or the state went non-finite): its features are
    /// +∞, so the evaluation counts as an infinitely bad fit instead of aborting the diagnosis.
    pub failed: bool,
}

/// Features of a simulated curve; +∞ for every feature of a failed simulation.
pub(crate) fn feat(c: &SimCurve) -> Features {
    if c.failed {
        Features { values: [f64::INFINITY; NF] }
    } else {
        features(&c.u_mm, &c.tau_kpa, &c.v_mm)
    }
}

/// Box width, split height (m) and shear displacement (mm) of the simulated rig.
#[derive(Debug, Clone, Copy)]
pub struct Rig {
    /// Inner box width (m).
    pub width: f64,
    /// Split height (m).
    pub split: f64,
    /// Shear displacement to reach (mm).
    pub shear_mm: f64,
}

/// The single-stress spec of one simulation: the scenario with `p` applied (the contact law and
/// the rig candidates, [`crate::candidate::Mapping`]), the packing `disks` jittered by `jitter_d`
/// rod diameters (uniform, seeded by `seed`; the size dispersion of `p` draws each diameter in
/// the same pass), and the rig fixed.
pub fn perturbed_spec(
    scenario: &DirectShearSpec,
    disks: &[Disk],
    rig: Rig,
    sigma_kpa: f64,
    p: &Params,
    seed: u64,
    jitter_d: f64,
    dt_safety: Option<f64>,
) -> DirectShearSpec {
    let mut s = scenario.clone();
    let d = 2.0 * disks.iter().map(|d| d.radius).sum::<f64>() / disks.len().max(1) as f64;
    let mut rng = Pcg64::seed_from_u64(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(1));
    let amp = jitter_d * d;
    let disks: Vec<Disk> = disks
        .iter()
        .map(|k| {
            let dx = amp * (rng.gen::<f64>() * 2.0 - 1.0);
            let dy = amp * (rng.gen::<f64>() * 2.0 - 1.0);
            // size dispersion shrinks only, so the given packing gains no overlap
            let delta = p.dispersion();
            let shrink = if delta > 0.0 { 1.0 - delta * rng.gen::<f64>() } else { 1.0 };
            Disk::at_rest(k.pos + Vec2::new(dx, dy), k.radius * shrink)
        })
        .collect();
    s.packing_disks = Some(disks);
    s.box_width_m = Some(rig.width);
    s.split_height_m = Some(rig.split);
    s.normal_stresses_kpa = vec![sigma_kpa];
    s.shear_displacement_m = rig.shear_mm * 1e-3;
    s.shear_speed_m_per_s *= p.speed_factor;
    s.snapshot_displacements_mm.clear();
    if let Some(f) = dt_safety {
        s.model.dt_safety = f;
        s.model.dt = None;
    }
    apply_contact(&mut s.model.material.contact, p);
    apply_shear_rig(&mut s, p);
    s
}

/// Runs one single-stress spec and returns its curve (mm, kPa).
pub fn run_curve(spec: &DirectShearSpec, ctl: &Control) -> Result<SimCurve, DiagnoseError> {
    let r = direct_shear::run(spec, ctl)?;
    let t = r.tests.first().ok_or(DiagnoseError::Cancelled)?;
    let col = |n: &str| t.curve.column(n).unwrap_or_default();
    Ok(SimCurve {
        u_mm: col("shear_displacement_mm"),
        tau_kpa: col("shear_stress_kpa"),
        v_mm: col("vertical_displacement_mm"),
        failed: false,
    })
}

/// Loss, z per case and curves of one evaluation.
pub(crate) type LossOut = (f64, Vec<[f64; NF]>, Vec<SimCurve>);

/// The runs of one diagnosis: the cases, the rig, the memo and the counts of simulations run
/// and stopped.
pub(crate) struct Engine<'a> {
    pub(crate) cfg: &'a DiagnoseConfig,
    pub(crate) cases: Vec<CaseInput>,
    pub(crate) width: f64,
    pub(crate) split: f64,
    pub(crate) shear_mm: f64,
    pub(crate) ctl: &'a Control,
    pub(crate) count: AtomicUsize,
    pub(crate) failed: AtomicUsize,
    /// Curves already run, by (case, seed, parameters' bits): a simulation is deterministic, so a
    /// point the search visits twice (the fit rescored after its refinement, a vertex equal to a
    /// refined point) is not run again.
    pub(crate) memo: Mutex<HashMap<MemoKey, SimCurve>>,
    /// Per case: the recording's instrument and its quanta of τ and of the platen rise.
    pub(crate) inst: Vec<(Instrument, f64, f64)>,
}

/// (case, packing seed, [`Params::bits`]).
type MemoKey = (usize, u64, Vec<u64>);

fn memo_key(case: usize, p: &Params, seed: u64) -> MemoKey {
    (case, seed, p.bits())
}

impl Engine<'_> {
    pub(crate) fn spec(&self, case: usize, p: &Params, seed: u64) -> Result<DirectShearSpec, DiagnoseError> {
        self.spec_with(case, p, seed, self.cfg.jitter_d, self.cfg.dt_safety)
    }

    /// [`Engine::spec`] with another packing jitter and time-step safety factor (the scatter
    /// realisations).
    pub(crate) fn spec_with(
        &self,
        case: usize,
        p: &Params,
        seed: u64,
        jitter_d: f64,
        dt_safety: Option<f64>,
    ) -> Result<DirectShearSpec, DiagnoseError> {
        let base_disks = match &self.cases[case].packing {
            Some(d) => d.clone(),
            None => self.cfg.scenario.geometry()?.0,
        };
        let rig = Rig { width: self.width, split: self.split, shear_mm: self.shear_mm };
        Ok(perturbed_spec(
            &self.cfg.scenario,
            &base_disks,
            rig,
            self.cases[case].recording.normal_stress_kpa,
            p,
            seed ^ (case as u64).wrapping_mul(0x51_7CC1_B727_220A),
            jitter_d,
            dt_safety,
        ))
    }

    /// One scatter realisation (not memoised: its packing jitter and time step are not the
    /// evaluations'); a stopped run is a failed curve, as in [`Engine::simulate`].
    pub(crate) fn realisation(
        &self,
        case: usize,
        p: &Params,
        seed: u64,
        dt_safety: Option<f64>,
    ) -> Result<SimCurve, DiagnoseError> {
        if self.ctl.cancelled() {
            return Err(DiagnoseError::Cancelled);
        }
        let jitter = self.cfg.scatter_jitter_d.unwrap_or(self.cfg.jitter_d);
        let mut spec = self.spec_with(case, p, seed, jitter, dt_safety.or(self.cfg.dt_safety))?;
        // two touching rods jittered toward each other overlap by up to 2√2 × the amplitude
        // (jitter·d = 2·jitter·r): allow that, the consolidation relaxes it
        let m = &mut spec.model.initial_overlap_tolerance;
        *m = m.max((6.0 * jitter).min(0.5));
        let ctl = Control { cancel: self.ctl.cancel.clone(), progress: None, observer: None };
        self.count.fetch_add(1, Ordering::Relaxed);
        match run_curve(&spec, &ctl) {
            Ok(c) => Ok(c),
            Err(DiagnoseError::Scenario(ScenarioError::Sim(
                rodbox_sim::SimError::Lost { .. } | rodbox_sim::SimError::NonFinite { .. },
            ))) => {
                self.failed.fetch_add(1, Ordering::Relaxed);
                Ok(SimCurve { failed: true, ..SimCurve::default() })
            }
            Err(e) => Err(e),
        }
    }

    pub(crate) fn simulate(&self, case: usize, p: &Params, seed: u64) -> Result<SimCurve, DiagnoseError> {
        if self.ctl.cancelled() {
            return Err(DiagnoseError::Cancelled);
        }
        let key = memo_key(case, p, seed);
        if let Some(c) = self.memo.lock().expect("memo").get(&key) {
            return Ok(c.clone());
        }
        let spec = self.spec(case, p, seed)?;
        let ctl = Control { cancel: self.ctl.cancel.clone(), progress: None, observer: None };
        let c = match run_curve(&spec, &ctl) {
            Ok(c) => c,
            // a candidate (or μ) for which the rig loses a rod or blows up is a bad fit, not a
            // reason to abandon the diagnosis
            Err(DiagnoseError::Scenario(ScenarioError::Sim(
                rodbox_sim::SimError::Lost { .. } | rodbox_sim::SimError::NonFinite { .. },
            ))) => {
                self.failed.fetch_add(1, Ordering::Relaxed);
                SimCurve { failed: true, ..SimCurve::default() }
            }
            Err(e) => return Err(e),
        };
        self.count.fetch_add(1, Ordering::Relaxed);
        self.memo.lock().expect("memo").insert(key, c.clone());
        Ok(c)
    }

    /// A simulated curve of case `case` as the recording's instrument would have recorded it: at
    /// the recording's abscissae, each record the mean over its window, quantised at the
    /// recording's quanta ([`Instrument::record`]). A failed run stays failed.
    pub(crate) fn recorded(&self, case: usize, c: &SimCurve) -> SimCurve {
        let (inst, qt, qv) = &self.inst[case];
        if c.failed || c.u_mm.is_empty() {
            return c.clone();
        }
        SimCurve {
            u_mm: inst.at_mm.clone(),
            tau_kpa: inst.record(&c.u_mm, &c.tau_kpa, *qt),
            v_mm: if c.v_mm.is_empty() { Vec::new() } else { inst.record(&c.u_mm, &c.v_mm, *qv) },
            failed: false,
        }
    }

    /// Features of a simulated curve of case `case` on the recording's instrument.
    pub(crate) fn feat(&self, case: usize, c: &SimCurve) -> Features {
        feat(&self.recorded(case, c))
    }

    /// Runs a batch of (case, params, seed) jobs in parallel.
    pub(crate) fn batch(&self, jobs: &[(usize, Params, u64)]) -> Result<Vec<SimCurve>, DiagnoseError> {
        jobs.par_iter().map(|(c, p, s)| self.simulate(*c, p, *s)).collect()
    }

    /// Mean features over `seeds_per_eval` seeds for each (case, params).
    pub(crate) fn eval(&self, points: &[(usize, Params)]) -> Result<Vec<(Features, SimCurve)>, DiagnoseError> {
        let k = self.cfg.seeds_per_eval.max(1);
        let jobs: Vec<(usize, Params, u64)> =
            points.iter().flat_map(|&(c, p)| (0..k as u64).map(move |s| (c, p, self.cfg.seed + s))).collect();
        let curves = self.batch(&jobs)?;
        Ok(curves
            .chunks(k)
            .zip(points)
            .map(|(ch, &(case, _))| {
                let mut f = Features::default();
                for c in ch {
                    let g = self.feat(case, c);
                    for j in 0..NF {
                        f.values[j] += g.values[j] / k as f64;
                    }
                }
                (f, ch[0].clone())
            })
            .collect())
    }
}

pub(crate) fn z_vec(sim: &Features, rec: &Features, sd: &[f64; NF]) -> [f64; NF] {
    let mut z = [f64::NAN; NF];
    for j in 0..NF {
        z[j] = (sim.values[j] - rec.values[j]) / sd[j];
    }
    z
}

/// Σ z² over the defined features (NaN: a feature the curve does not have, e.g. no dilation
/// column); +∞ where the simulation failed.
pub(crate) fn loss_of(z: &[f64; NF]) -> f64 {
    z.iter().filter(|v| !v.is_nan()).map(|v| v * v).sum()
}

pub(crate) fn count_of(z: &[f64; NF]) -> usize {
    z.iter().filter(|v| v.is_finite()).count()
}

/// The losses of parameter points against the recordings: the [`Engine`]'s curves scored with
/// the recordings' features `rec` and the sd `sd` of each case (from the scatter stage).
pub(crate) struct Scorer<'a> {
    pub(crate) eng: &'a Engine<'a>,
    /// Per case: the recording's features.
    pub(crate) rec: &'a [Features],
    /// Per case: the sd of each feature's residual (NaN: not compared).
    pub(crate) sd: &'a [[f64; NF]],
}

impl Scorer<'_> {
    /// One parameter refitted on `seeds` other packing seeds (`cfg.seed + 1000·k`, k = 1..): the
    /// loss over the fitted cases `fit_idx` at each of `pts` (at abscissae `xs`, e.g. ln of the
    /// magnitude) on that seed, and the vertex of the parabola through them
    /// ([`crate::optimise::parabola_min`], within the points): one estimate of x per seed.
    pub(crate) fn refit_on_seeds(
        &self,
        seeds: usize,
        fit_idx: &[usize],
        pts: &[Params],
        xs: &[f64],
    ) -> Result<Vec<f64>, DiagnoseError> {
        let mut estimates = Vec::new();
        for k in 1..=seeds as u64 {
            let seed = self.eng.cfg.seed + 1000 * k;
            let jobs: Vec<(usize, Params, u64)> =
                pts.iter().flat_map(|&q| fit_idx.iter().map(move |&c| (c, q, seed))).collect();
            let out = self.eng.batch(&jobs)?;
            let nf = fit_idx.len();
            let prof: Vec<(f64, f64)> = (0..pts.len())
                .map(|i| {
                    let l = (0..nf)
                        .map(|j| {
                            let c = fit_idx[j];
                            loss_of(&z_vec(&self.eng.feat(c, &out[i * nf + j]), &self.rec[c], &self.sd[c]))
                        })
                        .sum::<f64>();
                    (xs[i], l)
                })
                .collect();
            estimates.push(crate::optimise::parabola_min(&prof).0);
        }
        Ok(estimates)
    }

    /// Loss, z per case and curves of the cases `idx` at `p`.
    pub(crate) fn loss_cases(&self, idx: &[usize], p: Params) -> Result<LossOut, DiagnoseError> {
        let pts: Vec<(usize, Params)> = idx.iter().map(|&c| (c, p)).collect();
        let out = self.eng.eval(&pts)?;
        let zs: Vec<[f64; NF]> = idx.iter().zip(&out).map(|(&c, (f, _))| z_vec(f, &self.rec[c], &self.sd[c])).collect();
        Ok((zs.iter().map(loss_of).sum(), zs, out.into_iter().map(|o| o.1).collect()))
    }

    /// The loss of the cases `idx` at each of `pts`, run as one parallel batch.
    pub(crate) fn losses(&self, idx: &[usize], pts: &[Params]) -> Result<Vec<(Params, f64)>, DiagnoseError> {
        let jobs: Vec<(usize, Params)> = pts.iter().flat_map(|&p| idx.iter().map(move |&c| (c, p))).collect();
        let out = self.eng.eval(&jobs)?;
        let nf = idx.len();
        Ok(pts
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let l: f64 =
                    (0..nf).map(|i| loss_of(&z_vec(&out[k * nf + i].0, &self.rec[idx[i]], &self.sd[idx[i]]))).sum();
                (*p, l)
            })
            .collect())
    }
}
