//! Assembling the report: the tables of [`crate::summary`], the verdicts of
//! [`crate::conclusions`] and the wedges of [`crate::wedge`] from one [`PaperData`]. It sits
//! above the three so that none of them needs another's caller.

use crate::conclusions::five;
use crate::plan::{Role, PAPER_PHI_DEG};
use crate::summary::{element_test, sensitivity_rows, shear_row, shear_verdict, summary, Paper, PaperData, ShearRow};
use crate::wedge::detect;

impl Paper {
    /// The paper's tables and verdicts from its data.
    pub fn from_data(d: &PaperData) -> Paper {
        let shear: Vec<ShearRow> = d.shear.iter().filter_map(shear_row).collect();
        let mut sensitivity = Vec::new();
        if let Some(base) = d.study(Role::Packing) {
            for role in [Role::PaperSpeed, Role::PfcDamping] {
                if let Some(v) = d.study(role) {
                    sensitivity.extend(sensitivity_rows(v, base));
                }
            }
        }
        let element = d.biaxial.as_ref().map(element_test);
        let phi_el = element.as_ref().map(|e| e.phi_peak_deg);
        let wedges = d.wedges.iter().map(|w| detect(w, PAPER_PHI_DEG, phi_el)).collect();
        let complete = d.studies.iter().all(|s| s.output.finished == s.output.planned)
            && d.shear.iter().all(|s| s.result.as_ref().is_some_and(|r| !r.partial))
            && d.biaxial.is_some()
            && (d.plan.wedge.is_none() || d.wedges.len() == 2);
        Paper {
            quick: d.plan.quick,
            complete,
            shear_verdict: shear_verdict(&shear),
            shear,
            conclusions: five(d, element.as_ref()),
            element_test: element,
            studies: d.studies.iter().map(summary).collect(),
            sensitivity,
            wedges,
        }
    }
}
