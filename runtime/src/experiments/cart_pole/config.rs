//! The cart-pole's sections: the machine (`[robot.cart_pole]`, `[nominal.cart_pole]`), the
//! balancing law's weights (`[fast.cart_pole_lqr]`) and the cart's move
//! (`[slow.cart_move]`), each parsed and checked here.

use crate::config::{ConfigError, PluginSections};
use serde::{Deserialize, Serialize};

/// `[robot.cart_pole]` (and `[nominal.cart_pole]`): a cart on a rail, pushed by one force,
/// with a pole hinged on it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CartPoleSection {
    /// Mass of the cart, kg.
    pub cart_mass: f64,
    /// Mass of the pole, kg.
    pub pole_mass: f64,
    /// Distance from the hinge to the pole's centre of mass, m.
    pub pole_com: f64,
    /// The pole's moment of inertia about its centre of mass, kg·m² (m L²/12 for a uniform
    /// rod of length L, 0 for a point mass).
    pub pole_inertia: f64,
    /// Gravity, m/s² (down; the pole's angle is measured from upright).
    pub gravity: f64,
}

/// `[fast.cart_pole_lqr]`: the weights of the balancing law's discrete LQ design on the
/// linearisation about upright, state `x = (x_cart, θ, ẋ_cart, θ̇)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LqrSection {
    /// State weights, diag(Q): cart position (1/m²), pole angle (1/rad²), cart velocity,
    /// pole rate.
    pub q: [f64; 4],
    /// Input weight R (1/N²).
    pub r: f64,
}

/// `[slow.cart_move]`: the cart's reference, a quintic (rest to rest) from where it starts to
/// `to_m`, the pole upright throughout.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MoveSection {
    /// Where the cart goes, m.
    pub to_m: f64,
    /// When the move starts, s.
    pub start_s: f64,
    /// How long it takes, s.
    pub duration_s: f64,
}

fn finite_positive(field: String, x: f64, unit: &str) -> Result<(), ConfigError> {
    match x.is_finite() && x > 0.0 {
        true => Ok(()),
        false => Err(ConfigError::invalid(
            field,
            x,
            format!("must be finite and > 0 ({unit})"),
        )),
    }
}

/// `[<section>.cart_pole]` of `plugins`, checked (errors name the field).
pub fn cart_pole(plugins: &PluginSections, section: &str) -> Result<CartPoleSection, ConfigError> {
    let c: CartPoleSection = plugins.parse(section, "cart_pole")?.ok_or_else(|| {
        ConfigError::missing(
            format!("{section}.cart_pole"),
            "model = \"cart_pole\" needs [cart_pole] with cart_mass, pole_mass, pole_com, pole_inertia, gravity",
        )
    })?;
    let field = |name: &str| format!("{section}.cart_pole.{name}");
    finite_positive(field("cart_mass"), c.cart_mass, "kg")?;
    finite_positive(field("pole_mass"), c.pole_mass, "kg")?;
    finite_positive(field("pole_com"), c.pole_com, "m")?;
    finite_positive(field("gravity"), c.gravity, "m/s²")?;
    if !(c.pole_inertia.is_finite() && c.pole_inertia >= 0.0) {
        return Err(ConfigError::invalid(
            field("pole_inertia"),
            c.pole_inertia,
            "must be finite and ≥ 0 (kg·m²)",
        ));
    }
    Ok(c)
}

/// `[fast.cart_pole_lqr]` of `plugins`, checked.
pub fn lqr(plugins: &PluginSections) -> Result<LqrSection, ConfigError> {
    let l: LqrSection = plugins.parse("fast", "cart_pole_lqr")?.ok_or_else(|| {
        ConfigError::missing(
            "fast.cart_pole_lqr",
            "law = \"cart_pole_lqr\" needs a [fast.cart_pole_lqr] table (q, r)",
        )
    })?;
    if let Some((i, w)) =
        l.q.iter()
            .enumerate()
            .find(|(_, w)| !(w.is_finite() && **w >= 0.0))
    {
        return Err(ConfigError::invalid(
            format!("fast.cart_pole_lqr.q[{i}]"),
            w,
            "must be finite and ≥ 0",
        ));
    }
    if l.q[1] == 0.0 {
        // Without a weight on the angle the design may let the pole fall slowly.
        return Err(ConfigError::invalid(
            "fast.cart_pole_lqr.q[1]",
            l.q[1],
            "the pole angle's weight must be > 0",
        ));
    }
    finite_positive("fast.cart_pole_lqr.r".into(), l.r, "1/N²")?;
    Ok(l)
}

/// `[slow.cart_move]` of `plugins`, checked.
pub fn cart_move(plugins: &PluginSections) -> Result<MoveSection, ConfigError> {
    let m: MoveSection = plugins.parse("slow", "cart_move")?.ok_or_else(|| {
        ConfigError::invalid(
            "slow.reference",
            "cart_move",
            "needs a [slow.cart_move] table (to_m, start_s, duration_s)",
        )
    })?;
    if !m.to_m.is_finite() {
        return Err(ConfigError::invalid(
            "slow.cart_move.to_m",
            m.to_m,
            "must be finite",
        ));
    }
    if !(m.start_s.is_finite() && m.start_s >= 0.0) {
        return Err(ConfigError::invalid(
            "slow.cart_move.start_s",
            m.start_s,
            "must be finite and ≥ 0 (s)",
        ));
    }
    finite_positive("slow.cart_move.duration_s".into(), m.duration_s, "s")?;
    Ok(m)
}

/// The check of a present `[<section>.cart_pole]`.
pub fn check_cart_pole(plugins: &PluginSections, section: &str) -> Result<(), ConfigError> {
    cart_pole(plugins, section).map(|_| ())
}

/// The check of a present `[fast.cart_pole_lqr]`.
pub fn check_lqr(plugins: &PluginSections, _parent: &str) -> Result<(), ConfigError> {
    lqr(plugins).map(|_| ())
}

/// The check of a present `[slow.cart_move]`.
pub fn check_cart_move(plugins: &PluginSections, _parent: &str) -> Result<(), ConfigError> {
    cart_move(plugins).map(|_| ())
}
