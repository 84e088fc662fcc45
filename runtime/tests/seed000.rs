//! Seed 000's control-quality targets on the default scenario, in lockstep (deterministic, not a
//! timing test), plus the sliding-mode band and the NaN-plan fallback.

// Joint loops index several per-joint arrays at once, as the equations do.
#![allow(clippy::needless_range_loop)]

use cadence::channels::{clean_run, Endpoint, ReaderDepth};
use cadence::config::Scenario;
use cadence::sim::simulate;
use cadence::tasks::{FastTask, PlantTask, SlowTask};
use cadence::wire::{command_flags, Dims, JointCommand, Plan, Reject, Role, Telemetry};

fn scenario(name: &str) -> Scenario {
    Scenario::load(
        &std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../config")).join(name),
    )
    .unwrap()
}

/// `name` with `scenario.seed = seed`, applied as the command line's `--set` is.
fn seeded(name: &str, seed: u64) -> Scenario {
    Scenario::load_with(
        &std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../config")).join(name),
        &[format!("scenario.seed={seed}")],
    )
    .unwrap()
}

/// The paper's MPC/ISM row of TABLE II (rad).
const PAPER_MPC_ISM_RMS: [f64; 3] = [0.0070, 0.0102, 0.0152];

/// Realisations of the uncertain plant the paper's row is judged on: a figure of one draw of
/// a random plant says little (on joint 2 the sign law's e_RMS spans 0.0011–0.0031 rad over
/// seeds 1..20).
const SEEDS: u64 = 10;

#[test]
fn over_ten_seeds_mpc_ism_meets_the_paper_row_in_mean_and_worst_case_and_mpc_alone_is_ten_times_worse(
) {
    let (mut ism_rms, mut alone_rms) = (Vec::new(), Vec::new());
    for seed in 1..=SEEDS {
        let ism = simulate(
            &seeded("default.toml", seed),
            &cadence::experiments::catalog(),
        )
        .unwrap();
        let alone = simulate(
            &seeded("mpc-only.toml", seed),
            &cadence::experiments::catalog(),
        )
        .unwrap();
        let v = &ism.violations;
        assert!(
            v.q.iter().chain(&v.qd).chain(&v.v).all(|n| *n == 0),
            "seed {seed}: MPC/ISM violated constraints: {v:?}"
        );
        let m = ism.mpc.as_ref().unwrap();
        assert_eq!(m.fallback_plans, 0, "seed {seed}: {m:?}");
        assert_eq!(m.status["solved"], m.solves, "seed {seed}");
        assert_eq!(ism.fallback_cycles, 0, "seed {seed}");
        ism_rms.push(ism.tracking.rms_error.clone());
        alone_rms.push(alone.tracking.rms_error.clone());
    }
    let n = SEEDS as f64;
    for j in 0..3 {
        let mean = |runs: &[Vec<f64>]| runs.iter().map(|r| r[j]).sum::<f64>() / n;
        let worst = ism_rms.iter().map(|r| r[j]).fold(0.0, f64::max);
        let (a, b) = (mean(&ism_rms), mean(&alone_rms));
        assert!(
            a <= PAPER_MPC_ISM_RMS[j] && worst <= PAPER_MPC_ISM_RMS[j],
            "joint {j}: MPC/ISM e_RMS mean {a}, worst {worst} against the paper's {}",
            PAPER_MPC_ISM_RMS[j]
        );
        let alone_best = alone_rms.iter().map(|r| r[j]).fold(f64::INFINITY, f64::min);
        assert!(
            b >= 10.0 * a && alone_best >= 10.0 * worst,
            "joint {j}: MPC alone (mean {b}, best {alone_best}) is not 10× MPC/ISM (mean {a}, worst {worst})"
        );
    }
}

#[test]
fn on_the_uncertainty_free_plant_sigma_stays_in_its_band() {
    let mut s = scenario("default.toml");
    s.robot.uncertainty = None;
    s.robot.friction = None;
    s.robot.disturbance = None;
    s.scenario.duration_s = 3.0;
    let out = simulate(&s, &cadence::experiments::catalog()).unwrap();
    // Without uncertainty the only thing σ sees is the switching itself (plus the coupling of
    // the switching through the exact model): a band of order U_max·T.
    let catalog = cadence::experiments::catalog();
    let setup = cadence::tasks::Setup::new(&s, &catalog).unwrap();
    let mut fast = FastTask::new(&setup).unwrap();
    let mut plant = PlantTask::new(&setup).unwrap();
    let mut slow = SlowTask::new(&setup).unwrap();
    let (mut cmd, mut tel) = (JointCommand::default(), Telemetry::default());
    for k in 0..=3000u64 {
        let st = plant.state();
        if k % 20 == 0 {
            fast.accept_plan(&slow.plan(&st));
        }
        fast.step(&st, &mut cmd, &mut tel);
        plant.accept(&cmd);
        plant.advance(1).unwrap();
    }
    let gains = &s.fast.ism.as_ref().unwrap().gain;
    let sigma_abs_max = fast.results().signal_abs_max["sigma"].clone();
    for j in 0..3 {
        let band = 2.0 * gains[j] * 1e-3;
        assert!(
            sigma_abs_max[j] <= band,
            "joint {j}: |σ| max {} > 2·U_max·T = {band}",
            sigma_abs_max[j]
        );
    }
    // The seed's pure sign law on a plant without disturbance settles into a two-cycle whose
    // mean σ is not zero: a velocity bias of up to U_max·T/2 that the MPC (no integral action)
    // turns into a position offset ≈ (k2/k1)·bias. Bounded, and measured here.
    for j in 0..3 {
        let bias_bound = gains[j] * 1e-3 / 2.0 * 24.0 / 22.9;
        assert!(
            out.tracking.max_abs_error[j] <= 1.5 * bias_bound + 0.005,
            "joint {j}: {:?}",
            out.tracking
        );
    }
}

#[test]
fn the_boundary_layer_removes_the_limit_cycle_offset() {
    let mut s = scenario("default.toml");
    s.robot.uncertainty = None;
    s.robot.friction = None;
    s.robot.disturbance = None;
    s.fast.ism.as_mut().unwrap().boundary_layer = vec![0.05; 3];
    let out = simulate(&s, &cadence::experiments::catalog()).unwrap();
    for j in 0..3 {
        assert!(out.tracking.rms_error[j] < 1e-4, "{:?}", out.tracking);
    }
    // And on the seed's uncertain plant it still meets the paper's row.
    let mut s = scenario("default.toml");
    s.fast.ism.as_mut().unwrap().boundary_layer = vec![0.05; 3];
    let out = simulate(&s, &cadence::experiments::catalog()).unwrap();
    for j in 0..3 {
        assert!(
            out.tracking.rms_error[j] <= PAPER_MPC_ISM_RMS[j],
            "{:?}",
            out.tracking
        );
    }
}

#[test]
fn a_nan_plan_is_rejected_and_the_fast_loop_runs_the_terminal_law() {
    let s = scenario("default.toml");
    let id = 0x5EED_0000_0000_0000 | u64::from(std::process::id());
    struct Cleanup(u64);
    impl Drop for Cleanup {
        fn drop(&mut self) {
            clean_run(self.0);
        }
    }
    let _c = Cleanup(id);
    let slow_ep = Endpoint::create(Role::Slow, id).unwrap();
    let fast_ep = Endpoint::create(Role::Fast, id).unwrap();
    let mut out = slow_ep.writer::<Plan>().unwrap();
    let mut inp = fast_ep
        .reader::<Plan>(ReaderDepth::Control, Dims::full(3))
        .unwrap();
    let catalog = cadence::experiments::catalog();
    let setup = cadence::tasks::Setup::new(&s, &catalog).unwrap();
    let mut plant = PlantTask::new(&setup).unwrap();
    let mut slow = SlowTask::new(&setup).unwrap();
    let mut fast = FastTask::new(&setup).unwrap();
    let st = plant.state();
    let mut plan = out.loan().unwrap();
    slow.step(&st, &mut plan);
    plan.u[3][1] = f64::NAN;
    out.send(plan).unwrap();
    assert!(
        inp.drain_latest().unwrap().is_none(),
        "a NaN plan must never be returned"
    );
    assert_eq!(
        inp.rejects().by_kind[Reject::NonFinite {
            field: "u",
            index: 0,
            value: 0.0
        }
        .code()],
        1
    );
    let (mut cmd, mut tel) = (JointCommand::default(), Telemetry::default());
    // The rejected plan ends the start-up: the fallback is a fault from here.
    fast.plan_rejected();
    let events = fast.step(&st, &mut cmd, &mut tel);
    assert_eq!(events.fallback, Some(true), "no valid plan: terminal law");
    assert_eq!(cmd.flags & command_flags::STARTUP, 0);
    assert!(cmd.flags & command_flags::FALLBACK_LAW != 0);
    assert!(cmd.tau[..3].iter().all(|t| t.is_finite()));
    // A valid plan afterwards is used.
    let mut good = out.loan().unwrap();
    slow.step(&st, &mut good);
    out.send(good).unwrap();
    assert!(fast.accept_plan(&inp.drain_latest().unwrap().unwrap()));
    let events = fast.step(&st, &mut cmd, &mut tel);
    assert_eq!(events.fallback, Some(false));
    assert_eq!(cmd.flags & command_flags::FALLBACK_LAW, 0);
}

#[test]
fn the_start_before_the_first_plan_is_flagged_and_is_not_a_fault_until_the_plan_is_overdue() {
    let s = scenario("default.toml");
    let catalog = cadence::experiments::catalog();
    let setup = cadence::tasks::Setup::new(&s, &catalog).unwrap();
    let mut plant = PlantTask::new(&setup).unwrap();
    let mut fast = FastTask::new(&setup).unwrap();
    let (mut cmd, mut tel) = (JointCommand::default(), Telemetry::default());
    let mut st = plant.state();
    // The first plan is due one slow period after the slow loop's first release (0.5 ms).
    let due_ns = s.slow.timing.phase_ns() + s.slow.timing.period_ns();
    let period = s.plant.timing.period_ns();
    let mut k = 0;
    while k * period < due_ns {
        st.header.tick = k;
        st.header.sample_time_ns = k * period;
        let events = fast.step(&st, &mut cmd, &mut tel);
        assert_eq!(
            events.fallback, None,
            "tick {k}: the start-up is not a fault"
        );
        assert!(cmd.flags & command_flags::STARTUP != 0);
        assert!(cmd.flags & command_flags::FALLBACK_LAW != 0);
        k += 1;
    }
    // Overdue: now the missing plan is a fault.
    st.header.tick = k;
    st.header.sample_time_ns = k * period;
    let events = fast.step(&st, &mut cmd, &mut tel);
    assert_eq!(events.fallback, Some(true));
    assert_eq!(cmd.flags & command_flags::STARTUP, 0);
    let r = fast.results();
    assert_eq!(
        (r.startup_cycles, r.fallback_cycles, r.fallback_entries),
        (k, 1, 1)
    );
}
