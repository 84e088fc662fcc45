//! The safe stop of a plant whose commands stopped: brake within the torque limit, then hold
//! the position where the arm came to rest, for as long as the outage lasts (a controlled stop
//! with power kept, IEC 60204-1 stop category 2; IEC 61800-5-2's SS2: a monitored deceleration
//! followed by a safe operating stop).
//!
//! Per actuated coordinate, in acceleration space (the caller maps it to torques with the
//! nominal model, `τ = M̂ a + Ĉ q̇ + ĝ`, so the law sees unit masses):
//!
//! - a *braking reference* starts at the position and velocity where the stop begins and
//!   decelerates at `a_b` to standstill: `v_r(t) = v₀ − sign(v₀) a_b t` until it is zero, then
//!   stays; `q_r` is its integral, kept inside the joint range;
//! - the command tracks it with a PD law, `a = a_r − k_p (q − q_r) − k_d (q̇ − v_r)`, clamped to
//!   the acceleration the actuator has at worst, `A`. Position feedback from the first period
//!   on is what holds the arm against a disturbance the plant does not know (damping alone
//!   lets it drift at `d / k_d`); once the reference has stopped, the same law holds `q_r`.
//!
//! The reference reaches standstill after `|v₀| / a_b`; the arm follows within the settling time
//! of the PD loop, `8 / min(√k_p, k_d / 2)` (critically damped at `k_d = 2√k_p`), which bounds
//! the time to standstill: [`SafeStop::stop_time_s`].
//!
//! Coordinates no actuator drives get no acceleration of their own (`a = 0`). An elastic one is
//! damped through the actuated coordinate its spring couples it to: that coordinate's held
//! position is shifted by `S_ij q̇_j` ([`SafeStop::damp_through`]). For a link j on a spring of
//! stiffness `k` from a held motor i (`K_ij = −k`), `S_ij = c_j / K_ij` turns the spring's
//! force on the link into `−k (q_j − q_i,held) − c_j q̇_j`: a damped oscillator, and the shift
//! vanishes as the link comes to rest. The damping is the motor's motion: the held position
//! starts `S_ij q̇_j` away from where the motor stood (so the command has no step) and the motor
//! rests there.
//!
//! Where the actuator cannot do what the law asks (the command is clamped to `A`), the held
//! position gives way to where the clamped command is the law's: no error winds up to be paid
//! back with a lurch once the load eases, and the loop dissipates instead of ringing.
//!
//! ```
//! use cadence::control::SafeStop;
//! use cadence::model::linalg::{vec_from, ZERO_VEC};
//! // One unit mass at 2 rad/s, braking at 50 rad/s², held with k_p = 10⁴, k_d = 200.
//! let (lo, hi) = (vec_from(&[f64::NEG_INFINITY]), vec_from(&[f64::INFINITY]));
//! let mut s = SafeStop::new(1, &[true], &[50.0], &[100.0], 1e4, 200.0, &lo, &hi);
//! let (mut q, mut v, dt) = (vec_from(&[0.0]), vec_from(&[2.0]), 1e-3);
//! for _ in 0..200 {
//!     let mut a = ZERO_VEC;
//!     s.acceleration(&q, &v, dt, &mut a);
//!     q[0] += v[0] * dt + 0.5 * a[0] * dt * dt;
//!     v[0] += a[0] * dt;
//! }
//! // Stopped where the ramp ends, v₀² / (2 a_b) = 0.04 rad on.
//! assert!(v[0].abs() < 1e-3 && (q[0] - 0.04).abs() < 1e-3);
//! ```

use crate::dims::MAX_DOF;
use crate::model::linalg::{JointMat, JointVec, ZERO_MAT, ZERO_VEC};

/// How far inside a finite joint range the braking reference stays, rad.
pub const LIMIT_MARGIN: f64 = 0.02;

/// The safe stop of one plant: its gains and the reference of the stop under way.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafeStop {
    n: usize,
    actuated: [bool; MAX_DOF],
    /// Deceleration of the braking reference, per coordinate.
    brake: JointVec,
    /// Largest acceleration commanded, per coordinate.
    accel_limit: JointVec,
    kp: f64,
    kd: f64,
    /// Where the reference may go.
    lo: JointVec,
    hi: JointVec,
    engaged: bool,
    q_r: JointVec,
    v_r: JointVec,
    /// Shift of held positions per unactuated velocity (`S`), and whether any is set.
    shift: JointMat,
    shifted: bool,
}

impl SafeStop {
    /// A safe stop for `n` coordinates: which are actuated, the braking deceleration `a_b` and
    /// the acceleration limit `A` of each, the hold gains, and the joint range (infinite bounds
    /// for none). Gains and decelerations must be positive.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        n: usize,
        actuated: &[bool],
        brake: &[f64],
        accel_limit: &[f64],
        kp: f64,
        kd: f64,
        q_min: &JointVec,
        q_max: &JointVec,
    ) -> Self {
        let n = n.min(MAX_DOF);
        let mut s = SafeStop {
            n,
            actuated: [false; MAX_DOF],
            brake: ZERO_VEC,
            accel_limit: ZERO_VEC,
            kp,
            kd,
            lo: [f64::NEG_INFINITY; MAX_DOF],
            hi: [f64::INFINITY; MAX_DOF],
            engaged: false,
            q_r: ZERO_VEC,
            v_r: ZERO_VEC,
            shift: ZERO_MAT,
            shifted: false,
        };
        for i in 0..n {
            s.actuated[i] = actuated.get(i).copied().unwrap_or(false);
            s.brake[i] = brake.get(i).copied().unwrap_or(0.0);
            s.accel_limit[i] = accel_limit.get(i).copied().unwrap_or(0.0);
            let (lo, hi) = (q_min[i], q_max[i]);
            // A range narrower than twice the margin is held at its middle.
            if lo.is_finite() && hi.is_finite() && hi - lo < 2.0 * LIMIT_MARGIN {
                (s.lo[i], s.hi[i]) = ((lo + hi) / 2.0, (lo + hi) / 2.0);
            } else {
                s.lo[i] = lo + LIMIT_MARGIN;
                s.hi[i] = hi - LIMIT_MARGIN;
            }
        }
        s
    }

    /// Damp the unactuated coordinate `j` through the actuated coordinate `i`: `i`'s held
    /// position is shifted by `gain · q̇_j` (see the module docs for the gain of a spring).
    pub fn damp_through(&mut self, i: usize, j: usize, gain: f64) {
        if i < self.n && j < self.n && self.actuated[i] && !self.actuated[j] {
            self.shift[i][j] = gain;
            self.shifted = true;
        }
    }

    /// True while a stop is under way (between the first call of [`Self::acceleration`] and
    /// [`Self::release`]).
    pub fn engaged(&self) -> bool {
        self.engaged
    }

    /// Commands are back: the next stop starts afresh from the state it finds.
    pub fn release(&mut self) {
        self.engaged = false;
    }

    /// The braking deceleration `a_b` of coordinate `i`.
    pub fn brake(&self, i: usize) -> f64 {
        self.brake[i]
    }

    /// Settling time of the hold loop, s: `8 / min(√k_p, k_d / 2)`.
    pub fn settle_s(&self) -> f64 {
        8.0 / self.kp.sqrt().min(self.kd / 2.0)
    }

    /// Longest time to standstill of coordinate `i` from `speed`: the braking ramp plus the
    /// settling of the hold loop.
    pub fn stop_time_s(&self, i: usize, speed: f64) -> f64 {
        speed.abs() / self.brake[i] + self.settle_s()
    }

    /// The reference position of the stop under way (where coordinate `i` is held once the
    /// ramp has ended).
    pub fn held_position(&self, i: usize) -> f64 {
        self.q_r[i]
    }

    /// The acceleration to command over the coming period of `dt` s, from the state `(q, q̇)`
    /// at its start; the first call after a release begins the stop there. Unactuated
    /// coordinates get 0. Allocation-free.
    pub fn acceleration(&mut self, q: &JointVec, qd: &JointVec, dt: f64, out: &mut JointVec) {
        let n = self.n;
        if !self.engaged {
            self.engaged = true;
            for i in 0..n {
                // Where a shift acts, it starts from the position it finds: no step.
                let shift: f64 = (0..n).map(|j| self.shift[i][j] * qd[j]).sum();
                self.q_r[i] = (q[i] - shift).clamp(self.lo[i], self.hi[i]);
                self.v_r[i] = qd[i];
            }
        }
        for i in 0..n {
            if !self.actuated[i] {
                out[i] = 0.0;
                continue;
            }
            // The ramp over this period: full deceleration, or what is left of the speed.
            let v = self.v_r[i];
            let last = v.abs() <= self.brake[i] * dt;
            let a_r = if last {
                -v / dt
            } else {
                -v.signum() * self.brake[i]
            };
            let mut target = self.q_r[i];
            if self.shifted {
                target += (0..n).map(|j| self.shift[i][j] * qd[j]).sum::<f64>();
            }
            let a = a_r - self.kp * (q[i] - target) - self.kd * (qd[i] - v);
            let lim = self.accel_limit[i];
            out[i] = a.clamp(-lim, lim);
            if a.abs() > lim {
                // The actuator cannot do more: the held position gives way to where the clamped
                // command would be the law's, so no error winds up to be paid back later.
                self.q_r[i] = q[i] - (target - self.q_r[i])
                    + (out[i] - a_r + self.kd * (qd[i] - v)) / self.kp;
            }
            // Advance the reference to the end of the period; it never leaves the range.
            let q_next = self.q_r[i] + v * dt + 0.5 * a_r * dt * dt;
            let v_next = v + a_r * dt;
            if q_next < self.lo[i] || q_next > self.hi[i] {
                self.q_r[i] = q_next.clamp(self.lo[i], self.hi[i]);
                self.v_r[i] = 0.0;
            } else {
                self.q_r[i] = q_next;
                self.v_r[i] = if last { 0.0 } else { v_next };
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::linalg::vec_from;

    const DT: f64 = 1e-3;

    fn unbounded() -> (JointVec, JointVec) {
        ([f64::NEG_INFINITY; MAX_DOF], [f64::INFINITY; MAX_DOF])
    }

    /// Unit masses under the law, with an acceleration disturbance `d(t)`, for `steps`
    /// periods (zero-order hold, exact integration); returns the path of (q, v).
    fn simulate(
        s: &mut SafeStop,
        q0: &[f64],
        v0: &[f64],
        steps: usize,
        d: impl Fn(usize, f64) -> f64,
    ) -> Vec<(JointVec, JointVec)> {
        let n = q0.len();
        let (mut q, mut v) = (vec_from(q0), vec_from(v0));
        let mut path = Vec::new();
        for k in 0..steps {
            let mut a = ZERO_VEC;
            s.acceleration(&q, &v, DT, &mut a);
            for i in 0..n {
                let acc = a[i] + d(i, k as f64 * DT);
                q[i] += v[i] * DT + 0.5 * acc * DT * DT;
                v[i] += acc * DT;
            }
            path.push((q, v));
        }
        path
    }

    #[test]
    fn it_brakes_at_the_set_deceleration_and_stops_within_the_derived_time() {
        let (lo, hi) = unbounded();
        let mut s = SafeStop::new(
            2,
            &[true, true],
            &[50.0, 100.0],
            &[100.0, 200.0],
            1e4,
            200.0,
            &lo,
            &hi,
        );
        let path = simulate(&mut s, &[0.0, 1.0], &[2.0, -3.0], 400, |_, _| 0.0);
        // Never harder than the limit, and the ramp's distance v²/(2 a_b) is where it stops.
        assert!((path[399].0[0] - 0.04).abs() < 1e-3, "{:?}", path[399].0);
        assert!(
            (path[399].0[1] - (1.0 - 0.045)).abs() < 1e-3,
            "{:?}",
            path[399].0
        );
        for i in 0..2 {
            let t_stop = s.stop_time_s(i, [2.0, 3.0][i]);
            let k = (t_stop / DT).ceil() as usize;
            assert!(
                path[k..].iter().all(|(_, v)| v[i].abs() < 1e-3),
                "joint {i} after {t_stop} s"
            );
        }
        assert_eq!(s.settle_s(), 0.08);
    }

    #[test]
    fn it_holds_against_a_disturbance_that_damping_alone_would_drift_under() {
        let (lo, hi) = unbounded();
        let mut s = SafeStop::new(1, &[true], &[50.0], &[300.0], 1e4, 200.0, &lo, &hi);
        // 68 rad/s² steady plus a jittering part, as the seed-000 disturbance on joint 3:
        // damping of 200 /s alone would let it drift at 0.34 rad/s.
        let path = simulate(&mut s, &[0.5], &[0.0], 2000, |_, t| {
            68.0 + 20.0 * (97.0 * t).sin()
        });
        let q_hold = path[199].0[0];
        for (q, _) in &path[200..] {
            assert!((q[0] - q_hold).abs() < 0.01, "{} vs {q_hold}", q[0]);
        }
        assert!(
            (q_hold - 0.5).abs() < 0.01,
            "the offset is d / k_p: {q_hold}"
        );
    }

    #[test]
    fn the_reference_stays_inside_the_joint_range_and_unactuated_coordinates_get_nothing() {
        let lo = vec_from(&[-1.0, -1.0]);
        let hi = vec_from(&[1.0, 1.0]);
        let mut s = SafeStop::new(
            2,
            &[true, false],
            &[20.0, 20.0],
            &[400.0, 400.0],
            1e4,
            200.0,
            &lo,
            &hi,
        );
        // Heading for the upper limit at 3 rad/s from 0.9: the ramp would stop 0.225 rad on.
        let mut a = ZERO_VEC;
        s.acceleration(&vec_from(&[0.9, 0.0]), &vec_from(&[3.0, 5.0]), DT, &mut a);
        assert_eq!(a[1], 0.0);
        let path = simulate(&mut s, &[0.9], &[3.0], 1000, |_, _| 0.0);
        let top = path.iter().map(|(q, _)| q[0]).fold(f64::MIN, f64::max);
        assert!(top < 1.0, "crossed the limit: {top}");
        assert!(
            (path[999].0[0] - (1.0 - LIMIT_MARGIN)).abs() < 1e-3,
            "{:?}",
            path[999].0
        );
        assert!((s.held_position(0) - (1.0 - LIMIT_MARGIN)).abs() < 1e-12);
    }

    #[test]
    fn a_link_on_a_spring_from_a_held_motor_is_damped_through_the_motor() {
        // Motor (unit mass, held) and link (mass 2) on a spring k = 100: the link alone rings at
        // 7 rad/s for good; with the shift S = c / K_ml, c = 2 · 0.7 · √(k · m), it is damped.
        let (lo, hi) = unbounded();
        let (k, m_link): (f64, f64) = (100.0, 2.0);
        let ring = |damped: bool| {
            let mut s = SafeStop::new(
                2,
                &[true, false],
                &[50.0, 0.0],
                &[400.0, 0.0],
                1e4,
                200.0,
                &lo,
                &hi,
            );
            if damped {
                s.damp_through(0, 1, 2.0 * 0.7 * (k * m_link).sqrt() / -k);
            }
            let (mut q, mut v) = (vec_from(&[0.0, 0.0]), vec_from(&[0.0, 1.0]));
            let mut peak_late: f64 = 0.0;
            for step in 0..3000 {
                let mut a = ZERO_VEC;
                s.acceleration(&q, &v, DT, &mut a);
                // The motor's own dynamics: its commanded acceleration, less the spring's pull.
                let spring = k * (q[0] - q[1]);
                let acc = [a[0] - spring, spring / m_link];
                for i in 0..2 {
                    q[i] += v[i] * DT + 0.5 * acc[i] * DT * DT;
                    v[i] += acc[i] * DT;
                }
                if step > 2000 {
                    peak_late = peak_late.max(v[1].abs());
                }
            }
            (peak_late, q[0])
        };
        let (undamped, _) = ring(false);
        let (damped, motor) = ring(true);
        assert!(undamped > 0.5, "the undamped link still rings: {undamped}");
        assert!(
            damped < 1e-3,
            "the damped link is at rest after 2 s: {damped}"
        );
        // The motor gave the link its damping by moving: its hold starts S·q̇_link away from
        // where it stood (no step) and it rests there once the link does.
        let s_v0 = 2.0 * 0.7 * (k * m_link).sqrt() / k;
        assert!(
            (motor.abs() - s_v0).abs() < 0.02,
            "the motor is held: {motor} vs {s_v0}"
        );
    }

    #[test]
    fn a_release_starts_the_next_stop_from_the_state_it_finds() {
        let (lo, hi) = unbounded();
        let mut s = SafeStop::new(1, &[true], &[50.0], &[100.0], 1e4, 200.0, &lo, &hi);
        let mut a = ZERO_VEC;
        s.acceleration(&vec_from(&[0.0]), &vec_from(&[0.0]), DT, &mut a);
        assert!(s.engaged());
        s.release();
        assert!(!s.engaged());
        s.acceleration(&vec_from(&[2.0]), &vec_from(&[0.0]), DT, &mut a);
        assert_eq!(s.held_position(0), 2.0, "held where the new stop began");
        assert_eq!(a[0], 0.0);
    }
}
