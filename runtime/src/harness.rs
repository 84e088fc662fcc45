//! One task driven in-process from scripted or recorded inputs: the plant under commands one
//! writes, the fast loop on states one writes or reads from a recording, the slow loop on
//! states. The tasks are the ones the processes run (built from a [`Setup`] as they are), so a
//! behaviour of one task is checked in microseconds without starting a run; what only the
//! processes show (timing, transport, faults of the link) still needs one.
//!
//! ```
//! use cadence::harness::{PlantHarness, scripted_state};
//! let s = cadence::config::Scenario::load(std::path::Path::new(concat!(
//!     env!("CARGO_MANIFEST_DIR"), "/../config/double-integrator.toml"))).unwrap();
//! let catalog = cadence::experiments::catalog();
//! let setup = cadence::tasks::Setup::new(&s, &catalog).unwrap();
//! let mut plant = PlantHarness::new(&setup).unwrap();
//! // Push joint 1 with 1 N·m for 1 ms: it picks up speed, the others stay at rest.
//! let x = plant.command(&[1.0, 0.0]).unwrap();
//! assert!(x.qd[0] > 0.0 && x.qd[1] == 0.0);
//! // A state written by hand, as the fast loop would receive it at tick 7.
//! let st = scripted_state(&s, 7, &[0.1, 0.2], &[0.0, 0.0]);
//! assert_eq!(st.header.sample_time_ns, 7_000_000);
//! ```

use crate::config::{ConfigError, Scenario};
use crate::samples::StateSample;
use crate::stats::{EnergyReport, PlantCounters};
use crate::tasks::{Diverged, FastTask, PlantTask, Setup, SlowTask};
use crate::wire::{JointCommand, JointState, Plan, Telemetry, MAX_DOF};

/// A state message at plant tick `tick` with positions `q` and velocities `qd` (the first
/// entries; the rest 0), as the plant would publish it.
pub fn scripted_state(s: &Scenario, tick: u64, q: &[f64], qd: &[f64]) -> JointState {
    let mut st = JointState::default();
    st.header.tick = tick;
    st.header.seq = tick;
    st.header.sample_time_ns = tick * s.plant.timing.period_ns();
    st.dof = s.robot.dof as u32;
    st.inputs = s.robot.inputs() as u32;
    for (i, (a, b)) in q.iter().zip(qd).take(MAX_DOF).enumerate() {
        st.q[i] = *a;
        st.qd[i] = *b;
    }
    st
}

/// A recorded plant state as the message it was (its tick from its time and the plant's
/// period).
pub fn recorded_state(s: &Scenario, x: &StateSample) -> JointState {
    let period = s.plant.timing.period_ns() as f64 * 1e-9;
    let tick = (x.t / period).round() as u64;
    let mut st = scripted_state(s, tick, &x.q, &x.qd);
    st.flags = x.flags;
    for (i, t) in x.tau.iter().take(MAX_DOF).enumerate() {
        st.tau_applied[i] = *t;
    }
    st
}

/// The plant task under commands one writes.
pub struct PlantHarness {
    plant: PlantTask,
    command: JointCommand,
    state: JointState,
}

impl PlantHarness {
    /// The plant of `setup`, at its start state.
    pub fn new(setup: &Setup<'_>) -> Result<PlantHarness, ConfigError> {
        let mut plant = PlantTask::new(setup)?;
        let state = plant.state();
        Ok(PlantHarness {
            plant,
            command: JointCommand::default(),
            state,
        })
    }

    /// Apply the inputs `u` over one period (a command for the current tick, as the fast loop
    /// sends it) and measure: the state the next cycle sees.
    pub fn command(&mut self, u: &[f64]) -> Result<&JointState, Diverged> {
        self.command.header.tick = self.plant.tick();
        self.command.header.seq += 1;
        self.command.inputs = self.state.inputs;
        self.command.tau = [0.0; MAX_DOF];
        for (t, x) in self.command.tau.iter_mut().zip(u) {
            *t = *x;
        }
        self.plant.accept(&self.command);
        self.silent(1)
    }

    /// Run `periods` with no new command (the held one ages; the watchdog acts) and measure.
    pub fn silent(&mut self, periods: u64) -> Result<&JointState, Diverged> {
        self.plant.advance(periods)?;
        self.plant.measure(&mut self.state);
        Ok(&self.state)
    }

    /// The state measured last.
    pub fn state(&self) -> &JointState {
        &self.state
    }

    /// Its counters (saturations, watchdog, limits).
    pub fn counters(&self) -> PlantCounters {
        self.plant.counters()
    }

    /// Its energy books.
    pub fn energy(&self) -> EnergyReport {
        self.plant.energy_report()
    }

    /// The task itself.
    pub fn task(&mut self) -> &mut PlantTask {
        &mut self.plant
    }
}

/// What the fast loop answered to one state.
#[derive(Debug, Clone, Copy)]
pub struct FastAnswer<'a> {
    /// The command it sent.
    pub command: &'a JointCommand,
    /// Its telemetry.
    pub telemetry: &'a Telemetry,
}

/// The fast-loop task on states one writes or reads, with plans from the scenario's own slow
/// task (on the states the slow loop would see: every slow-ratio-th tick) or written by hand.
pub struct FastHarness {
    fast: FastTask,
    slow: Option<SlowTask>,
    ratio: u64,
    plan: Box<Plan>,
    command: JointCommand,
    telemetry: Telemetry,
}

impl FastHarness {
    /// The fast task of `setup`, planned for by the setup's slow task.
    pub fn new(setup: &Setup<'_>) -> Result<FastHarness, ConfigError> {
        Ok(FastHarness {
            fast: FastTask::new(setup)?,
            slow: Some(SlowTask::new(setup)?),
            ratio: setup.scenario.slow_ratio(),
            plan: Box::default(),
            command: JointCommand::default(),
            telemetry: Telemetry::default(),
        })
    }

    /// The fast task of `setup` with no slow task: plans come from [`FastHarness::plan`] alone.
    pub fn unplanned(setup: &Setup<'_>) -> Result<FastHarness, ConfigError> {
        let mut h = FastHarness::new(setup)?;
        h.slow = None;
        Ok(h)
    }

    /// Hand it a plan, as the slow loop's channel would; whether it adopted it.
    pub fn plan(&mut self, plan: &Plan) -> bool {
        self.fast.accept_plan(plan)
    }

    /// One cycle on `state` (its slow task plans first when the state's tick is one the slow
    /// loop computes on).
    pub fn step(&mut self, state: &JointState) -> FastAnswer<'_> {
        if let Some(slow) = self.slow.as_mut() {
            if state.header.tick.is_multiple_of(self.ratio) {
                slow.step(state, &mut self.plan);
                self.fast.accept_plan(&self.plan);
            }
        }
        self.fast
            .step(state, &mut self.command, &mut self.telemetry);
        FastAnswer {
            command: &self.command,
            telemetry: &self.telemetry,
        }
    }

    /// The task itself (its results, its monitors).
    pub fn task(&mut self) -> &mut FastTask {
        &mut self.fast
    }
}

/// The slow-loop task on states one writes.
pub struct SlowHarness {
    slow: SlowTask,
    plan: Box<Plan>,
}

impl SlowHarness {
    /// The slow task of `setup`.
    pub fn new(setup: &Setup<'_>) -> Result<SlowHarness, ConfigError> {
        Ok(SlowHarness {
            slow: SlowTask::new(setup)?,
            plan: Box::default(),
        })
    }

    /// Its plan from `state`.
    pub fn step(&mut self, state: &JointState) -> &Plan {
        self.slow.step(state, &mut self.plan);
        &self.plan
    }

    /// The task itself.
    pub fn task(&mut self) -> &mut SlowTask {
        &mut self.slow
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario(name: &str) -> Scenario {
        Scenario::load(
            &std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../config")).join(name),
        )
        .unwrap()
    }

    #[test]
    fn the_plant_under_commands_every_tick_never_engages_its_watchdog_and_does_when_they_stop() {
        // The PUMA under PD against the seed-000 disturbance, the law's commands handed to
        // the plant every tick: tracking visibly hurt but bounded, the watchdog idle; then no
        // command: the watchdog takes over once, after its time.
        let s = scenario("puma560-pd.toml");
        let catalog = crate::tasks::Catalog::core();
        let setup = Setup::new(&s, &catalog).unwrap();
        let mut plant = PlantHarness::new(&setup).unwrap();
        let mut fast = FastHarness::new(&setup).unwrap();
        for _ in 0..2000 {
            let state = *plant.state();
            let tau = fast.step(&state).command.tau;
            plant.command(&tau).unwrap();
        }
        let c = plant.counters();
        assert_eq!(
            (c.watchdog_periods, c.watchdog_engagements),
            (0, 0),
            "{c:?}"
        );
        let tracking = fast.task().results().tracking;
        for j in 0..3 {
            let rms = tracking.rms_error[j];
            assert!(rms > 1e-3 && rms < 0.2, "joint {j} rms {rms}");
        }
        let watchdog_ticks = (s.plant.watchdog_ms / 1.0).ceil() as u64; // 1 ms periods
        plant.silent(watchdog_ticks + 50).unwrap();
        let c = plant.counters();
        assert_eq!(c.watchdog_engagements, 1, "{c:?}");
        assert!(c.watchdog_periods > 0 && c.watchdog_periods <= 50, "{c:?}");
    }

    #[test]
    fn the_fast_loop_without_a_plan_holds_the_start_and_follows_one_handed_to_it() {
        // No slow task: the first cycle holds the start on the fallback law (the start-up);
        // a plan made by the scenario's own planner from the same state is adopted, and the
        // next cycle follows it.
        use crate::wire::command_flags::{FALLBACK_LAW, STARTUP};
        let s = scenario("default.toml");
        let catalog = crate::tasks::Catalog::core();
        let setup = Setup::new(&s, &catalog).unwrap();
        let mut fast = FastHarness::unplanned(&setup).unwrap();
        let mut slow = SlowHarness::new(&setup).unwrap();
        let st = scripted_state(&s, 0, &s.robot.q0, &[0.0; 3]);
        let flags = fast.step(&st).command.flags;
        assert_eq!(
            flags & (FALLBACK_LAW | STARTUP),
            FALLBACK_LAW | STARTUP,
            "{flags:#x}"
        );
        let plan = *slow.step(&st);
        assert!(fast.plan(&plan));
        let st = scripted_state(&s, 1, &s.robot.q0, &[0.0; 3]);
        let flags = fast.step(&st).command.flags;
        assert_eq!(flags & FALLBACK_LAW, 0, "{flags:#x}");
        assert_eq!(fast.task().results().fallback_cycles, 0);
    }
}
