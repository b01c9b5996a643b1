//! Render the kinds of charts the rodbox reports use, as SVG files.
//!
//! `cargo run -p rodbox-plot --example demo -- /tmp` writes
//! `plot-example.svg`, `plot-shear.svg`, `plot-ka.svg` and `plot-log.svg`.

use rodbox_plot::{Chart, HLine, Series};

fn main() -> std::io::Result<()> {
    let dir = std::env::args().nth(1).unwrap_or_else(|| "/tmp".to_string());
    let dir = std::path::Path::new(&dir);

    // K_h vs dH/H: DEM runs approach active and passive limits.
    let active: Vec<(f64, f64)> = (0..=40)
        .map(|i| {
            let d = i as f64 * 0.00025;
            (d, 0.33 + 0.17 * (-d / 0.0015).exp())
        })
        .collect();
    let mut noisy = active.clone();
    for (i, p) in noisy.iter_mut().enumerate() {
        p.1 += 0.012 * ((i as f64 * 1.7).sin());
    }
    noisy[17].1 = f64::NAN; // a failed sample leaves a gap
    Chart::new(
        "Lateral earth pressure coefficient <active> & \"at rest\"",
        "wall displacement ratio dH/H",
        "K_h = σ_h / σ_v",
    )
    .series(Series::line("DEM, seed 1", noisy))
    .series(Series::dashed("exponential fit", active))
    .hline(HLine::dashed("Coulomb K_a = 0.33", 0.33))
    .hline(HLine::new("Jaky K_0 = 0.50", 0.5))
    .save(dir.join("plot-example.svg"))?;

    // Shear stress vs displacement.
    let mut c = Chart::new("Direct shear", "shear displacement (mm)", "shear stress (kPa)");
    for (k, sn) in [50.0, 100.0, 200.0].into_iter().enumerate() {
        let pts: Vec<(f64, f64)> = (0..=60)
            .map(|i| {
                let u = i as f64 * 0.25;
                let peak = sn * 0.75 * (1.0 - (-u / 1.5).exp()) * (1.0 + 0.25 * (-(u - 3.0).powi(2) / 4.0).exp());
                (u, peak)
            })
            .collect();
        let s = format!("σ_n = {sn} kPa");
        c = c.series(if k == 1 { Series::line_markers(s, pts.into_iter().step_by(4)) } else { Series::line(s, pts) });
    }
    c.save(dir.join("plot-shear.svg"))?;

    // K_a vs friction angle with 95 % intervals.
    let phis = [20.0, 25.0, 30.0, 35.0, 40.0];
    let theory: Vec<(f64, f64)> = (36..=84)
        .map(|i| {
            let phi = i as f64 * 0.5;
            let t = (45.0 - phi / 2.0_f64).to_radians().tan();
            (phi, t * t)
        })
        .collect();
    let dem: Vec<(f64, f64)> = phis
        .iter()
        .map(|&phi| {
            let t = (45.0 - phi / 2.0_f64).to_radians().tan();
            (phi, t * t * 1.05)
        })
        .collect();
    Chart::new("Active coefficient vs friction angle", "friction angle φ (deg)", "K_a")
        .series(Series::dashed("Rankine", theory))
        .series(
            Series::markers("DEM mean ± 95 % CI", dem.clone()).with_symmetric_errors(dem.iter().map(|p| 0.08 * p.1)),
        )
        .save(dir.join("plot-ka.svg"))?;

    // Stiffness study on a log axis.
    let k: Vec<(f64, f64)> = [0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0]
        .into_iter()
        .map(|s: f64| (s, 0.3 + 0.05 * (1.0 / (1.0 + s))))
        .collect();
    Chart::new("Stiffness sensitivity", "contact stiffness / reference", "K_a")
        .series(Series::line_markers("DEM", k))
        .hline(HLine::dashed("Coulomb", 0.3))
        .log_x(true)
        .save(dir.join("plot-log.svg"))?;
    Ok(())
}
