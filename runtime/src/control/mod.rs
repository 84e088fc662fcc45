//! Control laws and the references they follow: plain numbers in, plain numbers out, no
//! configuration, transport or wire message. Allocation-free after construction.

pub mod backstepping;
pub mod flight;
pub mod ism;
pub mod lqr;
pub mod mpc;
mod pd;
pub mod perturbation;
mod quintic;
pub mod redundancy;
mod reference;
mod safe_stop;
mod setpoint;
pub mod tvlqr;

pub use pd::{inverse_dynamics_torque, ComputedTorquePd};
pub use quintic::QuinticTrajectory;
pub use reference::{JointReference, Sinusoid};
pub use safe_stop::{SafeStop, LIMIT_MARGIN};
pub use setpoint::ReferencePoint;
