//! From TOML to a scenario, every problem named by its full path: an unknown key by its path and
//! the keys its table knows (and, when it stands for a required key, the key that is missing);
//! a wrong type by the field's path, what it expected and what it found.

use super::error::ConfigError;
use serde::de::DeserializeOwned;

/// How many unknown keys are collected before the first is reported.
const MAX_UNKNOWN: usize = 16;

/// Parse TOML text into a table; a syntax error names the line and column.
pub fn table(text: &str) -> Result<toml::Table, ConfigError> {
    toml::from_str(text).map_err(|e| ConfigError::Parse(e.to_string()))
}

/// Parse TOML text into a table without quoting any of it (for files a scenario names, which
/// may hold anything): the line and the parser's words only.
pub fn table_quiet(text: &str) -> Result<toml::Table, ConfigError> {
    toml::from_str(text).map_err(|e: toml::de::Error| {
        let line = e
            .span()
            .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
        ConfigError::Parse(match line {
            Some(l) => format!("line {l}: {}", e.message()),
            None => e.message().to_string(),
        })
    })
}

/// Split a path as serde_path_to_error prints it (`robot.chain.links[2].mass`) into segments,
/// array indices kept in their own segments.
fn segments(path: &str) -> Vec<String> {
    path.split('.')
        .filter(|s| !s.is_empty() && *s != "?")
        .flat_map(|s| {
            let mut out = Vec::new();
            let mut rest = s;
            while let Some(i) = rest.find('[') {
                if i > 0 {
                    out.push(rest[..i].to_string());
                }
                let end = rest[i..].find(']').map(|e| i + e + 1).unwrap_or(rest.len());
                out.push(rest[i..end].to_string());
                rest = &rest[end..];
            }
            if !rest.is_empty() {
                out.push(rest.to_string());
            }
            out
        })
        .collect()
}

/// Remove `key` from the table at `path` (an index `[n]` after an array picks its n-th table).
fn remove(table: &mut toml::Table, path: &[String], key: &str) -> bool {
    let Some((seg, rest)) = path.split_first() else {
        return table.remove(key).is_some();
    };
    match table.get_mut(seg) {
        Some(toml::Value::Table(inner)) => remove(inner, rest, key),
        Some(toml::Value::Array(items)) => {
            let Some((index, rest)) = rest.split_first() else {
                return false;
            };
            let i = index
                .strip_prefix('[')
                .and_then(|s| s.strip_suffix(']'))
                .and_then(|s| s.parse::<usize>().ok());
            match i.and_then(|i| items.get_mut(i)) {
                Some(toml::Value::Table(t)) => remove(t, rest, key),
                _ => false,
            }
        }
        _ => false,
    }
}

/// The text between the first pair of backquotes.
fn quoted(msg: &str) -> Option<&str> {
    let a = msg.find('`')? + 1;
    let b = a + msg[a..].find('`')?;
    Some(&msg[a..b])
}

/// The sections whose loop timing the file holds at their top level (see [`nest_timing`]).
pub const LOOP_SECTIONS: [&str; 6] = ["plant", "fast", "slow", "logger", "live", "bridge"];
/// The loop sections whose timing has a default when the file gives none of its keys.
const TIMING_DEFAULTS: [&str; 2] = ["live", "bridge"];
/// The keys of a loop's timing.
const TIMING_KEYS: [&str; 5] = ["period_us", "phase_us", "deadline_us", "core", "priority"];

/// The path as the file spells it: a loop section's timing keys stand at its top level.
fn join(path: &[String], key: &str) -> String {
    let mut s = String::new();
    let nested =
        path.len() >= 2 && LOOP_SECTIONS.contains(&path[0].as_str()) && path[1] == "timing";
    for (i, p) in path.iter().enumerate() {
        if nested && i == 1 {
            continue;
        }
        if !s.is_empty() && !p.starts_with('[') {
            s.push('.');
        }
        s.push_str(p);
    }
    if !key.is_empty() {
        if !s.is_empty() {
            s.push('.');
        }
        s.push_str(key);
    }
    s
}

/// "invalid type: string \"x\", expected u64" → "expected u64, found string \"x\"".
fn reword(msg: &str) -> String {
    if let Some(rest) = msg.strip_prefix("invalid type: ") {
        if let Some((found, expected)) = rest.split_once(", expected ") {
            return format!("expected {expected}, found {found}");
        }
    }
    if let Some(rest) = msg.strip_prefix("invalid value: ") {
        if let Some((found, expected)) = rest.split_once(", expected ") {
            return format!("expected {expected}, found {found}");
        }
    }
    msg.to_string()
}

/// A loop section's timing keys (`period_us`, ...) stand beside its own keys in the file; the
/// types hold them as a `timing` table of their own (so every key is checked and named):
/// move them there. A `timing` key in the file itself is unknown.
pub fn nest_timing(table: &mut toml::Table) -> Result<(), ConfigError> {
    for name in LOOP_SECTIONS {
        let Some(toml::Value::Table(section)) = table.get_mut(name) else {
            continue;
        };
        if section.contains_key("timing") {
            return Err(ConfigError::Unknown {
                keys: vec![format!("{name}.timing")],
                known:
                    "the loop's keys, period_us, phase_us, deadline_us, core, priority among them"
                        .into(),
                missing: Vec::new(),
            });
        }
        let mut timing = toml::Table::new();
        for key in TIMING_KEYS {
            if let Some(v) = section.remove(key) {
                timing.insert(key.to_string(), v);
            }
        }
        // A section whose timing has defaults (the live view's) may give none of its keys.
        if !timing.is_empty() || !TIMING_DEFAULTS.contains(&name) {
            section.insert("timing".into(), toml::Value::Table(timing));
        }
    }
    Ok(())
}

/// The inverse of [`nest_timing`], for writing a scenario as the file format has it.
pub fn flatten_timing(table: &mut toml::Table) {
    for name in LOOP_SECTIONS {
        if let Some(toml::Value::Table(section)) = table.get_mut(name) {
            if let Some(toml::Value::Table(timing)) = section.remove("timing") {
                for (k, v) in timing {
                    section.insert(k, v);
                }
            }
        }
    }
}

/// Deserialize `T` from `table`. An unknown key is reported with its full path and the keys
/// its table knows; every unknown key is collected (up to 16), and a required key left missing
/// by a rename is named beside them. Any other error names the full path of its field.
pub fn from_table<T: DeserializeOwned>(mut table: toml::Table) -> Result<T, ConfigError> {
    let mut unknown: Vec<(String, String)> = Vec::new();
    loop {
        let value = toml::Value::Table(table.clone());
        let err = match serde_path_to_error::deserialize::<_, T>(value) {
            Ok(v) if unknown.is_empty() => return Ok(v),
            Ok(_) => {
                return Err(ConfigError::Unknown {
                    keys: unknown.iter().map(|(k, _)| k.clone()).collect(),
                    known: unknown[0].1.clone(),
                    missing: Vec::new(),
                })
            }
            Err(e) => e,
        };
        let mut path = segments(&err.path().to_string());
        let msg = err.inner().message().to_string();
        if msg.starts_with("unknown field") && unknown.len() < MAX_UNKNOWN {
            if let Some(key) = quoted(&msg) {
                let known = msg
                    .split_once("expected ")
                    .map(|(_, k)| k.to_string())
                    .unwrap_or_else(|| "none".into());
                let key = key.to_string();
                // The path may end with the unknown key itself.
                if path.last() == Some(&key) {
                    path.pop();
                }
                if remove(&mut table, &path, &key) {
                    // A loop section's `timing` is its timing keys in the file.
                    let known = if path.len() == 1 && LOOP_SECTIONS.contains(&path[0].as_str()) {
                        known.replace(
                            "`timing`",
                            "`period_us`, `phase_us`, `deadline_us`, `core`, `priority`",
                        )
                    } else {
                        known
                    };
                    unknown.push((join(&path, &key), known));
                    continue;
                }
            }
        }
        if msg.starts_with("missing field") {
            let field = join(&path, quoted(&msg).unwrap_or("?"));
            if !unknown.is_empty() {
                return Err(ConfigError::Unknown {
                    keys: unknown.iter().map(|(k, _)| k.clone()).collect(),
                    known: unknown[0].1.clone(),
                    missing: vec![field],
                });
            }
            return Err(ConfigError::Missing { field });
        }
        if !unknown.is_empty() {
            return Err(ConfigError::Unknown {
                keys: unknown.iter().map(|(k, _)| k.clone()).collect(),
                known: unknown[0].1.clone(),
                missing: Vec::new(),
            });
        }
        let field = join(&path, "");
        return Err(ConfigError::Type {
            field: if field.is_empty() {
                "(top)".into()
            } else {
                field
            },
            why: reword(&msg),
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_split_into_keys_and_indices() {
        assert_eq!(
            segments("robot.chain.links[2].mass"),
            ["robot", "chain", "links", "[2]", "mass"]
        );
        assert_eq!(segments("faults[0]"), ["faults", "[0]"]);
        assert_eq!(join(&segments("faults[0]"), "delay"), "faults[0].delay");
    }

    #[test]
    fn unknown_keys_are_removed_where_they_stand_even_in_arrays_of_tables() {
        let mut t: toml::Table =
            toml::from_str("[a]\nx = 1\n[[f]]\ny = 2\n[[f]]\nz = 3\n").unwrap();
        assert!(remove(&mut t, &segments("a"), "x"));
        assert!(remove(&mut t, &segments("f[1]"), "z"));
        assert!(!remove(&mut t, &segments("f[0]"), "z"));
        assert_eq!(t.to_string(), "[a]\n\n[[f]]\ny = 2\n\n[[f]]\n");
    }
}

#[cfg(test)]
mod scenario_tests {
    use crate::config::{ConfigError, Scenario};

    #[test]
    fn a_wrong_type_names_the_full_path_of_its_field() {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../config/default.toml"
        ))
        .unwrap();
        for (from, to, field) in [
            (
                "period_us = 1000\nphase_us = 0",
                "period_us = \"x\"\nphase_us = 0",
                "plant.period_us",
            ),
            ("c = [10.0, 10.0, 10.0]", "c = \"x\"", "fast.ism.c"),
            (
                "tolerance = 1e-6",
                "tolerance = true",
                "slow.mpc.solver.tolerance",
            ),
            ("scale = 1.0", "scale = [1.0]", "robot.uncertainty.scale"),
        ] {
            assert!(text.contains(from), "{from}");
            let e = Scenario::from_toml(&text.replacen(from, to, 1)).unwrap_err();
            assert!(
                matches!(&e, ConfigError::Type { field: f, why } if f == field && why.starts_with("expected")),
                "{to}: {e}"
            );
        }
    }
}
