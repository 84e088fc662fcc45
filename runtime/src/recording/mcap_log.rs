use super::record_names::RecordNames;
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

/// Where a recording's log times come from: one time base per recording, named in its
/// `cadence.time_base` metadata record.
///
/// Every message's log time is its simulated time (`header.sample_time_ns`, also in the
/// message as `stamp` and `t_s`) plus the base's offset, so a recording spans the run's
/// duration in both clocks and viewers that order by log time show the control at its own
/// pace. The publish time is the wall clock at publication in both (the run's epoch for a
/// message sent before the start barrier).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimeBase {
    /// Lockstep: log time = simulated time, ns from 0 (a viewer shows 1970-01-01 plus the
    /// run's seconds); the wall clock runs faster and unevenly and is kept as publish time.
    Simulated {
        /// Wall-clock ns (Unix epoch) of the run epoch.
        wall_epoch_ns: u64,
    },
    /// Realtime: log time = the run epoch on the wall clock (ns since the Unix epoch) plus the
    /// simulated time, which is the time since the epoch.
    WallClock {
        /// Wall-clock ns (Unix epoch) of the run epoch.
        wall_epoch_ns: u64,
    },
}

impl TimeBase {
    /// Wall-clock ns (Unix epoch) of the run epoch.
    pub fn wall_epoch_ns(self) -> u64 {
        match self {
            TimeBase::Simulated { wall_epoch_ns } | TimeBase::WallClock { wall_epoch_ns } => {
                wall_epoch_ns
            }
        }
    }

    /// Offset of log times from simulated time, ns.
    pub fn log_offset_ns(self) -> u64 {
        match self {
            TimeBase::Simulated { .. } => 0,
            TimeBase::WallClock { wall_epoch_ns } => wall_epoch_ns,
        }
    }

    /// The name written in the recording's metadata.
    pub fn name(self) -> &'static str {
        match self {
            TimeBase::Simulated { .. } => "simulated",
            TimeBase::WallClock { .. } => "wall_clock",
        }
    }
}

/// How a recording's chunks are compressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Compression {
    /// zstd at level 1.
    #[default]
    Zstd,
    /// LZ4 frames at the fast level.
    Lz4,
    /// Uncompressed chunks.
    None,
}

/// The MCAP topic of a Cadence channel: its name with a leading `/`, as ROS 2, Foxglove and
/// PlotJuggler users expect. File names and other keys use the bare channel name.
pub fn topic_of(channel: &str) -> String {
    format!("/{channel}")
}

/// The logger's MCAP writer: one channel (topic `/<name>`) per Cadence channel, JSON messages
/// with a JSON schema, chunks compressed as its [`Compression`] says, log times on the
/// recording's [`TimeBase`] and in order within each channel.
pub struct McapLog {
    writer: mcap::Writer<BufWriter<File>>,
    channels: BTreeMap<&'static str, (u16, u64)>,
    sequence: u32,
    last_flush_ns: u64,
    /// The recording's time base.
    pub time_base: TimeBase,
    /// Messages written per channel.
    pub written: BTreeMap<&'static str, u64>,
    /// Messages whose log time was raised to their channel's previous one (a channel with
    /// several publishers receives them in arrival order, not always in time order).
    pub reordered: u64,
    /// The last record's encoding, kept for its capacity.
    encoded: Vec<u8>,
    /// What the run names beyond the types (its law's signals).
    names: RecordNames,
}

impl McapLog {
    /// Close the current chunk this often (ns of wall time): what a crash can lose at most.
    pub const FLUSH_EVERY_NS: u64 = 200_000_000;
    /// Name of the metadata record that states the time base.
    pub const TIME_BASE_METADATA: &'static str = "cadence.time_base";

    /// Create `path`; `about` goes into the time-base metadata record beside the base itself
    /// (clock, run id, plant period); `names` names the run's law's signals.
    pub fn create(
        path: &Path,
        time_base: TimeBase,
        compression: Compression,
        about: &[(&str, String)],
        names: RecordNames,
    ) -> Result<Self, RecordingError> {
        let file = crate::layout::create_new(path).map_err(|e| RecordingError::Io {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        // zstd at level 1 (the fastest), in the logger's own thread: the compressor must not
        // start worker threads on the slow loop's core. LZ4 at its default level (0: fast).
        let (codec, level) = match compression {
            Compression::Zstd => (Some(mcap::Compression::Zstd), 1),
            Compression::Lz4 => (Some(mcap::Compression::Lz4), 0),
            Compression::None => (None, 0),
        };
        let opts = mcap::WriteOptions::new()
            .compression(codec)
            .compression_level(level)
            .compression_threads(0)
            .chunk_size(Some(256 * 1024))
            .profile("cadence");
        let mut writer = opts
            .create(BufWriter::new(file))
            .map_err(mcap_err("create"))?;
        let mut metadata = BTreeMap::from([
            ("time_base".to_string(), time_base.name().to_string()),
            (
                "wall_epoch_ns".to_string(),
                time_base.wall_epoch_ns().to_string(),
            ),
            (
                "log_time".to_string(),
                match time_base {
                    TimeBase::Simulated { .. } => "simulated time, ns from 0",
                    TimeBase::WallClock { .. } => "wall_epoch_ns + simulated time, ns",
                }
                .to_string(),
            ),
            (
                "publish_time".to_string(),
                "wall clock at publication, ns since the Unix epoch".to_string(),
            ),
        ]);
        for (k, v) in about {
            metadata.insert((*k).to_string(), v.clone());
        }
        writer
            .write_metadata(&mcap::records::Metadata {
                name: Self::TIME_BASE_METADATA.to_string(),
                metadata,
            })
            .map_err(mcap_err("metadata"))?;
        Ok(McapLog {
            writer,
            channels: BTreeMap::new(),
            sequence: 0,
            last_flush_ns: 0,
            time_base,
            written: BTreeMap::new(),
            reordered: 0,
            encoded: Vec::with_capacity(4096),
            names,
        })
    }

    fn channel<T: Topic + LogRecord>(&mut self) -> Result<u16, RecordingError> {
        if let Some((id, _)) = self.channels.get(T::NAME) {
            return Ok(*id);
        }
        let schema =
            serde_json::to_vec(&T::schema(&self.names)).map_err(|e| RecordingError::Mcap {
                what: "schema",
                reason: e.to_string(),
            })?;
        let sid = self
            .writer
            .add_schema(T::SCHEMA_NAME, "jsonschema", &schema)
            .map_err(mcap_err("schema"))?;
        let cid = self
            .writer
            .add_channel(sid, &topic_of(T::NAME), "json", &BTreeMap::new())
            .map_err(mcap_err("channel"))?;
        self.channels.insert(T::NAME, (cid, 0));
        Ok(cid)
    }

    /// Write one message of topic `T`.
    pub fn write<T: Topic + LogRecord>(&mut self, msg: &T) -> Result<(), RecordingError> {
        let id = self.channel::<T>()?;
        let h = msg.header();
        let mut data = std::mem::take(&mut self.encoded);
        data.clear();
        if !msg.write_json(&self.names, &mut data) {
            serde_json::to_writer(&mut data, &msg.to_json(&self.names)).map_err(|e| {
                RecordingError::Mcap {
                    what: "encode",
                    reason: e.to_string(),
                }
            })?;
        }
        let mut log_time = self.time_base.log_offset_ns() + h.sample_time_ns;
        if let Some((_, last)) = self.channels.get_mut(T::NAME) {
            if log_time < *last {
                log_time = *last;
                self.reordered += 1;
            }
            *last = log_time;
        }
        let publish_time = self.time_base.wall_epoch_ns() + h.publish_ns;
        self.writer
            .write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: id,
                    sequence: self.sequence,
                    log_time,
                    publish_time,
                },
                &data,
            )
            .map_err(mcap_err("write"))?;
        self.encoded = data;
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
    /// The Cadence channel: the MCAP topic without its leading `/`.
    pub topic: String,
    /// Log time, ns, on the recording's [`TimeBase`].
    pub log_time: u64,
    /// Publish time, ns since the Unix epoch (wall clock).
    pub publish_time: u64,
    /// The JSON record.
    pub data: Value,
}

/// Visit every record of a recording in file order, also of one cut short by a crash (up to
/// its last whole record).
fn for_each_record(
    path: &Path,
    mut visit: impl FnMut(mcap::records::Record<'_>),
) -> Result<(), RecordingError> {
    let buf = std::fs::read(path).map_err(|e| RecordingError::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    })?;
    let opts = enumset::enum_set!(mcap::read::Options::IgnoreEndMagic);
    let reader =
        mcap::read::LinearReader::new_with_options(&buf, opts).map_err(mcap_err("read"))?;
    for record in reader {
        match record {
            Ok(r) => visit(r),
            Err(_) => break,
        }
    }
    Ok(())
}

/// Every metadata record of a recording, by name (also of one cut short by a crash: the time
/// base is written first).
pub fn read_metadata(
    path: &Path,
) -> Result<BTreeMap<String, BTreeMap<String, String>>, RecordingError> {
    let mut out = BTreeMap::new();
    for_each_record(path, |r| {
        if let mcap::records::Record::Metadata(m) = r {
            out.insert(m.name, m.metadata);
        }
    })?;
    Ok(out)
}

/// Every attachment of a recording, as (name, contents), in file order.
pub fn read_attachments(path: &Path) -> Result<Vec<(String, Vec<u8>)>, RecordingError> {
    let mut out = Vec::new();
    for_each_record(path, |r| {
        if let mcap::records::Record::Attachment { header, data, .. } = r {
            out.push((header.name, data.into_owned()));
        }
    })?;
    Ok(out)
}

/// The first and last log time of the messages of channel `topic` in a recording (ns on its
/// [`TimeBase`]), also of one cut short by a crash; `None` when it holds none.
pub fn log_time_span(path: &Path, topic: &str) -> Option<(u64, u64)> {
    span(path, topic, |m| m.log_time)
}

/// The first and last publish time (wall clock, ns since the Unix epoch) of the messages of
/// channel `topic` in a recording; `None` when it holds none.
pub fn publish_time_span(path: &Path, topic: &str) -> Option<(u64, u64)> {
    span(path, topic, |m| m.publish_time)
}

fn span(path: &Path, topic: &str, time: fn(&LoggedMessage) -> u64) -> Option<(u64, u64)> {
    let msgs = read_messages(path).ok()?;
    let times = || msgs.iter().filter(|m| m.topic == topic).map(time);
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
                topic: m
                    .channel
                    .topic
                    .strip_prefix('/')
                    .unwrap_or(&m.channel.topic)
                    .to_string(),
                log_time: m.log_time,
                publish_time: m.publish_time,
                data: serde_json::from_slice(&m.data).unwrap_or(Value::Null),
            }),
            // A file cut mid-chunk ends in an incomplete record: keep what came before it.
            Err(_) => break,
        }
    }
    Ok(out)
}

/// The units a recording's schemas declare for their top-level fields (a law's signals carry
/// `unit` in their schema property), by topic and field.
fn schema_units(path: &Path) -> Result<BTreeMap<(String, String), String>, RecordingError> {
    let buf = std::fs::read(path).map_err(|e| RecordingError::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    })?;
    let opts = enumset::enum_set!(mcap::read::Options::IgnoreEndMagic);
    let stream = mcap::MessageStream::new_with_options(&buf, opts).map_err(mcap_err("read"))?;
    let mut units = BTreeMap::new();
    let mut seen = std::collections::BTreeSet::new();
    for m in stream {
        let Ok(m) = m else { break };
        let topic = m.channel.topic.trim_start_matches('/').to_string();
        if !seen.insert(topic.clone()) {
            continue;
        }
        let Some(schema) = m.channel.schema.as_ref() else {
            continue;
        };
        let Ok(v) = serde_json::from_slice::<Value>(&schema.data) else {
            continue;
        };
        for (field, p) in v["properties"].as_object().into_iter().flatten() {
            if let Some(u) = p["unit"].as_str() {
                units.insert((topic.clone(), field.clone()), u.to_string());
            }
        }
    }
    Ok(units)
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

/// Write one CSV per channel of the recording into `dir` (`<channel>.csv`, one column per
/// scalar field, nested fields dotted, array elements indexed, the unit in brackets after the
/// name where the field has one: `q[0] [rad|m]`). Returns rows written per channel.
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
    let declared = schema_units(recording)?;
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
        let header: Vec<String> = columns
            .iter()
            .map(|c| {
                let base = c.split('[').next().unwrap_or(c).to_string();
                let own = || super::json::unit(&topic, c).map(String::from);
                match declared.get(&(topic.clone(), base)).cloned().or_else(own) {
                    Some(u) => format!("{c} [{u}]"),
                    None => c.clone(),
                }
            })
            .collect();
        let mut text = header.join(",");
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
