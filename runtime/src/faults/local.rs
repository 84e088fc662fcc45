//! Faults a process applies to itself at the plan's simulated times: compute delay of its loop,
//! a frozen or noisy sensor, payload and disturbance steps. All decided by simulated time, so
//! both clocks apply them at the same tick.

use crate::config::{FaultKind, FaultSpec, Scenario};
use crate::rng::SplitMix64;
use crate::wire::{JointState, MAX_DOF};

/// The faults of the plan that `pick` selects, with their indices.
fn select(s: &Scenario, pick: impl Fn(&FaultSpec) -> bool) -> Vec<(usize, FaultSpec)> {
    s.faults
        .iter()
        .enumerate()
        .filter(|(_, f)| pick(f))
        .map(|(i, f)| (i, f.clone()))
        .collect()
}

/// `delay` faults of one loop: extra compute per cycle while active.
#[derive(Debug, Clone, Default)]
pub struct ComputeDelay {
    rules: Vec<(usize, FaultSpec)>,
    /// Cycles that carried the extra compute.
    pub delayed_cycles: u64,
}

impl ComputeDelay {
    /// The `delay` faults that target `role` (`fast` or `slow`).
    pub fn for_loop(s: &Scenario, role: &str) -> Self {
        ComputeDelay {
            rules: select(s, |f| f.kind == FaultKind::Delay && f.target == role),
            delayed_cycles: 0,
        }
    }

    /// Extra compute for the cycle at simulated time `t_ns`, ns (0 when none is active).
    pub fn extra_ns(&self, t_ns: u64) -> u64 {
        self.rules
            .iter()
            .filter(|(_, f)| f.active_at(t_ns))
            .map(|(_, f)| (f.delay_ms * 1e6).round() as u64)
            .sum()
    }

    /// Burn `extra_ns` of CPU (realtime: the loop really is late), and count the cycle.
    pub fn burn(&mut self, extra_ns: u64) {
        if extra_ns == 0 {
            return;
        }
        self.delayed_cycles += 1;
        let until = crate::time::monotonic_ns() + extra_ns;
        while crate::time::monotonic_ns() < until {
            core::hint::spin_loop();
        }
    }
}

/// Sensor faults of the plant: `freeze` and `noise_burst`.
#[derive(Debug, Clone)]
pub struct SensorFaults {
    rules: Vec<(usize, FaultSpec)>,
    frozen: Option<([f64; MAX_DOF], [f64; MAX_DOF])>,
    rng: SplitMix64,
    /// States published frozen.
    pub frozen_samples: u64,
    /// States published with burst noise.
    pub noisy_samples: u64,
}

impl SensorFaults {
    /// The plan's sensor faults.
    pub fn from_scenario(s: &Scenario) -> Self {
        SensorFaults {
            rules: select(s, |f| {
                matches!(f.kind, FaultKind::Freeze | FaultKind::NoiseBurst)
            }),
            frozen: None,
            rng: SplitMix64::new(s.scenario.seed, 0x5e50),
            frozen_samples: 0,
            noisy_samples: 0,
        }
    }

    /// Apply the active sensor faults to a measured state about to be published.
    pub fn apply(&mut self, state: &mut JointState) {
        if self.rules.is_empty() {
            return;
        }
        let t = state.header.sample_time_ns;
        let n = state.dof as usize;
        let mut freeze = false;
        for (_, f) in &self.rules {
            if !f.active_at(t) {
                continue;
            }
            match f.kind {
                FaultKind::Freeze => freeze = true,
                _ => {
                    for i in 0..n.min(f.magnitude.len()) {
                        state.q[i] += f.magnitude[i] * self.rng.gaussian();
                    }
                    self.noisy_samples += 1;
                }
            }
        }
        if freeze {
            let (q, qd) = *self.frozen.get_or_insert((state.q, state.qd));
            state.q = q;
            state.qd = qd;
            self.frozen_samples += 1;
        } else {
            self.frozen = None;
        }
    }
}

/// A step the plant takes at a fault time: a new payload or an added disturbance.
#[derive(Debug, Clone, PartialEq)]
pub enum PlantStep {
    /// The payload becomes this many kg.
    Payload(f64),
    /// A disturbance: amplitude per joint (rad/s²), frequency (0: step), end time (ns).
    Disturbance {
        /// Amplitude per joint (the first `dof` used).
        amplitude: [f64; MAX_DOF],
        /// 0 for a step.
        frequency_hz: f64,
        /// Start, ns of simulated time.
        from_ns: u64,
        /// End, ns of simulated time (`u64::MAX`: to the end).
        to_ns: u64,
    },
}

/// The plan's payload and disturbance faults, each fired once at its time.
#[derive(Debug, Clone, Default)]
pub struct PlantSteps {
    pending: Vec<(usize, FaultSpec)>,
}

impl PlantSteps {
    /// The plan's physics faults.
    pub fn from_scenario(s: &Scenario) -> Self {
        PlantSteps {
            pending: select(s, |f| {
                matches!(f.kind, FaultKind::Payload | FaultKind::Disturbance)
            }),
        }
    }

    /// The next step due at simulated time `t_ns`, with its plan index (call until `None`).
    /// Allocation-free: it runs inside the plant's loop.
    pub fn due(&mut self, t_ns: u64) -> Option<(usize, PlantStep)> {
        let pos = self.pending.iter().position(|(_, f)| f.at_ns() <= t_ns)?;
        let (i, f) = self.pending.swap_remove(pos);
        let step = match f.kind {
            FaultKind::Payload => PlantStep::Payload(f.magnitude.first().copied().unwrap_or(0.0)),
            _ => PlantStep::Disturbance {
                amplitude: {
                    let mut a = [0.0; MAX_DOF];
                    for (d, m) in a.iter_mut().zip(&f.magnitude) {
                        *d = *m;
                    }
                    a
                },
                frequency_hz: f.frequency_hz,
                from_ns: f.at_ns(),
                to_ns: f.end_ns(),
            },
        };
        Some((i, step))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::parse_fault_arg;

    fn scenario(faults: &[&str]) -> Scenario {
        let mut s = Scenario::from_toml(
            &std::fs::read_to_string(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../config/double-integrator.toml"
            ))
            .unwrap(),
        )
        .unwrap();
        s.faults = faults.iter().map(|f| parse_fault_arg(f).unwrap()).collect();
        s
    }

    fn state(tick: u64, q: f64) -> JointState {
        let mut st = JointState {
            dof: 3,
            ..Default::default()
        };
        st.header.tick = tick;
        st.header.sample_time_ns = tick * 1_000_000;
        st.q[0] = q;
        st.qd[0] = 1.0;
        st
    }

    #[test]
    fn a_frozen_sensor_repeats_the_first_frozen_reading_with_fresh_stamps() {
        let mut f = SensorFaults::from_scenario(&scenario(&[
            "kind=freeze,target=plant,at_s=1,duration_s=0.01",
        ]));
        let mut a = state(999, 0.5);
        f.apply(&mut a);
        assert_eq!(a.q[0], 0.5);
        let mut b = state(1000, 0.6);
        f.apply(&mut b);
        let mut c = state(1005, 0.7);
        f.apply(&mut c);
        assert_eq!((b.q[0], c.q[0], c.header.tick), (0.6, 0.6, 1005));
        let mut d = state(1010, 0.8);
        f.apply(&mut d);
        assert_eq!(d.q[0], 0.8);
        assert_eq!(f.frozen_samples, 2);
    }

    #[test]
    fn delays_and_steps_fire_in_their_windows() {
        let s = scenario(&[
            "kind=delay,target=slow,at_s=1,duration_s=0.5,delay_ms=30",
            "kind=disturbance,target=plant,at_s=2,magnitude=[1, 0, 0]",
        ]);
        let d = ComputeDelay::for_loop(&s, "slow");
        assert_eq!(d.extra_ns(900_000_000), 0);
        assert_eq!(d.extra_ns(1_000_000_000), 30_000_000);
        assert_eq!(
            ComputeDelay::for_loop(&s, "fast").extra_ns(1_000_000_000),
            0
        );
        let mut p = PlantSteps::from_scenario(&s);
        assert!(p.due(1_999_000_000).is_none());
        let (i, step) = p.due(2_000_000_000).unwrap();
        assert_eq!(i, 1);
        assert!(matches!(
            step,
            PlantStep::Disturbance {
                to_ns: u64::MAX,
                ..
            }
        ));
        assert!(p.due(3_000_000_000).is_none());
    }
}
