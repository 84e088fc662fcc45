//! The Zenoh link between hosts: the only module that knows Zenoh.
//!
//! A channel `c` of a run travels on the key `<prefix>/c` as the wire message's own bytes
//! ([`crate::wire::bytes`]), with the encoding `application/octet-stream;<type name>@<schema>`,
//! so the receiving bridge checks the type and the schema version before it reads a byte, then
//! validates the message exactly as a local reader would (schema, run id, writer role, counts,
//! finite and bounded values, sequence order). Optionally every exported message also goes as
//! JSON on `<prefix>/json/c` (the recording's JSON form), for dashboards in any language.
//!
//! The session talks only to the endpoints it is given: multicast scouting and gossip are off
//! unless `[bridge] scouting` turns them on, and a peer listens only where it is told.
//!
//! ```no_run
//! use cadence::bridge::{encoding_of, LinkSettings, ZenohLink};
//! use cadence::wire::JointState;
//! # fn main() -> Result<(), cadence::bridge::BridgeError> {
//! let settings = LinkSettings {
//!     listen: vec!["tcp/127.0.0.1:7447".into()],
//!     ..Default::default()
//! };
//! let link = ZenohLink::open(&settings, "cadence/demo")?;
//! let mut out = link.exporter::<JointState>(None)?;
//! out.send(&JointState::default())?;
//! assert!(encoding_of::<JointState>().ends_with("cadence.JointState.v2@6"));
//! # Ok(()) }
//! ```

use crate::channels::Topic;
use crate::recording::{LogRecord, RecordNames};
use crate::wire::bytes::{from_bytes, BytesError, WireBytes};
use crate::wire::SCHEMA_VERSION;
use zenoh::bytes::Encoding;
use zenoh::handlers::{FifoChannel, FifoChannelHandler};
use zenoh::key_expr::KeyExpr;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::sample::{Locality, Sample};
use zenoh::Wait;

/// Samples a subscriber holds before Zenoh drops the oldest (per channel): a bridge that polls
/// every 100 µs sees a few; more would only be stale.
const IMPORT_QUEUE: usize = 4096;

/// Failures of the link, each naming what failed.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// Zenoh refused a setting of the session.
    #[error("zenoh config {key} = {value}: {reason}")]
    Config {
        /// The configuration key.
        key: &'static str,
        /// The value given.
        value: String,
        /// Zenoh's reason.
        reason: String,
    },
    /// The session could not be opened (an endpoint taken or unreachable).
    #[error("cannot open the zenoh session (listen {listen:?}, connect {connect:?}): {reason}")]
    Open {
        /// Endpoints to listen on.
        listen: Vec<String>,
        /// Endpoints to connect to.
        connect: Vec<String>,
        /// Zenoh's reason.
        reason: String,
    },
    /// A publisher or subscriber could not be declared on a key.
    #[error("cannot declare {what} on '{key}': {reason}")]
    Declare {
        /// Publisher or subscriber.
        what: &'static str,
        /// The key expression.
        key: String,
        /// Zenoh's reason.
        reason: String,
    },
    /// A put or a receive failed.
    #[error("{what} on '{key}' failed: {reason}")]
    Io {
        /// Put or receive.
        what: &'static str,
        /// The key expression.
        key: String,
        /// Zenoh's reason.
        reason: String,
    },
}

/// Why a message from another host was not delivered.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ImportReject {
    /// The encoding names another type or schema version.
    #[error("encoding '{found}', expected '{expected}'")]
    Encoding {
        /// The encoding received.
        found: String,
        /// The one this bridge reads.
        expected: String,
    },
    /// The bytes are not a message of the type.
    #[error(transparent)]
    Bytes(#[from] BytesError),
}

/// The Zenoh encoding of channel type `T`: octet stream, schema `<type name>@<schema version>`.
pub fn encoding_of<T: WireBytes>() -> String {
    Encoding::APPLICATION_OCTET_STREAM
        .with_schema(format!("{}@{}", T::WIRE_TYPE, SCHEMA_VERSION))
        .to_string()
}

/// The key of channel `name` under `prefix`, raw or JSON.
pub fn key_of(prefix: &str, name: &str, json: bool) -> String {
    match json {
        false => format!("{prefix}/{name}"),
        true => format!("{prefix}/json/{name}"),
    }
}

/// How a session joins Zenoh (the shell fills it from `[bridge]`).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct LinkSettings {
    /// A client (connects to a router or a peer) rather than a peer.
    pub client: bool,
    /// Endpoints to listen on, `tcp/ADDR:PORT`.
    pub listen: Vec<String>,
    /// Endpoints to connect to, `tcp/ADDR:PORT`.
    pub connect: Vec<String>,
    /// Multicast scouting and gossip.
    pub scouting: bool,
}

/// A Zenoh session with the run's key prefix.
pub struct ZenohLink {
    session: zenoh::Session,
    prefix: String,
}

fn set(config: &mut zenoh::Config, key: &'static str, value: String) -> Result<(), BridgeError> {
    config
        .insert_json5(key, &value)
        .map_err(|e| BridgeError::Config {
            key,
            value,
            reason: e.to_string(),
        })
}

fn json_list(items: &[String]) -> String {
    serde_json::Value::from(items.to_vec()).to_string()
}

impl ZenohLink {
    /// Open a session as `settings` say: its mode, only its endpoints, scouting and gossip
    /// off unless asked; the connection retried every 100 ms to 1 s in the background, so the
    /// two sides start in any order.
    pub fn open(section: &LinkSettings, prefix: &str) -> Result<Self, BridgeError> {
        let mut c = zenoh::Config::default();
        let mode = if section.client { "client" } else { "peer" };
        set(&mut c, "mode", format!("\"{mode}\""))?;
        set(&mut c, "listen/endpoints", json_list(&section.listen))?;
        set(&mut c, "connect/endpoints", json_list(&section.connect))?;
        let scout = section.scouting.to_string();
        set(&mut c, "scouting/multicast/enabled", scout.clone())?;
        set(&mut c, "scouting/gossip/enabled", scout)?;
        // Neither side waits for the other at start: the connection is retried in the
        // background (no timeout, no exit on failure) until both are up.
        set(&mut c, "connect/timeout_ms", "-1".into())?;
        set(&mut c, "connect/exit_on_failure", "false".into())?;
        set(
            &mut c,
            "connect/retry",
            r#"{"period_init_ms": 100, "period_max_ms": 1000, "period_increase_factor": 2}"#.into(),
        )?;
        let session = zenoh::open(c).wait().map_err(|e| BridgeError::Open {
            listen: section.listen.clone(),
            connect: section.connect.clone(),
            reason: e.to_string(),
        })?;
        Ok(ZenohLink {
            session,
            prefix: prefix.to_string(),
        })
    }

    /// The key prefix.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// Whether another Zenoh node (a peer or a router) is connected now.
    pub fn connected(&self) -> bool {
        let info = self.session.info();
        info.peers_zid().wait().next().is_some() || info.routers_zid().wait().next().is_some()
    }

    fn publisher(
        &self,
        key: String,
        encoding: Encoding,
    ) -> Result<Publisher<'static>, BridgeError> {
        let ke = KeyExpr::try_from(key.clone()).map_err(|e| BridgeError::Declare {
            what: "a publisher",
            key: key.clone(),
            reason: e.to_string(),
        })?;
        self.session
            .declare_publisher(ke)
            .encoding(encoding)
            // A slow remote side loses its own samples, as a slow logger does: never block.
            .congestion_control(CongestionControl::Drop)
            // Sent at once, not batched with the next: the latency is the point.
            .express(true)
            .wait()
            .map_err(|e| BridgeError::Declare {
                what: "a publisher",
                key,
                reason: e.to_string(),
            })
    }

    /// The sending side of channel `T` (and its JSON key when `json`).
    pub fn exporter<T: Topic + WireBytes + LogRecord>(
        &self,
        json: Option<RecordNames>,
    ) -> Result<Exporter<T>, BridgeError> {
        let key = key_of(&self.prefix, T::NAME, false);
        let raw = self.publisher(key.clone(), Encoding::from(encoding_of::<T>()))?;
        let json = match json {
            Some(names) => Some((
                self.publisher(
                    key_of(&self.prefix, T::NAME, true),
                    Encoding::APPLICATION_JSON.with_schema(T::SCHEMA_NAME),
                )?,
                names,
            )),
            None => None,
        };
        Ok(Exporter {
            raw,
            json,
            key,
            sent: 0,
            _t: core::marker::PhantomData,
        })
    }

    /// The receiving side of channel `T`.
    pub fn importer<T: Topic + WireBytes>(&self) -> Result<Importer<T>, BridgeError> {
        let key = key_of(&self.prefix, T::NAME, false);
        let declare = |reason: String| BridgeError::Declare {
            what: "a subscriber",
            key: key.clone(),
            reason,
        };
        let ke = KeyExpr::try_from(key.clone()).map_err(|e| declare(e.to_string()))?;
        let sub = self
            .session
            .declare_subscriber(ke)
            // What this session publishes itself is this host's own: never brought back in.
            .allowed_origin(Locality::Remote)
            .with(FifoChannel::new(IMPORT_QUEUE))
            .wait()
            .map_err(|e| declare(e.to_string()))?;
        Ok(Importer {
            sub,
            expected: encoding_of::<T>(),
            key,
            received: 0,
            _t: core::marker::PhantomData,
        })
    }
}

/// Sends one channel's messages to other hosts.
pub struct Exporter<T> {
    raw: Publisher<'static>,
    /// The JSON publisher and the run's names of what the records carry.
    json: Option<(Publisher<'static>, RecordNames)>,
    key: String,
    sent: u64,
    _t: core::marker::PhantomData<T>,
}

impl<T: Topic + WireBytes + LogRecord> Exporter<T> {
    /// Publish `msg` (and its JSON form, if asked).
    pub fn send(&mut self, msg: &T) -> Result<(), BridgeError> {
        let io = |e: zenoh::Error| BridgeError::Io {
            what: "put",
            key: self.key.clone(),
            reason: e.to_string(),
        };
        self.raw.put(msg.as_bytes()).wait().map_err(io)?;
        if let Some((j, names)) = &self.json {
            let text = msg.to_json(names).to_string();
            j.put(text).wait().map_err(io)?;
        }
        self.sent += 1;
        Ok(())
    }

    /// Messages sent so far.
    pub fn sent(&self) -> u64 {
        self.sent
    }

    /// Whether a subscriber on another host is known to match the channel now: a message put
    /// before then reaches nobody.
    pub fn matched(&self) -> bool {
        self.raw
            .matching_status()
            .wait()
            .map(|m| m.matching())
            .unwrap_or(false)
    }
}

/// Receives one channel's messages from other hosts.
pub struct Importer<T> {
    sub: Subscriber<FifoChannelHandler<Sample>>,
    expected: String,
    key: String,
    received: u64,
    _t: core::marker::PhantomData<T>,
}

impl<T: Topic + WireBytes> Importer<T> {
    /// The next message that arrived, decoded, or why it cannot be one; `None` when none is
    /// waiting. The message still has to pass validation before delivery.
    #[allow(clippy::type_complexity)]
    pub fn try_next(&mut self) -> Result<Option<Result<T, ImportReject>>, BridgeError> {
        let sample = self.sub.try_recv().map_err(|e| BridgeError::Io {
            what: "receive",
            key: self.key.clone(),
            reason: e.to_string(),
        })?;
        let Some(sample) = sample else {
            return Ok(None);
        };
        self.received += 1;
        let found = sample.encoding().to_string();
        if found != self.expected {
            return Ok(Some(Err(ImportReject::Encoding {
                found,
                expected: self.expected.clone(),
            })));
        }
        Ok(Some(
            from_bytes::<T>(&sample.payload().to_bytes()).map_err(ImportReject::from),
        ))
    }

    /// Samples received so far (delivered or not).
    pub fn received(&self) -> u64 {
        self.received
    }
}

/// A TCP port on 127.0.0.1 that nothing listens on now (for the tests of the link).
#[cfg(test)]
pub(crate) fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::{Heartbeat, JointState};

    fn recv<T: Topic + WireBytes>(
        imp: &mut Importer<T>,
        wait_s: f64,
    ) -> Option<Result<T, ImportReject>> {
        let t0 = std::time::Instant::now();
        while t0.elapsed().as_secs_f64() < wait_s {
            if let Some(m) = imp.try_next().unwrap() {
                return Some(m);
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        None
    }

    #[test]
    fn two_sessions_on_loopback_carry_a_state_byte_for_byte_and_refuse_another_type() {
        let port = free_port();
        let a = LinkSettings {
            listen: vec![format!("tcp/127.0.0.1:{port}")],
            ..Default::default()
        };
        let b = LinkSettings {
            connect: vec![format!("tcp/127.0.0.1:{port}")],
            ..Default::default()
        };
        let la = ZenohLink::open(&a, "cadence/test-link").unwrap();
        let lb = ZenohLink::open(&b, "cadence/test-link").unwrap();
        let mut imp = lb.importer::<JointState>().unwrap();
        let mut out = la.exporter::<JointState>(None).unwrap();
        let t0 = std::time::Instant::now();
        while !(la.connected() && lb.connected()) && t0.elapsed().as_secs() < 10 {
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        let mut st = JointState::default();
        st.header.tick = 5;
        st.q[0] = 0.125;
        // The subscription reaches the publisher's side some time after it is declared: send
        // until the first arrives.
        let mut got = None;
        for _ in 0..200 {
            out.send(&st).unwrap();
            if let Some(m) = recv(&mut imp, 0.05) {
                got = Some(m);
                break;
            }
        }
        let got = got.expect("a state within 10 s").unwrap();
        assert_eq!(got.as_bytes(), st.as_bytes());

        // A heartbeat published on the state's key is refused by its encoding.
        let hb_on_state_key = la
            .publisher(
                key_of("cadence/test-link", "state", false),
                Encoding::from(encoding_of::<Heartbeat>()),
            )
            .unwrap();
        while recv(&mut imp, 0.05).is_some() {}
        hb_on_state_key
            .put(Heartbeat::default().as_bytes())
            .wait()
            .unwrap();
        match recv(&mut imp, 5.0) {
            Some(Err(ImportReject::Encoding { found, .. })) => {
                assert!(found.contains("Heartbeat"), "{found}")
            }
            other => panic!("expected an encoding reject, got {other:?}"),
        }
    }
}
