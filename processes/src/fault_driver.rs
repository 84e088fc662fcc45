//! The launcher's half of a fault plan: the faults applied from outside the processes (SIGKILL
//! and restart, SIGSTOP/SIGCONT, a busy process on a core), at the plan's simulated times. The
//! simulated time is read from the plant's state channel, so both clocks drive it alike.

use cadence::config::{FaultKind, Scenario};
use cadence::wire::Role;

/// One thing the launcher does to the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// SIGKILL the process.
    Kill(Role),
    /// Start the process again; it joins the run.
    Restart(Role),
    /// SIGSTOP.
    Stop(Role),
    /// SIGCONT.
    Cont(Role),
    /// Start a busy process pinned to the core.
    LoadOn(usize),
    /// Stop it.
    LoadOff(usize),
}

/// An action at a simulated time, for fault `index` of the plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Scheduled {
    /// Simulated time, ns.
    pub at_ns: u64,
    /// What.
    pub action: Action,
    /// Fault index in the plan.
    pub index: usize,
}

impl Action {
    /// Name in reports.
    pub fn name(self) -> &'static str {
        match self {
            Action::Kill(_) => "kill",
            Action::Restart(_) => "restart",
            Action::Stop(_) => "stop",
            Action::Cont(_) => "cont",
            Action::LoadOn(_) => "load_on",
            Action::LoadOff(_) => "load_off",
        }
    }
}

/// The external actions of a plan, in time order.
pub fn schedule(s: &Scenario) -> Vec<Scheduled> {
    let mut out = Vec::new();
    for (index, f) in s.faults.iter().enumerate() {
        // `remote_bridge` is the other side's to carry out: no role here.
        let role = Role::PROCESSES
            .into_iter()
            .chain([Role::Bridge])
            .find(|r| r.name() == f.target);
        let at = f.at_ns();
        let end = f.end_ns();
        let mut push = |at_ns: u64, action: Action| {
            out.push(Scheduled {
                at_ns,
                action,
                index,
            })
        };
        match (f.kind, role) {
            (FaultKind::Kill, Some(r)) => {
                push(at, Action::Kill(r));
                if end != u64::MAX {
                    push(end, Action::Restart(r));
                }
            }
            (FaultKind::Pause, Some(r)) => {
                push(at, Action::Stop(r));
                push(end, Action::Cont(r));
            }
            (FaultKind::CpuLoad, _) => {
                let core = if f.target == "core1" { 1 } else { 0 };
                push(at, Action::LoadOn(core));
                push(end, Action::LoadOff(core));
            }
            _ => {}
        }
    }
    out.sort_by_key(|a| a.at_ns);
    out
}

/// Pin the calling thread to `core` and spin until killed (`cadence burn`).
pub fn burn(core: usize) -> ! {
    if let Some(id) = core_affinity::get_core_ids()
        .unwrap_or_default()
        .into_iter()
        .find(|c| c.id == core)
    {
        core_affinity::set_for_current(id);
    }
    let mut x = 0u64;
    loop {
        x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
        std::hint::black_box(x);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plan_becomes_ordered_actions() {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../config/default.toml"
        ))
        .unwrap();
        let mut s = Scenario::from_toml(&text).unwrap();
        s.add_faults(&[
            "kind=pause,target=fast,at_s=2,duration_s=0.1".into(),
            "kind=kill,target=slow,at_s=1,restart_after_s=0.5".into(),
            "kind=kill,target=logger,at_s=3".into(),
            "kind=drop,target=command,at_s=1,duration_s=1,share=0.1".into(),
        ])
        .unwrap();
        let a: Vec<(u64, Action)> = schedule(&s).iter().map(|x| (x.at_ns, x.action)).collect();
        assert_eq!(
            a,
            vec![
                (1_000_000_000, Action::Kill(Role::Slow)),
                (1_500_000_000, Action::Restart(Role::Slow)),
                (2_000_000_000, Action::Stop(Role::Fast)),
                (2_100_000_000, Action::Cont(Role::Fast)),
                (3_000_000_000, Action::Kill(Role::Logger)),
            ]
        );
    }
}
