//! The hot paths allocate nothing: plant step, fast step, slow step, loop accounting, publish
//! and receive through iceoryx2. A counting global allocator counts allocations made by
//! the test's own thread while armed.

// Joint loops index several per-joint arrays at once, as the equations do.
#![allow(clippy::needless_range_loop)]

use cadence::channels::{clean_run, Endpoint, ReaderDepth};
use cadence::config::Scenario;
use cadence::loops::{CycleTimes, LoopMetrics, PeriodicLoop, ReleaseSchedule};
use cadence::tasks::{FastTask, PlantTask, SlowTask};
use cadence::time::{monotonic_ns, Monotonic};
use cadence::wire::{Dims, JointCommand, JointState, Plan, Role, Telemetry};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ARMED.try_with(|a| {
            if a.get() {
                COUNT.with(|c| c.set(c.get() + 1));
            }
        });
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ARMED.try_with(|a| {
            if a.get() {
                COUNT.with(|c| c.set(c.get() + 1));
            }
        });
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made by `f` on this thread.
fn allocations<R>(f: impl FnOnce() -> R) -> (u64, R) {
    COUNT.with(|c| c.set(0));
    ARMED.with(|a| a.set(true));
    let r = f();
    ARMED.with(|a| a.set(false));
    (COUNT.with(|c| c.get()), r)
}

/// Removes a test run's shared memory however the test ends.
struct Cleanup(u64);

impl Drop for Cleanup {
    fn drop(&mut self) {
        clean_run(self.0);
    }
}

fn scenario(name: &str) -> Scenario {
    Scenario::load(
        &std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../config")).join(name),
    )
    .unwrap()
}

#[test]
fn the_counter_sees_an_allocation() {
    let (n, v) = allocations(|| vec![1u8; 64]);
    assert!(n >= 1);
    drop(v);
}

/// Every shipped scenario, by file name.
fn shipped() -> Vec<String> {
    let dir = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../config"));
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    names.sort();
    names
}

/// The closed loop of scenario `name` for 200 ticks (slow step every 20th) and the watchdog's
/// safe stop after it: (plant and fast allocations, slow allocations), counted on this thread.
fn closed_loop_allocations(name: &str) -> (Scenario, u64, u64) {
    let s = scenario(name);
    let catalog = cadence::experiments::catalog();
    let setup = cadence::tasks::Setup::new(&s, &catalog).unwrap();
    let mut plant = PlantTask::new(&setup).unwrap();
    let mut fast = FastTask::new(&setup).unwrap();
    let mut slow = SlowTask::new(&setup).unwrap();
    let mut plan = Box::<Plan>::default();
    let (mut state, mut cmd, mut tel) = (
        JointState::default(),
        JointCommand::default(),
        Telemetry::default(),
    );
    let (mut loop_allocs, mut slow_allocs) = (0, 0);
    for k in 0..200u64 {
        let (n, _) = allocations(|| plant.measure(&mut state));
        loop_allocs += n;
        if k % 20 == 0 {
            let (n, _) = allocations(|| slow.step(&state, &mut plan));
            slow_allocs += n;
        }
        let (n, _) = allocations(|| {
            fast.accept_plan(&plan);
            fast.step(&state, &mut cmd, &mut tel);
            plant.accept(&cmd);
            plant.advance(1).unwrap();
        });
        loop_allocs += n;
    }
    // The watchdog's safe stop too (the held command ages out): brake, then hold.
    let (n, _) = allocations(|| plant.advance(10).unwrap());
    (s, loop_allocs + n, slow_allocs)
}

#[test]
fn plant_fast_and_slow_steps_allocate_nothing() {
    // Every shipped scenario, whoever brought its model, law and reference: the plant and
    // fast steps (the watchdog's safe stop included) allocate nothing, and so does the slow
    // step of every planner but the MPC, whose solver's own allocations are held below. One
    // thread per scenario (the counter is per thread): seed 001's planning takes seconds.
    let names = shipped();
    assert!(names.len() >= 15, "{names:?}");
    let counted: Vec<(String, Scenario, u64, u64)> = std::thread::scope(|scope| {
        let runs: Vec<_> = names
            .iter()
            .map(|name| (name, scope.spawn(move || closed_loop_allocations(name))))
            .collect();
        runs.into_iter()
            .map(|(name, h)| {
                let (s, l, sl) = h.join().expect("the closed loop ran");
                (name.clone(), s, l, sl)
            })
            .collect()
    });
    for (name, s, loop_allocs, slow_allocs) in counted {
        assert_eq!(
            loop_allocs, 0,
            "{name}: plant and fast steps allocated {loop_allocs} times"
        );
        if s.slow.planner != "mpc" {
            assert_eq!(
                slow_allocs, 0,
                "{name}: slow steps allocated {slow_allocs} times"
            );
        }
    }
}

/// Run `file`'s closed loop for 1000 ticks (slow step every 20th), counting the fast and slow
/// steps' allocations apart: (fast, slow, the slow task's MPC account).
fn ism_mpc_allocations(file: &str) -> (u64, u64, cadence::stats::MpcReport) {
    let s = scenario(file);
    let catalog = cadence::experiments::catalog();
    let setup = cadence::tasks::Setup::new(&s, &catalog).unwrap();
    let mut plant = PlantTask::new(&setup).unwrap();
    let mut fast = FastTask::new(&setup).unwrap();
    let mut slow = SlowTask::new(&setup).unwrap();
    // Setup and the first solve (Clarabel sizes its work space) are not the hot path.
    let mut plan = Box::<Plan>::default();
    let st = plant.state();
    slow.step(&st, &mut plan);
    fast.accept_plan(&plan);
    let before = slow.mpc_report().unwrap();
    let (mut cmd, mut tel) = (JointCommand::default(), Telemetry::default());
    let mut fast_allocs = 0;
    let mut slow_allocs = 0;
    for k in 1..1000u64 {
        let st = plant.state();
        if k % 20 == 0 {
            let (n, _) = allocations(|| slow.step(&st, &mut plan));
            slow_allocs += n;
            fast.accept_plan(&plan);
        }
        let (n, _) = allocations(|| fast.step(&st, &mut cmd, &mut tel));
        fast_allocs += n;
        plant.accept(&cmd);
        plant.advance(1).unwrap();
    }
    let mut m = slow.mpc_report().unwrap();
    m.solves -= before.solves;
    m.unconstrained_solves -= before.unconstrained_solves;
    m.interior_point_solves -= before.interior_point_solves;
    m.polished_solves -= before.polished_solves;
    (fast_allocs, slow_allocs, m)
}

#[test]
fn the_ism_mpc_cycles_allocate_nothing_on_the_unconstrained_path() {
    let (fast, slow, m) = ism_mpc_allocations("default.toml");
    assert_eq!(fast, 0, "ISM + inverse dynamics allocated {fast} times");
    // Seed 000's arm keeps inside its bounds: every solve is the unconstrained minimiser.
    assert_eq!(m.interior_point_solves, 0, "{m:?}");
    assert_eq!(
        slow, 0,
        "MPC: {slow} allocations in {} joint solves",
        m.solves
    );
}

#[test]
fn a_clarabel_solve_allocates_only_its_timer_table_and_the_refinement_nothing() {
    let (fast, slow, m) = ism_mpc_allocations("seed000-fast-quintic.toml");
    assert_eq!(fast, 0, "the fast step allocated {fast} times");
    assert!(
        m.interior_point_solves > 20 && m.unconstrained_solves > 20,
        "{m:?}"
    );
    assert_eq!(m.polished_solves, m.interior_point_solves, "{m:?}");
    // Clarabel 0.11.1 rebuilds one hash table of its internal timers per solve (timers.rs:
    // `InnerTimer::reset` clears the "solve" timer's children, so the first insertion into the
    // "IP iteration" timer's map allocates anew); nothing turns its timers off. Everything
    // else (the unconstrained minimiser, the data updates, the active-set refinement)
    // allocates nothing, so the count is pinned exactly: one per Clarabel solve.
    assert_eq!(
        slow, m.interior_point_solves,
        "MPC: {slow} allocations for {} Clarabel solves",
        m.interior_point_solves
    );
}

#[test]
fn the_parallel_manipulator_s_plant_ism_step_and_kinematics_allocate_nothing() {
    use cadence::model::parallel::{forward_newton, stiffness, Geometry, Material, Pose};
    let s = scenario("pm-mpc-ism.toml");
    let catalog = cadence::experiments::catalog();
    let setup = cadence::tasks::Setup::new(&s, &catalog).unwrap();
    let mut plant = PlantTask::new(&setup).unwrap();
    let mut fast = FastTask::new(&setup).unwrap();
    let mut slow = SlowTask::new(&setup).unwrap();
    let mut plan = Box::<Plan>::default();
    let st = plant.state();
    slow.step(&st, &mut plan);
    fast.accept_plan(&plan);
    let (mut cmd, mut tel) = (JointCommand::default(), Telemetry::default());
    let mut hot = 0;
    for k in 0..200u64 {
        let st = plant.state();
        if k % 20 == 0 {
            // the slow loop's allocations are counted in the MPC scenarios' tests
            slow.step(&st, &mut plan);
            fast.accept_plan(&plan);
        }
        let (n, _) = allocations(|| {
            fast.step(&st, &mut cmd, &mut tel);
            plant.accept(&cmd);
            plant.advance(1).unwrap();
        });
        hot += n;
    }
    assert_eq!(
        hot, 0,
        "plant and ISM steps of the parallel manipulator allocated {hot} times"
    );
    let g = Geometry::new(0.6, 0.4).unwrap();
    let pose = Pose {
        alpha: 0.1,
        lambda: -0.2,
        zo: 1.3,
    };
    let (n, _) = allocations(|| {
        let legs = g.inverse(&pose).unwrap();
        forward_newton(
            &g,
            legs,
            &Pose {
                alpha: 0.0,
                lambda: -0.25,
                zo: 1.2,
            },
        )
        .unwrap();
        stiffness(&g, &pose, &Material::default()).unwrap();
    });
    assert_eq!(
        n, 0,
        "inverse, Newton forward and stiffness allocated {n} times"
    );
}

#[test]
fn the_flexible_space_robot_s_dynamics_allocate_nothing() {
    use cadence::model::space_robot::{SpaceRobot, SpaceRobotParams};
    use cadence::model::Manipulator;
    let robot = SpaceRobot::new(SpaceRobotParams::default());
    let mut q = [0.0; cadence::dims::MAX_DOF];
    let mut qd = q;
    q[3] = 0.4;
    q[5] = 0.01;
    qd[2] = 0.2;
    qd[6] = -0.02;
    let mut u = [0.0; cadence::dims::MAX_DOF];
    for (i, v) in u.iter_mut().enumerate().take(robot.inputs()) {
        *v = 10.0 - i as f64; // the arms' forces too: B_f(q) is built per call
    }
    let mut qdd = u;
    let (n, _) = allocations(|| robot.forward_dynamics(&q, &qd, &u, &mut qdd).unwrap());
    assert_eq!(
        n, 0,
        "the space robot's forward dynamics allocated {n} times"
    );
    let (n, _) = allocations(|| {
        cadence::control::flight::period(&robot, &mut q, &mut qd, &u, 1e-3);
    });
    assert_eq!(n, 0, "the space robot's plant period allocated {n} times");
}

#[test]
fn the_tv_lqr_step_allocates_nothing() {
    use cadence::control::tvlqr::{Gain, Schedule, ScheduleSample};
    let sample = ScheduleSample {
        t_s: 0.0,
        q: [0.1, -0.2, 0.3, 0.4, 0.5],
        qd: [0.0; 5],
        qdd: [0.0; 5],
        force: [1.0, 2.0, 3.0, 4.0, 5.0],
        open_loop: [0.5; 15],
        gain: Gain::from_fn(|i, j| ((i * 31 + j) as f64).sin()),
    };
    let schedule = Schedule {
        period_s: 1e-3,
        inputs: 15,
        samples: vec![sample; 4],
    };
    let q = [0.05; cadence::dims::MAX_DOF];
    let qd = [0.01; cadence::dims::MAX_DOF];
    let mut u = [0.0; cadence::dims::MAX_DOF];
    let (n, _) = allocations(|| {
        if let Some(s) = schedule.sample_at(2e-3) {
            schedule.input(s, &q, &qd, &mut u);
        }
    });
    assert_eq!(n, 0, "the TV-LQR step allocated {n} times");
    assert!(u[0] != 0.0 && u.iter().all(|v| v.is_finite()));
}

#[test]
fn loop_accounting_allocates_nothing() {
    let mut m = LoopMetrics::new(1_000_000, 500_000);
    // Interval logs too: 1000 cycles over 100 intervals of 10 µs rotate into 8 slots and then
    // accumulate into the last.
    m.enable_intervals(10_000, 8, 0, 0);
    let schedule = ReleaseSchedule {
        epoch_ns: monotonic_ns(),
        phase_ns: 0,
        period_ns: 100_000,
    };
    let mut lp = PeriodicLoop::new(Monotonic::default(), schedule, 100_000);
    let (n, _) = allocations(|| {
        for k in 0..1000u64 {
            m.record(&CycleTimes {
                release_ns: k * 1000,
                wake_ns: k * 1000 + 7,
                start_ns: k * 1000 + 9,
                end_ns: k * 1000 + 400 + k,
            });
            m.record_input_age(k * 13);
        }
        for _ in 0..20 {
            let r = lp.wait_release();
            let start = lp.now_ns();
            lp.finish(&r, start);
        }
    });
    assert_eq!(n, 0, "loop accounting allocated {n} times");
}

#[test]
fn in_place_sends_and_receives_allocate_nothing() {
    let id = 0xA110_C000_0000_0000 | u64::from(std::process::id());
    let _cleanup = Cleanup(id);
    let dims = Dims::full(3);
    let plant = Endpoint::create(Role::Plant, id).unwrap();
    let fast = Endpoint::create(Role::Fast, id).unwrap();
    let slow = Endpoint::create(Role::Slow, id).unwrap();
    let mut state_out = plant.writer::<JointState>().unwrap();
    let mut state_in = fast
        .reader::<JointState>(ReaderDepth::Control, dims)
        .unwrap();
    let mut cmd_out = fast.writer::<JointCommand>().unwrap();
    let mut cmd_in = plant
        .reader::<JointCommand>(ReaderDepth::Control, dims)
        .unwrap();
    let mut plan_out = slow.writer::<Plan>().unwrap();
    let mut plan_in = fast.reader::<Plan>(ReaderDepth::Control, dims).unwrap();
    // Each message written in place in its loaned sample, as the processes do.
    let mut send_all = || {
        let mut st = state_out.loan().unwrap();
        st.dof = 3;
        st.inputs = 3;
        state_out.send(st).unwrap();
        let mut c = cmd_out.loan().unwrap();
        c.inputs = 3;
        cmd_out.send(c).unwrap();
        let mut p = plan_out.loan().unwrap();
        p.dof = 3;
        p.steps = 4;
        p.step_ns = 1_000_000;
        plan_out.send(p).unwrap();
    };
    // Warm up: the first send and receive establish the connections (that may allocate), and
    // the first loans fill the pool of per-sample blocks.
    send_all();
    state_in.drain_latest().unwrap();
    cmd_in.drain_latest().unwrap();
    plan_in.drain_latest().unwrap();
    // With `ipc::Service` iceoryx2 0.10 allocates one small reference-counted block per loaned
    // sample (`ChunkMutSharedState::new` in `SampleMutUninit::new`); the channels' own service
    // type takes it from a per-thread pool (`channels/service.rs`).
    let (n_pub, _) = allocations(|| {
        for _ in 0..100 {
            send_all();
        }
    });
    assert_eq!(n_pub, 0, "sending allocated {n_pub} times for 300 samples");
    let (n_recv, received) = allocations(|| {
        let mut received = 0;
        for _ in 0..100 {
            received += state_in.drain_latest().unwrap().is_some_and(|s| s.dof == 3) as u32;
            received += cmd_in.drain_latest().unwrap().is_some() as u32;
            received += plan_in
                .drain_latest()
                .unwrap()
                .is_some_and(|p| p.steps == 4) as u32;
            send_all();
        }
        received
    });
    assert_eq!(received, 300);
    assert_eq!(n_recv, 0, "300 receives and sends allocated {n_recv} times");
}

#[test]
fn fault_injection_on_the_hot_paths_allocates_nothing() {
    use cadence::faults::corrupt::Corruptor;
    use cadence::faults::link::{Link, LinkFaults};
    use cadence::faults::local::{ComputeDelay, SensorFaults};
    use cadence::tasks::fast::FrozenSensorMonitor;
    let mut s = scenario("default.toml");
    s.add_faults(&[
        "kind=drop,target=command,at_s=0,duration_s=1,share=0.3".into(),
        "kind=delay_msgs,target=command,at_s=0,duration_s=1,share=0.3,delay_ms=3".into(),
        "kind=corrupt,target=command,at_s=0,duration_s=1,share=0.2,corruption=huge".into(),
        "kind=corrupt,target=state,at_s=0,duration_s=1,share=0.2,corruption=stale_seq".into(),
        "kind=freeze,target=plant,at_s=0.2,duration_s=0.1".into(),
        "kind=noise_burst,target=plant,at_s=0,duration_s=1,magnitude=[0.01, 0.01, 0.01]".into(),
        "kind=delay,target=slow,at_s=0,duration_s=1,delay_ms=30".into(),
    ])
    .unwrap();
    let id = 0xA110_C100_0000_0000 | u64::from(std::process::id());
    let _cleanup = Cleanup(id);
    let plant = Endpoint::create(Role::Plant, id).unwrap();
    let fast = Endpoint::create(Role::Fast, id).unwrap();
    let mut cmd_out = fast.writer::<JointCommand>().unwrap();
    let mut state_out = plant.writer::<JointState>().unwrap();
    let mut cmd_in = Link::new(
        plant
            .reader::<JointCommand>(ReaderDepth::Control, Dims::full(3))
            .unwrap(),
        LinkFaults::for_channel(&s, "command"),
    );
    let mut corrupt_cmd = Corruptor::for_channel(&s, "command");
    let mut corrupt_state = Corruptor::for_channel(&s, "state");
    let mut sensor = SensorFaults::from_scenario(&s);
    let mut monitor = FrozenSensorMonitor::default();
    let delay = ComputeDelay::for_loop(&s, "slow");
    let at = |k: u64| cadence::wire::Header {
        tick: k,
        sample_time_ns: k * 1_000_000,
        ..Default::default()
    };
    // Warm-up: connections.
    cmd_out
        .publish(JointCommand {
            inputs: 3,
            ..Default::default()
        })
        .unwrap();
    cmd_in.drain_latest(0).unwrap();
    let (n, delivered) = allocations(|| {
        let mut delivered = 0;
        let mut extra = 0;
        for k in 1..=500u64 {
            let mut cmd = cmd_out.loan().unwrap();
            cmd.header = at(k);
            cmd.inputs = 3;
            corrupt_cmd.send(&mut cmd_out, cmd).unwrap();
            delivered += cmd_in.drain_latest(k * 1_000_000).unwrap().is_some() as u32;
            let mut st = state_out.loan().unwrap();
            st.header = at(k);
            st.dof = 3;
            st.inputs = 3;
            st.q[0] = k as f64 * 1e-3;
            st.qd[0] = 1.0;
            sensor.apply(&mut st);
            monitor.observe(&st, &[0.0; cadence::wire::MAX_DOF]);
            corrupt_state.send(&mut state_out, st).unwrap();
            extra += delay.extra_ns(k * 1_000_000);
        }
        assert_eq!(extra, 500 * 30_000_000);
        delivered
    });
    // 1000 loans and the injection around them: nothing.
    assert_eq!(n, 0, "fault injection allocated {n} times in 500 cycles");
    assert!(corrupt_cmd.corrupted > 50 && corrupt_state.corrupted > 50);
    let c = cmd_in.counters();
    assert!(c.dropped > 50 && c.delayed > 20, "{c:?}");
    assert!(delivered > 100, "{delivered}");
    assert!(monitor.detections >= 1 && sensor.frozen_samples == 100);
}
