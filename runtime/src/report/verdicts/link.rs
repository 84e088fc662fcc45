//! `drop` and `delay_msgs`: a lossy or late channel. The receiver's link must have hit
//! messages, and the receiver goes on with what it holds (the plant its last command, the fast
//! loop its last plan), its own fallback where that ages out.

use super::Judging;
use crate::stats::LinkCounters;

/// `drop`: a share of a channel's messages lost.
pub(super) fn drop(j: &mut Judging<'_>) {
    link(j)
}

/// `delay_msgs`: a share of a channel's messages late.
pub(super) fn delay_msgs(j: &mut Judging<'_>) {
    link(j)
}

fn link(j: &mut Judging<'_>) {
    let channel = j.f.target.clone();
    let counters: Option<LinkCounters> = match channel.as_str() {
        "command" => j.plant().map(|p| p.command_link),
        "plan" => j.fast().map(|f| f.plan_link),
        _ => j.fast().map(|f| f.state_link),
    };
    let hit = counters.map(|c| c.hit());
    j.o.detected = hit.is_some_and(|h| h > 0);
    j.o.fallback = Some(match channel.as_str() {
        "command" => "plant holds the last command (watchdog if older than W)".into(),
        "plan" => "fast loop keeps the last plan while it is valid".into(),
        _ => "fast loop skips the cycle; the plant holds the last command".into(),
    });
    if hit == Some(0) {
        j.fail("no message was hit (window or share too small?)".into());
    }
    let engagements =
        j.ev.stats
            .plant
            .as_ref()
            .map(|p| p.results.counters.watchdog_engagements);
    j.o.details = serde_json::json!({"receiver": counters,
        "watchdog_engagements_in_run": engagements});
}
