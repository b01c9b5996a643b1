//! # rodbox-paper
//!
//! "Does rodbox reproduce the paper?" answered in one command. This crate holds the *what* and
//! the *meaning*: [`plan`] lists everything the paper reports (its direct shear, the packing,
//! friction, stiffness and diameter studies, an element test, and two protocol variants);
//! [`summary`] turns their results into the tables of `paper.json`, the five conclusions with
//! verdicts computed from slope intervals and the reason where a claim is not reproduced;
//! [`mod@figures`] draws the figures as SVG text; [`mod@markdown`] writes `paper.md`. Running the
//! scenarios and studies and writing files is the binary's job (`rodbox paper`), as for studies.
#![warn(missing_docs)]

pub mod plan;

pub use plan::{PaperInputs, PaperPlan, PaperStudy, Role, ShearCase};
mod assemble;
pub mod conclusions;
pub mod figures;
pub mod markdown;
pub mod summary;
pub mod wedge;

pub use figures::{figures, Figure};
pub use markdown::{markdown, Provenance};
pub use summary::{Paper, PaperData, ShearData, StudyData, Verdict};
