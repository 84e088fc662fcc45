//! The runtime's own plug-ins, the first set of every [`Catalog`]: the models, laws, planners
//! and references of the reference design and its comparisons. Adding one of these is its file
//! and one line here; an experiment registers its own in its folder (`cadence::experiments`).

use super::catalog::{Catalog, LawEntry, ModelEntry, PlannerEntry, PluginSet, ReferenceEntry};
use super::{builders, laws, planners, reference};

impl Catalog {
    /// The runtime's own set, then `sets` in order.
    pub fn new(sets: impl IntoIterator<Item = &'static PluginSet>) -> Catalog {
        let mut all = vec![&CORE];
        all.extend(sets);
        Catalog { sets: all }
    }

    /// The runtime's own plug-ins alone.
    pub fn core() -> Catalog {
        Catalog::new([])
    }
}

/// The runtime's own set.
pub const CORE: PluginSet = PluginSet {
    name: "core",
    models: MODELS,
    laws: LAWS,
    planners: PLANNERS,
    references: REFERENCES,
    ..PluginSet::EMPTY
};

/// The runtime's own models.
pub const MODELS: &[ModelEntry] = &[
    ModelEntry {
        name: "double_integrator",
        about: "n decoupled double integrators m_i q̈_i = τ_i (inertia)",
        build: builders::double_integrator,
        perturbed: None,
        section: None,
    },
    ModelEntry {
        name: "puma560_3dof",
        about: "closed-form PUMA 560, joints 1–3 (AKB)",
        build: builders::puma560,
        perturbed: Some(builders::puma560_perturbed),
        section: None,
    },
    ModelEntry {
        name: "serial_chain",
        about: "a serial chain from a D-H table, RNEA/CRBA (chain or chain_file)",
        build: builders::serial_chain,
        perturbed: Some(builders::serial_chain_perturbed),
        section: None,
    },
];

/// The runtime's own fast-loop laws.
pub const LAWS: &[LawEntry] = &[
    LawEntry {
        name: "pd",
        about: "computed-torque PID on the plan ([fast.pd])",
        build: laws::pd::build,
        section: None,
        signals: &[],
    },
    LawEntry {
        name: "ism_mpc",
        about: "inverse dynamics + integral sliding mode, v = u_MPC + u_ISM ([fast.ism])",
        build: laws::ism_mpc::build,
        section: None,
        signals: laws::ism_mpc::SIGNALS,
    },
    LawEntry {
        name: "open_loop",
        about: "torque sinusoids ([fast.open_loop])",
        build: laws::open_loop::build,
        section: None,
        signals: &[],
    },
];

/// The runtime's own slow-loop planners.
pub const PLANNERS: &[PlannerEntry] = &[
    PlannerEntry {
        name: "reference",
        about: "the reference itself",
        build: planners::reference::build,
        section: None,
    },
    PlannerEntry {
        name: "quintic",
        about: "the reference itself (older name of reference)",
        build: planners::reference::build,
        section: None,
    },
    PlannerEntry {
        name: "mpc",
        about: "per-joint constrained MPC on Clarabel ([slow.mpc], [constraints])",
        build: planners::mpc::build,
        section: None,
    },
];

/// The runtime's own references.
pub const REFERENCES: &[ReferenceEntry] = &[
    ReferenceEntry {
        name: "quintic",
        about: "a rest-to-rest quintic from robot.q0 to a goal, then a hold ([slow.quintic])",
        build: reference::quintic,
        section: None,
    },
    ReferenceEntry {
        name: "sinusoid",
        about: "offset + amplitude sin(omega t + phase) per joint ([slow.sinusoid])",
        build: reference::sinusoid,
        section: None,
    },
];
