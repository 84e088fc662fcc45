use crate::wire::*;
use serde_json::{json, Value};

/// A wire type as a JSON log record, with the JSON schema that describes it. Arrays are cut
/// to the message's `dof` (and a plan's steps), so the log holds what the message meant.
pub trait LogRecord {
    /// Schema name (the wire type's name).
    const SCHEMA_NAME: &'static str;
    /// The record as JSON.
    fn to_json(&self) -> Value;
    /// JSON schema of [`LogRecord::to_json`]'s output.
    fn schema() -> Value;
}

fn header(h: &Header) -> Value {
    json!({"schema": h.schema, "source": h.source, "pid": h.pid, "run_id": format!("{:016x}", h.run_id),
           "seq": h.seq, "tick": h.tick, "sample_time_ns": h.sample_time_ns, "publish_ns": h.publish_ns})
}

fn header_schema() -> Value {
    let int = json!({"type": "integer"});
    json!({"type": "object", "properties": {"schema": int, "source": int, "pid": int, "run_id": {"type": "string"},
        "seq": int, "tick": int, "sample_time_ns": int, "publish_ns": int}})
}

fn cut(v: &[f64], n: usize) -> Value {
    json!(v[..n.min(v.len())])
}

fn cut2<const A: usize>(v: &[[f64; MAX_DOF]; A], rows: usize, n: usize) -> Value {
    Value::Array(v.iter().take(rows.min(A)).map(|r| cut(r, n)).collect())
}

fn object(props: &[(&str, Value)]) -> Value {
    let mut p = serde_json::Map::new();
    p.insert("header".into(), header_schema());
    for (k, v) in props {
        p.insert((*k).into(), v.clone());
    }
    json!({"type": "object", "properties": p})
}

fn numbers() -> Value {
    json!({"type": "array", "items": {"type": "number"}})
}

fn matrix() -> Value {
    json!({"type": "array", "items": numbers()})
}

fn integer() -> Value {
    json!({"type": "integer"})
}

fn dof(n: u32) -> usize {
    (n as usize).min(MAX_DOF)
}

impl LogRecord for JointState {
    const SCHEMA_NAME: &'static str = "cadence.JointState";
    fn to_json(&self) -> Value {
        let (n, m) = (dof(self.dof), dof(self.inputs));
        json!({"header": header(&self.header), "dof": self.dof, "inputs": self.inputs, "flags": self.flags,
               "q": cut(&self.q, n), "qd": cut(&self.qd, n), "tau_applied": cut(&self.tau_applied, m)})
    }
    fn schema() -> Value {
        object(&[
            ("dof", integer()),
            ("inputs", integer()),
            ("flags", integer()),
            ("q", numbers()),
            ("qd", numbers()),
            ("tau_applied", numbers()),
        ])
    }
}

impl LogRecord for JointCommand {
    const SCHEMA_NAME: &'static str = "cadence.JointCommand";
    fn to_json(&self) -> Value {
        let m = dof(self.inputs);
        json!({"header": header(&self.header), "inputs": self.inputs, "flags": self.flags, "state_seq": self.state_seq, "tau": cut(&self.tau, m)})
    }
    fn schema() -> Value {
        object(&[
            ("inputs", integer()),
            ("flags", integer()),
            ("state_seq", integer()),
            ("tau", numbers()),
        ])
    }
}

impl LogRecord for Telemetry {
    const SCHEMA_NAME: &'static str = "cadence.Telemetry";
    fn to_json(&self) -> Value {
        let n = dof(self.dof);
        json!({"header": header(&self.header), "dof": self.dof, "flags": self.flags, "q_ref": cut(&self.q_ref, n),
               "qd_ref": cut(&self.qd_ref, n), "v": cut(&self.v, n), "sigma": cut(&self.aux_a, n), "u_ism": cut(&self.aux_b, n)})
    }
    fn schema() -> Value {
        object(&[
            ("dof", integer()),
            ("flags", integer()),
            ("q_ref", numbers()),
            ("qd_ref", numbers()),
            ("v", numbers()),
            ("sigma", numbers()),
            ("u_ism", numbers()),
        ])
    }
}

impl LogRecord for Plan {
    const SCHEMA_NAME: &'static str = "cadence.Plan";
    fn to_json(&self) -> Value {
        let n = dof(self.dof);
        let s = (self.steps as usize).min(MAX_PLAN_STEPS);
        json!({"header": header(&self.header), "dof": self.dof, "steps": self.steps, "step_ns": self.step_ns,
               "status": self.status, "iterations": self.iterations, "solve_ns": self.solve_ns, "u": cut2(&self.u, s, n), "q": cut2(&self.q, s + 1, n),
               "qd": cut2(&self.qd, s + 1, n), "q_ref": cut2(&self.q_ref, s + 1, n), "qd_ref": cut2(&self.qd_ref, s + 1, n), "u_ref": cut2(&self.u_ref, s, n)})
    }
    fn schema() -> Value {
        object(&[
            ("dof", integer()),
            ("steps", integer()),
            ("step_ns", integer()),
            ("status", integer()),
            ("iterations", integer()),
            ("solve_ns", integer()),
            ("u", matrix()),
            ("q", matrix()),
            ("qd", matrix()),
            ("q_ref", matrix()),
            ("qd_ref", matrix()),
            ("u_ref", matrix()),
        ])
    }
}

impl LogRecord for LoopStats {
    const SCHEMA_NAME: &'static str = "cadence.LoopStats";
    fn to_json(&self) -> Value {
        json!({"header": header(&self.header), "cycles": self.cycles, "deadline_misses": self.deadline_misses, "overruns": self.overruns,
               "rejects": self.rejects, "wakeup_ns": self.wakeup_ns, "compute_ns": self.compute_ns, "response_ns": self.response_ns})
    }
    fn schema() -> Value {
        let ints = json!({"type": "array", "items": {"type": "integer"}});
        object(&[
            ("cycles", integer()),
            ("deadline_misses", integer()),
            ("overruns", integer()),
            ("rejects", integer()),
            ("wakeup_ns", ints.clone()),
            ("compute_ns", ints.clone()),
            ("response_ns", ints),
        ])
    }
}

impl LogRecord for Heartbeat {
    const SCHEMA_NAME: &'static str = "cadence.Heartbeat";
    fn to_json(&self) -> Value {
        json!({"header": header(&self.header), "pid": self.pid, "state": self.state})
    }
    fn schema() -> Value {
        object(&[("pid", integer()), ("state", integer())])
    }
}

impl LogRecord for FaultEvent {
    const SCHEMA_NAME: &'static str = "cadence.FaultEvent";
    fn to_json(&self) -> Value {
        // NaN is not JSON: a non-finite value is logged as its text.
        let value = if self.value.is_finite() {
            json!(self.value)
        } else {
            json!(self.value.to_string())
        };
        json!({"header": header(&self.header), "kind": self.kind, "code": self.code, "peer": self.peer, "value": value})
    }
    fn schema() -> Value {
        object(&[
            ("kind", integer()),
            ("code", integer()),
            ("peer", integer()),
            ("value", json!({"type": ["number", "string"]})),
        ])
    }
}
