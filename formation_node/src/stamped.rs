//! Stamp-ordered queues, the one way this crate keeps things by stamp: [`insert_by_stamp`]
//! (the base driver's commands and odometry, a leader's planner samples) and the `cmd_vel`
//! schedule of predictive and pipelined timing ([`TwistSchedule`]).

use std::collections::VecDeque;

use formation_core::platform::BaseCommand;

/// Stamps closer than this are the same tick (s; a tick is at least 1 µs: rates up to 1 MHz).
pub const SAME_STAMP_S: f64 = 1e-6;

/// Insert `item` into `q` (ordered by `stamp`, oldest first) after every element not newer;
/// an element with the same stamp (within [`SAME_STAMP_S`]) is replaced. Returns whether the
/// item was new (not a replacement).
pub fn insert_by_stamp<T>(q: &mut VecDeque<T>, item: T, stamp: impl Fn(&T) -> f64) -> bool {
    let s = stamp(&item);
    let at = q.iter().rposition(|o| stamp(o) <= s + SAME_STAMP_S).map_or(0, |i| i + 1);
    if at > 0 && (stamp(&q[at - 1]) - s).abs() < SAME_STAMP_S {
        q[at - 1] = item;
        false
    } else {
        q.insert(at, item);
        true
    }
}

/// Commands waiting for their tick (predictive timing): `cmd_vel` carries the command for
/// t_{k+1} only once the node's clock reaches t_{k+1}.
#[derive(Debug, Clone)]
pub struct TwistSchedule<T = BaseCommand> {
    /// (stamp, command), ordered by stamp.
    queue: VecDeque<(f64, T)>,
}

impl<T> Default for TwistSchedule<T> {
    fn default() -> Self {
        TwistSchedule { queue: VecDeque::new() }
    }
}

impl<T: Copy> TwistSchedule<T> {
    /// At most this many commands wait (older ones are dropped).
    pub const MAX: usize = 16;

    /// Schedule `velocity` for `stamp` (replaces a command for the same stamp).
    pub fn push(&mut self, stamp: f64, velocity: T) {
        insert_by_stamp(&mut self.queue, (stamp, velocity), |(s, _)| *s);
        while self.queue.len() > Self::MAX {
            self.queue.pop_front();
        }
    }

    /// The stamp of the next command to publish.
    pub fn next_due(&self) -> Option<f64> {
        self.queue.front().map(|(s, _)| *s)
    }

    /// The newest command due at `now` (dropping the older due ones), if any.
    pub fn pop_due(&mut self, now: f64) -> Option<T> {
        let mut due = None;
        while let Some(&(s, v)) = self.queue.front() {
            if s > now + 1e-9 {
                break;
            }
            self.queue.pop_front();
            due = Some(v);
        }
        due
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn insert_by_stamp_orders_and_replaces_the_same_tick() {
        let mut q: VecDeque<(f64, u32)> = VecDeque::new();
        for (s, v) in [(0.02, 2), (0.01, 1), (0.03, 3), (0.02 + 1e-12, 20), (0.0, 0)] {
            insert_by_stamp(&mut q, (s, v), |x| x.0);
        }
        let got: Vec<u32> = q.iter().map(|x| x.1).collect();
        assert_eq!(got, vec![0, 1, 20, 3], "0.02 replaced by the same tick's newer value");
        assert!(!insert_by_stamp(&mut q, (0.03 - 1e-12, 30), |x| x.0), "a replacement");
        assert_eq!(q.back(), Some(&(0.03 - 1e-12, 30)));
    }

    #[test]
    fn schedule_releases_commands_at_their_stamp() {
        let mut s: TwistSchedule<Vector3<f64>> = TwistSchedule::default();
        s.push(0.02, Vector3::new(2.0, 0.0, 0.0));
        s.push(0.01, Vector3::new(1.0, 0.0, 0.0));
        assert_eq!(s.next_due(), Some(0.01));
        assert_eq!(s.pop_due(0.005), None);
        assert_eq!(s.pop_due(0.01), Some(Vector3::new(1.0, 0.0, 0.0)));
        s.push(0.02, Vector3::new(3.0, 0.0, 0.0)); // replaces
        assert_eq!(s.pop_due(0.5), Some(Vector3::new(3.0, 0.0, 0.0)));
        assert_eq!(s.next_due(), None);
    }
}
