//! The part of a run one launcher starts: a subset of the roles and a namespace of channels,
//! so one run can span two hosts through their bridges; and the rules of such a split, checked
//! before anything starts.

use super::LaunchError;
use cadence::config::Scenario;
use cadence::wire::Role;

/// The part of a run one launcher starts: a subset of the roles (`--roles`) and a namespace of
/// channels (`--namespace`), so one run can span two hosts through their bridges, or two
/// launchers on one machine that see each other only through Zenoh.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Split {
    /// The roles started here; `None`: every role the scenario has.
    pub roles: Option<Vec<Role>>,
    /// Channels' namespace (`""`: the default).
    pub namespace: String,
}

impl Split {
    /// Parse `--roles plant,fast,logger,bridge`.
    pub fn parse_roles(text: &str) -> Result<Vec<Role>, String> {
        let mut roles = Vec::new();
        for name in text.split(',').map(str::trim) {
            let role = Role::from_name(name)
                .filter(|r| *r != Role::Launcher)
                .ok_or_else(|| {
                    format!(
                        "'{name}' is not a role; the roles: plant, fast, slow, logger, bridge, live"
                    )
                })?;
            if roles.contains(&role) {
                return Err(format!("'{name}' is named twice"));
            }
            roles.push(role);
        }
        Ok(roles)
    }

    /// Whether `role` runs under this launcher.
    pub fn local(&self, role: Role) -> bool {
        self.roles.as_ref().is_none_or(|r| r.contains(&role))
    }

    /// The run's processes that run under another launcher.
    pub fn remote(&self) -> Vec<Role> {
        Role::PROCESSES
            .into_iter()
            .filter(|r| !self.local(*r))
            .collect()
    }

    /// A launcher without the plant follows: it learns the run id from the other side and its
    /// processes start on the other side's start command.
    pub fn follower(&self) -> bool {
        !self.local(Role::Plant)
    }

    /// The rules of a split: checked before anything starts.
    pub fn check(&self, s: &Scenario) -> Result<(), LaunchError> {
        let bad = |why: String| LaunchError::Override {
            flag: "roles",
            value: self
                .roles
                .as_ref()
                .map(|r| r.iter().map(|r| r.name()).collect::<Vec<_>>().join(","))
                .unwrap_or_default(),
            why,
        };
        if self
            .namespace
            .chars()
            .any(|c| !(c.is_ascii_alphanumeric() || c == '-' || c == '_'))
        {
            return Err(LaunchError::Override {
                flag: "namespace",
                value: self.namespace.clone(),
                why: "letters, digits, '-' and '_' only".into(),
            });
        }
        if self.roles.is_none() {
            return Ok(());
        }
        if self.local(Role::Plant) != self.local(Role::Fast) {
            return Err(bad(
                "plant and fast run on one host: the 1 kHz loop never crosses a network".into(),
            ));
        }
        for (role, on) in [
            (Role::Bridge, s.bridge.enabled()),
            (Role::Live, s.live.enabled()),
        ] {
            if self.local(role) && !on {
                return Err(bad(format!(
                    "{role} is named but the scenario has none ([{role}] is off)"
                )));
            }
        }
        if self.remote().is_empty() {
            return Ok(());
        }
        if !self.local(Role::Bridge) {
            return Err(bad(format!(
                "{} run elsewhere: a split run needs the bridge here",
                self.remote()
                    .iter()
                    .map(|r| r.name())
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
        let needs = |c: &str, why: &str| -> Result<(), LaunchError> {
            match s.bridge.import.iter().any(|i| i == c) {
                true => Ok(()),
                false => Err(bad(format!("bridge.import must hold '{c}': {why}"))),
            }
        };
        if self.follower() {
            needs(
                "lifecycle",
                "the start and the stop come from the plant's host",
            )?;
            if s.bridge.connect.is_empty() {
                return Err(bad(
                    "bridge.connect is empty: this side learns the run id from the other side's bridge"
                        .into(),
                ));
            }
        } else {
            needs(
                "heartbeat",
                "the start barrier waits for the other side's processes",
            )?;
        }
        for name in &s.bridge.import {
            let writer = match name.as_str() {
                "state" => Some(Role::Plant),
                "telemetry" => Some(Role::Fast),
                "plan" => Some(Role::Slow),
                _ => None,
            };
            if let Some(w) = writer.filter(|w| self.local(*w)) {
                return Err(bad(format!(
                    "bridge.import holds '{name}', but its writer {w} runs here"
                )));
            }
        }
        Ok(())
    }
}
