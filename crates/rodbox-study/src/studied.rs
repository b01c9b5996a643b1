//! What a scenario must say to be studied: [`Studied`].
//!
//! A study is the same grid (values × ordered/random packing × seeds) whatever the experiment; what
//! differs per scenario is how a parameter value lands in its spec, which parameters make sense for
//! it, what its `--quick` version is, and how its finished runs are summarised. Those four answers
//! are the trait, so the planner and the runner are written once and a new studied scenario is one
//! `impl` here plus one arm in [`crate::AnyStudy`].
//!
//! The retaining wall keeps its own summary (the K_a/K_p table and the paper's conclusions, in the
//! layout every existing study folder already has); any other scenario is summarised from its
//! [`Outcome::numbers`] by [`crate::numbers`].

use crate::numbers::{self, ScenarioStudyOutput};
use crate::{Domain, Parameter, RunSpec, StudyOutput, StudySpec};
use rodbox_core::Real;
use rodbox_scenarios::biaxial::BiaxialSpec;
use rodbox_scenarios::wall::{BackfillPacking, WallMode, WallTestResult, WallTestSpec};
use rodbox_scenarios::{Outcome, ReportFile, Scenario};
use rodbox_sim::SimSpec;
use serde::Serialize;

/// What a study file's output says of itself, whatever the scenario.
pub trait StudyReport: Serialize {
    /// Runs planned.
    fn planned(&self) -> usize;
    /// Runs finished.
    fn finished(&self) -> usize;
    /// The verdicts computed from the data.
    fn conclusions(&self) -> &[crate::Conclusion];
}

/// A scenario a study can vary.
pub trait Studied: Scenario + Default + PartialEq + std::fmt::Debug {
    /// Its tag in a study file's `"scenario"` (the scenario file's tag).
    const SCENARIO: &'static str;
    /// The key of its spec in a line of `rodbox study plan`.
    const RUN_FIELD: &'static str;
    /// The parameters it can vary.
    const PARAMETERS: &'static [Parameter];
    /// The study's output (study.json).
    type Output: StudyReport;
    /// The base with `parameter` set to `value` (before the packing is chosen).
    fn vary(&self, parameter: Parameter, value: Real, domain: Domain) -> Self;
    /// Its initial packing (the random variants keep its porosity and dispersion).
    fn packing(&self) -> &BackfillPacking;
    /// The same spec with another initial packing.
    fn with_packing(&self, packing: BackfillPacking) -> Self;
    /// The `--quick` version of the base: small and short, for smoke runs and tests.
    fn quick(&self) -> Self;
    /// study.json from the finished runs (`results[k]` is run `k`'s, `None` when not finished).
    fn summarise(study: &StudySpec<Self>, runs: &[RunSpec<Self>], results: &[Option<Self::Outcome>]) -> Self::Output;
    /// study.md.
    fn markdown(output: &Self::Output) -> String;
    /// The figures, as named SVG texts.
    fn figures(
        study: &StudySpec<Self>,
        runs: &[RunSpec<Self>],
        results: &[Option<Self::Outcome>],
        output: &Self::Output,
    ) -> Vec<ReportFile>;
    /// The one-line summary of a run's result (`rodbox study run-one`).
    fn summary(result: &Self::Outcome) -> String {
        result.headline()
    }
    /// The progress line of one finished run.
    fn run_line(run: &RunSpec<Self>, result: &Self::Outcome, seconds: f64) -> String {
        format!(
            "  {} = {:<6} {:<7} seed {}: {}  ({seconds:.1} s)",
            run.parameter.label(),
            run.value,
            run.packing,
            run.seed,
            result.headline()
        )
    }
}

/// Sets `parameter` in a model: friction (μ = tan φ) and stiffness (Table 1's kn and ks scaled).
fn vary_contact(model: &mut SimSpec, parameter: Parameter, value: Real) {
    let c = &mut model.material.contact;
    match parameter {
        Parameter::FrictionDeg => c.set_kn_ks_mu(c.kn(), c.ks(), value.to_radians().tan()),
        Parameter::StiffnessFactor => {
            c.set_kn_ks_mu(rodbox_contact::TABLE1_KN * value, rodbox_contact::TABLE1_KS * value, c.mu())
        }
        Parameter::DiameterMm | Parameter::Packing => {}
    }
}

/// Sets the rod diameter (mm) of a box of `columns` × `layers` rods; [`Domain::Fixed`] keeps the
/// box and changes the rod counts.
fn vary_diameter(diameter: &mut Real, columns: &mut usize, layers: &mut usize, value: Real, domain: Domain) {
    let d = value * 1e-3;
    if domain == Domain::Fixed {
        let (w, h) = (*columns as Real * *diameter, *layers as Real * *diameter);
        *columns = ((w / d).round() as usize).max(2);
        *layers = ((h / d).round() as usize).max(2);
    }
    *diameter = d;
}

/// What a parameter changes in any backfill of `columns` × `layers` rods of diameter `diameter`:
/// its contact law, or its rod diameter (with the box or the rod count kept, by `domain`); the
/// time step is then rescaled per run from its own masses and stiffnesses.
fn vary_backfill(
    model: &mut SimSpec,
    (diameter, columns, layers): (&mut Real, &mut usize, &mut usize),
    parameter: Parameter,
    value: Real,
    domain: Domain,
) {
    vary_contact(model, parameter, value);
    if parameter == Parameter::DiameterMm {
        vary_diameter(diameter, columns, layers, value, domain);
    }
    model.dt = None;
}

impl StudyReport for StudyOutput {
    fn planned(&self) -> usize {
        self.planned
    }
    fn finished(&self) -> usize {
        self.finished
    }
    fn conclusions(&self) -> &[crate::Conclusion] {
        &self.conclusions
    }
}

impl Studied for WallTestSpec {
    const SCENARIO: &'static str = "retaining_wall";
    const RUN_FIELD: &'static str = "wall";
    const PARAMETERS: &'static [Parameter] =
        &[Parameter::FrictionDeg, Parameter::StiffnessFactor, Parameter::DiameterMm, Parameter::Packing];
    type Output = StudyOutput;

    fn vary(&self, parameter: Parameter, value: Real, domain: Domain) -> Self {
        let mut base = self.clone();
        base.mode = WallMode::Both;
        vary_backfill(
            &mut base.model,
            (&mut base.diameter, &mut base.columns, &mut base.layers),
            parameter,
            value,
            domain,
        );
        if parameter == Parameter::FrictionDeg {
            // as in the paper's Fig. 6, Coulomb is evaluated with the interior friction angle
            base.theory.phi_deg = value;
        }
        base
    }
    fn packing(&self) -> &BackfillPacking {
        &self.packing
    }
    fn with_packing(&self, packing: BackfillPacking) -> Self {
        WallTestSpec { packing, ..self.clone() }
    }
    fn quick(&self) -> Self {
        let mut s = self.clone();
        s.columns = 20;
        s.layers = 6;
        s.active_max_ratio = 0.01;
        s.passive_max_ratio = 0.03;
        s.settle_max_time_s = 0.15;
        s.samples = 40;
        s
    }
    fn summarise(study: &StudySpec<Self>, runs: &[RunSpec<Self>], results: &[Option<WallTestResult>]) -> StudyOutput {
        let rows = crate::aggregate(runs, results);
        let conclusions = crate::conclusions(study.parameter, &rows);
        StudyOutput {
            study: study.clone(),
            planned: runs.len(),
            finished: results.iter().filter(|r| r.is_some()).count(),
            rows,
            conclusions,
        }
    }
    fn markdown(output: &StudyOutput) -> String {
        crate::markdown::wall_markdown(output)
    }
    fn figures(
        study: &StudySpec<Self>,
        runs: &[RunSpec<Self>],
        results: &[Option<WallTestResult>],
        output: &StudyOutput,
    ) -> Vec<ReportFile> {
        let [ka, kp] = crate::plots::trend_charts(study, &output.rows);
        vec![
            ReportFile::new("ka.svg", ka.to_svg()),
            ReportFile::new("kp.svg", kp.to_svg()),
            ReportFile::new("curves.svg", crate::plots::curves_svg(study, runs, results)),
        ]
    }
    fn summary(r: &WallTestResult) -> String {
        format!("K0 {:.3}, K_a {:?}, K_p peak {:?}", r.k0, r.ka, r.kp_peak)
    }
    fn run_line(run: &RunSpec<Self>, r: &WallTestResult, seconds: f64) -> String {
        format!(
            "  {} = {:<6} {:<7} seed {}: K0 {:.3}  K_a {}  K_p peak {}  ({seconds:.1} s){}",
            run.parameter.label(),
            run.value,
            run.packing,
            run.seed,
            r.k0,
            r.ka.map_or("-".into(), |v| format!("{v:.3}")),
            r.kp_peak.map_or("-".into(), |v| format!("{v:.3}")),
            if r.branches.iter().any(|b| b.quasi_static.flagged) {
                "  [inertial number above 1e-3: flagged]"
            } else {
                ""
            }
        )
    }
}

impl Studied for BiaxialSpec {
    const SCENARIO: &'static str = "biaxial";
    const RUN_FIELD: &'static str = "biaxial";
    const PARAMETERS: &'static [Parameter] =
        &[Parameter::FrictionDeg, Parameter::StiffnessFactor, Parameter::DiameterMm, Parameter::Packing];
    type Output = ScenarioStudyOutput<BiaxialSpec>;

    fn vary(&self, parameter: Parameter, value: Real, domain: Domain) -> Self {
        let mut base = self.clone();
        vary_backfill(
            &mut base.model,
            (&mut base.diameter, &mut base.columns, &mut base.layers),
            parameter,
            value,
            domain,
        );
        base
    }
    fn packing(&self) -> &BackfillPacking {
        &self.packing
    }
    fn with_packing(&self, packing: BackfillPacking) -> Self {
        BiaxialSpec { packing, ..self.clone() }
    }
    /// 16 × 16 rods compressed twice as fast to 4 % axial strain (the peak of the dense random
    /// packing comes before 3.5 %; the inertial number stays below 1e-3).
    fn quick(&self) -> Self {
        let mut s = self.clone();
        s.columns = 16;
        s.layers = 16;
        s.axial_strain_rate *= 2.0;
        s.axial_speed_m_per_s = s.axial_speed_m_per_s.map(|v| 2.0 * v);
        s.max_axial_strain = 0.04;
        s.consolidation_max_time_s = 0.3;
        s.samples = 50;
        s
    }
    fn summarise(study: &StudySpec<Self>, runs: &[RunSpec<Self>], results: &[Option<Self::Outcome>]) -> Self::Output {
        numbers::summarise(study, runs, results)
    }
    fn markdown(output: &Self::Output) -> String {
        numbers::markdown(output)
    }
    fn figures(
        study: &StudySpec<Self>,
        _runs: &[RunSpec<Self>],
        _results: &[Option<Self::Outcome>],
        output: &Self::Output,
    ) -> Vec<ReportFile> {
        vec![ReportFile::new("trends.svg", numbers::trends_svg(study, &output.rows))]
    }
}
