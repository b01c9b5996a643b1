//! What `rodbox paper` runs: the paper's studies (Fig. 5 to 8), its direct shear (Fig. 3) with
//! the rig variants that explain the difference from the paper, the element test that gives the
//! assembly's own friction angle, and two protocol variants (the paper's wall speed, PFC's default
//! damping while the wall moves). Everything is a study (run by the study runner, so it resumes)
//! or a scenario; the plan itself is data, built from the built-in study files.

use rodbox_contact::{CoulombCap, DampingSpec, RollingSpec};
use rodbox_scenarios::biaxial::BiaxialSpec;
use rodbox_scenarios::direct_shear::DirectShearSpec;
use rodbox_scenarios::wall::WallTestSpec;
use rodbox_study::StudySpec;
use serde::{Deserialize, Serialize};

/// Real number type of the engine.
pub type Real = f64;

/// The paper's wall speed (section 3: "moved at a constant velocity of 0.1 mm/s"), m/s.
pub const PAPER_WALL_SPEED_M_PER_S: Real = 1e-4;
/// PFC's default local damping coefficient, applied while the wall moves in the damping variant.
pub const PFC_LOCAL_DAMPING: Real = 0.7;
/// Passive travel (|dH/H|) of the protocol variants: at 0.1 mm/s the paper size needs ~24 s of
/// simulated time for it; the comparison with the base protocol is made over the same travel.
pub const SENSITIVITY_PASSIVE_RATIO: Real = 0.02;
/// The paper's friction angle of the dense packing (eq. 4), degrees.
pub const PAPER_PHI_DEG: Real = 45.9;
/// LAMMPS's normal dashpot of the peer inputs (`mass_velocity`, 1/s).
pub const LAMMPS_GAMMA_N: Real = 6720.0;
/// The inter-rod friction coefficient of the peer inputs (tan 20.9°).
pub const LAMMPS_MU: Real = 0.3819;

/// What a study of the paper stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Role {
    /// Fig. 5: ordered and random packing at Table 1.
    Packing,
    /// Fig. 6: the inter-rod friction angle.
    Friction,
    /// Fig. 7: the contact stiffness.
    Stiffness,
    /// Fig. 8: the rod diameter.
    Diameter,
    /// Protocol: the wall at the paper's 0.1 mm/s.
    PaperSpeed,
    /// Protocol: PFC's default local damping 0.7 while the wall moves.
    PfcDamping,
}

impl Role {
    /// The figure or section of the paper.
    pub fn figure(self) -> &'static str {
        match self {
            Role::Packing => "Fig. 5",
            Role::Friction => "Fig. 6",
            Role::Stiffness => "Fig. 7",
            Role::Diameter => "Fig. 8",
            Role::PaperSpeed | Role::PfcDamping => "section 3 (protocol)",
        }
    }
}

/// One study of the paper.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PaperStudy {
    /// What it stands for.
    pub role: Role,
    /// The study (its `name` is its folder).
    pub spec: StudySpec,
}

/// One direct shear rig.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShearCase {
    /// Folder name.
    pub name: String,
    /// What the rig is, for the table.
    pub label: String,
    /// The scenario.
    pub spec: DirectShearSpec,
    /// True for the rig of `shared/peers/lammps/direct-shear.in`: run LAMMPS beside it.
    pub lammps_peer: bool,
}

/// Everything `rodbox paper` runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PaperPlan {
    /// The reduced version (small backfills, fewer values and seeds).
    pub quick: bool,
    /// The studies, in run order.
    pub studies: Vec<PaperStudy>,
    /// The direct shear rigs.
    pub shear: Vec<ShearCase>,
    /// The biaxial element test of the random Table 1 assembly.
    pub biaxial: BiaxialSpec,
    /// The wall test whose rods are kept at the active and passive peaks for the failure wedge:
    /// the packing study's first random run.
    pub wedge: Option<WallTestSpec>,
}

/// The built-in specs the plan is made from (`studies/*.json`).
#[derive(Debug, Clone)]
pub struct PaperInputs {
    /// `studies/packing.json`.
    pub packing: StudySpec,
    /// `studies/friction.json`.
    pub friction: StudySpec,
    /// `studies/stiffness.json`.
    pub stiffness: StudySpec,
    /// `studies/diameter.json`.
    pub diameter: StudySpec,
    /// `studies/direct-shear.json`.
    pub shear: DirectShearSpec,
    /// `studies/biaxial.json`.
    pub biaxial: BiaxialSpec,
}

fn named(mut s: StudySpec, name: &str) -> StudySpec {
    s.name = name.to_string();
    s
}

/// The quick version of a study: small backfill, two values (the ends of the range) and two seeds.
fn quick_study(s: &StudySpec) -> StudySpec {
    let mut q = s.quick();
    if q.values.len() > 2 {
        q.values = vec![q.values[0], q.values[q.values.len() - 1]];
    }
    q.seeds.truncate(2);
    q
}

fn protocol_variant(packing: &StudySpec, role: Role, quick: bool) -> StudySpec {
    let mut s = packing.clone();
    s.seeds.truncate(1);
    s.base.passive_max_ratio = s.base.passive_max_ratio.min(SENSITIVITY_PASSIVE_RATIO);
    match role {
        Role::PaperSpeed => {
            s.name = "paper-speed".into();
            // the quick version keeps the ratio of the speeds but not the paper's value (a smoke
            // run at 0.1 mm/s would take minutes); the table prints the speeds used
            let (a, p) = if quick {
                (s.base.active_speed_m_per_s / 5.0, s.base.passive_speed_m_per_s / 5.0)
            } else {
                (PAPER_WALL_SPEED_M_PER_S, PAPER_WALL_SPEED_M_PER_S)
            };
            s.base.active_speed_m_per_s = a;
            s.base.passive_speed_m_per_s = p;
            s.description = "The wall at the paper's speed (section 3: 0.1 mm/s), ordered and one random seed.".into();
        }
        _ => {
            s.name = "pfc-damping".into();
            s.base.loading_local_damping = PFC_LOCAL_DAMPING;
            s.description =
                "PFC's default local damping (0.7) while the wall moves, ordered and one random seed.".into();
        }
    }
    s
}

fn shear_cases(base: &DirectShearSpec, quick: bool) -> Vec<ShearCase> {
    let mut paper = base.clone();
    if quick {
        paper.normal_stresses_kpa = vec![paper.normal_stresses_kpa[0], paper.normal_stresses_kpa[2]];
        paper.shear_displacement_m = 0.004;
    }
    let mut gap = paper.clone();
    gap.gap_m = 0.001;
    let mut rolling = gap.clone();
    rolling.model.material.contact.rolling = RollingSpec::Linear { mu_r: 0.1 };
    let mut lammps = base.clone();
    if quick {
        lammps.normal_stresses_kpa = vec![base.normal_stresses_kpa[1]];
    }
    lammps.platen_rotate = false;
    lammps.model.local_damping = 0.0;
    let c = &mut lammps.model.material.contact;
    c.damping = DampingSpec::MassVelocity { gamma_n: LAMMPS_GAMMA_N, gamma_t: 0.0 };
    c.coulomb_cap = CoulombCap::Total;
    let (kn, ks) = (c.kn(), c.ks());
    c.set_kn_ks_mu(kn, ks, LAMMPS_MU);
    vec![
        ShearCase {
            name: "paper-rig".into(),
            label: "paper rig (Table 1, zero gap)".into(),
            spec: paper,
            lammps_peer: false,
        },
        ShearCase {
            name: "gap-1mm".into(),
            label: "1 mm gap between the halves".into(),
            spec: gap,
            lammps_peer: false,
        },
        ShearCase {
            name: "gap-rolling".into(),
            label: "1 mm gap + rolling resistance μ_r 0.1 (not in Table 1)".into(),
            spec: rolling,
            lammps_peer: false,
        },
        ShearCase {
            name: "lammps-rig".into(),
            label: "LAMMPS rig (zero gap, platen vertical only, mass-velocity dashpot, total Coulomb cap)".into(),
            spec: lammps,
            lammps_peer: true,
        },
    ]
}

impl PaperPlan {
    /// The plan at paper size, or its `quick` version.
    pub fn new(inputs: &PaperInputs, quick: bool) -> PaperPlan {
        let shrink = |s: &StudySpec| if quick { quick_study(s) } else { s.clone() };
        let packing = named(shrink(&inputs.packing), "packing");
        let mut studies = vec![PaperStudy { role: Role::Packing, spec: packing.clone() }];
        for (role, s) in [
            (Role::Friction, &inputs.friction),
            (Role::Stiffness, &inputs.stiffness),
            (Role::Diameter, &inputs.diameter),
        ] {
            studies.push(PaperStudy { role, spec: named(shrink(s), &s.name) });
        }
        for role in [Role::PaperSpeed, Role::PfcDamping] {
            studies.push(PaperStudy { role, spec: protocol_variant(&packing, role, quick) });
        }
        let mut biaxial = inputs.biaxial.clone();
        if quick {
            biaxial.columns = biaxial.columns.min(16);
            biaxial.layers = biaxial.layers.min(16);
            biaxial.max_axial_strain = biaxial.max_axial_strain.min(0.08);
        }
        let wedge = rodbox_study::plan(&packing)
            .ok()
            .and_then(|runs| runs.into_iter().find(|r| r.packing == "random"))
            .map(|r| r.spec);
        PaperPlan { quick, studies, shear: shear_cases(&inputs.shear, quick), biaxial, wedge }
    }

    /// The study of a role.
    pub fn study(&self, role: Role) -> Option<&PaperStudy> {
        self.studies.iter().find(|s| s.role == role)
    }
}
