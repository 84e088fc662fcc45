//! `cart_pole_lqr`: the pole balanced upright while the cart tracks its reference, by the
//! discrete LQ gain of the nominal cart-pole sampled at the fast loop's period
//! ([`super::lqr::Balance`], weights `[fast.cart_pole_lqr]`): `u = −K (x − x_ref)` with
//! `x = (x_cart, θ, ẋ_cart, θ̇)` and `x_ref` the reference's position and velocity of both
//! coordinates. Its output: the cart force; its signals: the state error and the linear
//! loop's cost-to-go `x̃ᵀ P x̃` (a Lyapunov function of the sampled linear loop, so it falls
//! each period near upright and tells how far the run went from where the design holds).

use super::config::lqr;
use super::lqr::{Balance, State};
use super::model;
use crate::config::ConfigError;
use crate::tasks::laws::{Law, LawInput, LawOutput};
use crate::tasks::{Setup, Task, Tick};
use crate::wire::{Lanes, Signal};

/// What the law publishes.
pub const SIGNALS: &[Signal] = &[
    Signal {
        name: "state_error",
        unit: "m|rad|m/s|rad/s",
        about: "x − x_ref: cart position, pole angle, cart velocity, pole rate",
        lanes: Lanes::Fixed(4),
    },
    Signal {
        name: "cost_to_go",
        unit: "(as x̃ᵀQx̃)",
        about: "the sampled linear loop's cost-to-go x̃ᵀ P x̃ (P from the Riccati equation)",
        lanes: Lanes::Fixed(1),
    },
];
const STATE_ERROR: usize = 0;
const COST_TO_GO: usize = 1;

/// The design of a setup: `[fast.cart_pole_lqr]` on the nominal cart-pole at the fast
/// loop's period; errors name the field.
pub fn design_of(setup: &Setup<'_>) -> Result<Balance, ConfigError> {
    let s = setup.scenario;
    let weights = lqr(&s.fast.plugins)?;
    let spec = s.nominal_model();
    let where_ = setup.nominal_section();
    if spec.model != "cart_pole" {
        return Err(ConfigError::invalid(
            format!("{where_}.model"),
            &spec.model,
            "law = \"cart_pole_lqr\" balances model = \"cart_pole\"",
        ));
    }
    let params = model::params(&spec, where_)?;
    let period = s.fast.timing.period_us as f64 * 1e-6;
    Balance::design(&params, period, weights.q, weights.r)
        .map_err(|e| ConfigError::invalid("fast.cart_pole_lqr", "", e.to_string()))
}

/// The balancing law.
pub struct BalanceLaw {
    design: Balance,
}

/// Build from `[fast.cart_pole_lqr]` and the nominal model.
pub fn build(setup: &Setup<'_>) -> Result<Box<dyn Law>, ConfigError> {
    Ok(Box::new(BalanceLaw {
        design: design_of(setup)?,
    }))
}

/// The state error `x − x_ref` of a measured state against a reference point.
pub fn state_error(q: &[f64], qd: &[f64], q_ref: &[f64], qd_ref: &[f64]) -> State {
    State::new(
        q[0] - q_ref[0],
        q[1] - q_ref[1],
        qd[0] - qd_ref[0],
        qd[1] - qd_ref[1],
    )
}

impl Task for BalanceLaw {
    type Input = LawInput;
    type Output = LawOutput;

    fn step(&mut self, _tick: Tick, x: &LawInput, out: &mut LawOutput) {
        let r = &x.reference;
        let e = state_error(&x.q, &x.qd, &r.q_ref, &r.qd_ref);
        out.tau[0] = self.design.input(&e);
        out.signals[STATE_ERROR][..4].copy_from_slice(e.as_slice());
        out.signals[COST_TO_GO][0] = self.design.cost_to_go(&e);
    }
}
