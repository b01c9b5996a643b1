//! The subcommands of the `rodbox` binary, one module each; `common` holds what they share.

pub mod bench;
pub mod common;
pub mod diagnose;
pub mod foreign;
pub mod paper;
pub mod run;
pub mod study;
