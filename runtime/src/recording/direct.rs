//! The JSON records of the messages of every tick (state, command, telemetry) written straight
//! into a buffer: byte for byte what serde_json makes of [`super::LogRecord::to_json`]'s value
//! (the keys in its sorted order, every number through serde_json's own formatter), without
//! building the value tree, its maps and its strings. These three channels are nearly all of
//! a recording, and in lockstep the logger's encoding bounds how fast a run goes
//! (docs/performance.md). A test compares both encodings on varied messages.

use super::names::{COMMAND_FLAG_NAMES, SOURCE_NAMES, STATE_FLAG_NAMES};
use super::record_names::{RecordNames, TelemetryKey};
use crate::wire::{Header, JointCommand, JointState, Telemetry, MAX_DOF};
use std::io::Write;

/// An object being written: keys must come in sorted order (serde_json's map order).
struct Object<'a> {
    out: &'a mut Vec<u8>,
    first: bool,
}

impl<'a> Object<'a> {
    fn open(out: &'a mut Vec<u8>) -> Self {
        out.push(b'{');
        Object { out, first: true }
    }

    fn key(&mut self, k: &str) -> &mut Vec<u8> {
        if !self.first {
            self.out.push(b',');
        }
        self.first = false;
        self.out.push(b'"');
        self.out.extend_from_slice(k.as_bytes());
        self.out.extend_from_slice(b"\":");
        self.out
    }

    fn num<T: serde::Serialize>(&mut self, k: &str, v: T) {
        let out = self.key(k);
        number(out, v);
    }

    fn str(&mut self, k: &str, v: &str) {
        let out = self.key(k);
        string(out, v);
    }

    fn nums(&mut self, k: &str, v: &[f64], n: usize) {
        let out = self.key(k);
        out.push(b'[');
        for (i, x) in v[..n.min(v.len())].iter().enumerate() {
            if i > 0 {
                out.push(b',');
            }
            number(out, *x);
        }
        out.push(b']');
    }

    fn names(&mut self, k: &str, bits: u32, names: &[&str]) {
        let out = self.key(k);
        out.push(b'[');
        let mut first = true;
        for (i, n) in names.iter().enumerate() {
            if bits & (1 << i) != 0 {
                if !first {
                    out.push(b',');
                }
                first = false;
                string(out, n);
            }
        }
        out.push(b']');
    }

    fn close(self) {
        self.out.push(b'}');
    }
}

fn number<T: serde::Serialize>(out: &mut Vec<u8>, v: T) {
    // Writing a number into a Vec cannot fail.
    let _ = serde_json::to_writer(&mut *out, &v);
}

fn string(out: &mut Vec<u8>, v: &str) {
    let _ = serde_json::to_writer(&mut *out, v);
}

fn stamp(out: &mut Vec<u8>, t: u64) {
    let mut o = Object::open(out);
    o.num("nsec", t % 1_000_000_000);
    o.num("sec", t / 1_000_000_000);
    o.close();
}

fn header(o: &mut Object<'_>, h: &Header) {
    let out = o.key("header");
    let mut hd = Object::open(out);
    hd.num("pid", h.pid);
    hd.num("publish_ns", h.publish_ns);
    let out = hd.key("run_id");
    let _ = write!(out, "\"{:016x}\"", h.run_id);
    hd.num("sample_time_ns", h.sample_time_ns);
    hd.num("schema", h.schema);
    hd.num("seq", h.seq);
    hd.num("source", h.source);
    let name = h
        .source
        .checked_sub(1)
        .and_then(|i| SOURCE_NAMES.get(i as usize))
        .copied()
        .unwrap_or("unknown");
    hd.str("source_name", name);
    stamp(hd.key("stamp"), h.sample_time_ns);
    hd.num("tick", h.tick);
    hd.close();
}

fn times(o: &mut Object<'_>, h: &Header) {
    stamp(o.key("stamp"), h.sample_time_ns);
    o.num("t_s", h.sample_time_ns as f64 * 1e-9);
}

fn dof(n: u32) -> usize {
    (n as usize).min(MAX_DOF)
}

/// A state's record.
pub fn state(m: &JointState, out: &mut Vec<u8>) {
    let (n, i) = (dof(m.dof), dof(m.inputs));
    let mut o = Object::open(out);
    o.num("dof", m.dof);
    o.names("flag_names", m.flags, &STATE_FLAG_NAMES);
    o.num("flags", m.flags);
    header(&mut o, &m.header);
    o.num("inputs", m.inputs);
    o.nums("q", &m.q, n);
    o.nums("qd", &m.qd, n);
    times(&mut o, &m.header);
    o.nums("tau_applied", &m.tau_applied, i);
    o.close();
}

/// A command's record.
pub fn command(m: &JointCommand, out: &mut Vec<u8>) {
    let i = dof(m.inputs);
    let mut o = Object::open(out);
    o.names("flag_names", m.flags, &COMMAND_FLAG_NAMES);
    o.num("flags", m.flags);
    header(&mut o, &m.header);
    o.num("inputs", m.inputs);
    // "stamp" < "state_seq" < "t_s" < "tau" in byte order
    stamp(o.key("stamp"), m.header.sample_time_ns);
    o.num("state_seq", m.state_seq);
    o.num("t_s", m.header.sample_time_ns as f64 * 1e-9);
    o.nums("tau", &m.tau, i);
    o.close();
}

/// A telemetry record, the law's signals named as `names` has them.
pub fn telemetry(m: &Telemetry, names: &RecordNames, out: &mut Vec<u8>) {
    let n = dof(m.dof);
    let mut o = Object::open(out);
    for key in names.telemetry_order() {
        match *key {
            TelemetryKey::Own("dof") => o.num("dof", m.dof),
            TelemetryKey::Own("e") => o.nums("e", &m.error, n),
            TelemetryKey::Own("flag_names") => o.names("flag_names", m.flags, &COMMAND_FLAG_NAMES),
            TelemetryKey::Own("flags") => o.num("flags", m.flags),
            TelemetryKey::Own("header") => header(&mut o, &m.header),
            TelemetryKey::Own("q_ref") => o.nums("q_ref", &m.q_ref, n),
            TelemetryKey::Own("qd_ref") => o.nums("qd_ref", &m.qd_ref, n),
            TelemetryKey::Own("stamp") => stamp(o.key("stamp"), m.header.sample_time_ns),
            TelemetryKey::Own("t_s") => o.num("t_s", m.header.sample_time_ns as f64 * 1e-9),
            TelemetryKey::Own("v") => o.nums("v", &m.v, n),
            TelemetryKey::Own("v_eq") => o.nums("v_eq", &m.v_eq, n),
            TelemetryKey::Own(_) => {}
            TelemetryKey::Signal(i) => {
                let name = names.signals()[i].name;
                o.nums(name, &m.signals[i], names.lanes(i));
            }
        }
    }
    o.close();
}

#[cfg(test)]
mod tests {
    use super::super::LogRecord;
    use super::*;

    fn varied(k: u64) -> (JointState, JointCommand, Telemetry) {
        let mut rng = crate::rng::SplitMix64::new(k, 3);
        let h = Header {
            reserved: 0,
            schema: 5,
            source: (k % 8) as u32, // 0 and 7 are unknown sources
            pid: 4242 + k as u32,
            run_id: rng.next_u64(),
            seq: k * 7,
            tick: k * 13,
            sample_time_ns: k * 1_000_000_123,
            publish_ns: rng.next_u64() >> 20,
        };
        let dof = (k % 17) as u32; // 16 at most, and one beyond it
        let mut s = JointState {
            header: h,
            dof,
            inputs: (k % 5) as u32,
            flags: (k % 8) as u32,
            ..Default::default()
        };
        let mut c = JointCommand {
            header: h,
            inputs: dof,
            flags: (k % 16) as u32,
            state_seq: k,
            ..Default::default()
        };
        let mut t = Telemetry {
            header: h,
            dof,
            flags: (k % 16) as u32,
            ..Default::default()
        };
        let special = [
            0.0,
            -0.0,
            1e-300,
            -2.5e17,
            f64::NAN,
            f64::INFINITY,
            1.0 / 3.0,
        ];
        for i in 0..MAX_DOF {
            let mut x = |j: usize| {
                if (k as usize + i + j).is_multiple_of(9) {
                    special[(i + j) % special.len()]
                } else {
                    100.0 * rng.symmetric()
                }
            };
            s.q[i] = x(0);
            s.qd[i] = x(1);
            s.tau_applied[i] = x(2);
            c.tau[i] = x(3);
            t.q_ref[i] = x(4);
            t.qd_ref[i] = x(5);
            t.v[i] = x(6);
            t.signals[0][i] = x(7);
            t.signals[1][i] = x(8);
            t.signals[2][i] = x(9);
            t.v_eq[i] = x(10);
            t.error[i] = x(11);
        }
        (s, c, t)
    }

    #[test]
    fn the_direct_records_equal_the_value_records_byte_for_byte() {
        use crate::wire::{Dims, Lanes, Signal};
        const ODD: &[Signal] = &[
            Signal {
                name: "dev",
                unit: "rad",
                about: "before dof",
                lanes: Lanes::Coordinates,
            },
            Signal {
                name: "state_x",
                unit: "rad",
                about: "between stamp and t_s",
                lanes: Lanes::Fixed(2),
            },
            Signal {
                name: "w",
                unit: "N",
                about: "after v_eq",
                lanes: Lanes::Inputs,
            },
        ];
        const ISM: &[Signal] = &[
            Signal {
                name: "sigma",
                unit: "rad/s",
                about: "σ",
                lanes: Lanes::Coordinates,
            },
            Signal {
                name: "u_ism",
                unit: "rad/s²",
                about: "u_ISM",
                lanes: Lanes::Coordinates,
            },
        ];
        let laws = [
            RecordNames::default(),
            RecordNames::new(ISM, Dims::new(16, 16)),
            RecordNames::new(ODD, Dims::new(5, 3)),
        ];
        let mut out = Vec::new();
        for k in 0..300 {
            let (s, c, t) = varied(k);
            out.clear();
            state(&s, &mut out);
            assert_eq!(
                String::from_utf8_lossy(&out),
                serde_json::to_string(&s.to_json(&RecordNames::default())).unwrap()
            );
            out.clear();
            command(&c, &mut out);
            assert_eq!(
                String::from_utf8_lossy(&out),
                serde_json::to_string(&c.to_json(&RecordNames::default())).unwrap()
            );
            // Every law's names fall among the record's own keys where serde_json's order
            // puts them: before `dof`, between `stamp` and `t_s`, after `v_eq`.
            for names in &laws {
                out.clear();
                telemetry(&t, names, &mut out);
                assert_eq!(
                    String::from_utf8_lossy(&out),
                    serde_json::to_string(&t.to_json(names)).unwrap()
                );
            }
        }
    }
}
