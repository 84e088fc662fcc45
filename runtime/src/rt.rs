//! Real-time setup of a process: scheduling policy, memory locking, core pinning, CPU idle
//! latency and timer slack. Each request is reported as granted or refused (with the OS error)
//! and none is fatal: a machine without the privileges still runs, and the report says so.

use std::fs::File;
use std::io::Write as _;

/// What a process asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RtRequest {
    /// SCHED_FIFO with this priority (1..=99), or `None` for the default policy.
    pub fifo_priority: Option<i32>,
    /// Lock all current and future memory (`mlockall`).
    pub mlockall: bool,
    /// Pin the process to this logical core.
    pub core: Option<usize>,
    /// Hold `/dev/cpu_dma_latency` at 0 while running (idle cores poll instead of halting).
    pub cpu_dma_latency: bool,
    /// Set the timer slack to this many ns (`prctl(PR_SET_TIMERSLACK)`).
    pub timer_slack_ns: Option<u64>,
    /// Under the normal policy, ask for a time slice of this many ns (`sched_setattr` with
    /// `sched_runtime`, EEVDF, Linux 6.12 and later; no privilege needed). A shorter slice
    /// gives an earlier virtual deadline, so the process preempts a longer-sliced one on its
    /// core when it wakes instead of waiting for that one's slice to end.
    pub time_slice_ns: Option<u64>,
}

/// `struct sched_attr` of `sched_setattr(2)`, its first version (48 bytes).
#[repr(C)]
struct SchedAttr {
    size: u32,
    sched_policy: u32,
    sched_flags: u64,
    sched_nice: i32,
    sched_priority: u32,
    sched_runtime: u64,
    sched_deadline: u64,
    sched_period: u64,
}

/// Ask for a time slice of `ns` under SCHED_OTHER for the calling thread.
fn request_time_slice(ns: u64) -> Grant {
    let attr = SchedAttr {
        size: core::mem::size_of::<SchedAttr>() as u32,
        sched_policy: libc::SCHED_OTHER as u32,
        sched_flags: 0,
        // keep the process's nice value
        // SAFETY: getpriority has no preconditions (errno is not consulted: nice may be -1).
        sched_nice: unsafe { libc::getpriority(libc::PRIO_PROCESS, 0) },
        sched_priority: 0,
        sched_runtime: ns,
        sched_deadline: 0,
        sched_period: 0,
    };
    // SAFETY: pid 0 is the calling thread, `attr` is a valid sched_attr of the size it states,
    // flags 0.
    let rc = unsafe { libc::syscall(libc::SYS_sched_setattr, 0, &attr as *const SchedAttr, 0) };
    grant_from_rc(rc as i32)
}

pub use crate::stats::{Grant, RtGrants};

fn grant_from_rc(rc: i32) -> Grant {
    if rc == 0 {
        Grant::Granted
    } else {
        last_os_error()
    }
}

fn last_os_error() -> Grant {
    let e = std::io::Error::last_os_error();
    Grant::Refused {
        errno: e.raw_os_error().unwrap_or(0),
        error: e.to_string(),
    }
}

/// Holds what must stay open while the loop runs (the cpu_dma_latency file).
#[derive(Debug)]
pub struct RtSession {
    /// What was granted.
    pub grants: RtGrants,
    _dma_latency: Option<File>,
}

/// Apply `req` to the calling process (and thread). Never fails; see [`RtSession::grants`].
pub fn apply(req: &RtRequest) -> RtSession {
    let timer_slack = match req.timer_slack_ns {
        None => Grant::NotRequested,
        // SAFETY: PR_SET_TIMERSLACK takes one unsigned long argument.
        Some(ns) => grant_from_rc(unsafe {
            libc::prctl(libc::PR_SET_TIMERSLACK, ns as libc::c_ulong, 0, 0, 0)
        }),
    };
    let pinned = match req.core {
        None => Grant::NotRequested,
        Some(core) => {
            // Not `core_affinity::get_core_ids()`: it lists only the cores in the *current*
            // mask, so a child of a pinned process could never move to another core.
            // SAFETY: sysconf has no preconditions.
            let online = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN) }.max(1) as usize;
            if core >= online {
                Grant::Refused {
                    errno: libc::EINVAL,
                    error: format!("core {core} does not exist ({online} online)"),
                }
            } else if core_affinity::set_for_current(core_affinity::CoreId { id: core }) {
                Grant::Granted
            } else {
                last_os_error()
            }
        }
    };
    let mlockall = if req.mlockall {
        // SAFETY: plain syscall with flag arguments.
        grant_from_rc(unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) })
    } else {
        Grant::NotRequested
    };
    let sched_fifo = match req.fifo_priority {
        None => Grant::NotRequested,
        Some(p) => {
            let param = libc::sched_param { sched_priority: p };
            // SAFETY: pid 0 is the calling thread; `param` is a valid sched_param.
            grant_from_rc(unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) })
        }
    };
    let (cpu_dma_latency, file) = if req.cpu_dma_latency {
        match hold_cpu_dma_latency() {
            Ok(f) => (Grant::Granted, Some(f)),
            Err(e) => (
                Grant::Refused {
                    errno: e.raw_os_error().unwrap_or(0),
                    error: e.to_string(),
                },
                None,
            ),
        }
    } else {
        (Grant::NotRequested, None)
    };
    RtSession {
        grants: RtGrants {
            sched_fifo,
            priority: req.fifo_priority,
            mlockall,
            pinned,
            core: req.core,
            cpu_dma_latency,
            timer_slack,
            time_slice: match req.time_slice_ns {
                // under SCHED_FIFO the slice means nothing
                Some(ns) if req.fifo_priority.is_none() => request_time_slice(ns),
                _ => Grant::NotRequested,
            },
        },
        _dma_latency: file,
    }
}

/// Back to the normal policy for the calling thread, once its loop is over: what a process does
/// after its last cycle (its statistics, its files) must not hold up loops still running on
/// its core. Whether it worked changes nothing: the loop is over either way.
pub fn leave_realtime() {
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: pid 0 is the calling thread; `param` is a valid sched_param for SCHED_OTHER.
    let _ = unsafe { libc::sched_setscheduler(0, libc::SCHED_OTHER, &param) };
}

fn hold_cpu_dma_latency() -> std::io::Result<File> {
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/cpu_dma_latency")?;
    // The PM QoS interface takes a 32-bit binary value; it holds while the file is open.
    f.write_all(&0i32.to_ne_bytes())?;
    Ok(f)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nothing_requested_grants_nothing_and_refuses_nothing() {
        let s = apply(&RtRequest::default());
        assert_eq!(s.grants.sched_fifo, Grant::NotRequested);
        assert!(s.grants.refusals().is_empty());
        assert_eq!(s.grants.policy(), "SCHED_OTHER");
    }

    #[test]
    fn an_absent_core_is_refused_not_fatal() {
        let s = apply(&RtRequest {
            core: Some(100_000),
            ..Default::default()
        });
        assert!(matches!(s.grants.pinned, Grant::Refused { .. }));
        assert_eq!(s.grants.refusals().len(), 1);
    }

    #[test]
    fn timer_slack_is_granted_to_anyone() {
        let s = apply(&RtRequest {
            timer_slack_ns: Some(1),
            ..Default::default()
        });
        assert_eq!(s.grants.timer_slack, Grant::Granted);
    }

    #[test]
    fn a_time_slice_of_the_normal_policy_is_granted_without_privileges() {
        // granted by any kernel that knows sched_setattr (3.14 on); from 6.12 it takes effect
        let s = apply(&RtRequest {
            time_slice_ns: Some(100_000),
            ..Default::default()
        });
        assert_eq!(s.grants.time_slice, Grant::Granted);
        assert_eq!(s.grants.policy(), "SCHED_OTHER");
    }
}
