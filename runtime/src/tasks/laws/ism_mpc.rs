//! `ism_mpc`: seed 000's inner law. Inverse dynamics with the nominal model turns the arm into
//! decoupled double integrators; `v = u + u_ISM`, u the plan's input for now (zero-order hold)
//! and u_ISM the integral sliding mode that rejects the matched uncertainty. With no plan that
//! covers the instant, u is the saturated terminal LQ law of the MPC toward the last planned
//! reference.

use super::{LawInput, LawOutput};
use crate::config::{rules, ConfigError};
use crate::control::inverse_dynamics_torque;
use crate::control::ism::IntegralSlidingMode;
use crate::control::lqr::LqDesign;
use crate::control::mpc::terminal_law;
use crate::dims::MAX_DOF;
use crate::model::linalg::{JointVec, ZERO_VEC};
use crate::model::Model;
use crate::tasks::{models, Setup, Task, Tick};
use crate::wire::{Lanes, Signal};

/// What the law publishes: σ, u_ISM and ũ_eq per joint.
pub const SIGNALS: &[Signal] = &[
    Signal {
        name: "sigma",
        unit: "rad/s|m/s",
        about: "the integral sliding variable σ",
        lanes: Lanes::Coordinates,
    },
    Signal {
        name: "u_ism",
        unit: "rad/s²|m/s²",
        about: "the switching term u_ISM = −U_max sgn(σ) (sat(σ/ε) with a boundary layer ε)",
        lanes: Lanes::Coordinates,
    },
    Signal {
        name: "u_eq",
        unit: "rad/s²|m/s²",
        about: "ũ_eq, the first-order filtered equivalent control (time constant fast.ism.mu)",
        lanes: Lanes::Coordinates,
    },
];
const SIGMA: usize = 0;
const U_ISM: usize = 1;
const U_EQ: usize = 2;

/// The ISM + MPC inner law.
pub struct IsmMpcLaw {
    dof: usize,
    enabled: bool,
    ism: [IntegralSlidingMode; MAX_DOF],
    lq: LqDesign,
    u_bound: JointVec,
    nominal: Model,
}

/// Build from `[fast.ism]`, the MPC's weights of `[slow.mpc]` (its terminal law) and the
/// nominal model.
pub fn build(setup: &Setup<'_>) -> Result<Box<dyn super::Law>, ConfigError> {
    let s = setup.scenario;
    let m = s.fast.ism.as_ref().ok_or_else(|| {
        ConfigError::missing("fast.ism", "law = \"ism_mpc\" needs a [fast.ism] table")
    })?;
    if s.slow.planner != "mpc" {
        return Err(ConfigError::invalid(
            "fast.law",
            "ism_mpc",
            "needs slow.planner = \"mpc\"",
        ));
    }
    let mpc = s.slow.mpc.as_ref().ok_or_else(|| {
        ConfigError::missing("slow.mpc", "the terminal law uses the MPC's weights")
    })?;
    let nominal = models::nominal(setup)?;
    if nominal.input_matrix().is_some() {
        return Err(ConfigError::invalid(
            "fast.law",
            "ism_mpc",
            "inverse dynamics needs a fully actuated model (every coordinate an input)",
        ));
    }
    let lq = LqDesign::double_integrator(
        s.slow.timing.period_us as f64 * 1e-6,
        mpc.q_weight[0],
        mpc.q_weight[1],
        mpc.r_weight,
    )
    .map_err(|e| ConfigError::invalid("slow.mpc", mpc.q_weight, e.to_string()))?;
    let dof = s.robot.dof;
    let mut ism = [IntegralSlidingMode::new(1.0, 0.0, 1.0, 0.0); MAX_DOF];
    let mut u_bound = ZERO_VEC;
    for i in 0..dof {
        let eps = m.boundary_layer.get(i).copied().unwrap_or(0.0);
        ism[i] = IntegralSlidingMode::new(m.c[i], m.gain[i], m.mu[i], eps);
        u_bound[i] = rules::mpc_input_bound(s, i);
    }
    Ok(Box::new(IsmMpcLaw {
        dof,
        enabled: m.enabled,
        ism,
        lq,
        u_bound,
        nominal,
    }))
}

impl Task for IsmMpcLaw {
    type Input = LawInput;
    type Output = LawOutput;

    fn step(&mut self, _tick: Tick, x: &LawInput, out: &mut LawOutput) {
        let r = &x.reference;
        for i in 0..self.dof {
            let u = if x.fallback {
                terminal_law(
                    &self.lq,
                    self.u_bound[i],
                    x.q[i] - r.q_ref[i],
                    x.qd[i] - r.qd_ref[i],
                    r.u_ref[i],
                )
            } else {
                r.u[i]
            };
            if self.enabled {
                out.signals[U_ISM][i] = self.ism[i].step(x.q[i], x.qd[i], u, x.dt);
                out.signals[SIGMA][i] = self.ism[i].sigma;
                out.signals[U_EQ][i] = self.ism[i].u_eq;
            }
            out.v[i] = u + out.signals[U_ISM][i];
            out.v_eq[i] = u + out.signals[U_EQ][i];
        }
        inverse_dynamics_torque(&*self.nominal, &x.q, &x.qd, &out.v, &mut out.tau);
    }
}
