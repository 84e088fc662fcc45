//! What names a run's records beyond their types: the signals the run's law publishes on the
//! telemetry channel (their names, units and meanings, and how many values each has in this
//! run). The logger, the live view and the bridge hold one for the run, from its catalog; a
//! record of another channel needs nothing of it.

use crate::wire::{Dims, Signal, LAW_SIGNALS};

/// One key of a telemetry record, in the record's (sorted) key order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum TelemetryKey {
    /// A field of every telemetry record.
    Own(&'static str),
    /// The law's signal of this lane.
    Signal(usize),
}

/// The keys of every telemetry record besides the law's signals.
const OWN: [&str; 11] = [
    "dof",
    "e",
    "flag_names",
    "flags",
    "header",
    "q_ref",
    "qd_ref",
    "stamp",
    "t_s",
    "v",
    "v_eq",
];

/// The run's names of what its records carry.
#[derive(Debug, Clone)]
pub struct RecordNames {
    signals: &'static [Signal],
    lanes: [usize; LAW_SIGNALS],
    order: Vec<TelemetryKey>,
}

impl Default for RecordNames {
    fn default() -> Self {
        RecordNames::new(&[], Dims::new(0, 0))
    }
}

impl RecordNames {
    /// The names of a run whose law publishes `signals`, with `dims` coordinates and inputs.
    pub fn new(signals: &'static [Signal], dims: Dims) -> RecordNames {
        let signals = &signals[..signals.len().min(LAW_SIGNALS)];
        let mut lanes = [0; LAW_SIGNALS];
        for (l, s) in lanes.iter_mut().zip(signals) {
            *l = s.lanes.count(dims);
        }
        let mut order: Vec<(&str, TelemetryKey)> = OWN
            .iter()
            .map(|k| (*k, TelemetryKey::Own(k)))
            .chain(
                signals
                    .iter()
                    .enumerate()
                    .map(|(i, s)| (s.name, TelemetryKey::Signal(i))),
            )
            .collect();
        // serde_json's map order: the direct writer must put the keys where it does.
        order.sort_by(|a, b| a.0.as_bytes().cmp(b.0.as_bytes()));
        RecordNames {
            signals,
            lanes,
            order: order.into_iter().map(|(_, k)| k).collect(),
        }
    }

    /// The law's signals, in their lanes' order.
    pub fn signals(&self) -> &'static [Signal] {
        self.signals
    }

    /// The values signal `i` has in this run.
    pub fn lanes(&self, i: usize) -> usize {
        self.lanes.get(i).copied().unwrap_or(0)
    }

    /// A telemetry record's keys in its key order.
    pub(super) fn telemetry_order(&self) -> &[TelemetryKey] {
        &self.order
    }
}
