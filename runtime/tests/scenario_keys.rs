//! The keys of every shipped scenario, held to the promise that a typo never falls back to a
//! default: renaming any key (config's own, or one of a plug-in's section, which its owner in
//! the catalog parses) is an error that names the renamed key, and the required key it leaves
//! out; every shipped scenario builds every task of its own.

use cadence::config::{ConfigError, Scenario};
use cadence::tasks::{check, Setup};
use std::path::{Path, PathBuf};

/// Every key of a TOML table, as paths (tables and their keys, arrays of tables indexed).
fn key_paths(t: &toml::Table, prefix: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    for (k, v) in t {
        prefix.push(k.clone());
        out.push(prefix.clone());
        if let toml::Value::Table(inner) = v {
            key_paths(inner, prefix, out);
        }
        prefix.pop();
    }
}

fn rename(t: &mut toml::Table, path: &[String], to: Option<&str>) {
    let (last, parents) = path.split_last().unwrap();
    let mut cur = t;
    for p in parents {
        cur = cur.get_mut(p).unwrap().as_table_mut().unwrap();
    }
    let v = cur.remove(last).unwrap();
    if let Some(to) = to {
        cur.insert(to.to_string(), v);
    }
}

/// Load `table` as a scenario file in a copy of `config/` (so `chain_file` resolves), its
/// plug-in sections parsed by their owners in the catalog of every experiment.
fn load(dir: &Path, table: &toml::Table) -> Result<Scenario, ConfigError> {
    let path = dir.join("scenario.toml");
    std::fs::write(&path, table.to_string()).unwrap();
    let s = Scenario::load(&path)?;
    cadence::experiments::catalog().check_sections(&s)?;
    Ok(s)
}

fn scratch(name: &str) -> PathBuf {
    let src = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../config"));
    let dir = std::env::temp_dir().join(format!("cadence-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("robots")).unwrap();
    for e in std::fs::read_dir(src.join("robots")).unwrap().flatten() {
        std::fs::copy(e.path(), dir.join("robots").join(e.file_name())).unwrap();
    }
    dir
}

#[test]
fn renaming_any_key_of_any_shipped_scenario_names_it_and_the_required_key_it_leaves_out() {
    let src = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../config"));
    let dir = scratch("rename");
    let mut checked = 0;
    for e in std::fs::read_dir(src).unwrap().flatten() {
        let p = e.path();
        if p.extension().is_none_or(|x| x != "toml") {
            continue;
        }
        let table: toml::Table = toml::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
        assert!(load(&dir, &table).is_ok(), "{} loads", p.display());
        let mut paths = Vec::new();
        key_paths(&table, &mut Vec::new(), &mut paths);
        for path in paths {
            let dotted = path.join(".");
            let mut renamed = table.clone();
            let new_name = format!("{}x", path.last().unwrap());
            rename(&mut renamed, &path, Some(&new_name));
            let mut new_path = path.clone();
            *new_path.last_mut().unwrap() = new_name;
            let new_dotted = new_path.join(".");
            let err = load(&dir, &renamed).unwrap_err();
            let msg = err.to_string();
            assert!(
                msg.contains(&format!("`{new_dotted}`")),
                "{}: renaming {dotted}: {msg}",
                p.display()
            );
            // Required where leaving it out is an error naming it: then the rename names it.
            let mut without = table.clone();
            rename(&mut without, &path, None);
            let required = matches!(load(&dir, &without),
                Err(ConfigError::Missing { field }) if field == dotted);
            if required {
                assert!(
                    msg.contains(&format!("`{dotted}` missing")),
                    "{}: renaming the required {dotted}: {msg}",
                    p.display()
                );
            }
            checked += 1;
        }
    }
    assert!(checked > 300, "{checked} keys");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn every_shipped_scenario_builds_its_tasks() {
    // One thread per scenario: seed 001's planning takes seconds.
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../config"));
    let files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    std::thread::scope(|scope| {
        let builds: Vec<_> = files
            .iter()
            .map(|p| {
                scope.spawn(move || {
                    let catalog = cadence::experiments::catalog();
                    let s = Scenario::load(p).unwrap();
                    let setup =
                        Setup::new(&s, &catalog).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
                    check(&setup).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
                })
            })
            .collect();
        for b in builds {
            b.join().expect("the scenario builds");
        }
    });
    assert!(files.len() >= 15, "{files:?}");
}

#[test]
fn a_plug_in_section_no_plug_in_reads_is_an_unknown_key_naming_the_known_tables() {
    let dir = scratch("unknown-section");
    let src = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../config/default.toml"
    ));
    let mut table: toml::Table = toml::from_str(&std::fs::read_to_string(src).unwrap()).unwrap();
    let fast = table.get_mut("fast").unwrap().as_table_mut().unwrap();
    fast.insert("isn".into(), toml::Value::Table(toml::Table::new()));
    let msg = load(&dir, &table).unwrap_err().to_string();
    assert!(
        msg.contains("`fast.isn`") && msg.contains("`ism`") && msg.contains("`tvlqr`"),
        "{msg}"
    );
    let _ = std::fs::remove_dir_all(dir);
}
