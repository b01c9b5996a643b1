//! Markdown, JSON and SVG output of a [`Diagnosis`].

use crate::diagnose::{Diagnosis, RegionResidual};
use rodbox_plot::{Chart, Series};
use rodbox_scenarios::ReportFile;
use std::fmt::Write as _;

fn table(out: &mut String, rows: &[RegionResidual]) {
    out.push_str("| curve | σ_n (kPa) | set | region | recording | simulation | difference | sd | z |\n");
    out.push_str("|---|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        let _ = writeln!(
            out,
            "| {} | {:.2} | {} | {} ({}) | {:.3} | {:.3} | {:+.3} | {:.3} | {:+.2} |",
            r.curve,
            r.normal_stress_kpa,
            if r.fitted { "fit" } else { "held out" },
            r.region,
            r.unit,
            r.recording,
            r.simulation,
            r.difference,
            r.sd,
            r.z
        );
    }
}

impl Diagnosis {
    /// A human-readable report: the verdict, the calibration, the final parameters and errors,
    /// the mismatches, the candidates, the rate check and rig, and the residual tables.
    pub fn to_markdown(&self) -> String {
        let mut s = String::from("# rodbox diagnosis\n\n");
        self.md_verdict(&mut s);
        self.md_calibration(&mut s);
        self.md_final(&mut s);
        self.md_mismatch(&mut s);
        self.md_candidates(&mut s);
        self.md_rate_and_rig(&mut s);
        self.md_residuals(&mut s);
        s
    }

    /// The verdict, the equally consistent candidates and the run.
    fn md_verdict(&self, s: &mut String) {
        let _ = writeln!(s, "**missing physics: `{}`**\n", self.missing_physics);
        for a in &self.also_consistent_with {
            let _ = writeln!(
                s,
                "**Equally consistent: `{}`** ({:.4} {}; held-out gain {:.1} ± {:.1}): the data cannot tell it from `{}`, \
                 which is named only for its lower fitted loss. To separate them: {}.\n",
                a.name,
                a.value,
                a.unit,
                a.heldout_improvement[0],
                a.heldout_improvement[1],
                self.missing_physics,
                a.separating_test
            );
        }
        let _ = writeln!(
            s,
            "Recordings: {} (held out: {}). {} simulations, {:.0} s.\n",
            self.recordings.join(", "),
            self.heldout.join(", "),
            self.simulations,
            self.wall_s
        );
    }

    /// The base calibration and how far it moved the scenario's parameters.
    fn md_calibration(&self, s: &mut String) {
        if self.base_fitted.len() > 1 {
            let parts: Vec<String> = self
                .base_fitted
                .iter()
                .map(|p| {
                    if p.unit == "-" {
                        format!("{} = {:.4} [{:.4}, {:.4}]", p.name, p.value, p.interval[0], p.interval[1])
                    } else {
                        format!(
                            "{} = {:.4e} {} [{:.4e}, {:.4e}]",
                            p.name, p.value, p.unit, p.interval[0], p.interval[1]
                        )
                    }
                })
                .collect();
            let _ = writeln!(
                s,
                "Base calibration (golden section on μ, then Nelder–Mead on μ and a common kn/ks scale; ranges: the \
                 evaluated points within the profile threshold): {}.\n",
                parts.join(", ")
            );
        } else {
            let _ = writeln!(
                s,
                "Base calibration: μ = {:.4} [{:.4}, {:.4}] (golden section; the range of the evaluated μ within the \
                 profile threshold).\n",
                self.base_mu.value, self.base_mu.interval[0], self.base_mu.interval[1]
            );
        }
        if !self.base_shift.is_empty() {
            s.push_str(
                "How far the base calibration moved the scenario's parameters:\n\n| parameter | scenario | calibrated | \
                 shift | relative | interval | scenario's value inside |\n|---|---|---|---|---|---|---|\n",
            );
            for p in &self.base_shift {
                let g = |v: f64| if p.unit == "-" { format!("{v:.4}") } else { format!("{v:.4e}") };
                let _ = writeln!(
                    s,
                    "| {} ({}) | {} | {} | {} | {:+.1} % | [{}, {}] | {} |",
                    p.name,
                    p.unit,
                    g(p.scenario),
                    g(p.calibrated),
                    g(p.shift),
                    100.0 * p.relative,
                    g(p.interval[0]),
                    g(p.interval[1]),
                    if p.scenario_within { "yes" } else { "no" }
                );
            }
            s.push('\n');
        }
    }

    /// The final parameters and the errors before and after.
    fn md_final(&self, s: &mut String) {
        s.push_str("## Final parameters\n\n| parameter | value | interval | unit |\n|---|---|---|---|\n");
        for p in &self.fitted {
            let iv = if p.interval.iter().all(|v| v.is_finite()) {
                format!("[{:.4}, {:.4}]", p.interval[0], p.interval[1])
            } else {
                "not profiled".into()
            };
            let _ = writeln!(s, "| {} | {:.4} | {iv} | {} |", p.name, p.value, p.unit);
        }
        let e = &self.errors;
        let _ = writeln!(
            s,
            "\n## Errors (sum of squared standardised residuals)\n\n| set | n | before | after |\n|---|---|---|---|\n| fitted | {} | {:.1} | {:.1} |\n| held out | {} | {:.1} | {:.1} |\n",
            e.n_fitted, e.fitted_before, e.fitted_after, e.n_heldout, e.heldout_before, e.heldout_after
        );
    }

    /// Where the base model misses.
    fn md_mismatch(&self, s: &mut String) {
        s.push_str("## Where the base model misses (|z| > 2)\n\n");
        if self.mismatch.is_empty() {
            s.push_str("Nowhere.\n\n");
        }
        for m in &self.mismatch {
            let parts: Vec<String> = m
                .by_normal_stress
                .iter()
                .map(|(sg, d, z)| format!("{sg:.1} kPa: {d:+.3} {} (z {z:+.1})", m.unit))
                .collect();
            let _ = writeln!(s, "* **{}**, {}: {}", m.region, m.trend, parts.join("; "));
        }
    }

    /// The candidates' table and the pairs the data cannot tell apart.
    fn md_candidates(&self, s: &mut String) {
        s.push_str("\n## Candidates (ranked by fitted-set loss)\n\n| candidate | value | interval | μ | kn/ks scale | fitted loss | held-out loss | held-out gain ± se | BIC base → cand | accepted |\n|---|---|---|---|---|---|---|---|---|---|\n");
        for c in &self.candidates {
            let _ = writeln!(s, "{}", c.markdown_row(true));
        }
        for nm in &self.not_modelled {
            let _ = writeln!(s, "| {} | — | — | — | — | — | — | — | — | {} |", nm.name, nm.reason);
        }
        for c in &self.candidates {
            for o in &c.indistinguishable_from {
                let _ = writeln!(
                    s,
                    "\n**{}** and **{}** cannot be told apart by these data (total loss difference {:.1} < 2 SE = {:.1}); \
                     to separate them: {}.",
                    c.name,
                    o.name,
                    o.loss_difference,
                    2.0 * o.se,
                    o.separating_test
                );
            }
        }
    }

    /// The rate check, the peaks' intercept and the rig notes.
    fn md_rate_and_rig(&self, s: &mut String) {
        if let Some(r) = &self.rate {
            let _ = writeln!(
                s,
                "\nRate check (half shear speed): change statistic T = {:.1} over {} features (99 % null quantile \
                 {:.1}; largest single change {:.1} sd), held-out gain {:.1} ± {:.1}: {}.",
                r.chi2,
                r.terms,
                r.chi2_q99,
                r.max_change_sd,
                r.heldout_improvement,
                r.heldout_se,
                match (r.changed, r.toward_recording) {
                    (true, true) =>
                        "the rate is indicated (changes beyond the realisation scatter, toward the recording)",
                    (true, false) =>
                        "rate not indicated (the slower run changes the simulation but not toward the recording)",
                    (false, _) => "rate not indicated (the change is within the realisation scatter)",
                }
            );
        }
        let _ = writeln!(
            s,
            "\nPeak Mohr-Coulomb intercept: recording {:.1} kPa, base simulation of the same rig {:.1} kPa.\n",
            self.intercept_kpa[0], self.intercept_kpa[1]
        );
        if !self.rig_notes.is_empty() {
            s.push_str("## Rig\n\n");
            for n in &self.rig_notes {
                let _ = writeln!(s, "* {n}");
            }
            s.push('\n');
        }
    }

    /// The residual tables of the base and the final model.
    fn md_residuals(&self, s: &mut String) {
        s.push_str("## Residuals by region, base model\n\n");
        table(s, &self.residuals_before);
        s.push_str("\n## Residuals by region, final model\n\n");
        table(s, &self.residuals_after);
    }

    /// The report files besides `diagnosis.json` (the value itself, which the caller writes):
    /// `diagnosis.md` and two SVG overlays per recording (`<name>_stress.svg`,
    /// `<name>_dilation.svg`: the recording, the base and the final model). Nothing is written
    /// here; the binary writes them.
    pub fn report(&self) -> Vec<ReportFile> {
        let mut files = vec![ReportFile::new("diagnosis.md", self.to_markdown())];
        for c in &self.curves {
            let pts = |u: &[f64], y: &[f64]| -> Vec<(f64, f64)> { u.iter().copied().zip(y.iter().copied()).collect() };
            let title = format!("{}: σ_n = {:.2} kPa", c.name, c.normal_stress_kpa);
            let tau = Chart::new(title.clone(), "shear displacement (mm)", "shear stress (kPa)")
                .series(Series::line("recording", pts(&c.recording.u_mm, &c.recording.tau_kpa)))
                .series(Series::dashed("base model", pts(&c.base.u_mm, &c.base.tau_kpa)))
                .series(Series::line(
                    format!("final ({})", self.missing_physics),
                    pts(&c.improved.u_mm, &c.improved.tau_kpa),
                ));
            let stem = c.name.trim_end_matches(".csv").replace(['/', '\\'], "_");
            files.push(ReportFile::new(format!("{stem}_stress.svg"), tau.to_svg()));
            let dil = Chart::new(title, "shear displacement (mm)", "platen rise (mm)")
                .series(Series::line("recording", pts(&c.recording.u_mm, &c.recording.v_mm)))
                .series(Series::dashed("base model", pts(&c.base.u_mm, &c.base.v_mm)))
                .series(Series::line(
                    format!("final ({})", self.missing_physics),
                    pts(&c.improved.u_mm, &c.improved.v_mm),
                ));
            files.push(ReportFile::new(format!("{stem}_dilation.svg"), dil.to_svg()));
        }
        files
    }
}
