//! # rodbox-sim
//!
//! The DEM engine proper: a [`World`] of disks and rigid walls advanced by velocity Verlet, with
//! the contact law chosen once per run ([`rodbox_contact::ContactModel`], monomorphised into the
//! hot loop), PFC-style local damping, optional global viscous drag, and gravity.
//!
//! ## Why it is built this way
//! * **Verlet list with a skin.** Candidate pairs within `r_i + r_j + skin` are found by the cell
//!   grid of `rodbox-core` and reused until some particle has moved more than `skin/2` (or a wall
//!   has moved far enough). Contact history lives in arrays parallel to that list, so the hot loop
//!   touches no hash map; on rebuild, history is carried over by merging two sorted lists.
//! * **Gather, not scatter.** The pair pass writes each pair's force into its own slot; the
//!   particle pass then sums, for every particle, its pairs in a fixed order. No locks, no atomics,
//!   and the floating-point summation order does not depend on how rayon splits the work: results
//!   are bitwise identical for any thread count.
//! * **Work split by contacts.** The pair pass is chunked by pair index, i.e. by contact count,
//!   which balances a bed whose bottom holds more contacts than its top.
//!
//! ## Time stepping (velocity Verlet, as LAMMPS `nve/sphere`)
//! `v += ½Δt·F/m; x += Δt·v;` forces from the new positions and half-step velocities;
//! `v += ½Δt·F/m`. Local damping replaces each force component `F` by `F - α|F|·sign(v)`.
//! The stable time step is estimated from masses and stiffnesses ([`World::critical_dt`]);
//! a user time step above it is refused.
#![warn(missing_docs)]

mod fast;
mod measure;
mod spec;
mod world;

pub use measure::{disk_rect_area, Rect, RegionStress};
pub use spec::{EndFriction, MaterialSpec, SimSpec};
#[doc(hidden)]
pub use world::PairKernels;
pub use world::{SimError, WallContactRecord, World};

/// The engine with the paper's linear law (the only law so far).
pub type Simulation = World<rodbox_contact::ContactLaw>;
