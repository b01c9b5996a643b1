//! `prove`: synthetic recordings with one concealed effect (or none), diagnosed blind.
//!
//! Each case draws its hidden effect (cohesion f0 in [3, 10] N, rolling resistance μ_r in
//! [0.05, 0.3], or nothing) and generates one recording per normal stress with a different packing
//! perturbation seed and a different time step (safety factor `gen_dt_safety`) than the diagnosis
//! uses, then adds lab-like noise: Gaussian, sd 1 % of the causal 5-sample running mean of |x|,
//! per column, then quantisation to 0.01 mm and 0.3 kPa. The recordings go through the CSV reader
//! (as text) and are diagnosed without the answer.

use crate::candidate::Candidate;
use crate::diagnose::{
    diagnose, perturbed_spec, run_curve, CaseInput, DiagnoseConfig, DiagnoseError, Params, Rig, SimCurve,
};
use crate::recording::parse_recording;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use rayon::prelude::*;
use rodbox_scenarios::Control;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// What a prove case hides: nothing, or one candidate that has a proof range
/// ([`crate::candidate::CandidateDef::proof`]), drawn from that range. The hideable effects are
/// the table's rows with a range ([`Hidden::all`]), so a new candidate with a range can be hidden
/// without a list here. In JSON: `"none"` or the candidate's name (`"cohesion"`, …).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum Hidden {
    /// Nothing (null case).
    None,
    /// This candidate, its magnitude drawn from its proof range.
    Effect(Candidate),
}

impl Hidden {
    /// The name `missing_physics` should give.
    pub fn name(self) -> &'static str {
        self.candidate().map_or("none", Candidate::name)
    }

    /// The candidate that models this hidden effect (None for a null case).
    pub fn candidate(self) -> Option<Candidate> {
        match self {
            Hidden::None => None,
            Hidden::Effect(c) => Some(c),
        }
    }

    /// Every kind of case: the null case, then each candidate with a proof range in table order.
    pub fn all() -> Vec<Hidden> {
        std::iter::once(Hidden::None)
            .chain(crate::candidate::ALL.into_iter().filter(|c| c.def().proof.is_some()).map(Hidden::Effect))
            .collect()
    }

    /// Draws a magnitude in this effect's proof range ([`crate::candidate::CandidateDef::proof`],
    /// inside its candidate's plausible grid); None for a null case or a candidate without a range
    /// ([`prove`] refuses such a case).
    pub fn draw(self, rng: &mut Pcg64) -> Option<f64> {
        Some(self.candidate()?.def().proof?.draw(rng))
    }
}

impl From<Hidden> for String {
    fn from(h: Hidden) -> String {
        h.name().to_string()
    }
}

impl TryFrom<String> for Hidden {
    type Error = String;

    fn try_from(name: String) -> Result<Hidden, String> {
        Hidden::all().into_iter().find(|h| h.name() == name).ok_or_else(|| {
            let names: Vec<&str> = Hidden::all().into_iter().map(Hidden::name).collect();
            format!("{name:?} cannot be hidden by the proof (allowed: {})", names.join(", "))
        })
    }
}

/// Settings of `prove`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ProveConfig {
    /// The diagnosis settings (its scenario is also the generator's rig and base model).
    pub diagnose: DiagnoseConfig,
    /// Normal stresses (kPa).
    pub normal_stresses_kpa: Vec<f64>,
    /// Shear displacement of the recordings (mm).
    pub shear_mm: f64,
    /// Kinds of the cases, in order; magnitudes are drawn at random.
    pub cases: Vec<Hidden>,
    /// Seed of the draws and the noise.
    pub seed: u64,
    /// Packing-perturbation seed offset of the generator (differs from the diagnosis').
    pub gen_seed: u64,
    /// Time-step safety factor of the generator (the diagnosis uses the scenario's).
    pub gen_dt_safety: f64,
    /// Cases to diagnose, numbered from 1 (empty: all). The others are still generated, so the
    /// draws and the noise of the chosen ones are those of the whole proof (rerun one case of it).
    #[serde(default)]
    pub only_cases: Vec<usize>,
}

/// The full proof (`rodbox prove`, `just prove`), sized to run in 30–50 min on 2 shared cores
/// (measured: 2199 s wall, 2960 s CPU, 4472 simulations, release, docs/diagnosis.md): the
/// reduced rig of [`ProveConfig::quick`] (1 mm gap, short consolidation), 3 normal stresses
/// (27.24, 108.96, 217.93 kPa; 108.96 held out), 3 mm of shear, every candidate of
/// [`crate::Candidate::all`] on its plausible grid with μ factors {0.75, 0.95, 1.15} (μ profiled
/// by a parabola at each magnitude), golden section on μ (5 iterations), 2 refinements of the
/// magnitude, the joint Nelder–Mead refinement of the best 2 candidates, 2 interval refits, the
/// rate check on, and 10 cases: one or two of each hidden effect and three nulls (the tenth is a
/// second rolling-resistance case; every case draws in order, so a case added at the end leaves
/// the draws and noise of the earlier ones unchanged).
impl Default for ProveConfig {
    fn default() -> Self {
        let mut d = DiagnoseConfig::default();
        let s = &mut d.scenario;
        s.gap_m = 1e-3;
        s.consolidation.drag_duration_s = 0.06;
        s.consolidation.settle_duration_s = 0.03;
        s.consolidation.reference_duration_s = 0.008;
        d.golden_iters = 5;
        d.refine_iters = 2;
        Self {
            diagnose: d,
            normal_stresses_kpa: vec![27.24, 108.96, 217.93],
            shear_mm: 3.0,
            cases: vec![
                Hidden::Effect(Candidate::Cohesion),
                Hidden::None,
                Hidden::Effect(Candidate::RollingResistance),
                Hidden::Effect(Candidate::EndFriction),
                Hidden::Effect(Candidate::HertzContact),
                Hidden::None,
                Hidden::Effect(Candidate::SizeDispersion),
                Hidden::Effect(Candidate::EndFriction),
                Hidden::None,
                Hidden::Effect(Candidate::RollingResistance),
            ],
            seed: 7,
            gen_seed: 1000,
            gen_dt_safety: 0.4,
            only_cases: Vec::new(),
        }
    }
}

/// One case of the proof.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProveCase {
    /// Case number in the proof (from 1).
    #[serde(default)]
    pub case: usize,
    /// Hidden effect.
    pub truth: String,
    /// Its magnitude (None for a null case).
    pub true_value: Option<f64>,
    /// What the diagnosis named.
    pub named: String,
    /// The magnitude it recovered (when it named an effect).
    pub recovered: Option<f64>,
    /// Its interval.
    pub interval: Option<[f64; 2]>,
    /// Whether the true magnitude lies in the interval (when both exist and the effect is right).
    pub within_interval: Option<bool>,
    /// Held-out loss before / after.
    pub heldout: [f64; 2],
    /// Candidates the diagnosis reported as indistinguishable from its best one.
    #[serde(default)]
    pub indistinguishable_from: Vec<String>,
    /// The verdict as a set: the named effect and those equally consistent with the data
    /// ([`crate::Diagnosis::also_consistent_with`]).
    #[serde(default)]
    pub consistent_set: Vec<String>,
}

impl ProveCase {
    /// The row of case `k` (from 0) whose concealed effect is `truth_name` (magnitude `truth`),
    /// scored from its diagnosis: the named effect, the accepted candidate's magnitude and
    /// interval, and whether the interval holds the truth when the right effect was named.
    pub fn scored(k: usize, truth_name: &str, truth: Option<f64>, d: &crate::diagnose::Diagnosis) -> ProveCase {
        let heldout = [d.errors.heldout_before, d.errors.heldout_after];
        Self::from_verdict(k, truth_name, truth, &d.missing_physics, &d.candidates, heldout, &d.also_consistent_with)
    }

    /// The row of case `k` (from 0) from the parts of any diagnosis's verdict: what it named, its
    /// candidates (the accepted one gives the magnitude and interval; the best one its
    /// indistinguishable rivals), the held-out loss before and after, and the equally consistent.
    pub fn from_verdict(
        k: usize,
        truth_name: &str,
        truth: Option<f64>,
        named: &str,
        candidates: &[crate::accept::CandidateResult],
        heldout: [f64; 2],
        also: &[crate::accept::AlsoConsistent],
    ) -> ProveCase {
        let acc = candidates.iter().find(|c| c.accepted);
        let within = match (truth, acc) {
            (Some(t), Some(c)) if c.name == truth_name => Some(t >= c.interval[0] && t <= c.interval[1]),
            _ => None,
        };
        ProveCase {
            case: k + 1,
            truth: truth_name.into(),
            true_value: truth,
            named: named.to_string(),
            recovered: acc.map(|c| c.value),
            interval: acc.map(|c| c.interval),
            within_interval: within,
            heldout,
            indistinguishable_from: candidates
                .first()
                .map(|c| c.indistinguishable_from.iter().map(|o| o.name.clone()).collect())
                .unwrap_or_default(),
            consistent_set: std::iter::once(named.to_string()).chain(also.iter().map(|a| a.name.clone())).collect(),
        }
    }
}

/// The proof's report, with the diagnoses `D` of its cases (a direct shear [`crate::Diagnosis`]
/// by default, a [`crate::WallDiagnosis`] for the wall proof).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ProveReport<D = crate::Diagnosis> {
    /// The cases.
    pub cases: Vec<ProveCase>,
    /// Labels of the confusion matrix (rows: truth, columns: named).
    pub labels: Vec<String>,
    /// Confusion matrix counts.
    pub confusion: Vec<Vec<usize>>,
    /// Fraction of cases named right (`named` is the truth).
    pub accuracy: f64,
    /// Fraction of cases whose verdict set (`consistent_set`) contains the truth, and the mean size
    /// of those sets: a set of two that contains the truth is an honest "one of these", not a hit.
    #[serde(default)]
    pub set_accuracy: [f64; 2],
    /// Wall time (s).
    pub wall_s: f64,
    /// The diagnoses, in case order (not serialised; for reports).
    #[serde(skip)]
    pub diagnoses: Vec<D>,
}

/// Adds the recording noise of the issue (and of the LAMMPS example) to one column.
pub fn add_noise(x: &[f64], quantum: f64, rng: &mut Pcg64) -> Vec<f64> {
    let mut out = Vec::with_capacity(x.len());
    for i in 0..x.len() {
        let a = i.saturating_sub(4);
        let amp = x[a..=i].iter().map(|v| v.abs()).sum::<f64>() / (i + 1 - a) as f64;
        // Box-Muller.
        let (u1, u2): (f64, f64) = (rng.gen::<f64>().max(1e-300), rng.gen());
        let g = (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos();
        let v = x[i] + 0.01 * amp * g;
        out.push((v / quantum).round() * quantum);
    }
    out
}

fn to_csv(c: &SimCurve) -> String {
    let mut s = String::from("shear_displacement_mm,shear_stress_kPa,vertical_displacement_mm\n");
    for i in 0..c.u_mm.len() {
        s.push_str(&format!("{:.2},{:.1},{:.2}\n", c.u_mm[i], c.tau_kpa[i], c.v_mm[i]));
    }
    s
}

impl ProveConfig {
    /// The reduced proof run in CI and by `rodbox prove --quick`: a rig with a 1 mm gap (no
    /// wedging, so the particles set the peaks), short consolidation, 2 normal stresses, 2 mm of
    /// shear, 3 cases (cohesion, rolling resistance, none), a coarse search and no rate check.
    pub fn quick() -> Self {
        let mut cfg = ProveConfig::default();
        cfg.diagnose.candidates = vec![crate::Candidate::Cohesion, crate::Candidate::RollingResistance];
        cfg.diagnose.golden_iters = 4;
        cfg.diagnose.mu_factors = vec![0.8, 1.25];
        cfg.diagnose.refine_iters = 0;
        cfg.diagnose.refine2d_top = 1;
        cfg.diagnose.refine2d_evals = 8;
        cfg.diagnose.stiffness_evals = 6;
        cfg.diagnose.mu_extend = 0;
        cfg.diagnose.rate_check = false;
        cfg.normal_stresses_kpa = vec![27.24, 108.96];
        cfg.shear_mm = 2.0;
        cfg.cases =
            vec![Hidden::Effect(Candidate::Cohesion), Hidden::Effect(Candidate::RollingResistance), Hidden::None];
        cfg
    }
}

/// Runs the proof.
pub fn prove(cfg: &ProveConfig, ctl: &Control) -> Result<ProveReport, DiagnoseError> {
    let t0 = Instant::now();
    check_only_cases(&cfg.only_cases, cfg.cases.len())?;
    if let Some(c) = cfg.cases.iter().filter_map(|h| h.candidate()).find(|c| c.def().proof.is_none()) {
        return Err(DiagnoseError::Input(format!("cases: {} has no proof range and cannot be hidden", c.name())));
    }
    let mut rng = Pcg64::seed_from_u64(cfg.seed);
    let scen = &cfg.diagnose.scenario;
    let (disks, width, split) = scen.geometry()?;
    let rig = Rig { width, split, shear_mm: cfg.shear_mm };
    let mu = scen.model.material.contact.mu();
    let mut cases = Vec::new();
    let mut diagnoses = Vec::new();
    for (k, &hidden) in cfg.cases.iter().enumerate() {
        let mut p = Params::base(mu, scen.wall_friction);
        let truth = hidden.draw(&mut rng);
        if let (Some(c), Some(m)) = (hidden.candidate(), truth) {
            p = p.with(c, m);
        }
        let sub = Control { cancel: ctl.cancel.clone(), progress: None, observer: None };
        let curves: Vec<SimCurve> = cfg
            .normal_stresses_kpa
            .par_iter()
            .enumerate()
            .map(|(i, &sg)| {
                let spec = perturbed_spec(
                    scen,
                    &disks,
                    rig,
                    sg,
                    &p,
                    cfg.gen_seed + 17 * k as u64 + i as u64,
                    cfg.diagnose.jitter_d,
                    Some(cfg.gen_dt_safety),
                );
                run_curve(&spec, &sub)
            })
            .collect::<Result<_, _>>()?;
        let mut inputs = Vec::new();
        for (c, &sg) in curves.iter().zip(&cfg.normal_stresses_kpa) {
            let noisy = SimCurve {
                u_mm: add_noise(&c.u_mm, 0.01, &mut rng),
                tau_kpa: add_noise(&c.tau_kpa, 0.3, &mut rng),
                v_mm: add_noise(&c.v_mm, 0.01, &mut rng),
                failed: false,
            };
            let mut noisy = noisy;
            noisy.u_mm[0] = 0.0;
            noisy.v_mm[0] = 0.0;
            let name = format!("sigma_{:.0}.csv", sg * 1e3);
            let rec =
                parse_recording(&to_csv(&noisy), &name, None, &[]).map_err(|e| DiagnoseError::Input(e.to_string()))?;
            inputs.push(CaseInput { recording: rec, packing: None });
        }
        if !cfg.only_cases.is_empty() && !cfg.only_cases.contains(&(k + 1)) {
            continue;
        }
        ctl.report(k as f64 / cfg.cases.len() as f64, &format!("prove case {}", k + 1));
        let d = diagnose(&cfg.diagnose, &inputs, &sub)?;
        cases.push(ProveCase::scored(k, hidden.name(), truth, &d));
        diagnoses.push(d);
    }
    ctl.report(1.0, "done");
    Ok(ProveReport::tally(direct_shear_labels(), cases, diagnoses, t0.elapsed().as_secs_f64()))
}

/// Refuses an `only_cases` entry that is not a case number of a proof of `n` cases (1..=n).
pub(crate) fn check_only_cases(only: &[usize], n: usize) -> Result<(), DiagnoseError> {
    match only.iter().find(|&&c| c == 0 || c > n) {
        Some(bad) => Err(DiagnoseError::Input(format!("only_cases: case {bad} does not exist (allowed 1..={n})"))),
        None => Ok(()),
    }
}

/// The confusion matrix's labels of a direct shear proof: none, every candidate, rate.
pub(crate) fn direct_shear_labels() -> Vec<String> {
    let mut labels = vec!["none".to_string()];
    labels.extend(crate::Candidate::all().into_iter().map(|c| c.name().to_string()));
    labels.push("rate".into());
    labels
}

impl<D> ProveReport<D> {
    /// The report of scored `cases` (with their `diagnoses`, in the same order): the confusion
    /// matrix over `labels` (a truth or verdict not among them is added), the fraction named
    /// right, and the verdict sets' hit rate and mean size.
    pub fn tally(mut labels: Vec<String>, cases: Vec<ProveCase>, diagnoses: Vec<D>, wall_s: f64) -> Self {
        for c in &cases {
            for l in [&c.truth, &c.named] {
                if !labels.contains(l) {
                    labels.push(l.clone());
                }
            }
        }
        let at = |l: &String| labels.iter().position(|x| x == l).unwrap_or(0);
        let mut confusion = vec![vec![0; labels.len()]; labels.len()];
        for c in &cases {
            confusion[at(&c.truth)][at(&c.named)] += 1;
        }
        let n = cases.len().max(1) as f64;
        let right = cases.iter().filter(|c| c.truth == c.named).count() as f64;
        let in_set = cases.iter().filter(|c| c.consistent_set.contains(&c.truth)).count() as f64;
        let set_size = cases.iter().map(|c| c.consistent_set.len()).sum::<usize>() as f64 / n;
        ProveReport {
            set_accuracy: [in_set / n, set_size],
            accuracy: right / n,
            cases,
            labels,
            confusion,
            wall_s,
            diagnoses,
        }
    }

    /// Markdown: confusion matrix and recovered-vs-true table.
    pub fn to_markdown(&self) -> String {
        let mut s = format!("# rodbox prove\n\n{} cases, accuracy {:.0} % (named effect right), {:.0} s; the truth is in the verdict set (named + equally consistent) in {:.0} % of the cases, mean set size {:.2}.\n\n## Confusion matrix (rows: truth, columns: named)\n\n| truth \\ named | {} |\n|---|{}\n", self.cases.len(), 100.0 * self.accuracy, self.wall_s, 100.0 * self.set_accuracy[0], self.set_accuracy[1], self.labels.join(" | "), "---|".repeat(self.labels.len()));
        for (l, row) in self.labels.iter().zip(&self.confusion) {
            let cells: Vec<String> = row.iter().map(|c| c.to_string()).collect();
            s.push_str(&format!("| {l} | {} |\n", cells.join(" | ")));
        }
        s.push_str("\n## Recovered vs true\n\n| truth | true value | named | recovered | interval | within | held-out loss before → after | best candidate indistinguishable from | equally consistent (verdict set) |\n|---|---|---|---|---|---|---|---|---|\n");
        let f = |v: Option<f64>| v.map(|x| format!("{x:.3}")).unwrap_or_else(|| "—".into());
        for c in &self.cases {
            s.push_str(&format!(
                "| {} | {} | {} | {} | {} | {} | {:.1} → {:.1} | {} | {} |\n",
                c.truth,
                f(c.true_value),
                c.named,
                f(c.recovered),
                c.interval.map(|i| format!("[{:.3}, {:.3}]", i[0], i[1])).unwrap_or_else(|| "—".into()),
                c.within_interval.map(|w| w.to_string()).unwrap_or_else(|| "—".into()),
                c.heldout[0],
                c.heldout[1],
                if c.indistinguishable_from.is_empty() {
                    "—".to_string()
                } else {
                    c.indistinguishable_from.join(", ")
                },
                if c.consistent_set.len() > 1 { c.consistent_set[1..].join(", ") } else { "—".to_string() }
            ));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_cases_outside_the_proof_are_refused_by_number() {
        assert!(check_only_cases(&[], 3).is_ok() && check_only_cases(&[1, 3], 3).is_ok());
        for bad in [0, 4] {
            let e = check_only_cases(&[2, bad], 3).unwrap_err().to_string();
            assert!(e.contains(&format!("case {bad} does not exist (allowed 1..=3)")), "{e}");
        }
        let prove_err = prove(&ProveConfig { only_cases: vec![11], ..ProveConfig::quick() }, &Control::default());
        assert!(prove_err.unwrap_err().to_string().contains("case 11"));
    }

    #[test]
    fn every_candidate_with_a_proof_range_can_be_hidden() {
        let all = Hidden::all();
        for c in crate::candidate::ALL {
            assert_eq!(all.contains(&Hidden::Effect(c)), c.def().proof.is_some(), "{}", c.name());
        }
        for h in all {
            let mut rng = Pcg64::seed_from_u64(1);
            assert_eq!(h.draw(&mut rng).is_some(), h != Hidden::None);
            // the JSON of a case is its name, as when Hidden was a list of unit variants
            let js = serde_json::to_string(&h).unwrap();
            assert_eq!(js, format!("{:?}", h.name()));
            assert_eq!(serde_json::from_str::<Hidden>(&js).unwrap(), h);
        }
        assert!(serde_json::from_str::<Hidden>("\"wall_friction\"").is_err());
    }
}
