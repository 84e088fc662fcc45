//! The run's recording: every channel's messages in one MCAP file (`log.mcap`), as JSON with a
//! JSON schema per channel, so Foxglove and PlotJuggler open it as it is; and its export to CSV.
//!
//! The logger writes it; chunks are closed every [`McapLog::FLUSH_EVERY_NS`] so a crash loses at
//! most the last chunk, and a file cut short by a kill stays readable up to its last chunk.

mod json;
mod mcap_log;
pub mod series;

pub use json::LogRecord;
pub use mcap_log::{
    export_csv, log_time_span, read_attachments, read_messages, LoggedMessage, McapLog,
    RecordingError,
};
pub use series::RunSeries;
