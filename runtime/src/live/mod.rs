//! The live view's server: the run over the Foxglove WebSocket protocol, with the `foxglove`
//! crate (Foxglove's own SDK, built without TLS). Every Cadence channel is a topic (`/state`,
//! `/command`, ...) with the recording's JSON and JSON schema ([`crate::recording::LogRecord`]),
//! so a live panel and the recorded file read the same fields; the robot's frames go out as
//! `foxglove.FrameTransforms` on `/tf` and its links as a `foxglove.SceneUpdate` on `/scene`, so
//! the 3D panel moves the arm.
//!
//! Nothing is encoded for a topic no client subscribed to: a live view without a client costs
//! the draining of its queues only.
//!
//! ```no_run
//! use cadence::live::LiveServer;
//! use cadence::recording::TimeBase;
//! let base = TimeBase::Simulated { wall_epoch_ns: 0 };
//! let names = cadence::recording::RecordNames::default();
//! let mut server = LiveServer::start("127.0.0.1", 8765, "cadence", base, 100.0, names)
//!     .expect("port free");
//! println!("open {} in Foxglove", server.url());
//! server.stop();
//! ```

use crate::channels::Topic;
use crate::recording::{topic_of, LogRecord, RecordNames, TimeBase};
use foxglove::messages::{
    Color, FrameTransform, FrameTransforms, LinePrimitive, Point3, Pose, Quaternion, SceneEntity,
    SceneUpdate, SpherePrimitive, Timestamp, Vector3,
};
use foxglove::{Channel, ChannelBuilder, Context, PartialMetadata, RawChannel, Schema};
use std::collections::BTreeMap;
use std::sync::Arc;

/// Failures of the live view's server.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// The server could not start (the port is taken, the address is not this machine's).
    #[error("live view: cannot serve on {addr}: {reason}")]
    Bind {
        /// `ADDR:PORT`.
        addr: String,
        /// The SDK's reason.
        reason: String,
    },
    /// A topic could not be created.
    #[error("live view: topic {topic}: {reason}")]
    Topic {
        /// Topic.
        topic: String,
        /// The SDK's reason.
        reason: String,
    },
}

/// One link frame for [`LiveServer::scene`]: its pose in the base frame `world`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkFrame {
    /// Origin, m.
    pub translation: [f64; 3],
    /// Orientation, unit quaternion (x, y, z, w).
    pub rotation: [f64; 4],
}

/// The WebSocket server of a run's live view and its topics.
pub struct LiveServer {
    context: Arc<Context>,
    server: Option<foxglove::WebSocketServerHandle>,
    channels: BTreeMap<&'static str, (Arc<RawChannel>, [Option<u64>; 8])>,
    min_interval_ns: u64,
    tf: Channel<FrameTransforms>,
    scene: Channel<SceneUpdate>,
    time_base: TimeBase,
    url: String,
    names: RecordNames,
    /// Messages forwarded per topic.
    pub forwarded: BTreeMap<String, u64>,
    /// Messages left out by the rate limit, over all topics.
    pub decimated: u64,
}

impl LiveServer {
    /// Serve on `bind:port` (port 0: any free port) as `name`; message times on `time_base`
    /// (the recording's), so a live plot and the recorded file share their time axis; at most
    /// `rate_hz` messages per second of simulated time per channel (0: all); records named
    /// as `names` says (the run's law's signals).
    pub fn start(
        bind: &str,
        port: u16,
        name: &str,
        time_base: TimeBase,
        rate_hz: f64,
        names: RecordNames,
    ) -> Result<LiveServer, LiveError> {
        let context = Context::new();
        let server = foxglove::WebSocketServer::new()
            .name(name)
            .bind(bind, port)
            .context(&context)
            .start_blocking()
            .map_err(|e| LiveError::Bind {
                addr: format!("{bind}:{port}"),
                reason: e.to_string(),
            })?;
        let url = format!("ws://{bind}:{}", server.port());
        let tf = context.channel_builder("/tf").build::<FrameTransforms>();
        let scene = context.channel_builder("/scene").build::<SceneUpdate>();
        Ok(LiveServer {
            context,
            server: Some(server),
            channels: BTreeMap::new(),
            min_interval_ns: if rate_hz > 0.0 {
                (1e9 / rate_hz) as u64
            } else {
                0
            },
            tf,
            scene,
            time_base,
            url,
            names,
            forwarded: BTreeMap::new(),
            decimated: 0,
        })
    }

    /// Place message times on `time_base` from now on (the run's epoch is known only at the
    /// start barrier; the server is up before it, so a taken port stops the run there).
    pub fn set_time_base(&mut self, time_base: TimeBase) {
        self.time_base = time_base;
    }

    /// The address to open in Foxglove: `ws://ADDR:PORT`.
    pub fn url(&self) -> &str {
        &self.url
    }

    /// Advertise channel `T` now (its topic and JSON schema), before its first message.
    pub fn advertise<T: Topic + LogRecord>(&mut self) -> Result<(), LiveError> {
        if self.channels.contains_key(T::NAME) {
            return Ok(());
        }
        let topic = topic_of(T::NAME);
        let schema = serde_json::to_vec(&T::schema(&self.names)).map_err(|e| LiveError::Topic {
            topic: topic.clone(),
            reason: e.to_string(),
        })?;
        let channel = ChannelBuilder::new(topic.clone())
            .context(&self.context)
            .message_encoding("json")
            .schema(Schema::new(T::SCHEMA_NAME, "jsonschema", schema))
            .build_raw()
            .map_err(|e| LiveError::Topic {
                topic,
                reason: e.to_string(),
            })?;
        self.channels.insert(T::NAME, (channel, [None; 8]));
        Ok(())
    }

    fn log_time(&self, sample_time_ns: u64) -> u64 {
        self.time_base.log_offset_ns() + sample_time_ns
    }

    /// Forward one message of channel `T` to the clients subscribed to its topic (none: not
    /// even encoded).
    pub fn forward<T: Topic + LogRecord>(&mut self, msg: &T) -> Result<(), LiveError> {
        self.advertise::<T>()?;
        let t = msg.header().sample_time_ns;
        let min = self.min_interval_ns;
        let Some((channel, last)) = self.channels.get_mut(T::NAME) else {
            return Ok(());
        };
        if !channel.has_sinks() {
            return Ok(());
        }
        // Decimated by simulated time, per publisher (heartbeats and statistics come from
        // every process); a message from before the last one (a restart) goes through.
        let last = &mut last[(msg.header().source as usize).min(7)];
        if let Some(l) = *last {
            if t >= l && t - l < min {
                self.decimated += 1;
                return Ok(());
            }
        }
        *last = Some(t);
        let channel = channel.clone();
        let data = serde_json::to_vec(&msg.to_json(&self.names)).map_err(|e| LiveError::Topic {
            topic: topic_of(T::NAME),
            reason: e.to_string(),
        })?;
        let log_time = self.log_time(t);
        channel.log_with_meta(
            &data,
            PartialMetadata {
                log_time: Some(log_time),
            },
        );
        *self.forwarded.entry(topic_of(T::NAME)).or_default() += 1;
        Ok(())
    }

    /// Send the robot at simulated time `sample_time_ns`: one transform per link frame and
    /// the tool (`world` → `link1`..`linkN`, `tool`, each absolute), and the links as a line
    /// strip through the frame origins with a sphere at each joint.
    pub fn scene(&mut self, sample_time_ns: u64, frames: &[LinkFrame]) {
        let t = self.log_time(sample_time_ns);
        let stamp = Timestamp::new((t / 1_000_000_000) as u32, (t % 1_000_000_000) as u32);
        let n = frames.len();
        let name = |i: usize| {
            if i + 1 == n {
                "tool".to_string()
            } else {
                format!("link{}", i + 1)
            }
        };
        if self.tf.has_sinks() {
            let transforms = frames
                .iter()
                .enumerate()
                .map(|(i, f)| FrameTransform {
                    timestamp: Some(stamp),
                    parent_frame_id: "world".into(),
                    child_frame_id: name(i),
                    translation: Some(vec3(f.translation)),
                    rotation: Some(quat(f.rotation)),
                })
                .collect();
            self.tf.log_with_meta(
                &FrameTransforms { transforms },
                PartialMetadata { log_time: Some(t) },
            );
            *self.forwarded.entry("/tf".into()).or_default() += 1;
        }
        if self.scene.has_sinks() {
            let origin = std::iter::once(Point3 {
                x: 0.0,
                y: 0.0,
                z: 0.0,
            });
            let points: Vec<Point3> = origin
                .chain(frames.iter().map(|f| Point3 {
                    x: f.translation[0],
                    y: f.translation[1],
                    z: f.translation[2],
                }))
                .collect();
            let link = Color {
                r: 0.25,
                g: 0.45,
                b: 0.8,
                a: 1.0,
            };
            let joint = Color {
                r: 0.95,
                g: 0.55,
                b: 0.1,
                a: 1.0,
            };
            let spheres = points
                .iter()
                .map(|p| SpherePrimitive {
                    pose: Some(Pose {
                        position: Some(Vector3 {
                            x: p.x,
                            y: p.y,
                            z: p.z,
                        }),
                        orientation: Some(quat([0.0, 0.0, 0.0, 1.0])),
                    }),
                    size: Some(vec3([0.08, 0.08, 0.08])),
                    color: Some(joint),
                })
                .collect();
            let entity = SceneEntity {
                timestamp: Some(stamp),
                frame_id: "world".into(),
                id: "arm".into(),
                frame_locked: false,
                lines: vec![LinePrimitive {
                    r#type: foxglove::messages::line_primitive::Type::LineStrip as i32,
                    pose: Some(Pose {
                        position: Some(vec3([0.0; 3])),
                        orientation: Some(quat([0.0, 0.0, 0.0, 1.0])),
                    }),
                    thickness: 0.04,
                    scale_invariant: false,
                    points,
                    color: Some(link),
                    ..Default::default()
                }],
                spheres,
                ..Default::default()
            };
            self.scene.log_with_meta(
                &SceneUpdate {
                    deletions: Vec::new(),
                    entities: vec![entity],
                },
                PartialMetadata { log_time: Some(t) },
            );
            *self.forwarded.entry("/scene".into()).or_default() += 1;
        }
    }

    /// Stop serving: clients are told, the port is freed.
    pub fn stop(&mut self) {
        if let Some(s) = self.server.take() {
            s.stop().wait_blocking();
        }
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        self.stop();
    }
}

fn vec3(v: [f64; 3]) -> Vector3 {
    Vector3 {
        x: v[0],
        y: v[1],
        z: v[2],
    }
}

fn quat(q: [f64; 4]) -> Quaternion {
    Quaternion {
        x: q[0],
        y: q[1],
        z: q[2],
        w: q[3],
    }
}
