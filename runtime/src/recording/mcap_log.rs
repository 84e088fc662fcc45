use super::LogRecord;
use crate::channels::Topic;
use serde_json::Value;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

/// Failures of the recording.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// File system.
    #[error("recording {path}: {reason}")]
    Io {
        /// File.
        path: String,
        /// OS reason.
        reason: String,
    },
    /// MCAP library.
    #[error("MCAP {what}: {reason}")]
    Mcap {
        /// Operation.
        what: &'static str,
        /// Reason.
        reason: String,
    },
}

fn mcap_err(what: &'static str) -> impl Fn(mcap::McapError) -> RecordingError {
    move |e| RecordingError::Mcap {
        what,
        reason: e.to_string(),
    }
}

/// The logger's MCAP writer: one channel (topic) per Cadence channel, JSON messages with a
/// JSON schema, log time = wall clock of publication.
pub struct McapLog {
    writer: mcap::Writer<BufWriter<File>>,
    channels: BTreeMap<&'static str, u16>,
    sequence: u32,
    last_flush_ns: u64,
    /// Wall-clock ns of the run epoch (log times are epoch + publish_ns).
    pub wall_epoch_ns: u64,
    /// Messages written per topic.
    pub written: BTreeMap<&'static str, u64>,
}

impl McapLog {
    /// Close the current chunk this often (ns of log time): what a crash can lose at most.
    pub const FLUSH_EVERY_NS: u64 = 200_000_000;

    /// Create `path`.
    pub fn create(path: &Path, wall_epoch_ns: u64) -> Result<Self, RecordingError> {
        let file = crate::layout::create_new(path).map_err(|e| RecordingError::Io {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        let opts = mcap::WriteOptions::new()
            .compression(None)
            .chunk_size(Some(256 * 1024))
            .profile("cadence");
        let writer = opts
            .create(BufWriter::new(file))
            .map_err(mcap_err("create"))?;
        Ok(McapLog {
            writer,
            channels: BTreeMap::new(),
            sequence: 0,
            last_flush_ns: 0,
            wall_epoch_ns,
            written: BTreeMap::new(),
        })
    }

    fn channel<T: Topic + LogRecord>(&mut self) -> Result<u16, RecordingError> {
        if let Some(id) = self.channels.get(T::NAME) {
            return Ok(*id);
        }
        let schema = serde_json::to_vec(&T::schema()).unwrap_or_default();
        let sid = self
            .writer
            .add_schema(T::SCHEMA_NAME, "jsonschema", &schema)
            .map_err(mcap_err("schema"))?;
        let cid = self
            .writer
            .add_channel(sid, T::NAME, "json", &BTreeMap::new())
            .map_err(mcap_err("channel"))?;
        self.channels.insert(T::NAME, cid);
        Ok(cid)
    }

    /// Write one message of topic `T`.
    pub fn write<T: Topic + LogRecord>(&mut self, msg: &T) -> Result<(), RecordingError> {
        let id = self.channel::<T>()?;
        let h = msg.header();
        let data = serde_json::to_vec(&msg.to_json()).unwrap_or_default();
        let log_time = self.wall_epoch_ns + h.publish_ns;
        self.writer
            .write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: id,
                    sequence: self.sequence,
                    log_time,
                    publish_time: self.wall_epoch_ns + h.sample_time_ns,
                },
                &data,
            )
            .map_err(mcap_err("write"))?;
        self.sequence = self.sequence.wrapping_add(1);
        *self.written.entry(T::NAME).or_default() += 1;
        if h.publish_ns >= self.last_flush_ns + Self::FLUSH_EVERY_NS {
            self.flush()?;
            self.last_flush_ns = h.publish_ns;
        }
        Ok(())
    }

    /// Attach a file (`name` is its path relative to the run directory): what the reports are
    /// built from besides the messages, so they can be rebuilt from the recording alone.
    pub fn attach(
        &mut self,
        name: &str,
        media_type: &str,
        data: &[u8],
    ) -> Result<(), RecordingError> {
        let now = crate::time::wall_clock_ns();
        self.writer
            .attach(&mcap::Attachment {
                log_time: now,
                create_time: now,
                name: name.to_string(),
                media_type: media_type.to_string(),
                data: std::borrow::Cow::Borrowed(data),
            })
            .map_err(mcap_err("attach"))
    }

    /// Close the current chunk and flush it to the file.
    pub fn flush(&mut self) -> Result<(), RecordingError> {
        self.writer.flush().map_err(mcap_err("flush"))
    }

    /// Write the summary and close the file.
    pub fn finish(mut self) -> Result<(), RecordingError> {
        self.writer.finish().map_err(mcap_err("finish"))?;
        Ok(())
    }
}

/// One message read back from a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct LoggedMessage {
    /// Topic.
    pub topic: String,
    /// Log time, ns (wall clock).
    pub log_time: u64,
    /// The JSON record.
    pub data: Value,
}

/// Every attachment of a recording, as (name, contents), in file order.
pub fn read_attachments(path: &Path) -> Result<Vec<(String, Vec<u8>)>, RecordingError> {
    let buf = std::fs::read(path).map_err(|e| RecordingError::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    })?;
    let opts = enumset::enum_set!(mcap::read::Options::IgnoreEndMagic);
    let reader =
        mcap::read::LinearReader::new_with_options(&buf, opts).map_err(mcap_err("read"))?;
    let mut out = Vec::new();
    for record in reader {
        match record {
            Ok(mcap::records::Record::Attachment { header, data, .. }) => {
                out.push((header.name, data.into_owned()))
            }
            Ok(_) => {}
            Err(_) => break,
        }
    }
    Ok(out)
}

/// The first and last log time of the messages of `topic` in a recording (ns since the Unix
/// epoch), also of one cut short by a crash; `None` when it holds none.
pub fn log_time_span(path: &Path, topic: &str) -> Option<(u64, u64)> {
    let msgs = read_messages(path).ok()?;
    let times = || msgs.iter().filter(|m| m.topic == topic).map(|m| m.log_time);
    Some((times().min()?, times().max()?))
}

/// Read every message of a recording, also one cut short by a crash (up to its last complete
/// chunk).
pub fn read_messages(path: &Path) -> Result<Vec<LoggedMessage>, RecordingError> {
    let buf = std::fs::read(path).map_err(|e| RecordingError::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    })?;
    let opts = enumset::enum_set!(mcap::read::Options::IgnoreEndMagic);
    let stream = mcap::MessageStream::new_with_options(&buf, opts).map_err(mcap_err("read"))?;
    let mut out = Vec::new();
    for m in stream {
        match m {
            Ok(m) => out.push(LoggedMessage {
                topic: m.channel.topic.clone(),
                log_time: m.log_time,
                data: serde_json::from_slice(&m.data).unwrap_or(Value::Null),
            }),
            // A file cut mid-chunk ends in an incomplete record: keep what came before it.
            Err(_) => break,
        }
    }
    Ok(out)
}

fn flatten(prefix: &str, v: &Value, out: &mut Vec<(String, String)>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&p, x, out);
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                flatten(&format!("{prefix}[{i}]"), x, out);
            }
        }
        Value::String(s) => out.push((prefix.to_string(), s.clone())),
        other => out.push((prefix.to_string(), other.to_string())),
    }
}

/// Write one CSV per topic of the recording into `dir` (`<topic>.csv`, one column per scalar
/// field, nested fields dotted, array elements indexed). Returns rows written per topic.
pub fn export_csv(recording: &Path, dir: &Path) -> Result<BTreeMap<String, usize>, RecordingError> {
    let io = |p: &Path, e: std::io::Error| RecordingError::Io {
        path: p.display().to_string(),
        reason: e.to_string(),
    };
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    let mut by_topic: BTreeMap<String, Vec<LoggedMessage>> = BTreeMap::new();
    for m in read_messages(recording)? {
        by_topic.entry(m.topic.clone()).or_default().push(m);
    }
    let mut rows = BTreeMap::new();
    for (topic, msgs) in by_topic {
        // Columns: the union over all messages, in first-seen order (plans vary in size).
        let mut columns: Vec<String> = vec!["log_time_ns".into()];
        let mut flat_rows = Vec::with_capacity(msgs.len());
        for m in &msgs {
            let mut f = Vec::new();
            flatten("", &m.data, &mut f);
            for (k, _) in &f {
                if !columns.contains(k) {
                    columns.push(k.clone());
                }
            }
            flat_rows.push((m.log_time, f));
        }
        let mut text = columns.join(",");
        text.push('\n');
        for (t, f) in &flat_rows {
            let map: BTreeMap<&str, &str> =
                f.iter().map(|(k, v)| (k.as_str(), v.as_str())).collect();
            let line: Vec<String> = columns
                .iter()
                .map(|c| {
                    if c == "log_time_ns" {
                        t.to_string()
                    } else {
                        map.get(c.as_str())
                            .map(|v| v.to_string())
                            .unwrap_or_default()
                    }
                })
                .collect();
            text.push_str(&line.join(","));
            text.push('\n');
        }
        // The topic comes from the file: one safe path component, never a path.
        let path = dir.join(format!("{}.csv", crate::layout::safe_component(&topic)));
        crate::layout::write_file(&path, text.as_bytes()).map_err(|e| io(&path, e))?;
        rows.insert(topic, flat_rows.len());
    }
    Ok(rows)
}
