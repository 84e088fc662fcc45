//! Every argument or scenario the command line must refuse, in one table: exit status 2, the
//! message naming what is wrong (the field or the flag, and the value), and nothing started or
//! written. A row is the command's arguments and the words its stderr must hold.

use crate::common::*;
use std::path::{Path, PathBuf};

/// One refusal.
struct Refusal {
    /// What the row checks, for the failure message.
    what: &'static str,
    /// The arguments (`{out}` is replaced by a fresh directory that must stay absent).
    args: Vec<String>,
    /// Words the error must hold.
    names: &'static [&'static str],
}

fn row(what: &'static str, args: &[&str], names: &'static [&'static str]) -> Refusal {
    Refusal {
        what,
        args: args.iter().map(|a| a.to_string()).collect(),
        names,
    }
}

/// A pose of seed 004's mechanism (α, λ, z_o) its velocity and stiffness rows share.
const POSE: &[&str] = &["--alpha", "0.1", "--lambda", "-0.2", "--zo", "1.4"];

/// `pm <sub>` on the 0.6 m base and 0.4 m platform, with `extra`.
fn pm_row(
    what: &'static str,
    sub: &str,
    extra: &[&str],
    names: &'static [&'static str],
) -> Refusal {
    let head = ["pm", sub, "--base", "0.6", "--platform", "0.4"];
    row(what, &[&head[..], extra].concat(), names)
}

/// The seed-000 scenario with `from` replaced by `to` once, written to a file of its own.
fn edited(name: &str, from: &str, to: &str) -> PathBuf {
    let text = std::fs::read_to_string(repo().join("config/default.toml")).unwrap();
    assert!(text.contains(from), "default.toml holds {from:?}");
    let path = std::env::temp_dir().join(format!("cadence-cli-{name}-{}.toml", std::process::id()));
    std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
    path
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn scenario(name: &str) -> String {
    repo()
        .join("config")
        .join(name)
        .to_string_lossy()
        .into_owned()
}

#[test]
fn every_refused_argument_exits_2_naming_it_and_starts_nothing() {
    let _lock = shared();
    let zero_period = edited("period", "period_us = 1000", "period_us = 0");
    let typo = edited(
        "typo",
        "q_max = [1.83, 2.71, 3.49]\n\n[robot",
        "q_mx = [1.83, 2.71, 3.49]\n\n[robot",
    );
    let seed000 = scenario("default.toml");
    let prrr = scenario("prrr-pid.toml");
    let space = scenario("space-robot-case1.toml");
    let cart = scenario("cart-pole.toml");
    let prrr_chain = repo().join("config/robots/prrr.toml");
    let rows = vec![
        // run: a bad scenario stops before any process starts, naming the field.
        row("a period of 0", &["run", "--config", path(&zero_period), "--out", "{out}"], &["plant.period_us", "0"]),
        row("a negative duration", &["run", "--config", &seed000, "--duration", "-3", "--out", "{out}"], &["--duration", "-3"]),
        row("a misspelt key in the file", &["run", "--config", path(&typo), "--out", "{out}"], &["`robot.q_mx`"]),
        row("a misspelt key in --set", &["run", "--config", &seed000, "--set", "robot.q_mx=[1.0, 1.0, 1.0]", "--out", "{out}"], &["`robot.q_mx`"]),
        row("a core the machine lacks", &["run", "--config", &seed000, "--set", "plant.core=1000", "--out", "{out}"], &["plant.core"]),
        row(
            "seed 001: a start off its planned maneuver",
            &["run", "--config", &space, "--clock", "lockstep", "--out", "{out}", "--set",
              "robot.q0=[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]"],
            &["robot.q0", "-6.41"],
        ),
        row("the cart-pole: a pole below the horizontal", &["run", "--config", &cart, "--set", "robot.q0=[0.0, 2.0]", "--out", "{out}"], &["robot.q0[1]", "swing up"]),
        row("the cart-pole: an input weight of 0", &["run", "--config", &cart, "--set", "fast.cart_pole_lqr.r=0.0", "--out", "{out}"], &["fast.cart_pole_lqr.r", "0"]),
        row("the cart-pole: a negative pole mass", &["run", "--config", &cart, "--set", "robot.cart_pole.pole_mass=-0.2", "--out", "{out}"], &["robot.cart_pole.pole_mass", "-0.2"]),
        // model
        row("model: too few coordinates", &["model", "--config", &seed000, "--q", "0.1,0.2"], &["--q has 2 values"]),
        row("model: not a number", &["model", "--config", &seed000, "--q", "0.1,x,0.3"], &["--q", "x"]),
        row("model: a target out of reach", &["model", "--config", &prrr, "--ik", "3,0,0.5,0"], &["out of reach"]),
        row("model: a negative payload", &["model", "--chain", path(&prrr_chain), "--payload", "-1"], &["--payload -1"]),
        // seed 004's mechanism
        pm_row("pm: a leg that cannot reach", "forward", &["--legs", "1.6,-1,1.6"], &["leg 2"]),
        pm_row("pm: legs with no assembly", "forward", &["--legs", "0.1,3,0.1"], &["no assembly"]),
        row("pm: a negative base", &["pm", "inverse", "--base", "-0.6", "--platform", "0.4", "--alpha", "0", "--lambda", "0", "--zo", "1"], &["base"]),
        row("pm: λ at 90°", &["pm", "inverse", "--base", "0.6", "--platform", "0.4", "--alpha", "0", "--lambda-deg", "90", "--zo", "1"], &["lambda"]),
        pm_row("pm: a negative EI", "stiffness", &[POSE, &["--ei", "-5"]].concat(), &["ei = -5"]),
        pm_row("pm: two rates for three legs", "velocity", &[POSE, &["--rates", "1,2"]].concat(), &["--rates"]),
        // seed 001's planner
        row("space-robot-plan: a case that is not 1 or 2", &["space-robot-plan", "--case", "3", "--out", "{out}"], &["--case 3"]),
        // sweeps
        row("sweep: a grid point the scenario refuses", &["sweep", "--config", &seed000, "--param", "fast.ism.boundary_layer=[0,0,0];[-1,0,0]", "--out", "{out}"], &["grid point 1", "boundary_layer"]),
        row("sweep: a parameter without a key", &["sweep", "--param", "nokey", "--out", "{out}"], &["nokey"]),
        row("sweep: an empty value", &["sweep", "--param", "k=1;;2", "--out", "{out}"], &["k=1;;2"]),
    ];
    assert!(rows.len() >= 20);
    let mut failures = Vec::new();
    for (i, r) in rows.iter().enumerate() {
        let out = out_dir(&format!("cli-refusal-{i}"));
        let _guard = RunGuard::new(&out);
        let args: Vec<String> = r
            .args
            .iter()
            .map(|a| a.replace("{out}", path(&out)))
            .collect();
        let argv: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = run(&argv);
        let err = String::from_utf8_lossy(&o.stderr);
        if o.status.code() != Some(2) {
            failures.push(format!(
                "{}: exit {:?}, not 2: {err}",
                r.what,
                o.status.code()
            ));
        } else if let Some(w) = r.names.iter().find(|w| !err.contains(*w)) {
            failures.push(format!("{}: the error does not name {w:?}: {err}", r.what));
        } else if out.exists() {
            failures.push(format!("{}: {} was written", r.what, out.display()));
        }
    }
    for f in [zero_period, typo] {
        let _ = std::fs::remove_file(f);
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
