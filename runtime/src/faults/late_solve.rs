//! The lockstep emulation of a compute-delay fault of the slow loop. In simulated time a solve
//! takes no time, so a delayed one is held back until the simulated time it would have come
//! out: the cycles in between publish no new plan (each a missed release), and the plan comes
//! out in the cycle its delay ends, stamped with that cycle (the lockstep step it answers) but
//! keeping the sample time of the state it was planned from, so the fast loop follows the part
//! of it that is still ahead. The realtime clock needs none of this: the loop really is late.

/// What the slow loop may publish this cycle.
#[derive(Debug)]
pub enum SolveSlot<P> {
    /// A delayed solve is still running: nothing new this cycle.
    Busy,
    /// Free; `Some` is a late plan that comes out now.
    Free(Option<P>),
}

/// One solve in flight at most, preallocated.
#[derive(Debug)]
pub struct LateSolve<P> {
    in_flight: Option<(P, u64)>,
    /// Cycles that published no plan because the solve was still running.
    pub busy_cycles: u64,
    /// Late plans not published because a fresh one came out in the same cycle.
    pub superseded_plans: u64,
}

impl<P> Default for LateSolve<P> {
    fn default() -> Self {
        LateSolve {
            in_flight: None,
            busy_cycles: 0,
            superseded_plans: 0,
        }
    }
}

impl<P> LateSolve<P> {
    /// The slot of the cycle at simulated time `now_ns`.
    pub fn poll(&mut self, now_ns: u64) -> SolveSlot<P> {
        match self.in_flight.take() {
            Some((p, out_at)) if out_at > now_ns => {
                self.in_flight = Some((p, out_at));
                self.busy_cycles += 1;
                SolveSlot::Busy
            }
            Some((p, _)) => SolveSlot::Free(Some(p)),
            None => SolveSlot::Free(None),
        }
    }

    /// A solve started now comes out at simulated time `out_at_ns`.
    pub fn start(&mut self, plan: P, out_at_ns: u64) {
        self.in_flight = Some((plan, out_at_ns));
    }

    /// A late plan was dropped for a fresh one of the same cycle.
    pub fn supersede(&mut self) {
        self.superseded_plans += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_late_solve_blocks_the_cycles_of_its_delay_and_comes_out_once() {
        let mut s = LateSolve::default();
        assert!(matches!(s.poll(0), SolveSlot::Free(None)));
        s.start("plan", 30);
        assert!(matches!(s.poll(10), SolveSlot::Busy));
        assert!(matches!(s.poll(20), SolveSlot::Busy));
        assert!(matches!(s.poll(30), SolveSlot::Free(Some("plan"))));
        assert!(matches!(s.poll(40), SolveSlot::Free(None)));
        assert_eq!(s.busy_cycles, 2);
    }
}
