//! Bad messages on purpose: `corrupt` faults, applied by the sender so that what stops them is
//! the receivers' validation, across the process boundary, as with a real faulty peer.

use crate::channels::{ChannelError, Loan, Topic, Writer};
use crate::config::{Corruption, FaultKind, FaultSpec, Scenario};
use crate::wire::{Header, JointCommand, JointState, Plan};

/// A message type the corruptor knows how to damage.
pub trait Corruptible {
    /// The first value a receiver would act on.
    fn first_value(&mut self) -> &mut f64;
    /// The joint count field.
    fn dof_field(&mut self) -> &mut u32;
}

impl Corruptible for JointState {
    fn first_value(&mut self) -> &mut f64 {
        &mut self.q[0]
    }
    fn dof_field(&mut self) -> &mut u32 {
        &mut self.dof
    }
}

impl Corruptible for JointCommand {
    fn first_value(&mut self) -> &mut f64 {
        &mut self.tau[0]
    }
    fn dof_field(&mut self) -> &mut u32 {
        &mut self.inputs
    }
}

impl Corruptible for Plan {
    fn first_value(&mut self) -> &mut f64 {
        &mut self.u[0][0]
    }
    fn dof_field(&mut self) -> &mut u32 {
        &mut self.dof
    }
}

/// The `corrupt` faults of one channel, on its sending side.
#[derive(Debug, Clone, Default)]
pub struct Corruptor {
    rules: Vec<(usize, FaultSpec)>,
    seed: u64,
    /// Messages sent corrupted (each one a receiver must reject).
    pub corrupted: u64,
}

impl Corruptor {
    /// The `corrupt` faults of `channel` in the scenario's plan.
    pub fn for_channel(s: &Scenario, channel: &str) -> Self {
        Corruptor {
            rules: s
                .faults
                .iter()
                .enumerate()
                .filter(|(_, f)| f.kind == FaultKind::Corrupt && f.target == channel)
                .map(|(i, f)| (i, f.clone()))
                .collect(),
            seed: s.scenario.seed,
            corrupted: 0,
        }
    }

    /// The corruption for the message stamped `header` (tick and sample time), if hit.
    pub fn pick(&self, header: &Header) -> Option<Corruption> {
        self.rules.iter().find_map(|(i, f)| {
            (f.active_at(header.sample_time_ns) && f.hits(self.seed, *i, header.tick))
                .then_some(f.corruption)
        })
    }

    /// Send the loaned `msg` on `writer`, corrupted in place first if the plan says so.
    /// Returns the header as sent.
    pub fn send<T>(
        &mut self,
        writer: &mut Writer<T>,
        mut msg: Loan<T>,
    ) -> Result<Header, ChannelError>
    where
        T: Topic + Corruptible,
    {
        let Some(how) = self.pick(msg.header()) else {
            return writer.send(msg);
        };
        match how {
            Corruption::Nan => *msg.first_value() = f64::NAN,
            Corruption::Huge => *msg.first_value() = 1e30,
            Corruption::WrongDof => *msg.dof_field() += 1,
            Corruption::StaleSeq => {
                let (sent, stale) = writer.send_replayed(msg)?;
                self.corrupted += stale as u64;
                return Ok(sent);
            }
        }
        self.corrupted += 1;
        writer.send(msg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::parse_fault_arg;
    use crate::wire::validate::{Expect, Validate};
    use crate::wire::Role;

    #[test]
    fn every_corruption_is_rejected_by_validation() {
        let expect = Expect {
            run_id: 7,
            source: Some(Role::Fast),
            dims: crate::wire::Dims::full(3),
        };
        for (how, damage) in [
            (Corruption::Nan, 0),
            (Corruption::Huge, 1),
            (Corruption::WrongDof, 2),
        ] {
            let mut c = JointCommand {
                header: Header::new(Role::Fast, 7),
                inputs: 3,
                ..Default::default()
            };
            assert_eq!(c.validate(&expect), Ok(()));
            match damage {
                0 => *c.first_value() = f64::NAN,
                1 => *c.first_value() = 1e30,
                _ => *c.dof_field() += 1,
            }
            assert!(c.validate(&expect).is_err(), "{how:?} passed validation");
        }
    }

    #[test]
    fn the_plan_picks_messages_in_its_window_only() {
        let mut s = crate::config::Scenario::from_toml(
            &std::fs::read_to_string(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../config/double-integrator.toml"
            ))
            .unwrap(),
        )
        .unwrap();
        s.faults = vec![parse_fault_arg(
            "kind=corrupt,target=command,at_s=1,duration_s=0.1,corruption=huge",
        )
        .unwrap()];
        let c = Corruptor::for_channel(&s, "command");
        let h = |tick: u64| Header {
            tick,
            sample_time_ns: tick * 1_000_000,
            ..Default::default()
        };
        assert_eq!(c.pick(&h(999)), None);
        assert_eq!(c.pick(&h(1000)), Some(Corruption::Huge));
        assert_eq!(c.pick(&h(1100)), None);
        assert!(Corruptor::for_channel(&s, "state").pick(&h(1000)).is_none());
    }
}
