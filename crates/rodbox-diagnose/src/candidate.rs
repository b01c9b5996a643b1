//! The candidate physics, as data: one row of [`Candidate::def`] per effect.
//!
//! Why a table: a candidate is the same handful of facts wherever it is used — its parameter and
//! unit, the plausible grid the fit starts from, how a magnitude changes the engine's spec (the
//! contact law, the direct shear rig, the wall rig), whether it can be told apart from a common
//! stiffness scale, the test that separates it from another candidate, and the range a blind proof
//! hides it in. Keeping them in one [`CandidateDef`] per candidate means a new candidate is one
//! enum variant and one row: the match in [`Candidate::def`] is exhaustive, so the compiler names
//! the missing row, and every field of the row must be filled (there is no fallthrough that lets a
//! candidate into a rig unchecked). The magnitudes live in [`Params`] by candidate index, so the
//! memo key of a simulation ([`Params::bits`]) is derived from the table's length, not counted by
//! hand.

use rand::Rng;
use rand_pcg::Pcg64;
use rodbox_contact::{CohesionSpec, ContactLawSpec, NormalSpec, RollingSpec};
use rodbox_scenarios::direct_shear::{DirectShearSpec, DsEndFriction};
use rodbox_scenarios::wall::{BackfillPacking, WallTestSpec};
use serde::{Deserialize, Serialize};

/// The candidate enum and [`ALL`] from one list, so no variant can be left out of [`ALL`].
macro_rules! candidates {
    (@one $v:ident) => {
        1
    };
    ($($(#[$doc:meta])* $v:ident,)*) => {
        /// Candidate physics that the engine can model and the diagnosis fits.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
        #[serde(rename_all = "snake_case")]
        pub enum Candidate {
            $($(#[$doc])* $v,)*
        }

        /// Number of candidates (length of [`ALL`]).
        pub const N_CANDIDATES: usize = 0 $(+ candidates!(@one $v))*;

        /// Every candidate, in declaration order (the default candidate list and the order of the
        /// magnitudes in [`Params`]).
        pub const ALL: [Candidate; N_CANDIDATES] = [$(Candidate::$v),*];
    };
}

candidates! {
    /// Constant pull-off force per contact, `CohesionSpec::ConstantPull { f0 }` (N).
    Cohesion,
    /// PFC rrlinear-type rolling resistance, `RollingSpec::Linear { mu_r }`.
    RollingResistance,
    /// Friction of the box walls and the platen (`wall_friction`).
    WallFriction,
    /// Friction of the rod ends on the side plates, proportional to the normal stress
    /// (`DsEndFriction { mu, lateral_ratio: 1 }`): the magnitude is the product μ_end·λ (the cap per
    /// rod is `μ_end·λ·σ_n·2πr²`; only the product is identifiable).
    EndFriction,
    /// Hertz-type normal law (`NormalSpec::Hertz` with Mindlin tangential scaling): the magnitude
    /// is the reference contact force F_ref (N) at which the Hertz law has the scenario's kn as its
    /// secant stiffness (`overlap_ref = F_ref/kn`): stiffer than the linear law above F_ref,
    /// softer below. F_ref and a common stiffness scale s are one parameter for this law (its
    /// modulus is (s·kn)^{3/2}/√F_ref, and the Mindlin tangential law scales alike), so this
    /// candidate is fitted at s = 1, the scenario's kn that defines F_ref.
    HertzContact,
    /// Size dispersion of the rods: each diameter is `d·(1 − δ·u)`, u uniform in [0, 1) (seeded
    /// with the packing perturbation), positions kept (no new overlaps; consolidation closes the
    /// gaps); the magnitude is δ.
    SizeDispersion,
}

/// How a magnitude changes the engine's spec.
#[derive(Debug, Clone, Copy)]
pub enum Mapping {
    /// A term of the contact law, so the same law in both rigs: `f(law, kn, m)` with `kn` the
    /// law's (already scaled) normal stiffness. Called for every magnitude, 0 included (0 is off:
    /// the scenario's own term is replaced).
    Contact(fn(&mut ContactLawSpec, f64, f64)),
    /// A property of the rig: `shear` on the direct shear spec, `wall` on the wall test spec (its
    /// `Err` says why the wall rig cannot carry the magnitude). Called for every magnitude.
    Rig {
        /// On a direct shear spec.
        shear: fn(&mut DirectShearSpec, f64),
        /// On a wall test spec.
        wall: fn(&mut WallTestSpec, f64) -> Result<(), &'static str>,
    },
}

/// The range a blind proof draws a concealed magnitude from (inside the plausible grid).
#[derive(Debug, Clone, Copy)]
pub struct ProofRange {
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
    /// Drawn uniformly in ln(magnitude) (else uniformly).
    pub log: bool,
}

impl ProofRange {
    /// One draw.
    pub fn draw(&self, rng: &mut Pcg64) -> f64 {
        if self.log {
            rng.gen_range(self.lo.ln()..self.hi.ln()).exp()
        } else {
            rng.gen_range(self.lo..self.hi)
        }
    }
}

/// Everything the diagnosis knows about one candidate.
#[derive(Debug, Clone, Copy)]
pub struct CandidateDef {
    /// The name used in `missing_physics`.
    pub name: &'static str,
    /// Parameter name.
    pub parameter: &'static str,
    /// Unit of the parameter.
    pub unit: &'static str,
    /// Plausible magnitudes, increasing: the grid the fit starts from and the bounds of its
    /// refinement.
    pub grid: &'static [f64],
    /// How a magnitude changes the engine's spec.
    pub mapping: Mapping,
    /// Whether the joint refinement may fit a common stiffness scale with it (false where the
    /// magnitude and the scale are one parameter).
    pub with_stiffness: bool,
    /// The test that separates this candidate from any other, and its precedence (lower first)
    /// when both of a pair have one; None: the other's, or the general one.
    pub separating_test: Option<(u8, &'static str)>,
    /// Where a blind proof draws a concealed magnitude; None: not concealed by the proof.
    pub proof: Option<ProofRange>,
}

/// Tests that separate a particular pair (checked before the per-candidate ones).
const PAIR_TESTS: [(Candidate, Candidate, &str); 2] = [
    (
        Candidate::EndFriction,
        Candidate::WallFriction,
        "rerun with lubricated (or removed) side plates: end friction goes, wall friction stays; or a retaining-wall test, where wall friction sets the wall force directly",
    ),
    (
        Candidate::RollingResistance,
        Candidate::SizeDispersion,
        "measure the rod diameters, or track rod rotations (rolling resistance stops them, dispersion does not)",
    ),
];

/// The separating test where neither candidate of a pair has one.
const GENERAL_TEST: &str = "another normal stress (e.g. 54.48 kPa) and a rerun at half the shear speed";

impl Candidate {
    /// The table row of this candidate.
    pub fn def(self) -> &'static CandidateDef {
        match self {
            Candidate::Cohesion => &CandidateDef {
                name: "cohesion",
                parameter: "f0",
                unit: "N per contact",
                grid: &[1.0, 2.5, 5.0, 10.0, 20.0],
                mapping: Mapping::Contact(|c, _, m| {
                    c.cohesion = if m > 0.0 { CohesionSpec::ConstantPull { f0: m } } else { CohesionSpec::None }
                }),
                with_stiffness: true,
                separating_test: Some((
                    0,
                    "a test at a lower normal stress (e.g. 10 kPa): a pull-off force gives an intercept that does not shrink with σ_n",
                )),
                proof: Some(ProofRange { lo: 3.0, hi: 10.0, log: false }),
            },
            Candidate::RollingResistance => &CandidateDef {
                name: "rolling_resistance",
                parameter: "mu_r",
                unit: "-",
                grid: &[0.02, 0.05, 0.1, 0.2, 0.4],
                mapping: Mapping::Contact(|c, _, m| {
                    c.rolling = if m > 0.0 { RollingSpec::Linear { mu_r: m } } else { RollingSpec::None }
                }),
                with_stiffness: true,
                separating_test: None,
                proof: Some(ProofRange { lo: 0.05, hi: 0.3, log: false }),
            },
            Candidate::WallFriction => &CandidateDef {
                name: "wall_friction",
                parameter: "mu_wall",
                unit: "-",
                grid: &[0.05, 0.15, 0.3, 0.5],
                mapping: Mapping::Rig {
                    shear: |s, m| s.wall_friction = m,
                    wall: |s, m| {
                        s.wall_friction = m;
                        Ok(())
                    },
                },
                with_stiffness: true,
                separating_test: None,
                proof: None,
            },
            Candidate::EndFriction => &CandidateDef {
                name: "end_friction",
                parameter: "mu_end_times_lateral_ratio",
                unit: "-",
                // aluminium on glass/acrylic μ_end 0.2-0.6 times a plate pressure of 0.1-1 σ_n
                grid: &[0.02, 0.05, 0.1, 0.2, 0.5],
                mapping: Mapping::Rig {
                    shear: |s, m| {
                        if m > 0.0 {
                            s.end_friction = Some(DsEndFriction { mu: m, lateral_ratio: 1.0 });
                        }
                    },
                    wall: |_, m| {
                        if m > 0.0 {
                            Err("the wall rig has no model of the rods' ends on its side plates")
                        } else {
                            Ok(())
                        }
                    },
                },
                with_stiffness: true,
                separating_test: Some((2, "a test with another side-plate pressure (clamping), which scales end friction alone")),
                proof: Some(ProofRange { lo: 0.05, hi: 0.3, log: false }),
            },
            Candidate::HertzContact => &CandidateDef {
                name: "hertz_contact",
                parameter: "f_ref",
                unit: "N",
                // the contact forces of the paper's tests are ~5-100 N (σ_n·d·t = 10-80 N)
                grid: &[3.0, 10.0, 30.0, 100.0, 300.0],
                mapping: Mapping::Contact(|c, kn, m| {
                    if m > 0.0 {
                        c.normal = NormalSpec::hertz(kn, m / kn);
                    }
                }),
                with_stiffness: false,
                separating_test: Some((
                    1,
                    "an unload-reload cycle at two normal stresses: the Hertz contact stiffness grows as σ_n^(1/3), the linear one does not",
                )),
                proof: Some(ProofRange { lo: 10.0, hi: 100.0, log: true }),
            },
            Candidate::SizeDispersion => &CandidateDef {
                name: "size_dispersion",
                parameter: "dispersion",
                unit: "-",
                // machined rods (< 1 %) to deliberately mixed sizes (20 %)
                grid: &[0.005, 0.01, 0.02, 0.05, 0.1, 0.2],
                mapping: Mapping::Rig {
                    // the direct shear packing realisation draws the diameters
                    // (`crate::evaluate::perturbed_spec`)
                    shear: |_, _| {},
                    wall: |s, m| {
                        if m <= 0.0 {
                            return Ok(());
                        }
                        match &mut s.packing {
                            BackfillPacking::Random { dispersion, .. } | BackfillPacking::Deposited { dispersion, .. } => {
                                *dispersion = m;
                                Ok(())
                            }
                            _ => Err("only a random or deposited backfill has a dispersion parameter"),
                        }
                    },
                },
                with_stiffness: true,
                separating_test: None,
                proof: Some(ProofRange { lo: 0.02, hi: 0.1, log: false }),
            },
        }
    }

    /// Index of this candidate in [`ALL`] (its slot in [`Params`]).
    pub fn index(self) -> usize {
        self as usize
    }

    /// The name used in `missing_physics`.
    pub fn name(self) -> &'static str {
        self.def().name
    }

    /// Every candidate the diagnosis can fit.
    pub fn all() -> Vec<Candidate> {
        ALL.to_vec()
    }

    /// The magnitude of this candidate in `p`.
    pub fn magnitude(self, p: &Params) -> f64 {
        p.magnitudes.0[self.index()]
    }

    /// A test that separates this candidate from `other` when the data cannot tell them apart.
    pub fn separating_test(self, other: Candidate) -> &'static str {
        if let Some(t) = PAIR_TESTS.iter().find(|t| (t.0, t.1) == (self, other) || (t.0, t.1) == (other, self)) {
            return t.2;
        }
        [self.def().separating_test, other.def().separating_test]
            .into_iter()
            .flatten()
            .min_by_key(|t| t.0)
            .map_or(GENERAL_TEST, |t| t.1)
    }

    /// Parameter name and unit.
    pub fn parameter(self) -> (&'static str, &'static str) {
        (self.def().parameter, self.def().unit)
    }

    /// Default magnitude grid (physically plausible range).
    pub fn default_grid(self) -> Vec<f64> {
        self.def().grid.to_vec()
    }

    /// Why the wall rig `spec` cannot carry this candidate, if it cannot (its mapping refuses the
    /// grid's first magnitude).
    pub fn wall_support(self, spec: &WallTestSpec) -> Result<(), &'static str> {
        match self.def().mapping {
            Mapping::Contact(_) => Ok(()),
            Mapping::Rig { wall, .. } => wall(&mut spec.clone(), self.def().grid[0]),
        }
    }
}

/// Model parameters varied by the diagnosis (everything else comes from the scenario).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Params {
    /// Inter-particle friction coefficient.
    pub mu: f64,
    /// Factor on the shear speed (1 = as the scenario; 0.5 = the rate check).
    pub speed_factor: f64,
    /// Factor on the scenario's contact stiffnesses kn and ks (both; their ratio is kept): the
    /// base calibration fits it (1 = Table 1).
    pub stiffness_scale: f64,
    /// The magnitude of each candidate (0 = off; wall friction: the coefficient that replaces the
    /// scenario's). Read and set through [`Candidate::magnitude`] and [`Params::with`].
    pub magnitudes: Magnitudes,
}

/// One magnitude per candidate, in the order of [`ALL`]. A struct, not a bare array field of
/// [`Params`]: a closure that copies `Params { mu, ..p }` then captures a struct place, which
/// rustc 1.95 handles (it fails with an internal error on a captured array place whose length is
/// a constant from a macro).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Magnitudes(pub [f64; N_CANDIDATES]);

impl Params {
    /// The bits of every field: a key for memoising the (deterministic) simulations.
    pub fn bits(&self) -> Vec<u64> {
        [self.mu, self.speed_factor, self.stiffness_scale]
            .iter()
            .chain(&self.magnitudes.0)
            .map(|x| x.to_bits())
            .collect()
    }

    /// The base model: friction `mu`, the scenario's wall friction, nothing else added.
    pub fn base(mu: f64, wall_friction: f64) -> Self {
        Self { mu, speed_factor: 1.0, stiffness_scale: 1.0, magnitudes: Magnitudes([0.0; N_CANDIDATES]) }
            .with(Candidate::WallFriction, wall_friction)
    }

    /// The same parameters with candidate `c` at magnitude `m`.
    pub fn with(mut self, c: Candidate, m: f64) -> Self {
        self.magnitudes.0[c.index()] = m;
        self
    }

    /// The wall friction coefficient.
    pub fn wall_friction(&self) -> f64 {
        Candidate::WallFriction.magnitude(self)
    }

    /// The size dispersion δ.
    pub fn dispersion(&self) -> f64 {
        Candidate::SizeDispersion.magnitude(self)
    }
}

/// The contact law of `p` on a scenario's law `c`: kn and ks times `p.stiffness_scale`, μ, and
/// the contact candidates ([`Mapping::Contact`]: the scenario's own cohesion and rolling
/// resistance are replaced, off where `p` has none). Shared by the direct shear and the wall
/// diagnoses, so a candidate means the same law in both.
pub fn apply_contact(c: &mut ContactLawSpec, p: &Params) {
    let (kn, ks) = (c.kn() * p.stiffness_scale, c.ks() * p.stiffness_scale);
    c.set_kn_ks_mu(kn, ks, p.mu);
    for cand in ALL {
        if let Mapping::Contact(f) = cand.def().mapping {
            f(c, kn, cand.magnitude(p));
        }
    }
}

/// The rig candidates of `p` ([`Mapping::Rig`]) on a direct shear spec.
pub fn apply_shear_rig(s: &mut DirectShearSpec, p: &Params) {
    for cand in ALL {
        if let Mapping::Rig { shear, .. } = cand.def().mapping {
            shear(s, cand.magnitude(p));
        }
    }
}

/// The rig candidates of `p` ([`Mapping::Rig`]) on a wall test spec; `Err` names the candidate
/// the wall rig cannot carry and why.
pub fn apply_wall_rig(s: &mut WallTestSpec, p: &Params) -> Result<(), String> {
    for cand in ALL {
        if let Mapping::Rig { wall, .. } = cand.def().mapping {
            wall(s, cand.magnitude(p)).map_err(|why| format!("{}: {why}", cand.name()))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_is_complete_and_consistent() {
        for (i, c) in ALL.iter().enumerate() {
            let d = c.def();
            assert_eq!(c.index(), i);
            assert!(!d.grid.is_empty() && d.grid.windows(2).all(|w| w[0] < w[1]), "{}: grid", d.name);
            assert!(d.grid[0] > 0.0, "{}: a grid magnitude of 0 is the base model", d.name);
            if let Some(r) = d.proof {
                assert!(d.grid[0] <= r.lo && r.hi <= d.grid[d.grid.len() - 1], "{}: proof range off the grid", d.name);
            }
            assert_eq!(ALL.iter().filter(|o| o.name() == d.name).count(), 1, "{}: name used twice", d.name);
        }
    }

    /// Each candidate is an engine model: its magnitude lands where the engine reads it, in the
    /// contact law or in each rig. One arm per candidate (the match is exhaustive, so a new
    /// candidate's row and its check go together).
    #[test]
    fn each_magnitude_lands_in_the_engine_spec() {
        use rodbox_contact::CohesionSpec as Coh;
        use rodbox_contact::RollingSpec as Rol;
        for c in ALL {
            let m = c.def().grid[c.def().grid.len() / 2];
            let p = Params::base(0.38, 0.0).with(c, m);
            assert_eq!(c.magnitude(&p), m);
            let mut shear = DirectShearSpec::default();
            let kn = shear.model.material.contact.kn();
            apply_contact(&mut shear.model.material.contact, &p);
            apply_shear_rig(&mut shear, &p);
            let mut wall = WallTestSpec {
                packing: BackfillPacking::Random { porosity: 0.207, seed: 0, dispersion: 0.0 },
                ..Default::default()
            };
            let wall_rig = apply_wall_rig(&mut wall, &p);
            let law = &shear.model.material.contact;
            // each arm checks the specs and says whether the wall rig carries the magnitude
            let wall_carries = match c {
                Candidate::Cohesion => {
                    assert!(matches!(law.cohesion, Coh::ConstantPull { f0 } if f0 == m));
                    true
                }
                Candidate::RollingResistance => {
                    assert!(matches!(law.rolling, Rol::Linear { mu_r } if mu_r == m));
                    true
                }
                Candidate::WallFriction => {
                    assert_eq!((shear.wall_friction, wall.wall_friction), (m, m));
                    true
                }
                Candidate::EndFriction => {
                    let e = shear.end_friction.expect("end friction on the direct shear rig");
                    assert_eq!(e.mu * e.lateral_ratio, m);
                    false // the wall rig has no rod ends on side plates
                }
                Candidate::HertzContact => {
                    let NormalSpec::Hertz { kn: k, overlap_ref, .. } = law.normal else {
                        panic!("not Hertz: {:?}", law.normal)
                    };
                    assert!(k == kn && (k * overlap_ref - m).abs() < 1e-9 * m, "F_ref = kn·overlap_ref");
                    true
                }
                // the direct shear packing realisation draws the diameters (tests/diagnose.rs)
                Candidate::SizeDispersion => {
                    assert!(matches!(wall.packing, BackfillPacking::Random { dispersion, .. } if dispersion == m));
                    true
                }
            };
            assert_eq!(wall_rig.is_ok(), wall_carries, "{}: the wall rig says {wall_rig:?}", c.name());
        }
    }

    #[test]
    fn separating_tests_are_symmetric() {
        for a in ALL {
            for b in ALL {
                assert_eq!(a.separating_test(b), b.separating_test(a));
            }
        }
        assert!(Candidate::HertzContact.separating_test(Candidate::EndFriction).contains("unload-reload"));
        assert!(Candidate::Cohesion.separating_test(Candidate::HertzContact).contains("lower normal stress"));
    }

    #[test]
    fn memo_keys_tell_every_magnitude_apart() {
        let base = Params::base(0.4, 0.1);
        for c in ALL {
            assert_ne!(base.bits(), base.with(c, 0.123).bits(), "{}", c.name());
        }
        assert_eq!(base.bits().len(), 3 + N_CANDIDATES);
    }
}
