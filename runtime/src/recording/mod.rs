//! The run's recording: every channel's messages in one MCAP file (`log.mcap`), as JSON with a
//! JSON schema per channel (topics `/state`, `/command`, ...; zstd-compressed chunks), so
//! Foxglove and PlotJuggler open it as it is; and its export to CSV. Log times are on one
//! [`TimeBase`] per recording: simulated time in lockstep, the run's epoch on the wall clock
//! plus simulated time in realtime; every message also carries its simulated time as `stamp`
//! {`sec`, `nsec`} and `t_s`.
//!
//! The logger writes it; chunks are closed every [`McapLog::FLUSH_EVERY_NS`] so a crash loses at
//! most the last chunk, and a file cut short by a kill stays readable up to its last chunk.

mod direct;
mod json;
mod mcap_log;
mod names;
mod record_names;
pub mod series;

pub use json::LogRecord;
pub use mcap_log::{
    export_csv, log_time_span, publish_time_span, read_attachments, read_messages, read_metadata,
    topic_of, Compression, LoggedMessage, McapLog, RecordingError, TimeBase,
};
pub use record_names::RecordNames;
pub use series::RunSeries;
