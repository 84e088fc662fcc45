//! The dimensions every fixed-capacity type is sized by. The wire messages and the numeric
//! kernels both use them, and neither imports the other.

/// Generalized coordinates (and actuator inputs) a message or a kernel can carry.
pub const MAX_DOF: usize = 16;
/// Input steps a plan can carry (it carries one more predicted state than steps).
pub const MAX_PLAN_STEPS: usize = 32;
