//! `cadence seed002`: the figures of docs/seed-002.md, each from one subcommand
//! (`scripts/seed002 --help`):
//! - `continuous`: the report's design (ω = 1) in continuous time, in double-double with an
//!   adaptive integrator: V against V(0) e^{−2t}, convergence times, the transient's peaks;
//! - `sampled [--omega W] [--tau-max T]`: the law sampled at 1 kHz with the torques held (the
//!   shipped scenario's plant and period);
//! - `robustness [--seeds N]`: the shipped scenario with the plant's p1..p7, K1, K2 each off by
//!   up to ±10 % (`robot.uncertainty.scale = 1`), and with lower torque limits.

use crate::ad::{DoubleDouble, Scalar};
use crate::config::{Scenario, UncertaintySpec};
use crate::control::backstepping::{
    chain_state, coordinates, lyapunov, Backstepping, BacksteppingGains, ChainForm, STATES,
    STATE_NAMES,
};
use crate::experiments::command::{parsed, CommandEntry, CommandError, Host};
use crate::model::adaptive::{dopri5, Tolerance};
use crate::model::{ElasticJoint, ElasticJointParams};
use clap::{CommandFactory, Parser, Subcommand};
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// `cadence seed002`.
pub const COMMAND: CommandEntry = CommandEntry {
    name: "seed002",
    args: Seed002::command,
    run: seed002,
};

/// Seed 002's figures: the report's law in continuous time, the laws sampled at 1 kHz, and
/// robustness to parameter error and torque limits.
#[derive(Parser, Debug)]
#[command(name = "seed002")]
pub struct Seed002 {
    /// The elastic-joint scenario the sampled figures run.
    #[arg(long, default_value = "config/elastic-joint.toml")]
    config: PathBuf,
    #[command(subcommand)]
    figure: Figure,
}

#[derive(Subcommand, Debug)]
enum Figure {
    /// The report's law (omega = 1) in continuous time: double-double arithmetic, an adaptive
    /// Dormand-Prince integrator with the law at every stage (about a minute).
    Continuous,
    /// The scenario in-process: the law every 1 ms, torques held, RK4 plant.
    Sampled {
        /// Time scale ω, rad/s (1: the report's law).
        #[arg(long, default_value_t = 5.0)]
        omega: f64,
        /// Torque limit of both motors, N·m (default: the scenario's).
        #[arg(long)]
        tau_max: Option<f64>,
        /// Simulated seconds (default: the scenario's).
        #[arg(long)]
        duration: Option<f64>,
    },
    /// The same with p1..p7, K1, K2 each off by up to ±10 % (seeds 1..N), at torque limits
    /// 200, 100 and 60 N·m.
    Robustness {
        /// Seeds.
        #[arg(long, default_value_t = 10)]
        seeds: u64,
    },
}

fn seed002(m: &clap::ArgMatches, _host: &dyn Host) -> Result<String, CommandError> {
    let a: Seed002 = parsed(m)?;
    let mut out = String::new();
    match a.figure {
        Figure::Continuous => continuous(&mut out),
        Figure::Sampled {
            omega,
            tau_max,
            duration,
        } => sampled(&mut out, &a.config, omega, tau_max, duration),
        Figure::Robustness { seeds } => robustness(&mut out, &a.config, seeds),
    }
    .map_err(CommandError::Failed)?;
    Ok(out)
}

const X0: [f64; STATES] = [0.0, 0.0, PI / 4.0, 0.0, PI / 8.0, 0.0, 0.0, 0.0];
const X_EQ: [f64; STATES] = [0.0, 0.0, 0.0, 0.0, 0.25, 0.0, 0.0, 0.0];

fn law(omega: f64) -> Result<Backstepping, String> {
    let chain = ChainForm::new(ElasticJoint::new(ElasticJointParams::default()))
        .map_err(|e| e.to_string())?;
    Ok(Backstepping::new(
        chain,
        BacksteppingGains::time_scaled(omega),
    ))
}

fn continuous(out: &mut String) -> Result<(), String> {
    let arm = ElasticJoint::new(ElasticJointParams::default());
    let l = law(1.0)?;
    type D = DoubleDouble;
    let mut x = X0.map(D::constant);
    let v0 = lyapunov(&l.errors(&X0));
    let (mut worst, mut v_peak) = (0.0f64, 0.0f64);
    let mut peak = [0.0f64; STATES];
    let mut last_outside = [0.0f64; STATES];
    let mut tau_peak = [0.0f64; 2];
    let field = |_t: f64, x: &[D; STATES]| {
        let (v, _) = l.input_of(x);
        let tau = l.chain().torques_of(x, v);
        let (q, qd) = coordinates(x);
        let a = arm.accelerations_of(&q, &qd, &tau);
        [x[1], a[0], x[3], a[1], x[5], a[3], x[7], a[2]]
    };
    let tol = Tolerance {
        rel: 1e-11,
        abs: 1e-14,
    };
    let stats = dopri5(field, &mut x, 0.0, 20.0, tol, 0.01, |t, x| {
        let (v, e) = l.input_of(x);
        let vl: f64 = 0.5 * e.iter().map(|e| (*e * *e).value()).sum::<f64>();
        worst = worst.max((vl / (v0 * (-2.0 * t).exp()) - 1.0).abs());
        v_peak = v_peak.max(v.value().abs());
        let tau = l.chain().torques_of(x, v);
        for j in 0..2 {
            tau_peak[j] = tau_peak[j].max(tau[j].value().abs());
        }
        for i in 0..STATES {
            let d = x[i].value() - X_EQ[i];
            peak[i] = peak[i].max(d.abs());
            if d.abs() > 1e-3 {
                last_outside[i] = t;
            }
        }
    })
    .map_err(|e| e.to_string())?;
    let _ = writeln!(
        out,
        "report's design (omega = 1), continuous time, double-double, Dormand-Prince rel 1e-11"
    );
    let _ = writeln!(
        out,
        "  steps accepted {}, rejected {}",
        stats.accepted, stats.rejected
    );
    let _ = writeln!(
        out,
        "  V(0) = {v0:.4e}, max |V(t)/(V(0) e^-2t) - 1| = {worst:.2e}"
    );
    let _ = writeln!(
        out,
        "  peak |v| = {v_peak:.3e} rad/s^2, peak |tau| = [{:.3e}, {:.3e}] N m",
        tau_peak[0], tau_peak[1]
    );
    for i in 0..STATES {
        let _ = writeln!(
        out,
            "  x{} {:6}: peak |x - x_eq| = {:11.4e}, within 1e-3 after {:6.2} s, final error {:.1e}",
            i + 1,
            STATE_NAMES[i],
            peak[i],
            last_outside[i],
            x[i].value() - X_EQ[i]
        );
    }
    Ok(())
}

fn scenario(path: &Path) -> Result<Scenario, String> {
    Scenario::load(path).map_err(|e| format!("{}: {e}", path.display()))
}

struct Outcome {
    diverged_at: Option<f64>,
    convergence: [Option<f64>; STATES],
    tau_peak: [f64; 2],
    v_peak: f64,
    v_max_increase: f64,
    final_x: [f64; STATES],
    saturations: u64,
}

/// The scenario in-process (its plant and period), observed at every sample.
fn run(s: &Scenario, l: &Backstepping) -> Outcome {
    let mut out = Outcome {
        diverged_at: None,
        convergence: [None; STATES],
        tau_peak: [0.0; 2],
        v_peak: 0.0,
        v_max_increase: 0.0,
        final_x: X_EQ,
        saturations: 0,
    };
    let mut last_outside = [Some(0.0); STATES];
    let mut prev_v: Option<f64> = None;
    let mut t_last = 0.0;
    let dt = s.plant.timing.period_us as f64 * 1e-6;
    let mut k = 0u64;
    let res =
        crate::sim::simulate_observed(s, &crate::tasks::Catalog::new([&super::PLUGINS]), |state| {
            let t = k as f64 * dt;
            k += 1;
            t_last = t;
            let x = chain_state(&state.q, &state.qd);
            let step = l.step_chain(&x);
            out.v_peak = out.v_peak.max(step.v.abs());
            for j in 0..2 {
                out.tau_peak[j] = out.tau_peak[j].max(step.tau[j].abs().min(s.robot.tau_max[j]));
            }
            if let Some(p) = prev_v {
                out.v_max_increase = out.v_max_increase.max(step.lyapunov - p);
            }
            prev_v = Some(step.lyapunov);
            for i in 0..STATES {
                if (x[i] - X_EQ[i]).abs() > 1e-3 {
                    last_outside[i] = Some(t);
                }
            }
            out.final_x = x;
        });
    match res {
        Ok(o) => out.saturations = o.plant.saturations,
        Err(_) => out.diverged_at = Some(t_last),
    }
    for i in 0..STATES {
        out.convergence[i] = match last_outside[i] {
            Some(t) if t >= t_last - 1e-9 => None,
            Some(t) => Some(t + dt),
            None => Some(0.0),
        };
    }
    out
}

fn fmt_conv(c: &[Option<f64>; STATES]) -> String {
    c.iter()
        .map(|x| {
            x.map(|t| format!("{t:.2}"))
                .unwrap_or_else(|| "never".into())
        })
        .collect::<Vec<_>>()
        .join(" ")
}

fn sampled(
    out: &mut String,
    config: &Path,
    omega: f64,
    tau_max: Option<f64>,
    duration: Option<f64>,
) -> Result<(), String> {
    let mut s = scenario(config)?;
    s.fast
        .plugins
        .set(
            "backstepping",
            &super::config::BacksteppingSection { omega },
        )
        .map_err(|e| e.to_string())?;
    if let Some(t) = tau_max {
        s.robot.tau_max = vec![t, t];
    }
    if let Some(d) = duration {
        s.scenario.duration_s = d;
    }
    let l = law(omega)?;
    let o = run(&s, &l);
    let _ = writeln!(
        out,
        "omega = {omega} rad/s, sampled every {} us, torque limit {:?} N m, {} s",
        s.fast.timing.period_us, s.robot.tau_max, s.scenario.duration_s
    );
    if let Some(t) = o.diverged_at {
        let _ = writeln!(out, "  the plant diverged at {t:.3} s");
    }
    let _ = writeln!(
        out,
        "  V(0) = {:.4e}, largest increase of V between samples {:.3e}",
        lyapunov(&l.errors(&X0)),
        o.v_max_increase
    );
    let _ = writeln!(
        out,
        "  peak |v| = {:.3e} rad/s^2, peak |tau| = [{:.2}, {:.2}] N m, saturated periods {}",
        o.v_peak, o.tau_peak[0], o.tau_peak[1], o.saturations
    );
    let _ = writeln!(
        out,
        "  within 1e-3 after (s), x1..x8: {}",
        fmt_conv(&o.convergence)
    );
    let _ = writeln!(
        out,
        "  final error, x1..x8: {:?}",
        (0..STATES)
            .map(|i| format!("{:.1e}", o.final_x[i] - X_EQ[i]))
            .collect::<Vec<_>>()
    );
    Ok(())
}

fn robustness(out: &mut String, config: &Path, seeds: u64) -> Result<(), String> {
    let omega = 5.0;
    let l = law(omega)?;
    let _ = writeln!(
        out,"omega = {omega}: plant parameters p1..p7, K1, K2 each uniform in +-10 % (robot.uncertainty.scale = 1), law on the nominal model");
    let _ = writeln!(
        out,"seed  tau_max  settled  within-1e-3-after(s) x1..x8                          final |x_l - 0|  peak|tau|");
    for tau_max in [200.0, 100.0, 60.0] {
        let mut settled = 0;
        for seed in 1..=seeds {
            let mut s = scenario(config)?;
            s.scenario.seed = seed;
            s.scenario.duration_s = 8.0;
            s.robot.uncertainty = Some(UncertaintySpec { scale: 1.0 });
            s.robot.tau_max = vec![tau_max, tau_max];
            let o = run(&s, &l);
            // Settled: every velocity below 1e-3 at the end (the perturbed plant's rest state
            // differs from the nominal one, so positions are judged apart).
            let ok =
                o.diverged_at.is_none() && [1, 3, 5, 7].iter().all(|&i| o.final_x[i].abs() < 1e-3);
            settled += ok as u32;
            let _ = writeln!(
                out,
                "{seed:4}  {tau_max:7.0}  {:7}  {:55}  {:.1e} {:.1e}  {:.1}/{:.1}",
                if ok { "yes" } else { "NO" },
                fmt_conv(&o.convergence),
                o.final_x[0].abs(),
                o.final_x[2].abs(),
                o.tau_peak[0],
                o.tau_peak[1]
            );
        }
        let _ = writeln!(out, "tau_max {tau_max}: {settled}/{seeds} settled");
    }
    Ok(())
}
