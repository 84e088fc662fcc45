//! Validation of received messages: what a receiver checks before it lets a value near a torque.

use super::messages::*;

/// Largest magnitude accepted for any floating-point field. Finite but absurd values (a
/// corrupted `1e30`) are as dangerous as NaN; no joint quantity of an arm comes near this.
pub const MAX_ABS_VALUE: f64 = 1.0e6;

/// Why a message was rejected. Each variant names the field and the value.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum Reject {
    /// Written by a binary with another wire layout.
    #[error("schema version {found}, expected {expected}")]
    Schema {
        /// Version in the message.
        found: u32,
        /// Version of this binary.
        expected: u32,
    },
    /// Belongs to another run.
    #[error("run id {found:#x}, expected {expected:#x}")]
    RunId {
        /// Run id in the message.
        found: u64,
        /// Run id of this process.
        expected: u64,
    },
    /// Published by a role that does not write this channel.
    #[error("source {found}, expected {expected}")]
    Source {
        /// Source code in the message.
        found: u32,
        /// Expected source code.
        expected: u32,
    },
    /// A count of coordinates or inputs differs from the configured one.
    #[error("count {found}, expected {expected}")]
    Dof {
        /// Dof in the message.
        found: u32,
        /// Configured dof.
        expected: u32,
    },
    /// A value is NaN or infinite.
    #[error("{field}[{index}] is not finite ({value})")]
    NonFinite {
        /// Field name.
        field: &'static str,
        /// Index in the field.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A value is finite but beyond [`MAX_ABS_VALUE`].
    #[error("{field}[{index}] = {value:e} exceeds the magnitude bound {MAX_ABS_VALUE:e}")]
    OutOfRange {
        /// Field name.
        field: &'static str,
        /// Index in the field.
        index: usize,
        /// The value.
        value: f64,
    },
    /// Sequence number not after the last accepted one from the same writer.
    #[error("seq {found} not after the last accepted seq {last}")]
    StaleSeq {
        /// Seq in the message.
        found: u64,
        /// Last accepted seq.
        last: u64,
    },
    /// A structural field of a plan is out of range.
    #[error("plan {field} = {value} is out of range")]
    BadPlan {
        /// Field name.
        field: &'static str,
        /// The value.
        value: u64,
    },
}

impl Reject {
    /// Number of reject kinds (size of [`RejectCounters`]).
    pub const KINDS: usize = 8;
    /// Names of the kinds, indexed by [`Reject::code`].
    pub const NAMES: [&'static str; Reject::KINDS] = [
        "schema",
        "run_id",
        "source",
        "dof",
        "non_finite",
        "out_of_range",
        "stale_seq",
        "bad_plan",
    ];

    /// Index of the kind, for counters and fault events.
    pub fn code(&self) -> usize {
        match self {
            Reject::Schema { .. } => 0,
            Reject::RunId { .. } => 1,
            Reject::Source { .. } => 2,
            Reject::Dof { .. } => 3,
            Reject::NonFinite { .. } => 4,
            Reject::OutOfRange { .. } => 5,
            Reject::StaleSeq { .. } => 6,
            Reject::BadPlan { .. } => 7,
        }
    }

    /// The offending value as a number, for the fault event.
    pub fn value(&self) -> f64 {
        match *self {
            Reject::Schema { found, .. } => found as f64,
            Reject::RunId { found, .. } => found as f64,
            Reject::Source { found, .. } => found as f64,
            Reject::Dof { found, .. } => found as f64,
            Reject::NonFinite { value, .. } | Reject::OutOfRange { value, .. } => value,
            Reject::StaleSeq { found, .. } => found as f64,
            Reject::BadPlan { value, .. } => value as f64,
        }
    }
}

/// Rejects counted per kind. Plain integers: counting never allocates.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RejectCounters {
    /// Count per [`Reject::code`].
    pub by_kind: [u64; Reject::KINDS],
}

impl RejectCounters {
    /// Count one reject.
    pub fn count(&mut self, reject: &Reject) {
        self.by_kind[reject.code()] += 1;
    }

    /// All rejects.
    pub fn total(&self) -> u64 {
        self.by_kind.iter().sum()
    }

    /// Add another set of counters.
    pub fn merge(&mut self, other: &RejectCounters) {
        for (a, b) in self.by_kind.iter_mut().zip(other.by_kind.iter()) {
            *a += *b;
        }
    }
}

/// What a receiver expects of every message on a channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Expect {
    /// Run id of this run.
    pub run_id: u64,
    /// Role that writes the channel, or `None` for channels any role writes.
    pub source: Option<Role>,
    /// Configured coordinates and inputs, for payloads that carry them.
    pub dims: super::Dims,
}

/// A payload a receiver can check.
pub trait Validate {
    /// The common header.
    fn header(&self) -> &Header;
    /// Checks beyond the header (dof, values). Must not allocate.
    fn validate_payload(&self, expect: &Expect) -> Result<(), Reject>;

    /// Full check of header and payload; sequence order is the reader's job.
    fn validate(&self, expect: &Expect) -> Result<(), Reject> {
        let h = self.header();
        if h.schema != SCHEMA_VERSION {
            return Err(Reject::Schema {
                found: h.schema,
                expected: SCHEMA_VERSION,
            });
        }
        if h.run_id != expect.run_id {
            return Err(Reject::RunId {
                found: h.run_id,
                expected: expect.run_id,
            });
        }
        if let Some(src) = expect.source {
            if h.source != src.code() {
                return Err(Reject::Source {
                    found: h.source,
                    expected: src.code(),
                });
            }
        }
        self.validate_payload(expect)
    }
}

fn check_count(found: u32, expected: u32) -> Result<usize, Reject> {
    if found != expected || found as usize > MAX_DOF || found == 0 {
        return Err(Reject::Dof { found, expected });
    }
    Ok(found as usize)
}

fn check_dof(found: u32, expect: &Expect) -> Result<usize, Reject> {
    check_count(found, expect.dims.coordinates)
}

/// Check the first `n` values of a field: finite and within [`MAX_ABS_VALUE`].
pub fn check_values(field: &'static str, values: &[f64], n: usize) -> Result<(), Reject> {
    for (index, &value) in values.iter().take(n).enumerate() {
        if !value.is_finite() {
            return Err(Reject::NonFinite {
                field,
                index,
                value,
            });
        }
        if value.abs() > MAX_ABS_VALUE {
            return Err(Reject::OutOfRange {
                field,
                index,
                value,
            });
        }
    }
    Ok(())
}

impl Validate for JointState {
    fn header(&self) -> &Header {
        &self.header
    }
    fn validate_payload(&self, expect: &Expect) -> Result<(), Reject> {
        let n = check_dof(self.dof, expect)?;
        let m = check_count(self.inputs, expect.dims.inputs)?;
        check_values("q", &self.q, n)?;
        check_values("qd", &self.qd, n)?;
        check_values("tau_applied", &self.tau_applied, m)
    }
}

impl Validate for JointCommand {
    fn header(&self) -> &Header {
        &self.header
    }
    fn validate_payload(&self, expect: &Expect) -> Result<(), Reject> {
        let m = check_count(self.inputs, expect.dims.inputs)?;
        check_values("tau", &self.tau, m)
    }
}

impl Validate for Plan {
    fn header(&self) -> &Header {
        &self.header
    }
    fn validate_payload(&self, expect: &Expect) -> Result<(), Reject> {
        let n = check_dof(self.dof, expect)?;
        if self.steps == 0 || self.steps as usize > MAX_PLAN_STEPS {
            return Err(Reject::BadPlan {
                field: "steps",
                value: self.steps as u64,
            });
        }
        if self.step_ns == 0 {
            return Err(Reject::BadPlan {
                field: "step_ns",
                value: 0,
            });
        }
        let steps = self.steps as usize;
        for j in 0..steps {
            check_values("u", &self.u[j], n)?;
            check_values("u_ref", &self.u_ref[j], n)?;
        }
        for j in 0..=steps {
            check_values("q", &self.q[j], n)?;
            check_values("qd", &self.qd[j], n)?;
            check_values("q_ref", &self.q_ref[j], n)?;
            check_values("qd_ref", &self.qd_ref[j], n)?;
        }
        Ok(())
    }
}

impl Validate for Telemetry {
    fn header(&self) -> &Header {
        &self.header
    }
    fn validate_payload(&self, expect: &Expect) -> Result<(), Reject> {
        let n = check_dof(self.dof, expect)?;
        check_values("q_ref", &self.q_ref, n)?;
        check_values("v", &self.v, n)
    }
}

/// Payloads without joint values: only the header is checked.
macro_rules! header_only {
    ($($t:ty),*) => {$(
        impl Validate for $t {
            fn header(&self) -> &Header {
                &self.header
            }
            fn validate_payload(&self, _expect: &Expect) -> Result<(), Reject> {
                Ok(())
            }
        }
    )*};
}
header_only!(LoopStats, Heartbeat, Lifecycle);

impl Validate for FaultEvent {
    fn header(&self) -> &Header {
        &self.header
    }
    fn validate_payload(&self, _expect: &Expect) -> Result<(), Reject> {
        // The value of a fault event may legitimately be the NaN that caused it.
        Ok(())
    }
}

/// Writers tracked per channel (one per role plus restarts); the oldest is forgotten beyond it.
const TRACKED_WRITERS: usize = 8;

/// Tracks the sequence order of each writer (identified by its pid) on one channel.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SeqTracker {
    writers: [Option<(u32, u64)>; TRACKED_WRITERS],
    next_slot: usize,
}

impl SeqTracker {
    /// Accept `header` if its seq is after the last accepted one of the same writer. A new pid is
    /// a restarted (or another) writer and starts its own sequence. Returns the number of
    /// sequence numbers skipped (messages this reader never saw).
    pub fn accept(&mut self, header: &Header) -> Result<u64, Reject> {
        let slot = self
            .writers
            .iter()
            .position(|w| matches!(w, Some((pid, _)) if *pid == header.pid));
        match slot {
            Some(i) => {
                let last = self.writers[i].map(|(_, s)| s).unwrap_or(0);
                if header.seq <= last {
                    return Err(Reject::StaleSeq {
                        found: header.seq,
                        last,
                    });
                }
                self.writers[i] = Some((header.pid, header.seq));
                Ok(header.seq - last - 1)
            }
            None => {
                self.writers[self.next_slot] = Some((header.pid, header.seq));
                self.next_slot = (self.next_slot + 1) % TRACKED_WRITERS;
                Ok(0)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const RUN: u64 = 0xC0FFEE;

    fn expect() -> Expect {
        Expect {
            run_id: RUN,
            source: Some(Role::Plant),
            dims: crate::wire::Dims::full(3),
        }
    }

    fn good_state() -> JointState {
        let mut s = JointState {
            header: Header::new(Role::Plant, RUN),
            dof: 3,
            inputs: 3,
            ..Default::default()
        };
        s.q[..3].copy_from_slice(&[0.1, 0.2, 0.3]);
        s
    }

    #[test]
    fn a_good_state_passes() {
        assert_eq!(good_state().validate(&expect()), Ok(()));
    }

    #[test]
    fn each_bad_header_is_rejected_with_its_kind() {
        let mut s = good_state();
        s.header.schema = 99;
        assert!(matches!(
            s.validate(&expect()),
            Err(Reject::Schema { found: 99, .. })
        ));

        let mut s = good_state();
        s.header.run_id = 7;
        assert!(matches!(
            s.validate(&expect()),
            Err(Reject::RunId { found: 7, .. })
        ));

        let mut s = good_state();
        s.header.source = Role::Fast.code();
        assert!(matches!(s.validate(&expect()), Err(Reject::Source { .. })));
    }

    #[test]
    fn wrong_dof_is_rejected_including_zero_and_overflow() {
        for dof in [0u32, 2, 4, 17, u32::MAX] {
            let mut s = good_state();
            s.dof = dof;
            assert!(
                matches!(s.validate(&expect()), Err(Reject::Dof { found, .. }) if found == dof),
                "dof {dof}"
            );
        }
    }

    #[test]
    fn nan_inf_and_huge_values_are_rejected_naming_field_and_index() {
        let mut s = good_state();
        s.qd[2] = f64::NAN;
        let err = s.validate(&expect()).unwrap_err();
        assert!(matches!(
            err,
            Reject::NonFinite {
                field: "qd",
                index: 2,
                ..
            }
        ));
        assert!(err.to_string().contains("qd[2]"));

        let mut s = good_state();
        s.q[1] = f64::NEG_INFINITY;
        assert!(matches!(
            s.validate(&expect()),
            Err(Reject::NonFinite {
                field: "q",
                index: 1,
                ..
            })
        ));

        let mut s = good_state();
        s.q[0] = 1e30;
        assert!(matches!(
            s.validate(&expect()),
            Err(Reject::OutOfRange {
                field: "q",
                index: 0,
                ..
            })
        ));
    }

    #[test]
    fn values_beyond_dof_are_not_inspected() {
        let mut s = good_state();
        s.q[10] = f64::NAN;
        assert_eq!(s.validate(&expect()), Ok(()));
    }

    #[test]
    fn bad_command_and_plan_fields_are_rejected() {
        let e = Expect {
            source: Some(Role::Fast),
            ..expect()
        };
        let mut c = JointCommand {
            header: Header::new(Role::Fast, RUN),
            inputs: 3,
            ..Default::default()
        };
        assert_eq!(c.validate(&e), Ok(()));
        c.tau[1] = f64::NAN;
        assert!(matches!(
            c.validate(&e),
            Err(Reject::NonFinite {
                field: "tau",
                index: 1,
                ..
            })
        ));

        let e = Expect {
            source: Some(Role::Slow),
            ..expect()
        };
        let mut p = Plan {
            header: Header::new(Role::Slow, RUN),
            dof: 3,
            steps: 4,
            step_ns: 10_000_000,
            ..Default::default()
        };
        assert_eq!(p.validate(&e), Ok(()));
        p.qd[4][0] = f64::INFINITY; // the last boundary state is inspected
        assert!(matches!(
            p.validate(&e),
            Err(Reject::NonFinite {
                field: "qd",
                index: 0,
                ..
            })
        ));
        p.qd[4][0] = 0.0;
        p.u[5][0] = f64::NAN; // beyond `steps`: not inspected
        assert_eq!(p.validate(&e), Ok(()));
        p.steps = 0;
        assert!(matches!(
            p.validate(&e),
            Err(Reject::BadPlan { field: "steps", .. })
        ));
        p.steps = MAX_PLAN_STEPS as u32 + 1;
        assert!(matches!(
            p.validate(&e),
            Err(Reject::BadPlan { field: "steps", .. })
        ));
        p.steps = 4;
        p.step_ns = 0;
        assert!(matches!(
            p.validate(&e),
            Err(Reject::BadPlan {
                field: "step_ns",
                ..
            })
        ));
    }

    #[test]
    fn sequence_must_increase_per_writer_and_gaps_are_reported() {
        let mut t = SeqTracker::default();
        let mut h = Header::new(Role::Plant, RUN);
        h.seq = 5;
        assert_eq!(t.accept(&h), Ok(0));
        h.seq = 5;
        assert!(matches!(
            t.accept(&h),
            Err(Reject::StaleSeq { found: 5, last: 5 })
        ));
        h.seq = 3;
        assert!(matches!(t.accept(&h), Err(Reject::StaleSeq { .. })));
        h.seq = 9;
        assert_eq!(t.accept(&h), Ok(3));
        // A restarted writer (new pid) starts again from 0; the first keeps its own order.
        let first_pid = h.pid;
        h.pid += 1;
        h.seq = 0;
        assert_eq!(t.accept(&h), Ok(0));
        h.seq = 1;
        assert_eq!(t.accept(&h), Ok(0));
        h.pid = first_pid;
        h.seq = 9;
        assert!(matches!(
            t.accept(&h),
            Err(Reject::StaleSeq { found: 9, last: 9 })
        ));
        h.seq = 10;
        assert_eq!(t.accept(&h), Ok(0));
    }

    #[test]
    fn counters_count_per_kind() {
        let mut c = RejectCounters::default();
        c.count(&Reject::StaleSeq { found: 1, last: 2 });
        c.count(&Reject::StaleSeq { found: 1, last: 2 });
        c.count(&Reject::Dof {
            found: 1,
            expected: 3,
        });
        assert_eq!(c.by_kind[6], 2);
        assert_eq!(c.by_kind[3], 1);
        assert_eq!(c.total(), 3);
        assert_eq!(Reject::NAMES[6], "stale_seq");
    }
}
