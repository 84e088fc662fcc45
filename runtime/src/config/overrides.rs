//! `--set dotted.key=value`: one value of a scenario overridden for one run, applied to the
//! TOML table before it is parsed, so an override is checked like the file.

use super::error::ConfigError;

/// Set `dotted.key=value` in a TOML table, creating intermediate tables. The value is TOML
/// (`[0.05, 0.05, 0.05]`, `7`, `"x"`); a bare word is a string (`scenario.clock=lockstep`).
pub fn apply_override(table: &mut toml::Table, o: &str) -> Result<(), ConfigError> {
    let bad = |why: &str| ConfigError::Invalid {
        field: "--set".into(),
        value: format!("{o:?}"),
        why: why.into(),
    };
    let (key, value) = o.split_once('=').ok_or_else(|| bad("expected KEY=VALUE"))?;
    let key = key.trim();
    let path: Vec<&str> = key.split('.').collect();
    if path.iter().any(|p| p.is_empty()) {
        return Err(bad("the key must be dotted names like fast.ism.gain"));
    }
    let value: toml::Value = match toml::from_str::<toml::Table>(&format!("v = {}", value.trim())) {
        Ok(mut t) => t.remove("v").ok_or_else(|| bad("no value"))?,
        Err(_) => toml::Value::String(value.trim().to_string()),
    };
    let mut t = table;
    for part in &path[..path.len() - 1] {
        let entry = t
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = entry
            .as_table_mut()
            .ok_or_else(|| bad(&format!("'{part}' is not a table")))?;
    }
    t.insert(path[path.len() - 1].to_string(), value);
    Ok(())
}
