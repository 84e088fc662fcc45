//! What a fast-loop law publishes beside the commanded acceleration: up to [`LAW_SIGNALS`]
//! signals of its own on the telemetry channel, each declared by the law with its name, unit
//! and meaning. The recording's schema, its CSV columns, the live view and the report name
//! them as the law does (`sigma`, `u_ism`, `u_eq` for the sliding mode; `chain_error`,
//! `lyapunov` for backstepping; ...); the message carries only the numbers.

use super::Dims;

/// Signals a law may publish.
pub const LAW_SIGNALS: usize = 3;

/// How many values one signal has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lanes {
    /// One per coordinate (n).
    Coordinates,
    /// One per actuator input (m).
    Inputs,
    /// A fixed number (a chain's states, a scalar).
    Fixed(usize),
}

impl Lanes {
    /// The values of the signal in a run of `dims`, at most the wire's capacity.
    pub fn count(self, dims: Dims) -> usize {
        let n = match self {
            Lanes::Coordinates => dims.coordinates as usize,
            Lanes::Inputs => dims.inputs as usize,
            Lanes::Fixed(k) => k,
        };
        n.min(crate::dims::MAX_DOF)
    }
}

/// One signal of a law, as it declares it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Signal {
    /// Its name in the recording (a JSON key: lower case, digits and `_`).
    pub name: &'static str,
    /// Its unit (`rad/s|m/s`: rad/s for a revolute coordinate, m/s for a prismatic or modal
    /// one).
    pub unit: &'static str,
    /// What it is, in one line.
    pub about: &'static str,
    /// How many values it has.
    pub lanes: Lanes,
}

/// The names a telemetry record uses besides its own (`v`, `e`, ...): a signal may not take
/// one of these.
pub const TELEMETRY_FIELDS: [&str; 14] = [
    "dof",
    "e",
    "flag_names",
    "flags",
    "header",
    "publish_ns",
    "q_ref",
    "qd_ref",
    "stamp",
    "t_s",
    "v",
    "v_eq",
    "tick",
    "seq",
];

/// Why a law's signals cannot be recorded: a name taken twice or by a field of the record, a
/// name that is not a plain key, more than [`LAW_SIGNALS`].
pub fn check_signals(signals: &[Signal]) -> Result<(), String> {
    if signals.len() > LAW_SIGNALS {
        return Err(format!(
            "{} signals: the telemetry carries at most {LAW_SIGNALS}",
            signals.len()
        ));
    }
    for (i, s) in signals.iter().enumerate() {
        let plain = !s.name.is_empty()
            && s.name
                .chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_');
        if !plain {
            return Err(format!(
                "signal {:?}: a name is lower case, digits and _",
                s.name
            ));
        }
        if TELEMETRY_FIELDS.contains(&s.name) {
            return Err(format!(
                "signal {:?}: the record has a field of that name",
                s.name
            ));
        }
        if signals[..i].iter().any(|o| o.name == s.name) {
            return Err(format!("signal {:?} is declared twice", s.name));
        }
    }
    Ok(())
}
