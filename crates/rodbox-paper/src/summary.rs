//! From results to `paper.json`: the direct shear table beside the paper's eq. (4) and LAMMPS,
//! the element test, the studies' mean rows, the protocol sensitivity, and the five conclusions.
//! Every verdict is computed here from the numbers it prints, never written by hand.

use crate::plan::{PaperPlan, Real, Role, ShearCase, PAPER_PHI_DEG};
use rodbox_scenarios::biaxial::BiaxialResult;
use rodbox_scenarios::direct_shear::DirectShearResult;
use rodbox_scenarios::wall::WallTestResult;
use rodbox_study::{Conclusion, Row, RunSpec, StudyOutput, StudySpec};
use serde::{Deserialize, Serialize};

/// A study's runs and results, as the binary read them from its folder.
#[derive(Debug, Clone)]
pub struct StudyData {
    /// What the study stands for.
    pub role: Role,
    /// The study.
    pub spec: StudySpec,
    /// Its planned runs.
    pub runs: Vec<RunSpec>,
    /// The finished runs' results (`None`: not finished).
    pub results: Vec<Option<WallTestResult>>,
    /// Its aggregate (study.json).
    pub output: StudyOutput,
}

/// A direct shear rig's result and, for the LAMMPS rig, LAMMPS's peaks.
#[derive(Debug, Clone)]
pub struct ShearData {
    /// The rig.
    pub case: ShearCase,
    /// rodbox's result (`None`: not run).
    pub result: Option<DirectShearResult>,
    /// LAMMPS's peak shear stress (kPa) at each normal stress (kPa), when `lmp` ran.
    pub lammps_peaks: Option<Vec<(Real, Real)>>,
}

/// Everything the paper's tables are made from.
#[derive(Debug, Clone)]
pub struct PaperData {
    /// The plan that was run.
    pub plan: PaperPlan,
    /// The studies, in plan order.
    pub studies: Vec<StudyData>,
    /// The direct shear rigs, in plan order.
    pub shear: Vec<ShearData>,
    /// The element test.
    pub biaxial: Option<BiaxialResult>,
    /// The rods at rest and at each branch's peak of the wedge run.
    pub wedges: Vec<crate::wedge::WedgeInput>,
}

impl PaperData {
    /// The data of a role's study.
    pub fn study(&self, role: Role) -> Option<&StudyData> {
        self.studies.iter().find(|s| s.role == role)
    }
}

/// How a claim of the paper fares.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The data show the claim (every part significant with the paper's sign).
    Reproduced,
    /// The data contradict it (a part significant with the opposite sign, or outside the bound).
    NotReproduced,
    /// The intervals cannot tell.
    Inconclusive,
    /// Its runs are missing.
    NotRun,
}

impl Verdict {
    /// The word in the tables.
    pub fn word(self) -> &'static str {
        match self {
            Verdict::Reproduced => "reproduced",
            Verdict::NotReproduced => "not reproduced",
            Verdict::Inconclusive => "inconclusive",
            Verdict::NotRun => "not run",
        }
    }

    /// The study crate's `yes` / `no` / `inconclusive`.
    pub(crate) fn from_study_word(reproduced: &str) -> Verdict {
        match reproduced {
            "yes" => Verdict::Reproduced,
            "no" => Verdict::NotReproduced,
            _ => Verdict::Inconclusive,
        }
    }

    /// All parts: not reproduced if any part is, reproduced if every part is, else inconclusive.
    pub(crate) fn all(parts: &[Verdict]) -> Verdict {
        if parts.is_empty() || parts.contains(&Verdict::NotRun) {
            Verdict::NotRun
        } else if parts.contains(&Verdict::NotReproduced) {
            Verdict::NotReproduced
        } else if parts.iter().all(|v| *v == Verdict::Reproduced) {
            Verdict::Reproduced
        } else {
            Verdict::Inconclusive
        }
    }
}

/// One direct shear peak.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShearPeak {
    /// Normal stress (kPa).
    pub normal_stress_kpa: Real,
    /// rodbox's peak shear stress (kPa).
    pub peak_kpa: Real,
    /// Shear displacement at the peak (mm).
    pub peak_displacement_mm: Real,
    /// LAMMPS's peak (kPa), same rig.
    pub lammps_peak_kpa: Option<Real>,
    /// (rodbox − LAMMPS) / LAMMPS (%).
    pub lammps_difference_pct: Option<Real>,
}

/// One direct shear rig's row.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShearRow {
    /// Folder name.
    pub name: String,
    /// The rig.
    pub label: String,
    /// Peaks at each normal stress.
    pub peaks: Vec<ShearPeak>,
    /// Mohr–Coulomb through the origin, φ (deg).
    pub phi_origin_deg: Option<Real>,
    /// Free fit, φ (deg).
    pub phi_free_deg: Option<Real>,
    /// Free fit, c (kPa).
    pub c_free_kpa: Option<Real>,
    /// Largest inertial number of the shearing.
    pub max_inertial_number: Option<Real>,
}

/// The direct shear against eq. (4) of the paper (φ = 45.9°, c ≈ 0).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShearVerdict {
    /// Reproduced when the paper rig's free fit is within 2° of 45.9° with c below 5 kPa.
    pub verdict: Verdict,
    /// The numbers and what the rig variants show.
    pub evidence: String,
    /// Largest |rodbox − LAMMPS| / LAMMPS over the LAMMPS rig's peaks (%), when LAMMPS ran.
    pub lammps_max_difference_pct: Option<Real>,
}

/// The element test of the random Table 1 assembly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ElementTest {
    /// Rods.
    pub particles: usize,
    /// Mobilised friction angle at the peak (deg).
    pub phi_peak_deg: Real,
    /// At the end (deg).
    pub phi_residual_deg: Real,
    /// Coulomb K_a at φ_peak (smooth wall).
    pub coulomb_ka_at_phi_peak: Option<Real>,
    /// Coulomb K_p at φ_peak (smooth wall).
    pub coulomb_kp_at_phi_peak: Option<Real>,
}

/// A protocol variant against the base protocol, same packing and seed, same travel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensitivityRow {
    /// `paper speed` or `PFC damping`.
    pub protocol: String,
    /// `ordered` / `random`.
    pub packing: String,
    /// Seed.
    pub seed: u64,
    /// Wall speeds (mm/s, active / passive) of the base run and of the variant.
    pub speeds_mm_per_s: [[Real; 2]; 2],
    /// Local damping while the wall moves, base and variant.
    pub loading_local_damping: [Real; 2],
    /// Mean K over the active window, base and variant.
    pub ka: [Option<Real>; 2],
    /// Mean K over the passive window, base and variant.
    pub kp: [Option<Real>; 2],
    /// The windows of |dH/H| the means are taken over (active, passive).
    pub windows: [[Real; 2]; 2],
    /// Relative change of the active mean, variant against base (%).
    pub ka_change_pct: Option<Real>,
    /// Relative change of the passive mean (%).
    pub kp_change_pct: Option<Real>,
    /// Largest inertial number of the variant.
    pub max_inertial_number: Real,
}

/// One of the paper's five conclusions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PaperConclusion {
    /// 1 to 5.
    pub number: u8,
    /// The paper's claim.
    pub claim: String,
    /// rodbox's verdict.
    pub verdict: Verdict,
    /// The numbers (slopes with 95 % intervals, differences).
    pub effect: String,
    /// Why, where not reproduced (empty otherwise).
    pub reason: String,
}

/// A study's part of the paper.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudySummary {
    /// What it stands for.
    pub role: Role,
    /// Its folder.
    pub name: String,
    /// Runs planned and finished.
    pub planned: usize,
    /// Runs finished.
    pub finished: usize,
    /// Its mean rows.
    pub means: Vec<Row>,
    /// Its own conclusions.
    pub conclusions: Vec<Conclusion>,
}

/// `paper.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Paper {
    /// The reduced version.
    pub quick: bool,
    /// True when every run of the plan finished.
    pub complete: bool,
    /// Fig. 3: the direct shear rigs.
    pub shear: Vec<ShearRow>,
    /// Fig. 3 against eq. (4).
    pub shear_verdict: ShearVerdict,
    /// The element test.
    pub element_test: Option<ElementTest>,
    /// Figs. 5 to 8 and the protocol variants.
    pub studies: Vec<StudySummary>,
    /// Protocol sensitivity.
    pub sensitivity: Vec<SensitivityRow>,
    /// The five conclusions.
    pub conclusions: Vec<PaperConclusion>,
    /// Beyond the paper: the failure surfaces at the active and passive peaks.
    pub wedges: Vec<crate::wedge::Wedge>,
}

pub(crate) fn shear_row(d: &ShearData) -> Option<ShearRow> {
    let r = d.result.as_ref()?;
    let peaks = r
        .tests
        .iter()
        .map(|t| {
            let lammps = d.lammps_peaks.as_ref().and_then(|p| {
                p.iter().find(|(s, _)| (s - t.normal_stress_kpa).abs() < 1e-6 * s.abs().max(1.0)).map(|p| p.1)
            });
            ShearPeak {
                normal_stress_kpa: t.normal_stress_kpa,
                peak_kpa: t.peak_stress_kpa,
                peak_displacement_mm: t.peak_displacement_mm,
                lammps_peak_kpa: lammps,
                lammps_difference_pct: lammps.map(|l| 100.0 * (t.peak_stress_kpa - l) / l),
            }
        })
        .collect();
    Some(ShearRow {
        name: d.case.name.clone(),
        label: d.case.label.clone(),
        peaks,
        phi_origin_deg: r.phi_origin_deg,
        phi_free_deg: r.mohr_coulomb.as_ref().map(|m| m.phi_deg),
        c_free_kpa: r.mohr_coulomb.as_ref().map(|m| m.c_kpa),
        max_inertial_number: r.tests.iter().map(|t| t.quasi_static.inertial_number).reduce(Real::max),
    })
}

fn fmt_fit(r: &ShearRow) -> String {
    match (r.phi_free_deg, r.c_free_kpa) {
        (Some(p), Some(c)) => format!("φ {p:.1}°, c {c:.1} kPa"),
        _ => "no fit".into(),
    }
}

pub(crate) fn shear_verdict(rows: &[ShearRow]) -> ShearVerdict {
    let lammps_max = rows
        .iter()
        .flat_map(|r| r.peaks.iter().filter_map(|p| p.lammps_difference_pct))
        .map(Real::abs)
        .reduce(Real::max);
    let Some(paper) = rows.iter().find(|r| r.name == "paper-rig") else {
        return ShearVerdict {
            verdict: Verdict::NotRun,
            evidence: "the paper rig did not run".into(),
            lammps_max_difference_pct: lammps_max,
        };
    };
    let verdict = match (paper.phi_free_deg, paper.c_free_kpa) {
        (Some(p), Some(c)) if (p - PAPER_PHI_DEG).abs() <= 2.0 && c.abs() <= 5.0 => Verdict::Reproduced,
        (Some(_), Some(_)) => Verdict::NotReproduced,
        _ => Verdict::Inconclusive,
    };
    let variants: Vec<String> =
        rows.iter().filter(|r| r.name != "paper-rig").map(|r| format!("{}: {}", r.label, fmt_fit(r))).collect();
    ShearVerdict {
        verdict,
        evidence: format!("paper rig: {} (paper: φ {PAPER_PHI_DEG}°, c ≈ 0); {}", fmt_fit(paper), variants.join("; ")),
        lammps_max_difference_pct: lammps_max,
    }
}

pub(crate) fn element_test(b: &BiaxialResult) -> ElementTest {
    ElementTest {
        particles: b.particles,
        phi_peak_deg: b.phi_peak_deg,
        phi_residual_deg: b.phi_residual_deg,
        coulomb_ka_at_phi_peak: rodbox_theory::coulomb_ka(b.phi_peak_deg, 0.0).ok(),
        coulomb_kp_at_phi_peak: rodbox_theory::coulomb_kp(b.phi_peak_deg, 0.0).ok(),
    }
}

/// The mean of K_h over |dH/H| in `[lo, hi]` of a branch: a mobilised value that does not depend
/// on how densely the branch was sampled (unlike a maximum).
pub fn window_mean(r: &WallTestResult, direction: &str, [lo, hi]: [Real; 2]) -> Option<Real> {
    let b = r.branches.iter().find(|b| b.direction == direction)?;
    let x = b.curve.column("displacement_ratio")?;
    let k = b.curve.column("k_h")?;
    let v: Vec<Real> = x.iter().zip(&k).filter(|(x, _)| (lo..=hi).contains(&x.abs())).map(|(_, k)| *k).collect();
    (!v.is_empty()).then(|| v.iter().sum::<Real>() / v.len() as Real)
}

fn change_pct(base: Option<Real>, v: Option<Real>) -> Option<Real> {
    match (base, v) {
        (Some(b), Some(v)) if b != 0.0 => Some(100.0 * (v - b) / b),
        _ => None,
    }
}

pub(crate) fn sensitivity_rows(variant: &StudyData, base: &StudyData) -> Vec<SensitivityRow> {
    let protocol = if variant.role == Role::PaperSpeed { "paper speed" } else { "PFC damping" };
    let mut out = Vec::new();
    for (run, res) in variant.runs.iter().zip(&variant.results) {
        let Some(res) = res else { continue };
        let twin = base.runs.iter().zip(&base.results).find(|(b, _)| b.packing == run.packing && b.seed == run.seed);
        let Some((brun, Some(bres))) = twin else { continue };
        let (va, vp) = (run.spec.active_max_ratio, run.spec.passive_max_ratio);
        let windows = [[0.5 * va, va], [0.5 * vp, vp]];
        let ka = [window_mean(bres, "active", windows[0]), window_mean(res, "active", windows[0])];
        let kp = [window_mean(bres, "passive", windows[1]), window_mean(res, "passive", windows[1])];
        let speeds =
            |w: &rodbox_scenarios::wall::WallTestSpec| [w.active_speed_m_per_s * 1e3, w.passive_speed_m_per_s * 1e3];
        out.push(SensitivityRow {
            protocol: protocol.into(),
            packing: run.packing.clone(),
            seed: run.seed,
            speeds_mm_per_s: [speeds(&brun.spec), speeds(&run.spec)],
            loading_local_damping: [brun.spec.loading_local_damping, run.spec.loading_local_damping],
            ka,
            kp,
            windows,
            ka_change_pct: change_pct(ka[0], ka[1]),
            kp_change_pct: change_pct(kp[0], kp[1]),
            max_inertial_number: res.branches.iter().map(|b| b.quasi_static.inertial_number).fold(0.0, Real::max),
        });
    }
    out
}

pub(crate) fn summary(d: &StudyData) -> StudySummary {
    StudySummary {
        role: d.role,
        name: d.spec.name.clone(),
        planned: d.output.planned,
        finished: d.output.finished,
        means: d.output.rows.iter().filter(|r| r.kind == "mean").cloned().collect(),
        conclusions: d.output.conclusions.clone(),
    }
}
