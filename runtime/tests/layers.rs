//! The parts of the runtime and the direction of their imports (ARCHITECTURE.md has the table):
//! every `crate::…` and `super::…` path of every source file is resolved to the module it names,
//! and a path from a part to one it may not use fails this test, naming the file and the line.
//! The numeric kernels (`model/`, `control/`) in particular take plain numbers: they import
//! neither config, channels, wire messages, tasks nor iceoryx2.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Each top-level module and its part.
const PARTS: &[(&str, &str)] = &[
    ("dims", "contracts"),
    ("wire", "contracts"),
    ("stats", "contracts"),
    ("layout", "contracts"),
    ("time", "contracts"),
    ("rng", "contracts"),
    ("figure", "contracts"),
    ("samples", "contracts"),
    ("section", "contracts"),
    ("channels", "platform"),
    ("loops", "platform"),
    ("metrics", "platform"),
    ("rt", "platform"),
    ("recording", "platform"),
    ("live", "platform"),
    ("bridge", "platform"),
    ("config", "config"),
    ("ad", "math"),
    ("model", "math"),
    ("control", "math"),
    ("tasks", "tasks"),
    ("sim", "tasks"),
    ("harness", "tasks"),
    ("faults", "faults"),
    ("process", "shells"),
    ("report", "report"),
    ("experiments", "experiments"),
];

/// What each part may use besides itself.
fn allowed(part: &str) -> &'static [&'static str] {
    match part {
        "contracts" => &[],
        "platform" => &["contracts"],
        "config" => &["contracts"],
        "math" => &[],
        "tasks" => &["math", "config", "contracts"],
        "faults" => &["platform", "config", "contracts"],
        "shells" => &["tasks", "faults", "platform", "config", "contracts"],
        "report" => &["platform", "config", "contracts"],
        "experiments" => &["tasks", "math", "config", "contracts"],
        _ => &[],
    }
}

/// Single modules a part may use although their part is not allowed as a whole.
fn allowed_modules(part: &str) -> &'static [&'static str] {
    match part {
        // The numeric kernels are sized by the dimensions leaf and draw from the seeded
        // generator; nothing else of the contracts (no wire message) reaches them.
        "math" => &["dims", "rng"],
        _ => &[],
    }
}

/// External crates only some parts may name.
const CRATES: &[(&str, &[&str])] = &[
    ("iceoryx2", &["channels", "wire"]),
    ("clarabel", &["control"]),
    ("mcap", &["recording"]),
    ("foxglove", &["live"]),
    ("zenoh", &["bridge"]),
    ("hdrhistogram", &["metrics"]),
];

fn part_of(module: &str) -> Option<&'static str> {
    PARTS.iter().find(|(m, _)| *m == module).map(|(_, p)| *p)
}

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The module path of a source file: `tasks/laws/pd.rs` → [tasks, laws, pd].
fn module_path(rel: &Path) -> Vec<String> {
    let mut parts: Vec<String> = rel
        .iter()
        .map(|c| c.to_string_lossy().trim_end_matches(".rs").to_string())
        .collect();
    if parts.last().is_some_and(|l| l == "mod" || l == "lib") {
        parts.pop();
    }
    parts
}

/// The first identifier of each entry of a `{ … }` group.
fn group_heads(group: &str) -> Vec<String> {
    let inner = group.trim_start_matches('{').trim_end_matches('}');
    let (mut depth, mut start, mut heads) = (0, 0, Vec::new());
    let bytes = inner.as_bytes();
    for (i, &b) in bytes.iter().enumerate() {
        match b {
            b'{' => depth += 1,
            b'}' => depth -= 1,
            b',' if depth == 0 => {
                heads.push(inner[start..i].to_string());
                start = i + 1;
            }
            _ => {}
        }
    }
    heads.push(inner[start..].to_string());
    heads
        .iter()
        .filter_map(|h| {
            let h = h.trim();
            let id: String = h
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            (!id.is_empty()).then_some(id)
        })
        .collect()
}

/// Every module a line's `crate::`/`super::` paths name, resolved from `here`.
fn targets(line: &str, here: &[String]) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let mut rest = line;
    while let Some(i) = rest.find("crate::").or_else(|| rest.find("super::")) {
        // Take whichever of the two comes first.
        let (i, absolute) = match (rest.find("crate::"), rest.find("super::")) {
            (Some(c), Some(s)) if c < s => (c, true),
            (Some(_), Some(s)) => (s, false),
            (Some(c), None) => (c, true),
            (None, Some(s)) => (s, false),
            (None, None) => (i, true),
        };
        // Not part of a longer identifier (`my_crate::`).
        let prev = rest[..i].chars().last();
        let mut tail = &rest[i..];
        if prev.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            rest = &tail[1..];
            continue;
        }
        let mut base: Vec<String> = if absolute {
            tail = &tail["crate::".len()..];
            Vec::new()
        } else {
            // `super` is the parent of the module the file is (a `mod.rs` is its folder's
            // module), once per `super::`.
            let mut b = here.to_vec();
            while let Some(t) = tail.strip_prefix("super::") {
                b.pop();
                tail = t;
            }
            b
        };
        if tail.starts_with('{') {
            let end = tail.find('}').map(|e| e + 1).unwrap_or(tail.len());
            for h in group_heads(&tail[..end]) {
                let mut t = base.clone();
                t.push(h);
                out.push(t);
            }
            rest = &tail[end..];
        } else {
            let id: String = tail
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            base.push(id.clone());
            out.push(base);
            rest = &tail[id.len().max(1).min(tail.len())..];
        }
    }
    out
}

/// Whether a path from module `here` to `target` runs from one experiment's folder into
/// another's (`folders`: the experiments; what else `experiments/` holds is the seam every
/// experiment may use).
fn crosses_experiments(here: &[String], target: &[String], folders: &[String]) -> bool {
    let folder = |p: &[String]| match p {
        [top, name, ..] if top == "experiments" && folders.contains(name) => Some(name.clone()),
        _ => None,
    };
    match (folder(here), folder(target)) {
        (Some(a), Some(b)) => a != b,
        _ => false,
    }
}

/// The experiments: the folders of `experiments/`.
fn experiment_folders(src: &Path) -> Vec<String> {
    std::fs::read_dir(src.join("experiments"))
        .unwrap()
        .flatten()
        .filter(|e| e.path().is_dir())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect()
}

fn code_of(line: &str) -> &str {
    match line.find("//") {
        Some(i) => &line[..i],
        None => line,
    }
}

#[test]
fn every_import_runs_in_an_allowed_direction() {
    let src = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/src"));
    let mut files = Vec::new();
    sources(src, &mut files);
    files.sort();
    let mut violations = Vec::new();
    let mut checked: BTreeMap<&str, usize> = BTreeMap::new();
    let folders = experiment_folders(src);
    assert!(folders.len() >= 4, "{folders:?}");
    for file in &files {
        let rel = file.strip_prefix(src).unwrap();
        let here = module_path(rel);
        let Some(top) = here.first() else { continue };
        let Some(part) = part_of(top) else {
            assert!(
                top == "lib" || here.is_empty(),
                "{}: module {top} has no part in the table",
                rel.display()
            );
            continue;
        };
        let text = std::fs::read_to_string(file).unwrap();
        for (n, line) in text.lines().enumerate() {
            let code = code_of(line);
            for target in targets(code, &here) {
                let Some(module) = target.first() else {
                    continue;
                };
                let Some(to) = part_of(module) else { continue };
                *checked.entry(part).or_default() += 1;
                let ok = to == part
                    || allowed(part).contains(&to)
                    || allowed_modules(part).contains(&module.as_str());
                if crosses_experiments(&here, &target, &folders) {
                    violations.push(format!(
                        "{}:{}: experiment {} uses experiment {}: {}",
                        rel.display(),
                        n + 1,
                        here[1],
                        target[1],
                        line.trim()
                    ));
                }
                if !ok {
                    violations.push(format!(
                        "{}:{}: {part} ({top}) uses {to} ({module}): {}",
                        rel.display(),
                        n + 1,
                        line.trim()
                    ));
                }
            }
            for (krate, users) in CRATES {
                let named =
                    code.contains(&format!("{krate}::")) || code.contains(&format!("use {krate}"));
                if named && !users.contains(&top.as_str()) {
                    violations.push(format!(
                        "{}:{}: {top} names the crate {krate} (only {users:?} may): {}",
                        rel.display(),
                        n + 1,
                        line.trim()
                    ));
                }
            }
        }
    }
    assert!(
        violations.is_empty(),
        "imports against the direction of the parts:\n{}",
        violations.join("\n")
    );
    // The scan saw the parts it judges (a scanner that sees nothing passes nothing).
    for part in [
        "platform",
        "config",
        "math",
        "tasks",
        "faults",
        "shells",
        "report",
        "experiments",
    ] {
        assert!(
            checked.get(part).copied().unwrap_or(0) > 5,
            "{part}: only {:?} paths seen",
            checked.get(part)
        );
    }
}

#[test]
fn the_scanner_resolves_crate_super_and_groups() {
    let here: Vec<String> = ["tasks", "laws", "pd"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let t = targets(
        "use crate::{config::Scenario, model::Model}; use super::Task; x = super::super::wire::X;",
        &here,
    );
    let heads: Vec<String> = t.iter().map(|p| p.join("::")).collect();
    assert_eq!(
        heads,
        ["config", "model", "tasks::laws::Task", "tasks::wire"]
    );
    let root: Vec<String> = vec!["sim".into()];
    let t = targets("use super::config::Scenario;", &root);
    assert_eq!(t[0], vec!["config".to_string()]);
    let modrs: Vec<String> = vec!["tasks".into(), "laws".into()];
    let t = targets("use super::Task;", &modrs);
    assert_eq!(t[0], vec!["tasks".to_string(), "Task".to_string()]);
    assert!(targets("my_crate::config::x", &root).is_empty());
    let path = |p: &str| p.split("::").map(String::from).collect::<Vec<_>>();
    let folders = vec!["space_robot".to_string(), "elastic_joint".to_string()];
    let law = path("experiments::space_robot::law");
    let crosses = |to: &str| crosses_experiments(&law, &path(to), &folders);
    assert!(crosses("experiments::elastic_joint::model"));
    assert!(!crosses("experiments::space_robot::schedule"));
    assert!(!crosses("experiments::RecordedRun"));
    assert!(!crosses("experiments::bench::BenchEntry"));
    assert!(!crosses_experiments(
        &path("experiments::registry"),
        &path("experiments::space_robot::SpaceRobot"),
        &folders
    ));
}

/// Every `cadence::experiments::…` path of a line: the name after `experiments::` (or each
/// head of a `{ … }` group there).
fn experiment_paths(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = line;
    while let Some(i) = rest.find("experiments::") {
        let tail = &rest[i + "experiments::".len()..];
        if tail.starts_with('{') {
            let end = tail.find('}').map(|e| e + 1).unwrap_or(tail.len());
            out.extend(group_heads(&tail[..end]));
            rest = &tail[end..];
        } else {
            let id: String = tail
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            rest = &tail[id.len().min(tail.len())..];
            out.push(id);
        }
    }
    out
}

#[test]
fn the_binaries_reach_an_experiment_only_through_the_seam() {
    // The launcher, the command line, the benchmarks and the batch tools use the registry,
    // the trait and the command and bench tables; an experiment's folder is its own.
    let src = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/src"));
    let folders = experiment_folders(src);
    let top = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../processes/src"));
    let mut files = Vec::new();
    sources(top, &mut files);
    files.sort();
    let (mut seen, mut violations) = (0, Vec::new());
    for file in &files {
        let text = std::fs::read_to_string(file).unwrap();
        for (n, line) in text.lines().enumerate() {
            for name in experiment_paths(code_of(line)) {
                seen += 1;
                if folders.contains(&name) {
                    violations.push(format!(
                        "{}:{}: names experiment {name}'s folder: {}",
                        file.display(),
                        n + 1,
                        line.trim()
                    ));
                }
            }
        }
    }
    assert!(violations.is_empty(), "{}", violations.join("\n"));
    assert!(seen > 5, "only {seen} paths into experiments seen");
    assert_eq!(
        experiment_paths("use cadence::experiments::{self, cart_pole::law}; x::experiments::prrr"),
        ["self", "cart_pole", "prrr"]
    );
}
