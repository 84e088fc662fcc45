//! Configuration errors: which field, which value, what is wrong.

/// A configuration error. Each names the field by its TOML path and shows the value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read config {path}: {reason}")]
    Read {
        /// Path.
        path: String,
        /// OS reason.
        reason: String,
    },
    /// Not valid TOML, a missing or unknown key, or a wrong type (the message names the key).
    #[error("config is not a valid scenario: {0}")]
    Parse(String),
    /// Keys no table of the scenario knows (a typo must not fall back to a default).
    #[error("{}", describe_unknown(.keys, .known, .missing))]
    Unknown {
        /// Full paths of the unknown keys.
        keys: Vec<String>,
        /// The keys the first one's table knows.
        known: String,
        /// Required keys left missing (a renamed one).
        missing: Vec<String>,
    },
    /// A required key is missing.
    #[error("config key `{field}` is missing")]
    Missing {
        /// Its full path.
        field: String,
    },
    /// A value of the wrong type.
    #[error("config field `{field}`: {why}")]
    Type {
        /// Its full path.
        field: String,
        /// What was expected and what was found.
        why: String,
    },
    /// A value outside its allowed range.
    #[error("config field `{field}` = {value}: {why}")]
    Invalid {
        /// TOML path of the field.
        field: String,
        /// The value as written.
        value: String,
        /// What is allowed.
        why: String,
    },
}

fn describe_unknown(keys: &[String], known: &str, missing: &[String]) -> String {
    let list = |v: &[String]| {
        v.iter()
            .map(|k| format!("`{k}`"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut s = format!(
        "config key{} {} unknown (known there: {known})",
        if keys.len() > 1 { "s" } else { "" },
        list(keys)
    );
    if !missing.is_empty() {
        s.push_str(&format!("; and {} missing", list(missing)));
    }
    s
}

impl ConfigError {
    /// The field `field` holds `value`, which is wrong because `why`.
    pub fn invalid(
        field: impl Into<String>,
        value: impl core::fmt::Debug,
        why: impl Into<String>,
    ) -> ConfigError {
        ConfigError::Invalid {
            field: field.into(),
            value: format!("{value:?}"),
            why: why.into(),
        }
    }

    /// `field` names `name`, which is none of the `known` names.
    pub fn unknown_name(field: impl Into<String>, name: &str, known: &[&str]) -> ConfigError {
        ConfigError::invalid(field, name, format!("unknown; known: {}", known.join(", ")))
    }

    /// The table `field` is required by `who` and absent.
    pub fn missing(field: impl Into<String>, who: impl Into<String>) -> ConfigError {
        ConfigError::Invalid {
            field: field.into(),
            value: "missing".into(),
            why: who.into(),
        }
    }
}

pub(crate) fn invalid(
    field: impl Into<String>,
    value: impl core::fmt::Debug,
    why: impl Into<String>,
) -> ConfigError {
    ConfigError::invalid(field, value, why)
}

/// Check a per-joint vector: exactly `n` entries, each finite and `ok`.
pub fn check_vec(
    field: &str,
    v: &[f64],
    n: usize,
    ok: impl Fn(f64) -> bool,
    what: &str,
) -> Result<(), ConfigError> {
    if v.len() != n {
        return Err(invalid(
            field,
            v,
            format!("must have {n} entries, has {}", v.len()),
        ));
    }
    for (i, &x) in v.iter().enumerate() {
        if !x.is_finite() || !ok(x) {
            return Err(invalid(
                format!("{field}[{i}]"),
                x,
                format!("must be finite and {what}"),
            ));
        }
    }
    Ok(())
}

/// [`check_vec`] for a vector that may be left empty (then a default applies).
pub fn check_optional_vec(
    field: &str,
    v: &[f64],
    n: usize,
    ok: impl Fn(f64) -> bool,
    what: &str,
) -> Result<(), ConfigError> {
    if v.is_empty() {
        Ok(())
    } else {
        check_vec(field, v, n, ok, what)
    }
}
