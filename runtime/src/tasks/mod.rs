//! Tasks: each layer of the controller as a step function, independent of transport and clock.
//!
//! The task interface is [`Task`], in the spirit of copper-rs's `CuTask`: a task is set up once
//! from its own config section (its constructor in the [`registry`]) and then stepped once per
//! tick over input and output that the caller preallocates. The runtime owns the loop, the
//! clock and the transport; a task sees none of them.
//!
//! What plugs in by name, through the [`Catalog`] every constructor gets in its [`Setup`]:
//! - a fast-loop [`Law`] (`fast.law`), a slow-loop [`Planner`] (`slow.planner`), a reference
//!   (`slow.reference`, a [`crate::control::JointReference`]) and a plant model (`robot.model`,
//!   a [`crate::model::Manipulator`]): the runtime's own in [`registry::CORE`], an
//!   experiment's in its own folder;
//! - a plug-in's own config section (`[fast.<law>]`, ...), parsed by the plug-in
//!   ([`crate::config::PluginSections`]);
//! - an offline planning step ([`catalog::PlanStep`]), run once per setup.
//!
//! Each role has one task that holds its plug-in and the role's control policy, so that a
//! process and the in-process simulation ([`crate::sim`]) run the same code: [`PlantTask`]
//! (integration, saturation, watchdog and safe stop, which commands it accepts),
//! [`FastTask`] (plan following, the fallback law, the frozen-sensor monitor, tracking
//! statistics) and [`SlowTask`] (the reference and the planner).

pub mod builders;
pub mod catalog;
mod check;
pub mod fast;
pub mod laws;
pub mod models;
pub mod planners;
pub mod plant;
pub mod reference;
pub mod registry;
pub mod scene;
mod setup;
pub mod slow;
mod tracking;

pub use catalog::{Catalog, PluginSet};
pub use check::check;
pub use fast::{FastEvents, FastTask};
pub use laws::{Law, LawInput, LawOutput};
pub use planners::Planner;
pub use plant::{Diverged, EnergyBalance, PlantTask};
pub use setup::{Plans, Setup};
pub use slow::SlowTask;
pub use tracking::TrackingStats;

/// The instant a task steps at: plant tick `k` and its simulated time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Tick {
    /// Plant tick.
    pub k: u64,
    /// Simulated time, ns since the run epoch.
    pub t_ns: u64,
}

impl Tick {
    /// Simulated time, s.
    pub fn t_s(&self) -> f64 {
        self.t_ns as f64 * 1e-9
    }
}

/// The task interface: one step at `tick`, reading `input` and writing `output` in place.
/// Steps must not allocate, lock or block: they run in the 1 kHz loop.
///
/// ```
/// use cadence::tasks::{Task, Tick};
/// /// Integrates its input: the smallest task there is.
/// struct Integrator { sum: f64 }
/// impl Task for Integrator {
///     type Input = f64;
///     type Output = f64;
///     fn step(&mut self, _tick: Tick, input: &f64, output: &mut f64) {
///         self.sum += input;
///         *output = self.sum;
///     }
/// }
/// let mut t = Integrator { sum: 0.0 };
/// let mut out = 0.0;
/// for _ in 0..3 {
///     t.step(Tick::default(), &2.0, &mut out);
/// }
/// assert_eq!(out, 6.0);
/// ```
pub trait Task {
    /// What the task reads at a step.
    type Input: ?Sized;
    /// What it writes at a step; preallocated by the caller and overwritten.
    type Output: ?Sized;
    /// One step at `tick`.
    fn step(&mut self, tick: Tick, input: &Self::Input, output: &mut Self::Output);
}

/// FNV-1a over 64-bit words: a cheap, allocation-free fingerprint of a trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fingerprint(u64);

impl Default for Fingerprint {
    fn default() -> Self {
        Fingerprint(0xcbf2_9ce4_8422_2325)
    }
}

impl Fingerprint {
    /// Mix in one word.
    #[inline]
    pub fn mix(&mut self, word: u64) {
        for b in word.to_le_bytes() {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    /// The fingerprint so far.
    pub fn value(&self) -> u64 {
        self.0
    }
}
