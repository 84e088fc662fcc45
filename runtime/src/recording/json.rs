use super::record_names::RecordNames;
use crate::wire::*;
use serde_json::{json, Map, Value};

/// A wire type as a JSON log record, with the JSON schema that describes it. Arrays are cut
/// to the message's `dof` (and a plan's steps), so the log holds what the message meant.
///
/// Every record starts with the message's simulated time twice: `stamp` {`sec`, `nsec`}
/// (Foxglove's time convention, which its plots and 3D panel pick up) and `t_s` (seconds, for
/// message-path plots and CSV), then the `header` and the payload. Coded fields keep their
/// number and gain a name beside it (`source_name`, `flag_names`, `state_name`, `kind_name`,
/// `code_name`), so a reader need not know the codes; the schema lists both.
pub trait LogRecord {
    /// Schema name (the wire type's name).
    const SCHEMA_NAME: &'static str;
    /// The record as JSON (`names`: what the run names beyond the type, its law's signals).
    fn to_json(&self, names: &RecordNames) -> Value;
    /// JSON schema of [`LogRecord::to_json`]'s output in a run of `names`.
    fn schema(names: &RecordNames) -> Value;
    /// [`LogRecord::to_json`]'s record serialised straight into `out`, byte for byte the same,
    /// for the messages of every tick; `false` (and nothing written) for a type without one.
    fn write_json(&self, _names: &RecordNames, _out: &mut Vec<u8>) -> bool {
        false
    }
}

use super::names::SOURCE_NAMES;
pub use super::names::*;

const COORD: &str = "SI unit of the coordinate: rad (revolute), m (prismatic or modal)";

/// The unit of a record's own field, for column headers (`field` as the CSV export names it:
/// nested fields dotted, array elements indexed, `q[0]` or `header.publish_ns`). Coordinates
/// are SI: `rad|m` means rad for a revolute joint, m for a prismatic joint or a modal
/// amplitude. `None` for counts, codes and names, and for a law's signal, whose unit its
/// schema property carries (`unit`).
pub fn unit(channel: &str, field: &str) -> Option<&'static str> {
    let base = field.split('[').next().unwrap_or(field);
    if base.ends_with("_ns") || base.ends_with("stamp.nsec") || base == "log_time_ns" {
        return Some("ns");
    }
    if base == "t_s" || base.ends_with("stamp.sec") {
        return Some("s");
    }
    Some(match (channel, base) {
        ("state", "q") | ("telemetry" | "plan", "q_ref") | ("plan", "q") | ("telemetry", "e") => {
            "rad|m"
        }
        ("state", "qd") | ("telemetry" | "plan", "qd_ref") | ("plan", "qd") => "rad/s|m/s",
        ("telemetry", "v" | "v_eq") | ("plan", "u" | "u_ref") => "rad/s²|m/s²",
        ("state", "tau_applied") | ("command", "tau") => "N·m|N",
        _ => return None,
    })
}

fn bit_names(bits: u32, names: &[&'static str]) -> Value {
    let set: Vec<&str> = names
        .iter()
        .enumerate()
        .filter(|(i, _)| bits & (1 << i) != 0)
        .map(|(_, n)| *n)
        .collect();
    json!(set)
}

fn code_name(code: u32, names: &[&'static str], first: u32) -> Value {
    code.checked_sub(first)
        .and_then(|i| names.get(i as usize))
        .map(|n| json!(n))
        .unwrap_or_else(|| json!("unknown"))
}

/// The record of message header `h` with payload `fields`: `stamp`, `t_s`, `header`, then the
/// fields.
fn record(h: &Header, fields: Value) -> Value {
    let mut m = Map::new();
    let t = h.sample_time_ns;
    let stamp = json!({"sec": t / 1_000_000_000, "nsec": t % 1_000_000_000});
    m.insert("stamp".into(), stamp.clone());
    m.insert("t_s".into(), json!(t as f64 * 1e-9));
    // Also as `header.stamp`, where Foxglove's "header stamp" timestamp method looks.
    m.insert(
        "header".into(),
        json!({"stamp": stamp, "schema": h.schema, "source": h.source,
            "source_name": code_name(h.source, &SOURCE_NAMES, 1), "pid": h.pid,
            "run_id": format!("{:016x}", h.run_id), "seq": h.seq, "tick": h.tick,
            "sample_time_ns": h.sample_time_ns, "publish_ns": h.publish_ns}),
    );
    if let Value::Object(f) = fields {
        m.extend(f);
    }
    Value::Object(m)
}

fn described(mut v: Value, description: &str) -> Value {
    v["description"] = json!(description);
    v
}

fn integer(description: &str) -> Value {
    described(json!({"type": "integer", "minimum": 0}), description)
}

fn number(description: &str) -> Value {
    described(json!({"type": "number"}), description)
}

fn numbers(description: &str) -> Value {
    described(
        json!({"type": "array", "items": {"type": "number"}}),
        description,
    )
}

fn matrix(description: &str) -> Value {
    described(
        json!({"type": "array", "items": {"type": "array", "items": {"type": "number"}}}),
        description,
    )
}

fn name_of(names: &[&str], description: &str) -> Value {
    let mut all: Vec<&str> = names.to_vec();
    all.push("unknown");
    described(json!({"type": "string", "enum": all}), description)
}

fn names_of(names: &[&str], description: &str) -> Value {
    described(
        json!({"type": "array", "items": {"type": "string", "enum": names}}),
        description,
    )
}

fn object(description: &str, props: Vec<(&str, Value)>) -> Value {
    let mut p = Map::new();
    let mut required = Vec::new();
    for (k, v) in props {
        required.push(k.to_string());
        p.insert(k.into(), v);
    }
    json!({"type": "object", "description": description, "properties": p, "required": required})
}

/// A message schema: `stamp`, `t_s` and `header` before the payload's own properties.
fn message(description: &str, props: Vec<(&str, Value)>) -> Value {
    let stamp = || {
        object(
            "Simulated time of the data (header.sample_time_ns), Foxglove's time convention",
            vec![
                ("sec", integer("whole seconds since the run epoch, s")),
                ("nsec", integer("nanoseconds within the second, 0..1e9, ns")),
            ],
        )
    };
    let header = object(
        "Common header of every Cadence message",
        vec![
            ("stamp", stamp()),
            ("schema", integer("wire layout version of the writer")),
            (
                "source",
                integer("role code of the writer: 1 plant, 2 fast, 3 slow, 4 logger, 5 launcher, 6 live, 7 bridge"),
            ),
            (
                "source_name",
                name_of(&SOURCE_NAMES, "the writer's role, named"),
            ),
            (
                "pid",
                integer("OS process id of the writer (a restart starts a new one)"),
            ),
            (
                "run_id",
                described(
                    json!({"type": "string"}),
                    "run the message belongs to, 16 hex digits",
                ),
            ),
            ("seq", integer("per-publisher sequence number from 0")),
            (
                "tick",
                integer("plant tick the data refers to (heartbeat, statistics, fault: the publisher's cycle)"),
            ),
            (
                "sample_time_ns",
                integer("simulated time of the data since the run epoch, ns"),
            ),
            (
                "publish_ns",
                integer("CLOCK_MONOTONIC at publication since the run epoch, ns (0: before the start barrier)"),
            ),
        ],
    );
    let mut all = vec![
        ("stamp", stamp()),
        (
            "t_s",
            number("simulated time of the data since the run epoch, s"),
        ),
        ("header", header),
    ];
    all.extend(props);
    object(description, all)
}

fn cut(v: &[f64], n: usize) -> Value {
    json!(v[..n.min(v.len())])
}

fn cut2<const A: usize>(v: &[[f64; MAX_DOF]; A], rows: usize, n: usize) -> Value {
    Value::Array(v.iter().take(rows.min(A)).map(|r| cut(r, n)).collect())
}

fn dof(n: u32) -> usize {
    (n as usize).min(MAX_DOF)
}

impl LogRecord for JointState {
    const SCHEMA_NAME: &'static str = "cadence.JointState";
    fn write_json(&self, _names: &RecordNames, out: &mut Vec<u8>) -> bool {
        super::direct::state(self, out);
        true
    }
    fn to_json(&self, _names: &RecordNames) -> Value {
        let (n, m) = (dof(self.dof), dof(self.inputs));
        record(
            &self.header,
            json!({"dof": self.dof, "inputs": self.inputs, "flags": self.flags,
               "flag_names": bit_names(self.flags, &STATE_FLAG_NAMES),
               "q": cut(&self.q, n), "qd": cut(&self.qd, n), "tau_applied": cut(&self.tau_applied, m)}),
        )
    }
    fn schema(_names: &RecordNames) -> Value {
        message(
            "Measured state of the plant, every plant period",
            vec![
                ("dof", integer("generalized coordinates n in use")),
                ("inputs", integer("actuator inputs m in use")),
                (
                    "flags",
                    integer("bits: 1 watchdog (safe stop), 2 limit (a joint outside its limits), 4 saturated (an input clipped)"),
                ),
                (
                    "flag_names",
                    names_of(&STATE_FLAG_NAMES, "the set bits of flags, named"),
                ),
                (
                    "q",
                    numbers(&format!("generalized coordinates, {COORD}")),
                ),
                ("qd", numbers(&format!("their rates, {COORD} per s"))),
                (
                    "tau_applied",
                    numbers("input applied over the previous period after saturation, N·m (N for a prismatic joint or a force actuator)"),
                ),
            ],
        )
    }
}

impl LogRecord for JointCommand {
    const SCHEMA_NAME: &'static str = "cadence.JointCommand";
    fn write_json(&self, _names: &RecordNames, out: &mut Vec<u8>) -> bool {
        super::direct::command(self, out);
        true
    }
    fn to_json(&self, _names: &RecordNames) -> Value {
        let m = dof(self.inputs);
        record(
            &self.header,
            json!({"inputs": self.inputs, "flags": self.flags,
                "flag_names": bit_names(self.flags, &COMMAND_FLAG_NAMES),
                "state_seq": self.state_seq, "tau": cut(&self.tau, m)}),
        )
    }
    fn schema(_names: &RecordNames) -> Value {
        message(
            "Actuator command of the fast loop, every fast period",
            vec![
                ("inputs", integer("actuator inputs m in use")),
                (
                    "flags",
                    integer("bits: 1 fallback_law (no valid plan), 2 hold (lockstep: no new input), 4 sensor_frozen, 8 startup (before the first plan, not a fault)"),
                ),
                (
                    "flag_names",
                    names_of(&COMMAND_FLAG_NAMES, "the set bits of flags, named"),
                ),
                (
                    "state_seq",
                    integer("sequence number of the state it was computed from"),
                ),
                (
                    "tau",
                    numbers("actuator inputs, N·m (N for a prismatic joint or a force actuator)"),
                ),
            ],
        )
    }
}

impl LogRecord for Telemetry {
    const SCHEMA_NAME: &'static str = "cadence.Telemetry";
    fn write_json(&self, names: &RecordNames, out: &mut Vec<u8>) -> bool {
        super::direct::telemetry(self, names, out);
        true
    }
    fn to_json(&self, names: &RecordNames) -> Value {
        let n = dof(self.dof);
        let mut fields = json!({"dof": self.dof, "flags": self.flags,
            "flag_names": bit_names(self.flags, &COMMAND_FLAG_NAMES),
            "q_ref": cut(&self.q_ref, n), "qd_ref": cut(&self.qd_ref, n), "v": cut(&self.v, n),
            "v_eq": cut(&self.v_eq, n), "e": cut(&self.error, n)});
        for (i, s) in names.signals().iter().enumerate() {
            fields[s.name] = cut(&self.signals[i], names.lanes(i));
        }
        record(&self.header, fields)
    }
    fn schema(names: &RecordNames) -> Value {
        let mut props = vec![
            ("dof", integer("coordinates in use")),
            (
                "flags",
                integer("the command's bits: 1 fallback_law, 2 hold, 4 sensor_frozen, 8 startup"),
            ),
            (
                "flag_names",
                names_of(&COMMAND_FLAG_NAMES, "the set bits of flags, named"),
            ),
            (
                "q_ref",
                numbers(&format!("reference position used this cycle, {COORD}")),
            ),
            (
                "qd_ref",
                numbers(&format!("reference velocity used this cycle, {COORD} per s")),
            ),
            (
                "v",
                numbers("commanded acceleration of the decoupled double integrators (v = u_MPC + u_ISM for seed 000's law; the law's own input otherwise), rad/s² (m/s²)"),
            ),
            (
                "v_eq",
                numbers("v with the switching term replaced by its equivalent control (u_MPC + ũ_eq for the sliding mode; v for a law without one), rad/s² (m/s²)"),
            ),
            (
                "e",
                numbers(&format!("tracking error q − q_ref of the state this cycle acted on, {COORD}")),
            ),
        ];
        for s in names.signals() {
            let mut v = numbers(&format!("the law's signal: {}, {}", s.about, s.unit));
            v["unit"] = json!(s.unit);
            props.push((s.name, v));
        }
        message("What the fast loop did in one cycle", props)
    }
}

impl LogRecord for Plan {
    const SCHEMA_NAME: &'static str = "cadence.Plan";
    fn to_json(&self, _names: &RecordNames) -> Value {
        let n = dof(self.dof);
        let s = (self.steps as usize).min(MAX_PLAN_STEPS);
        record(
            &self.header,
            json!({"dof": self.dof, "steps": self.steps, "step_ns": self.step_ns,
               "status": self.status, "status_names": bit_names(self.status, &PLAN_STATUS_NAMES),
               "iterations": self.iterations, "solve_ns": self.solve_ns, "u": cut2(&self.u, s, n), "q": cut2(&self.q, s + 1, n),
               "qd": cut2(&self.qd, s + 1, n), "q_ref": cut2(&self.q_ref, s + 1, n), "qd_ref": cut2(&self.qd_ref, s + 1, n), "u_ref": cut2(&self.u_ref, s, n)}),
        )
    }
    fn schema(_names: &RecordNames) -> Value {
        message(
            "A planned trajectory of the slow loop: piecewise-constant acceleration over steps",
            vec![
                ("dof", integer("joints in use")),
                ("steps", integer("steps in use")),
                ("step_ns", integer("length of one step, ns")),
                (
                    "status",
                    integer("bits: 1 fallback (solver failed), 2 limit_hit (iteration or time bound), 4 hold (lockstep: no new plan)"),
                ),
                (
                    "status_names",
                    names_of(&PLAN_STATUS_NAMES, "the set bits of status, named"),
                ),
                (
                    "iterations",
                    integer("solver iterations (0 for a planner without)"),
                ),
                ("solve_ns", integer("time the plan took to compute, ns")),
                (
                    "u",
                    matrix("planned acceleration per step and joint, rad/s² (m/s²); u[0] is u_MPC"),
                ),
                (
                    "q",
                    matrix(&format!(
                        "planned positions at the step boundaries (steps + 1), {COORD}"
                    )),
                ),
                (
                    "qd",
                    matrix(&format!(
                        "planned velocities at the step boundaries, {COORD} per s"
                    )),
                ),
                (
                    "q_ref",
                    matrix(&format!(
                        "reference positions at the step boundaries, {COORD}"
                    )),
                ),
                (
                    "qd_ref",
                    matrix(&format!(
                        "reference velocities at the step boundaries, {COORD} per s"
                    )),
                ),
                (
                    "u_ref",
                    matrix("reference acceleration per step, rad/s² (m/s²)"),
                ),
            ],
        )
    }
}

impl LogRecord for LoopStats {
    const SCHEMA_NAME: &'static str = "cadence.LoopStats";
    fn to_json(&self, _names: &RecordNames) -> Value {
        record(
            &self.header,
            json!({"cycles": self.cycles, "deadline_misses": self.deadline_misses, "overruns": self.overruns,
               "rejects": self.rejects, "wakeup_ns": self.wakeup_ns, "compute_ns": self.compute_ns, "response_ns": self.response_ns}),
        )
    }
    fn schema(_names: &RecordNames) -> Value {
        let p3 = |what: &str| {
            described(
                json!({"type": "array", "items": {"type": "integer"}, "minItems": 3, "maxItems": 3}),
                &format!("{what} since the start: p50, p99, max, ns"),
            )
        };
        message(
            "A loop's running totals, about once a second (header.source says which loop)",
            vec![
                ("cycles", integer("cycles run so far")),
                (
                    "deadline_misses",
                    integer("cycles whose response time exceeded the deadline"),
                ),
                ("overruns", integer("cycles that ran past the next release")),
                ("rejects", integer("messages rejected by validation so far")),
                ("wakeup_ns", p3("wake-up latency")),
                ("compute_ns", p3("compute time")),
                ("response_ns", p3("response time (release to end of cycle)")),
            ],
        )
    }
}

impl LogRecord for Heartbeat {
    const SCHEMA_NAME: &'static str = "cadence.Heartbeat";
    fn to_json(&self, _names: &RecordNames) -> Value {
        record(
            &self.header,
            json!({"pid": self.pid, "state": self.state,
                "state_name": code_name(self.state, &PROCESS_STATE_NAMES, 1)}),
        )
    }
    fn schema(_names: &RecordNames) -> Value {
        message(
            "Liveness of a process",
            vec![
                ("pid", integer("OS process id")),
                (
                    "state",
                    integer("1 ready (at the start barrier), 2 running, 3 stopping"),
                ),
                ("state_name", name_of(&PROCESS_STATE_NAMES, "state, named")),
            ],
        )
    }
}

impl LogRecord for Lifecycle {
    const SCHEMA_NAME: &'static str = "cadence.Lifecycle";
    fn to_json(&self, _names: &RecordNames) -> Value {
        let name = match self.command {
            lifecycle_command::START => "start",
            lifecycle_command::STOP => "stop",
            _ => "unknown",
        };
        record(
            &self.header,
            json!({"command": self.command, "command_name": name, "epoch_ns": self.epoch_ns,
                "epoch_wall_ns": self.epoch_wall_ns, "lead_ns": self.lead_ns}),
        )
    }
    fn schema(_names: &RecordNames) -> Value {
        message(
            "The launcher's command to every process",
            vec![
                ("command", integer("1 start, 2 stop")),
                (
                    "command_name",
                    described(json!({"type": "string"}), "command, named: start or stop"),
                ),
                (
                    "epoch_ns",
                    integer("the run epoch on CLOCK_MONOTONIC, ns (start only)"),
                ),
                (
                    "epoch_wall_ns",
                    integer(
                        "the run epoch on the wall clock, ns since the Unix epoch (start only)",
                    ),
                ),
            ],
        )
    }
}

/// The name of a fault event's code: the reject kind for a reject, on or off for a state
/// that is entered and left, the plan index for an injected fault.
fn fault_code_name(kind: u32, code: u32) -> String {
    match kind {
        fault_kind::REJECT => Reject::NAMES
            .get(code as usize)
            .copied()
            .unwrap_or("unknown")
            .to_string(),
        fault_kind::INJECTED => format!("plan_index_{code}"),
        _ if code == 1 => "on".into(),
        _ if code == 0 => "off".into(),
        _ => "unknown".into(),
    }
}

impl LogRecord for FaultEvent {
    const SCHEMA_NAME: &'static str = "cadence.FaultEvent";
    fn to_json(&self, _names: &RecordNames) -> Value {
        // NaN is not JSON: a non-finite value is logged as its text.
        let value = if self.value.is_finite() {
            json!(self.value)
        } else {
            json!(self.value.to_string())
        };
        record(
            &self.header,
            json!({"kind": self.kind, "kind_name": code_name(self.kind, &FAULT_KIND_NAMES, 1),
                "code": self.code, "code_name": fault_code_name(self.kind, self.code),
                "peer": self.peer, "peer_name": if self.peer == 0 { json!("none") } else { code_name(self.peer, &SOURCE_NAMES, 1) },
                "value": value}),
        )
    }
    fn schema(_names: &RecordNames) -> Value {
        let mut peers = SOURCE_NAMES.to_vec();
        peers.push("none");
        let rejects = Reject::NAMES
            .iter()
            .enumerate()
            .map(|(i, n)| format!("{i} {n}"))
            .collect::<Vec<_>>()
            .join(", ");
        message(
            "Something a process detected that a person should see",
            vec![
                (
                    "kind",
                    integer("1 reject, 2 fallback, 3 watchdog, 4 sensor_frozen, 5 injected, 6 peer_absent"),
                ),
                ("kind_name", name_of(&FAULT_KIND_NAMES, "kind, named")),
                (
                    "code",
                    integer(&format!("reject: the reject kind ({rejects}); injected: the fault's index in the plan; the others: 1 on (entered), 0 off (left)")),
                ),
                (
                    "code_name",
                    described(
                        json!({"type": "string"}),
                        "code, named: a reject kind, on, off, or plan_index_N",
                    ),
                ),
                (
                    "peer",
                    integer("role code of the peer involved (0 none): 1 plant, 2 fast, 3 slow, 4 logger, 5 launcher, 6 live, 7 bridge"),
                ),
                ("peer_name", name_of(&peers, "peer, named")),
                (
                    "value",
                    described(
                        json!({"type": ["number", "string"]}),
                        "kind-specific: a reject's offending value (text when not finite); an injected fault's simulated time, s",
                    ),
                ),
            ],
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_against_schema(record: &Value, schema: &Value, path: &str) {
        match (record, schema["type"].as_str()) {
            (Value::Object(m), Some("object")) => {
                let props = schema["properties"].as_object().expect("properties");
                for r in schema["required"].as_array().expect("required") {
                    let k = r.as_str().expect("key");
                    assert!(m.contains_key(k), "{path}.{k} missing in the record");
                }
                for (k, v) in m {
                    let p = props
                        .get(k)
                        .unwrap_or_else(|| panic!("{path}.{k} not in the schema"));
                    assert!(
                        p["description"].as_str().is_some_and(|d| !d.is_empty()),
                        "{path}.{k} has no description"
                    );
                    check_against_schema(v, p, &format!("{path}.{k}"));
                }
            }
            (Value::String(s), Some("string")) => {
                if let Some(e) = schema["enum"].as_array() {
                    assert!(e.iter().any(|x| x == s), "{path} = {s} not in its enum");
                }
            }
            (Value::Array(a), Some("array")) => {
                for (i, x) in a.iter().enumerate() {
                    check_against_schema(x, &schema["items"], &format!("{path}[{i}]"));
                }
            }
            (Value::Number(n), Some("integer")) => assert!(n.is_u64(), "{path} = {n}"),
            (Value::Number(_), Some("number")) => {}
            (_, None) => {} // a union such as ["number", "string"]
            (v, t) => panic!("{path} = {v} is not of type {t:?}"),
        }
    }

    fn check<T: LogRecord>(msg: &T) {
        check_named(msg, &RecordNames::default());
    }

    fn check_named<T: LogRecord>(msg: &T, names: &RecordNames) {
        check_against_schema(&msg.to_json(names), &T::schema(names), T::SCHEMA_NAME);
    }

    #[test]
    fn every_record_matches_its_schema_and_every_field_is_described() {
        let h = Header {
            source: Role::Fast.code(),
            tick: 1234,
            sample_time_ns: 1_234_000_000,
            ..Header::default()
        };
        let state = JointState {
            header: h,
            dof: 3,
            inputs: 3,
            flags: state_flags::WATCHDOG | state_flags::SATURATED,
            ..Default::default()
        };
        check(&state);
        check(&JointCommand {
            header: h,
            inputs: 3,
            flags: command_flags::HOLD,
            ..Default::default()
        });
        const LAW: &[Signal] = &[
            Signal {
                name: "sigma",
                unit: "rad/s",
                about: "σ",
                lanes: Lanes::Coordinates,
            },
            Signal {
                name: "lyapunov",
                unit: "1",
                about: "V",
                lanes: Lanes::Fixed(1),
            },
        ];
        let names = RecordNames::new(LAW, Dims::new(3, 2));
        let tel = Telemetry {
            header: h,
            dof: 3,
            ..Default::default()
        };
        check_named(&tel, &names);
        let r = tel.to_json(&names);
        assert_eq!(
            (
                r["sigma"].as_array().map(Vec::len),
                r["lyapunov"].as_array().map(Vec::len)
            ),
            (Some(3), Some(1))
        );
        assert_eq!(
            Telemetry::schema(&names)["properties"]["sigma"]["unit"],
            "rad/s"
        );
        check(&Plan {
            header: h,
            dof: 3,
            steps: 10,
            status: plan_status::LIMIT_HIT,
            ..Default::default()
        });
        check(&LoopStats {
            header: h,
            ..Default::default()
        });
        check(&Heartbeat {
            header: h,
            pid: 7,
            state: process_state::RUNNING,
        });
        for (kind, code) in [(fault_kind::REJECT, 4), (fault_kind::WATCHDOG, 1)] {
            check(&FaultEvent {
                header: h,
                kind,
                code,
                peer: Role::Plant.code(),
                value: f64::NAN,
                ..Default::default()
            });
        }
    }

    #[test]
    fn records_carry_simulated_time_as_stamp_and_seconds_and_codes_by_name() {
        let h = Header {
            source: Role::Plant.code(),
            sample_time_ns: 2_500_000_001,
            ..Header::default()
        };
        let r = JointState {
            header: h,
            flags: state_flags::WATCHDOG | state_flags::SATURATED,
            ..Default::default()
        }
        .to_json(&RecordNames::default());
        assert_eq!(r["stamp"], json!({"sec": 2, "nsec": 500_000_001}));
        assert_eq!(
            r["header"]["stamp"], r["stamp"],
            "where Foxglove's header stamp looks"
        );
        assert_eq!(r["t_s"], json!(2.500000001));
        assert_eq!(r["header"]["source_name"], json!("plant"));
        assert_eq!(r["flag_names"], json!(["watchdog", "saturated"]));
        let f = FaultEvent {
            header: h,
            kind: fault_kind::REJECT,
            code: Reject::NonFinite {
                field: "q",
                index: 0,
                value: 0.0,
            }
            .code() as u32,
            ..Default::default()
        }
        .to_json(&RecordNames::default());
        assert_eq!(f["kind_name"], json!("reject"));
        assert_eq!(f["code_name"], json!("non_finite"));
        assert_eq!(f["peer_name"], json!("none"));
    }
}
