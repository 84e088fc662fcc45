//! Seed 004: the 3-DOF RPU+UPU+SPU parallel manipulator, its kinematics and stiffness
//! (docs/seed-004.md). Plain numbers in, plain numbers out.
//!
//! - [`geometry`]: the triangles, the platform frame from θ = (α, λ, Z_o) with the coupled
//!   X_o, Y_o, the inverse position model (eq. 5–11);
//! - [`forward`]: the forward position by the paper's elimination to a polynomial in
//!   tan(λ/2), every root, and by Newton's method (eq. 12–16);
//! - [`velocity`]: the 6 × 6 Jacobian, the decoupling Jacobians, the Hessians and the
//!   platform's and legs' motion (eq. 17–40);
//! - [`stiffness`]: constraint decomposition, leg compliance, the platform's compliance and
//!   stiffness, the deformation under a load (eq. 41–56);
//! - [`legs`]: the mechanism as a plant in its leg coordinates (three lead-screw legs, the
//!   platform's inertia reflected through the Jacobian).

pub mod forward;
pub mod geometry;
pub mod legs;
pub mod polynomial;
pub mod stiffness;
pub mod vec3;
pub mod velocity;

pub use forward::{
    forward_all, forward_newton, nearest, ForwardAnalysis, ForwardError, ForwardSolution,
    NewtonSolution,
};
pub use geometry::{FullPose, Geometry, GeometryError, Pose};
pub use legs::{LegPlantParams, ParallelLegs};
pub use stiffness::{stiffness, Material, Stiffness, StiffnessError};
pub use velocity::{hessians, jacobians, motion, Hessians, Jacobians, Motion};
