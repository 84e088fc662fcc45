//! Sections a plug-in brings: the tables under `[robot]`, `[nominal]`, `[fast]` and `[slow]`
//! that config itself does not know (`[fast.tvlqr]`, `[robot.elastic]`, `[slow.platform]`, ...).
//! Config keeps them as plain TOML where the file put them; the plug-in that reads one parses
//! it with its own type ([`PluginSections::parse`]), every error named by its full path, and
//! the task layer's check refuses a section no plug-in of the catalog reads, before any process
//! starts. So a new law, model or reference brings its section in its own file, and config
//! never learns its fields.

use super::error::ConfigError;
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::collections::BTreeMap;

/// The sections of config's that may hold plug-in tables.
pub const PLUGIN_PARENTS: [&str; 4] = ["robot", "nominal", "fast", "slow"];

/// The plug-in tables of one section (`fast`: `tvlqr`, ...), by key, as written.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PluginSections {
    tables: BTreeMap<String, toml::Table>,
}

impl PluginSections {
    /// The table `key`, as written.
    pub fn get(&self, key: &str) -> Option<&toml::Table> {
        self.tables.get(key)
    }

    /// The keys of the tables present.
    pub fn keys(&self) -> impl Iterator<Item = &str> {
        self.tables.keys().map(String::as_str)
    }

    /// Whether there is none.
    pub fn is_empty(&self) -> bool {
        self.tables.is_empty()
    }

    /// Keep `table` as `key` (replacing one of that key).
    pub fn insert(&mut self, key: &str, table: toml::Table) {
        self.tables.insert(key.to_string(), table);
    }

    /// Set `key` to `value` serialised (a plug-in writing back what it resolved, such as the
    /// schedule file the launcher planned).
    pub fn set<T: Serialize>(&mut self, key: &str, value: &T) -> Result<(), ConfigError> {
        let table = toml::Table::try_from(value)
            .map_err(|e| ConfigError::invalid(key, "", format!("cannot be written: {e}")))?;
        self.insert(key, table);
        Ok(())
    }

    /// The table `key` parsed as `T`, its errors naming `<parent>.<key>.<field>`; `None` when
    /// the section is absent.
    pub fn parse<T: DeserializeOwned>(
        &self,
        parent: &str,
        key: &str,
    ) -> Result<Option<T>, ConfigError> {
        match self.tables.get(key) {
            None => Ok(None),
            Some(t) => parse_table(t.clone(), &format!("{parent}.{key}")).map(Some),
        }
    }

    /// Into a TOML table (the file's form), beside `parent`'s own keys.
    pub(crate) fn write_into(&self, parent: &mut toml::Table) {
        for (k, t) in &self.tables {
            parent.insert(k.clone(), toml::Value::Table(t.clone()));
        }
    }

    /// Take the plug-in tables out of `section` (a table of the file): every table-valued key
    /// that `known` (the section's own fields) does not name.
    pub(crate) fn take_from(section: &mut toml::Table, known: &[&str]) -> PluginSections {
        let keys: Vec<String> = section
            .iter()
            .filter(|(k, v)| v.is_table() && !known.contains(&k.as_str()))
            .map(|(k, _)| k.clone())
            .collect();
        let mut out = PluginSections::default();
        for k in keys {
            if let Some(toml::Value::Table(t)) = section.remove(&k) {
                out.tables.insert(k, t);
            }
        }
        out
    }
}

/// Deserialize `T` from `table`, every error named with `prefix` before its path, as if the
/// table stood at `prefix` in the scenario file.
pub fn parse_table<T: DeserializeOwned>(
    table: toml::Table,
    prefix: &str,
) -> Result<T, ConfigError> {
    let full = |k: &str| match k {
        "" | "(top)" => prefix.to_string(),
        k => format!("{prefix}.{k}"),
    };
    super::parse::from_table::<T>(table).map_err(|e| match e {
        ConfigError::Unknown {
            keys,
            known,
            missing,
        } => ConfigError::Unknown {
            keys: keys.iter().map(|k| full(k)).collect(),
            known,
            missing: missing.iter().map(|k| full(k)).collect(),
        },
        ConfigError::Missing { field } => ConfigError::Missing {
            field: full(&field),
        },
        ConfigError::Type { field, why } => ConfigError::Type {
            field: full(&field),
            why,
        },
        ConfigError::Invalid { field, value, why } => ConfigError::Invalid {
            field: full(&field),
            value,
            why,
        },
        e => e,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct Gains {
        omega: f64,
        #[serde(default)]
        extra: Vec<f64>,
    }

    #[test]
    fn a_plug_in_section_parses_with_its_own_type_and_its_errors_carry_the_full_path() {
        let mut fast: toml::Table =
            toml::from_str("law = \"x\"\n[ism]\nc = 1\n[backstepping]\nomega = 5.0\n").unwrap();
        let p = PluginSections::take_from(&mut fast, &["law", "ism"]);
        assert!(fast.contains_key("ism") && !fast.contains_key("backstepping"));
        assert_eq!(p.keys().collect::<Vec<_>>(), ["backstepping"]);
        let g: Gains = p.parse("fast", "backstepping").unwrap().unwrap();
        assert_eq!(g.omega, 5.0);
        assert!(p.parse::<Gains>("fast", "tvlqr").unwrap().is_none());
        let mut bad = PluginSections::default();
        bad.insert("backstepping", toml::from_str("omegax = 1.0").unwrap());
        let e = bad.parse::<Gains>("fast", "backstepping").unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("`fast.backstepping.omegax`") && msg.contains("omega"),
            "{msg}"
        );
        bad.insert("backstepping", toml::from_str("omega = \"fast\"").unwrap());
        let msg = bad
            .parse::<Gains>("fast", "backstepping")
            .unwrap_err()
            .to_string();
        assert!(msg.contains("`fast.backstepping.omega`"), "{msg}");
    }
}
