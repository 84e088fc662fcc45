//! Control laws and the reference they follow. Allocation-free after construction.

pub mod ism;
pub mod lqr;
pub mod mpc;
mod pd;
mod plan_follower;
mod quintic;
mod reference;
mod tracking;

pub use pd::{inverse_dynamics_torque, ComputedTorquePd};
pub use plan_follower::{PlanFollower, ReferencePoint};
pub use quintic::QuinticTrajectory;
pub use reference::{Reference, Sinusoid};
pub use tracking::{TrackingStats, TrackingSummary};
