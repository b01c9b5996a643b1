//! What each scenario's result shows: its [`Outcome`](crate::Outcome) impl (headline, numbers,
//! certified quantities, curves) and its report as named texts (`curves.csv`, `report.md`, SVG
//! figures). The caller writes them (the command line atomically, into the run's folder), so the
//! drivers stay free of files. These modules use the drivers' result types; the drivers do not
//! use them.

pub mod biaxial;
pub mod direct_shear;
pub mod wall;

/// A value with three decimals, `n/a` when absent.
pub(crate) fn fmt_opt(v: Option<f64>) -> String {
    v.map_or("n/a".into(), |x| format!("{x:.3}"))
}

/// Appends a `## Notes` section listing `notes`, if there are any.
pub(crate) fn notes(md: &mut String, notes: &[String]) {
    if !notes.is_empty() {
        md.push_str("\n## Notes\n\n");
        for n in notes {
            md.push_str(&format!("- {n}\n"));
        }
    }
}

/// Short name of a backfill packing (wall and biaxial tests).
pub fn packing_name(p: &crate::wall::BackfillPacking) -> String {
    use crate::wall::BackfillPacking as P;
    match p {
        P::Square { diameter_spread_m, seed } => {
            if *diameter_spread_m > 0.0 {
                format!("square lattice, rod diameters in [d - {:.3} mm, d], seed {seed}", diameter_spread_m * 1e3)
            } else {
                "square lattice (exact)".into()
            }
        }
        P::Hexagonal => "hexagonal lattice".into(),
        P::Random { seed, porosity, dispersion } => {
            if *dispersion > 0.0 {
                format!("random {:.1} % seed {seed}, size dispersion {dispersion}", porosity * 100.0)
            } else {
                format!("random {:.1} % seed {seed}", porosity * 100.0)
            }
        }
        P::Deposited { seed, .. } => format!("gravity deposition, seed {seed}"),
        P::Disks { disks } => format!("{} disks from file", disks.len()),
    }
}

/// A value with three decimals, `-` when absent (headlines).
pub(crate) fn opt3(v: Option<f64>) -> String {
    v.map_or("-".into(), |v| format!("{v:.3}"))
}
