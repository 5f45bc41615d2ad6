//! The controllers' watchdog (pure, no clock of its own): inputs older than `timeout` → the
//! controller commands zero, says so once, counts it, and resumes by itself on fresh data.
//!
//! A controller calls [`Watchdog::fresh`] whenever it computed a command from fresh inputs and
//! [`Watchdog::check`] when time passes (at [`Watchdog::deadline`], or periodically); times are
//! seconds on any monotonic clock (the nodes use their ROS clock: sim time with `use_sim_time`,
//! so that a slow lockstep tick, during which simulated time stands still, is not taken for dead
//! inputs; the wall clock otherwise).

/// What changed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Transition {
    /// No fresh input for `age` s (> timeout): command zero from now on.
    Tripped { age: f64 },
    /// Fresh input again after `down` s of safe stop.
    Resumed { down: f64 },
}

#[derive(Debug, Clone)]
pub struct Watchdog {
    timeout: f64,
    last_fresh: Option<f64>,
    tripped_at: Option<f64>,
    /// How many times it tripped.
    pub trips: u64,
    /// Total time spent in safe stop (s), over completed stops.
    pub stopped_s: f64,
}

impl Watchdog {
    /// `timeout` s (positive). Not armed before the first fresh input (a node waiting for the
    /// world to start is not a fault: it commands nothing yet).
    pub fn new(timeout: f64) -> Self {
        Watchdog { timeout, last_fresh: None, tripped_at: None, trips: 0, stopped_s: 0.0 }
    }

    pub fn timeout(&self) -> f64 {
        self.timeout
    }

    /// A new timeout (a rate step scales it with the control period, issue 21).
    pub fn set_timeout(&mut self, timeout: f64) {
        self.timeout = timeout;
    }

    pub fn is_tripped(&self) -> bool {
        self.tripped_at.is_some()
    }

    /// A command from fresh inputs at `now`.
    pub fn fresh(&mut self, now: f64) -> Option<Transition> {
        self.last_fresh = Some(now);
        let at = self.tripped_at.take()?;
        let down = (now - at).max(0.0);
        self.stopped_s += down;
        Some(Transition::Resumed { down })
    }

    /// When [`Watchdog::check`] would trip next (None: not armed, or already tripped): a
    /// controller sleeps until just after it instead of polling.
    pub fn deadline(&self) -> Option<f64> {
        match self.tripped_at {
            Some(_) => None,
            None => self.last_fresh.map(|t| t + self.timeout),
        }
    }

    /// Time has passed: trip if the newest fresh input is older than the timeout.
    pub fn check(&mut self, now: f64) -> Option<Transition> {
        let last = self.last_fresh?;
        let age = now - last;
        if self.tripped_at.is_none() && age > self.timeout {
            self.tripped_at = Some(now);
            self.trips += 1;
            return Some(Transition::Tripped { age });
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trips_after_the_timeout_and_resumes_on_fresh_data() {
        let mut w = Watchdog::new(0.25);
        assert_eq!(w.check(100.0), None, "not armed before the first input");
        assert_eq!(w.deadline(), None);
        assert_eq!(w.fresh(1.0), None);
        assert_eq!(w.deadline(), Some(1.25));
        assert_eq!(w.check(1.125), None);
        assert_eq!(w.check(1.25), None, "exactly the timeout is still fresh");
        assert_eq!(w.check(1.5), Some(Transition::Tripped { age: 0.5 }));
        assert!(w.is_tripped());
        assert_eq!(w.deadline(), None, "tripped: nothing to wait for");
        assert_eq!(w.check(2.0), None, "said once");
        assert_eq!(w.fresh(3.5), Some(Transition::Resumed { down: 2.0 }));
        assert!(!w.is_tripped());
        assert_eq!(w.trips, 1);
        assert_eq!(w.stopped_s, 2.0);
        assert!(matches!(w.check(3.875), Some(Transition::Tripped { .. })));
        assert_eq!(w.trips, 2);
    }
}
