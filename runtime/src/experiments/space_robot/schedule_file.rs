//! The TV-LQR schedule as a file (the run directory's `tvlqr-schedule.bin`): what the planning
//! step hands the fast loop, the slow loop's reference and the report.
//!
//! Layout: a first line `cadence-tvlqr 1`, a second line of JSON (`period_s`, `inputs`,
//! `samples`, `record`: the f64 count per sample, and `fields`: each field's name and length in
//! order), then `samples` records of little-endian f64: `t_s`, `q` (5), `qd` (5), `qdd` (5),
//! `force` (Q0, 5), `open_loop` (u_o, 15), `gain` (G, 15 × 30, row-major). Reading checks every
//! size, that every number is finite and that the samples are `period_s` apart from 0.

use crate::control::perturbation::STATES;
use crate::control::tvlqr::{Gain, Schedule, ScheduleSample};
use crate::model::space_robot::rigid::RIGID_DOF;
use crate::model::space_robot::INPUTS;
use serde_json::json;
use std::path::Path;

const MAGIC: &str = "cadence-tvlqr 1";
const FIELDS: [(&str, usize); 7] = [
    ("t_s", 1),
    ("q", RIGID_DOF),
    ("qd", RIGID_DOF),
    ("qdd", RIGID_DOF),
    ("force", RIGID_DOF),
    ("open_loop", INPUTS),
    ("gain", INPUTS * STATES),
];
/// f64 per sample.
pub const RECORD: usize = 1 + 4 * RIGID_DOF + INPUTS + INPUTS * STATES;

/// Why a schedule file was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScheduleFileError {
    /// Reading or writing failed.
    #[error("{path}: {reason}")]
    Io {
        /// The file.
        path: String,
        /// The system's reason.
        reason: String,
    },
    /// Not a schedule file of this version, or its header or size is wrong.
    #[error("{path}: {why}")]
    Format {
        /// The file.
        path: String,
        /// What is wrong.
        why: String,
    },
}

fn fields() -> serde_json::Value {
    serde_json::Value::Array(
        FIELDS
            .iter()
            .map(|(n, l)| json!({"name": n, "len": l}))
            .collect(),
    )
}

/// Writes `s` to `path` (whole or not at all).
pub fn write(path: &Path, s: &Schedule) -> Result<(), ScheduleFileError> {
    let header = json!({"period_s": s.period_s, "inputs": s.inputs, "samples": s.samples.len(),
                        "record": RECORD, "fields": fields()});
    let mut bytes = format!("{MAGIC}\n{header}\n").into_bytes();
    bytes.reserve(s.samples.len() * RECORD * 8);
    for x in &s.samples {
        let mut put = |v: f64| bytes.extend_from_slice(&v.to_le_bytes());
        put(x.t_s);
        for v in
            x.q.iter()
                .chain(&x.qd)
                .chain(&x.qdd)
                .chain(&x.force)
                .chain(&x.open_loop)
        {
            put(*v);
        }
        for i in 0..INPUTS {
            for j in 0..STATES {
                put(x.gain[(i, j)]);
            }
        }
    }
    crate::layout::write_file(path, &bytes).map_err(|e| ScheduleFileError::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    })
}

/// Reads a schedule written by [`write`], checking it whole.
pub fn read(path: &Path) -> Result<Schedule, ScheduleFileError> {
    let name = path.display().to_string();
    let bad = |why: String| ScheduleFileError::Format {
        path: name.clone(),
        why,
    };
    let bytes = std::fs::read(path).map_err(|e| ScheduleFileError::Io {
        path: name.clone(),
        reason: e.to_string(),
    })?;
    let line = |from: usize| -> Result<(usize, &str), ScheduleFileError> {
        let end = bytes[from..]
            .iter()
            .position(|b| *b == b'\n')
            .ok_or_else(|| bad("no header line".into()))?;
        let text = std::str::from_utf8(&bytes[from..from + end])
            .map_err(|_| bad("the header is not text".into()))?;
        Ok((from + end + 1, text))
    };
    let (next, magic) = line(0)?;
    if magic != MAGIC {
        return Err(bad(format!("starts with {magic:?}, not {MAGIC:?}")));
    }
    let (data, header) = line(next)?;
    let h: serde_json::Value =
        serde_json::from_str(header).map_err(|e| bad(format!("header: {e}")))?;
    let period_s = h["period_s"].as_f64().unwrap_or(f64::NAN);
    let inputs = h["inputs"].as_u64().unwrap_or(u64::MAX) as usize;
    let samples = h["samples"].as_u64().unwrap_or(0) as usize;
    if !(period_s.is_finite() && period_s > 0.0) {
        return Err(bad(format!("period_s = {}: must be > 0", h["period_s"])));
    }
    if inputs == 0 || inputs > INPUTS {
        return Err(bad(format!(
            "inputs = {}: must be 1..={INPUTS}",
            h["inputs"]
        )));
    }
    if h["record"].as_u64() != Some(RECORD as u64) || h["fields"] != fields() {
        return Err(bad(format!(
            "record layout {} / {}: this build reads {RECORD} f64 as {}",
            h["record"],
            h["fields"],
            fields()
        )));
    }
    let body = &bytes[data..];
    if samples == 0 || samples.checked_mul(RECORD * 8) != Some(body.len()) {
        return Err(bad(format!(
            "{} bytes of samples for {samples} samples of {RECORD} f64",
            body.len()
        )));
    }
    let mut out = Vec::with_capacity(samples);
    for (k, rec) in body.chunks_exact(RECORD * 8).enumerate() {
        let v: Vec<f64> = rec
            .chunks_exact(8)
            .map(|b| f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]))
            .collect();
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(bad(format!("sample {k}: value {i} is {}", v[i])));
        }
        let t_s = v[0];
        if (t_s - k as f64 * period_s).abs() > 1e-9 * (1.0 + t_s.abs()) {
            return Err(bad(format!(
                "sample {k}: t_s = {t_s}, not {} (every period_s from 0)",
                k as f64 * period_s
            )));
        }
        let arr = |o: usize| -> [f64; RIGID_DOF] { std::array::from_fn(|i| v[o + i]) };
        let o = 1 + 4 * RIGID_DOF;
        out.push(ScheduleSample {
            t_s,
            q: arr(1),
            qd: arr(1 + RIGID_DOF),
            qdd: arr(1 + 2 * RIGID_DOF),
            force: arr(1 + 3 * RIGID_DOF),
            open_loop: std::array::from_fn(|i| v[o + i]),
            gain: Gain::from_fn(|i, j| v[o + INPUTS + i * STATES + j]),
        });
    }
    Ok(Schedule {
        period_s,
        inputs,
        samples: out,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn schedule() -> Schedule {
        let samples = (0..4)
            .map(|k| ScheduleSample {
                t_s: k as f64 * 1e-3,
                q: [k as f64, 1.0, 2.0, 3.0, 4.0],
                qd: [0.5; 5],
                qdd: [-0.5; 5],
                force: [10.0; 5],
                open_loop: std::array::from_fn(|i| i as f64),
                gain: Gain::from_fn(|i, j| (i * 100 + j) as f64 + k as f64),
            })
            .collect();
        Schedule {
            period_s: 1e-3,
            inputs: 15,
            samples,
        }
    }

    #[test]
    fn a_schedule_round_trips_exactly_and_a_damaged_one_is_refused_with_the_reason() {
        let dir = std::env::temp_dir().join(format!("cadence-sched-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("s.bin");
        let s = schedule();
        write(&path, &s).unwrap();
        let back = read(&path).unwrap();
        assert_eq!(back.samples, s.samples);
        assert_eq!((back.period_s, back.inputs), (s.period_s, s.inputs));
        let bytes = std::fs::read(&path).unwrap();
        // truncated
        std::fs::write(&path, &bytes[..bytes.len() - 8]).unwrap();
        let e = read(&path).unwrap_err().to_string();
        assert!(e.contains("bytes of samples"), "{e}");
        // a NaN in a gain
        let mut nan = bytes.clone();
        let at = nan.len() - 8;
        nan[at..].copy_from_slice(&f64::NAN.to_le_bytes());
        std::fs::write(&path, &nan).unwrap();
        let e = read(&path).unwrap_err().to_string();
        assert!(e.contains("sample 3") && e.contains("NaN"), "{e}");
        // another file
        std::fs::write(&path, b"hello\n{}\n").unwrap();
        let e = read(&path).unwrap_err().to_string();
        assert!(e.contains("not \"cadence-tvlqr 1\""), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
