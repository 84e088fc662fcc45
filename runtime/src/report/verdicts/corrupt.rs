//! `corrupt`: bad messages on a channel, made by the sender. The receiver's validation must
//! reject every one (in lockstep, where every message is read, exactly as many as were sent),
//! and no applied torque may be non-finite or beyond its limit.

use super::Judging;
use crate::config::ClockMode;

/// `corrupt`, on the state, command or plan channel.
pub(super) fn corrupt(j: &mut Judging<'_>) {
    let stats = j.ev.stats;
    let (sent, rejected, rejects_by_kind) = match j.f.target.as_str() {
        "command" => {
            j.fast();
            j.plant();
            (
                stats
                    .fast
                    .as_ref()
                    .map(|f| f.results.command_corrupted_sent),
                stats.plant.as_ref().map(|p| p.rejects_total()),
                stats.plant.as_ref().map(|p| &p.rejects),
            )
        }
        "plan" => {
            j.slow();
            j.fast();
            (
                stats.slow.as_ref().map(|s| s.results.plan_corrupted_sent),
                stats.fast.as_ref().map(|f| f.rejects_total()),
                stats.fast.as_ref().map(|f| &f.rejects),
            )
        }
        _ => {
            j.plant();
            j.fast();
            (
                stats.plant.as_ref().map(|p| p.results.state_corrupted_sent),
                stats.fast.as_ref().map(|f| f.rejects_total()),
                stats.fast.as_ref().map(|f| &f.rejects),
            )
        }
    };
    j.o.detected = rejected.is_some_and(|r| r > 0);
    j.o.fallback = Some("receiver rejects and counts it, keeps its last good input".into());
    if let (Some(sent), Some(rejected)) = (sent, rejected) {
        if sent == 0 {
            j.fail("no message was corrupted (window or share too small?)".into());
        } else if rejected == 0 || rejected > sent {
            j.fail(format!("{sent} corrupted sent, {rejected} rejected"));
        } else if j.ev.scenario.scenario.clock == ClockMode::Lockstep && rejected != sent {
            // In lockstep every message is read, so every one must be rejected.
            j.fail(format!("{sent} corrupted sent, only {rejected} rejected"));
        }
    }
    let tau_max = &j.ev.scenario.robot.tau_max;
    let bad_torques =
        j.ev.series
            .states_in(j.at, j.w.judged_until())
            .filter(|st| {
                st.tau
                    .iter()
                    .zip(tau_max)
                    .any(|(t, m)| !t.is_finite() || t.abs() > m * (1.0 + 1e-12))
            })
            .count();
    if bad_torques > 0 {
        j.fail(format!(
            "{bad_torques} applied torque(s) non-finite or beyond tau_max"
        ));
    }
    j.o.details = serde_json::json!({"corrupted_sent": sent, "rejected": rejected,
        "rejects_by_kind": rejects_by_kind, "bad_torques": bad_torques});
}
