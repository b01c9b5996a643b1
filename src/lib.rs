//! # rodbox
//!
//! The facade crate: re-exports the engine crates and holds the pieces the `rodbox` binary, the
//! integration tests and the benches share (the peer benchmark case). Physics lives in the
//! `rodbox-*` crates; this crate wires them together.
#![warn(missing_docs)]

pub mod bench;
pub mod input;
pub mod output;
pub mod paper;
pub mod png;
pub mod slurm;
pub mod study_run;
pub mod vtk;

pub use rodbox_contact as contact;
pub use rodbox_core as core;
pub use rodbox_packing as packing;
pub use rodbox_scenarios as scenarios;
pub use rodbox_sim as sim;
pub use rodbox_walls as walls;
