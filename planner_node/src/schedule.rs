//! When the planner publishes its maneuver samples in sim time (pure; the node calls
//! [`PublishSchedule::on_tick`] on every accepted `/clock` tick and publishes what it returns).
//!
//! On a tick t_k (ns) the samples for t_(k+1) ..= t_(k+lookahead_ticks) not yet published go out
//! — all of them at the first tick, then one a tick — so that with a lookahead of two or more
//! every tick up to the horizon still has its own sample when a leader computes ahead
//! (formation_node::timing). With `lookahead_ticks` 0 the sample for t_k itself goes out. Ticks
//! between publish instants (a /clock faster than `publish_rate`) publish nothing; a /clock that
//! goes back (the world restarted) restarts the schedule.

/// The publish schedule of one run (module docs).
#[derive(Debug, Clone)]
pub struct PublishSchedule {
    /// 1 / publish_rate in ns, exact: tick n is at round(n · period) ns, as the world stamps it
    /// (a period rounded to whole ns would drift from the world's ticks by a fraction of a ns a
    /// tick, and a leader predicting several ticks ahead would miss its samples)
    period: f64,
    lookahead_ticks: i64,
    last_tick: Option<i64>,
    /// the next tick (ns) at which samples go out
    next_ns: i64,
    /// the furthest tick whose sample was published
    ahead_until: Option<i64>,
    /// the team's control ticks (issue 21, the rate step; ticks of `period`), by origin
    grids: formation_core::rate::TickGrids,
}

/// What one tick asks for.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct TickPlan {
    /// The clock went back from this tick (ns): the schedule restarted.
    pub went_back_from: Option<i64>,
    /// Stamps (ns) of the samples to publish now, in order.
    pub publish: Vec<i64>,
}

impl PublishSchedule {
    /// `period_ns` (≥ 1): 1 / publish_rate; `lookahead_ticks` ≥ 0.
    pub fn new(period_ns: i64, lookahead_ticks: i64) -> Self {
        Self::with_period(period_ns.max(1) as f64, lookahead_ticks)
    }

    /// At `rate` Hz (the period exact, not rounded to ns).
    pub fn at_rate(rate: f64, lookahead_ticks: i64) -> Self {
        Self::with_period((1e9 / rate).max(1.0), lookahead_ticks)
    }

    fn with_period(period: f64, lookahead_ticks: i64) -> Self {
        PublishSchedule {
            period,
            lookahead_ticks: lookahead_ticks.max(0),
            last_tick: None,
            next_ns: i64::MIN,
            ahead_until: None,
            grids: Default::default(),
        }
    }

    /// From tick `grid.origin` on the team's control ticks are `grid`'s (the supervisor's rate
    /// step): the horizon is the `lookahead_ticks`-th control tick after a tick, so that a
    /// leader predicting over a longer period still has its samples.
    pub fn set_grid(&mut self, grid: formation_core::rate::TickGrid) {
        self.grids.set(grid);
    }

    /// The time (ns) of tick `n`.
    fn stamp(&self, n: i64) -> i64 {
        (n as f64 * self.period).round() as i64
    }

    /// The tick at or before `ns` (a clock within 1 µs of a tick is at it).
    fn tick_of(&self, ns: i64) -> i64 {
        ((ns as f64 + 1e3) / self.period).floor() as i64
    }

    /// The `lookahead_ticks`-th control tick after tick `k`.
    fn horizon(&self, k: i64) -> i64 {
        let plain = k.saturating_add(self.lookahead_ticks);
        if k < 0 || self.grids.is_nominal() {
            return plain;
        }
        let mut n = k as u64;
        for _ in 0..self.lookahead_ticks {
            n = self.grids.next(n);
        }
        plain.max(n as i64)
    }

    /// The newest tick seen (ns).
    pub fn last_tick(&self) -> Option<i64> {
        self.last_tick
    }

    /// A `/clock` tick at `ns`.
    pub fn on_tick(&mut self, ns: i64) -> TickPlan {
        let mut plan = TickPlan::default();
        if let Some(last) = self.last_tick.filter(|&last| ns < last) {
            plan.went_back_from = Some(last);
            self.next_ns = i64::MIN;
            self.ahead_until = None;
        }
        self.last_tick = Some(ns);
        if ns < self.next_ns {
            return plan;
        }
        let k = self.tick_of(ns);
        let horizon = self.horizon(k);
        let first = match self.ahead_until {
            Some(a) if a > k => a.saturating_add(1),
            _ if self.lookahead_ticks == 0 => k,
            _ => k.saturating_add(1),
        };
        plan.publish = (first..=horizon).map(|n| self.stamp(n)).collect();
        self.ahead_until = Some(horizon);
        self.next_ns = self.stamp(k.saturating_add(1)).saturating_sub(1_000);
        plan
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS10: i64 = 10_000_000;

    fn ticks(s: &mut PublishSchedule, from: i64, to: i64, step: i64) -> Vec<Vec<i64>> {
        (from..=to).step_by(step as usize).map(|ns| s.on_tick(ns).publish).collect()
    }

    #[test]
    fn lookahead_one_publishes_the_next_tick_on_every_tick() {
        let mut s = PublishSchedule::new(MS10, 1);
        let got = ticks(&mut s, 0, 3 * MS10, MS10);
        assert_eq!(got, vec![vec![MS10], vec![2 * MS10], vec![3 * MS10], vec![4 * MS10]]);
    }

    #[test]
    fn lookahead_two_fills_the_horizon_at_the_first_tick_then_one_a_tick() {
        let mut s = PublishSchedule::new(MS10, 2);
        let got = ticks(&mut s, 0, 2 * MS10, MS10);
        assert_eq!(got, vec![vec![MS10, 2 * MS10], vec![3 * MS10], vec![4 * MS10]]);
        // every stamp up to the horizon published exactly once
        let all: Vec<i64> = got.concat();
        assert_eq!(all, (1..=4).map(|k| k * MS10).collect::<Vec<_>>());
    }

    /// A rate step to every second tick from tick 4 (issue 21): the clock comes at 0..=4, 6, 8;
    /// with a lookahead of 2 the horizon at tick 3 is tick 6 (4, then 6 on the new grid) and at 4
    /// it is 8: every sample up to it, once each.
    #[test]
    fn across_a_rate_step_the_horizon_is_the_lookahead_th_control_tick() {
        let mut s = PublishSchedule::new(MS10, 2);
        s.set_grid(formation_core::rate::TickGrid::new(4, 2));
        let got: Vec<Vec<i64>> = [0, 1, 2, 3, 4, 6, 8].iter().map(|&k| s.on_tick(k * MS10).publish).collect();
        let k = |v: &[i64]| v.iter().map(|ns| ns / MS10).collect::<Vec<_>>();
        assert_eq!(
            got.iter().map(|v| k(v)).collect::<Vec<_>>(),
            vec![vec![1, 2], vec![3], vec![4], vec![5, 6], vec![7, 8], vec![9, 10], vec![11, 12]]
        );
    }

    #[test]
    fn lookahead_zero_publishes_the_tick_itself() {
        let mut s = PublishSchedule::new(MS10, 0);
        assert_eq!(ticks(&mut s, 0, MS10, MS10), vec![vec![0], vec![MS10]]);
    }

    #[test]
    fn a_clock_faster_than_the_publish_rate_publishes_once_a_period() {
        // /clock every 5 ms, samples every 10 ms
        let mut s = PublishSchedule::new(MS10, 1);
        let got = ticks(&mut s, 0, 2 * MS10, MS10 / 2);
        assert_eq!(got, vec![vec![MS10], vec![], vec![2 * MS10], vec![], vec![3 * MS10]]);
    }

    #[test]
    fn the_same_tick_twice_publishes_nothing_new() {
        let mut s = PublishSchedule::new(MS10, 2);
        s.on_tick(0);
        assert_eq!(s.on_tick(0), TickPlan::default());
        assert_eq!(s.last_tick(), Some(0));
    }

    #[test]
    fn a_clock_that_goes_back_restarts_the_schedule() {
        let mut s = PublishSchedule::new(MS10, 2);
        ticks(&mut s, 0, 5 * MS10, MS10);
        let plan = s.on_tick(0);
        assert_eq!(plan.went_back_from, Some(5 * MS10));
        assert_eq!(plan.publish, vec![MS10, 2 * MS10], "the new session's horizon, all of it");
        assert_eq!(s.on_tick(MS10).publish, vec![3 * MS10]);
    }

    #[test]
    fn a_gap_in_the_ticks_publishes_from_the_new_tick_on() {
        let mut s = PublishSchedule::new(MS10, 2);
        ticks(&mut s, 0, MS10, MS10); // published up to 3
                                      // a jump forward past the horizon: the samples ahead of the new tick, none in the past
        assert_eq!(s.on_tick(10 * MS10).publish, vec![11 * MS10, 12 * MS10]);
    }

    /// At 150 Hz the period is 6 666 666.67 ns: tick n's sample is stamped round(n · period), as
    /// the world stamps the tick, however far ahead (issue 21: a leader at a lower rate predicts
    /// four ticks ahead; a rounded period drifted 1.3 ns there, past the leaders' tolerance).
    #[test]
    fn stamps_are_the_worlds_tick_times_at_a_rate_with_no_whole_ns_period() {
        let mut s = PublishSchedule::at_rate(150.0, 4);
        s.set_grid(formation_core::rate::TickGrid::new(0, 2));
        let clock = |n: i64| (n as f64 * 1e9 / 150.0).round() as i64;
        let mut all = vec![];
        for n in (0..3000).step_by(2) {
            all.extend(s.on_tick(clock(n)).publish);
        }
        let want: Vec<i64> = (1..=2998 + 8).map(clock).collect();
        assert_eq!(all, want, "every tick's sample once, at the world's stamp of that tick");
    }
}
