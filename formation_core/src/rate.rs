//! The rate step-down's rule (issue 21; docs/DESIGN.md, "The rate step-down"): when a team
//! misses its deadlines persistently, its control rate steps down to the nominal rate divided by
//! 2, 4, …; when the misses stop for a while, it steps back up one divisor at a time.
//!
//! Pure: evidence in — at time t, an agent's own count of late commands since it started
//! (`AgentStatus.late_commands`: on a real team there is no world to count missed deadlines) —
//! advice out. [`RateGovernor`] assumes the team runs at the rate it last adopted
//! ([`RateGovernor::adopt`]); until the step itself is built, the supervisor only says what it
//! would do and adopts nothing.

use std::collections::{BTreeMap, VecDeque};

use serde::{Deserialize, Serialize};

use crate::config::AgentId;

/// When to step down and back up.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RateRule {
    /// Step down when more than this fraction of the team's agent-ticks were late over
    /// `window_s` (0.02: 2 %).
    #[serde(default = "RateRule::default_down_fraction")]
    pub down_fraction: f64,
    /// The window of evidence (s of the supervisor's clock).
    #[serde(default = "RateRule::default_window_s")]
    pub window_s: f64,
    /// Step back up when fewer than this fraction were late, over every window for `hold_s`.
    #[serde(default = "RateRule::default_up_fraction")]
    pub up_fraction: f64,
    /// How long the misses must stay below `up_fraction` before a step up (s).
    #[serde(default = "RateRule::default_hold_s")]
    pub hold_s: f64,
    /// Never below this rate (Hz).
    #[serde(default = "RateRule::default_min_rate")]
    pub min_rate: f64,
}

impl RateRule {
    fn default_down_fraction() -> f64 {
        0.02
    }
    fn default_window_s() -> f64 {
        1.0
    }
    fn default_up_fraction() -> f64 {
        0.002
    }
    fn default_hold_s() -> f64 {
        10.0
    }
    fn default_min_rate() -> f64 {
        10.0
    }

    /// Every field in range, or the first that is not, named.
    pub fn validate(&self) -> Result<(), RateRuleError> {
        let fraction = |name, v: f64| {
            if v.is_finite() && v > 0.0 && v < 1.0 {
                Ok(())
            } else {
                Err(RateRuleError::Field { name, value: v, why: "must be a fraction in (0, 1)" })
            }
        };
        let positive = |name, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(RateRuleError::Field { name, value: v, why: "must be a positive number" })
            }
        };
        fraction("down_fraction", self.down_fraction)?;
        fraction("up_fraction", self.up_fraction)?;
        positive("window_s", self.window_s)?;
        positive("hold_s", self.hold_s)?;
        positive("min_rate", self.min_rate)?;
        if self.up_fraction >= self.down_fraction {
            return Err(RateRuleError::Field {
                name: "up_fraction",
                value: self.up_fraction,
                why: "must be below down_fraction (else the rate would step up into the misses it stepped down from)",
            });
        }
        Ok(())
    }
}

impl Default for RateRule {
    fn default() -> Self {
        RateRule {
            down_fraction: Self::default_down_fraction(),
            window_s: Self::default_window_s(),
            up_fraction: Self::default_up_fraction(),
            hold_s: Self::default_hold_s(),
            min_rate: Self::default_min_rate(),
        }
    }
}

/// A rule or nominal rate the governor cannot run with.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RateRuleError {
    #[error("rate rule: {name} = {value}: {why}")]
    Field { name: &'static str, value: f64, why: &'static str },
    #[error("rate rule: the nominal rate {rate} Hz must be a finite positive number at least min_rate {min_rate} Hz")]
    Nominal { rate: f64, min_rate: f64 },
}

/// What the rule says: run at `nominal / to_divisor` from now on.
#[derive(Debug, Clone, PartialEq)]
pub struct RateAdvice {
    pub from_divisor: u32,
    pub to_divisor: u32,
    pub from_rate: f64,
    pub to_rate: f64,
    /// the fraction of agent-ticks late over the last window
    pub late_fraction: f64,
    /// why, in one line
    pub why: String,
}

/// The rule's state (module docs).
#[derive(Debug, Clone)]
pub struct RateGovernor {
    rule: RateRule,
    nominal: f64,
    divisor: u32,
    /// each agent's newest count
    counts: BTreeMap<AgentId, u64>,
    /// the team's late commands since the governor started (restarts counted from 0 again)
    total: u64,
    /// (t, total) samples over the window
    window: VecDeque<(f64, u64)>,
    /// since when every full window was below `up_fraction`
    quiet_since: Option<f64>,
    /// divisor → how often the team stepped down from it: the hold before stepping back up to
    /// it doubles each time (a rate that failed is tried again later, not every `hold_s`)
    fails: BTreeMap<u32, u32>,
}

impl RateGovernor {
    pub fn new(rule: RateRule, nominal_rate: f64) -> Result<Self, RateRuleError> {
        rule.validate()?;
        if !(nominal_rate.is_finite() && nominal_rate >= rule.min_rate) {
            return Err(RateRuleError::Nominal { rate: nominal_rate, min_rate: rule.min_rate });
        }
        Ok(RateGovernor {
            rule,
            nominal: nominal_rate,
            divisor: 1,
            counts: BTreeMap::new(),
            total: 0,
            window: VecDeque::new(),
            quiet_since: None,
            fails: BTreeMap::new(),
        })
    }

    /// The rate the team runs at (the nominal one divided by the adopted divisor).
    pub fn rate(&self) -> f64 {
        self.nominal / self.divisor as f64
    }

    pub fn divisor(&self) -> u32 {
        self.divisor
    }

    /// An agent reported `late_commands` (its own count since it started) at time `t`; `team`
    /// is the number of agents that run the law now. Advice when the window's evidence calls
    /// for a step (once per window: the evidence starts again after advice).
    pub fn on_report(&mut self, t: f64, agent: AgentId, late_commands: u64, team: usize) -> Option<RateAdvice> {
        // an agent's first report is its baseline; a restarted node counts from 0 again, so all
        // of a count below the last one is new
        self.total += match self.counts.insert(agent, late_commands) {
            None => 0,
            Some(before) if late_commands >= before => late_commands - before,
            Some(_) => late_commands,
        };
        self.window.push_back((t, self.total));
        while self.window.len() > 2 && self.window[1].0 <= t - self.rule.window_s {
            self.window.pop_front();
        }
        let &(t0, total0) = self.window.front()?;
        let span = t - t0;
        if span < self.rule.window_s || team == 0 {
            return None;
        }
        let fraction = (self.total - total0) as f64 / (team as f64 * self.rate() * span);
        if fraction > self.rule.down_fraction {
            self.quiet_since = None;
            let advice = self.advise(self.divisor * 2, fraction, t);
            if advice.is_some() {
                *self.fails.entry(self.divisor).or_default() += 1;
            }
            return advice;
        }
        if fraction >= self.rule.up_fraction {
            self.quiet_since = None;
            return None;
        }
        let since = *self.quiet_since.get_or_insert(t0);
        if self.divisor > 1 && t - since >= self.hold_before(self.divisor / 2) {
            return self.advise(self.divisor / 2, fraction, t);
        }
        None
    }

    /// How long the team must stay quiet before stepping up to `divisor`: `hold_s`, doubled for
    /// each time it stepped down from that divisor (at most 64×).
    pub fn hold_before(&self, divisor: u32) -> f64 {
        let n = self.fails.get(&divisor).copied().unwrap_or(0).min(6);
        self.rule.hold_s * (1u32 << n) as f64
    }

    fn advise(&mut self, to: u32, fraction: f64, t: f64) -> Option<RateAdvice> {
        let to_rate = self.nominal / to as f64;
        if to_rate < self.rule.min_rate - 1e-9 {
            return None;
        }
        let pct = 100.0 * fraction;
        let why = if to > self.divisor {
            format!(
                "{pct:.1} % of the agent-ticks were late over the last {:.1} s (more than {:.1} %): step down to {to_rate} Hz",
                self.rule.window_s,
                100.0 * self.rule.down_fraction
            )
        } else {
            format!(
                "fewer than {:.1} % of the agent-ticks late for {:.1} s (now {pct:.2} %): step back up to {to_rate} Hz",
                100.0 * self.rule.up_fraction,
                self.hold_before(to)
            )
        };
        let advice = RateAdvice {
            from_divisor: self.divisor,
            to_divisor: to,
            from_rate: self.rate(),
            to_rate,
            late_fraction: fraction,
            why,
        };
        // fresh evidence after advice
        self.window.clear();
        self.window.push_back((t, self.total));
        self.quiet_since = None;
        Some(advice)
    }

    /// The team switched to `nominal / divisor` (the step was made): evidence from now on is
    /// judged at that rate.
    pub fn adopt(&mut self, divisor: u32, t: f64) {
        self.divisor = divisor.max(1);
        self.window.clear();
        self.window.push_back((t, self.total));
        self.quiet_since = None;
    }
}

/// The control ticks a team runs at (issue 21): the numbering stays nominal (tick k is at
/// t = k / nominal rate), and from `origin` on only every `stride`-th tick is a control tick
/// (the rate is nominal / stride). A rate step is a new grid from its apply tick, which is a tick
/// of the grid before it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TickGrid {
    pub origin: u64,
    pub stride: u64,
}

impl Default for TickGrid {
    fn default() -> Self {
        TickGrid { origin: 0, stride: 1 }
    }
}

impl TickGrid {
    /// From `origin` on, every `stride`-th tick (a stride of 0 is taken as 1).
    pub fn new(origin: u64, stride: u64) -> TickGrid {
        TickGrid { origin, stride: stride.max(1) }
    }

    /// Is tick `k` (at or after `origin`) a control tick of this grid?
    pub fn contains(&self, k: u64) -> bool {
        k >= self.origin && (k - self.origin).is_multiple_of(self.stride)
    }

    /// The first control tick at or after `k` (the origin for a `k` before it).
    pub fn at_or_after(&self, k: u64) -> u64 {
        if k <= self.origin {
            return self.origin;
        }
        self.origin + (k - self.origin).div_ceil(self.stride) * self.stride
    }

    /// The next control tick after control tick `k`.
    pub fn next(&self, k: u64) -> u64 {
        self.at_or_after(k.saturating_add(1))
    }

    /// A control tick's number in a grid of stride 1 with the same origin (what a step machine
    /// with unit-step arithmetic works in); `None` off the grid.
    pub fn to_local(&self, k: u64) -> Option<u64> {
        self.contains(k).then(|| self.origin + (k - self.origin) / self.stride)
    }

    /// [`Self::to_local`] back: the world's tick of local step `l` (`l` before the origin is
    /// left as it is).
    pub fn to_world(&self, l: u64) -> u64 {
        if l < self.origin {
            return l;
        }
        self.origin.saturating_add((l - self.origin).saturating_mul(self.stride))
    }
}

/// The grids of a run by origin: each applies from its origin until the next one's (a node that
/// predicts across an announced rate step needs both).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TickGrids(Vec<TickGrid>);

impl Default for TickGrids {
    fn default() -> Self {
        TickGrids(vec![TickGrid::default()])
    }
}

impl TickGrids {
    /// From `grid.origin` on, `grid` (grids from that origin on are replaced).
    pub fn set(&mut self, grid: TickGrid) {
        if self.0.last() == Some(&grid) {
            return;
        }
        self.0.retain(|g| g.origin < grid.origin);
        self.0.push(grid);
    }

    /// The grid of tick `k`.
    pub fn at(&self, k: u64) -> TickGrid {
        self.0.iter().rev().find(|g| g.origin <= k).copied().unwrap_or_default()
    }

    /// The control tick after tick `k`.
    pub fn next(&self, k: u64) -> u64 {
        self.at(k).next(k)
    }

    /// Every tick a control tick (no step announced).
    pub fn is_nominal(&self) -> bool {
        self.0 == [TickGrid::default()]
    }
}

/// The stride of `rate` under `nominal` (a whole divisor, within 1e-6), or `None`.
pub fn stride_of(nominal: f64, rate: f64) -> Option<u64> {
    if !(nominal.is_finite() && rate.is_finite() && nominal > 0.0 && rate > 0.0 && rate <= nominal * (1.0 + 1e-9)) {
        return None;
    }
    let m = (nominal / rate).round();
    ((nominal / rate - m).abs() < 1e-6 && m >= 1.0).then_some(m as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 9 agents each report every 0.1 s; `late_per_s` of each agent's commands a second are
    /// late. With `adopt`, every advice is followed at once. Returns the advice with its time.
    fn drive(
        g: &mut RateGovernor,
        (from, to): (f64, f64),
        late_per_s: f64,
        counts: &mut [f64; 9],
        adopt: bool,
    ) -> Vec<(f64, RateAdvice)> {
        let mut out = vec![];
        let mut t = from;
        while t < to - 1e-9 {
            t += 0.1;
            for (k, c) in counts.iter_mut().enumerate() {
                *c += late_per_s * 0.1;
                if let Some(a) = g.on_report(t, k as AgentId + 1, c.round() as u64, 9) {
                    if adopt {
                        g.adopt(a.to_divisor, t);
                    }
                    out.push((t, a));
                }
            }
        }
        out
    }

    /// 20 late commands a second per agent from t = 5 to 7 s, none before (1 a second) or after:
    /// the rate steps down within the first window (2 % of 1 s is reached after 0.1 s at 20 %),
    /// down again while the evidence at the lower rate says so, never below min_rate, and back
    /// up one divisor per quiet hold to the nominal 100 Hz: 20 s each, the hold of 10 s doubled
    /// because the team stepped down from each of those rates once.
    #[test]
    fn persistent_misses_step_down_and_a_quiet_team_steps_back_up_one_hold_at_a_time() {
        let mut g = RateGovernor::new(RateRule::default(), 100.0).unwrap();
        let mut counts = [0.0; 9];
        assert!(drive(&mut g, (0.0, 5.0), 1.0, &mut counts, true).is_empty(), "1 % late: below 2 %");
        let down = drive(&mut g, (5.0, 7.0), 20.0, &mut counts, true);
        let (t1, a1) = &down[0];
        assert!(*t1 > 5.0 && *t1 <= 5.5, "within the first window: {t1}");
        assert_eq!((a1.from_divisor, a1.to_divisor, a1.to_rate), (1, 2, 50.0));
        assert!(a1.late_fraction > 0.02 && a1.why.contains("step down to 50 Hz"), "{a1:?}");
        assert!(down.iter().all(|(_, a)| a.to_divisor == 2 * a.from_divisor && a.to_rate >= 10.0), "{down:?}");
        let up = drive(&mut g, (7.0, 120.0), 0.0, &mut counts, true);
        let downs_after: Vec<_> = up.iter().filter(|(_, a)| a.to_divisor > a.from_divisor).collect();
        assert!(downs_after.iter().all(|(t, _)| *t < 8.5), "only the lagging window of misses: {downs_after:?}");
        let ups: Vec<_> = up.iter().filter(|(_, a)| a.to_divisor < a.from_divisor).collect();
        assert!(!ups.is_empty() && ups.iter().all(|(_, a)| a.to_divisor * 2 == a.from_divisor), "{ups:?}");
        let mut last = up.iter().filter(|(_, a)| a.to_divisor > a.from_divisor).map(|(t, _)| *t).fold(*t1, f64::max);
        for (t, a) in &ups {
            assert_eq!(g.hold_before(a.to_divisor), 20.0, "{a:?}");
            assert!(*t - last >= 20.0 - 1e-9, "a step up {:.1} s after the previous advice: {a:?}", t - last);
            assert!(a.why.contains("step back up"), "{}", a.why);
            last = *t;
        }
        assert_eq!((g.divisor(), g.rate()), (1, 100.0), "back at the nominal rate");
    }

    /// Advice not followed (the supervisor only says it): the same advice again once per window.
    #[test]
    fn advice_not_adopted_is_repeated_once_per_window() {
        let mut g = RateGovernor::new(RateRule::default(), 100.0).unwrap();
        let mut counts = [0.0; 9];
        let said = drive(&mut g, (0.0, 10.0), 50.0, &mut counts, false);
        assert!((9..=10).contains(&said.len()), "{} times in 10 s", said.len());
        assert!(said
            .iter()
            .all(|(_, a)| (a.from_divisor, a.to_divisor) == (1, 2) && (a.late_fraction - 0.5).abs() < 0.05));
    }

    #[test]
    fn the_floor_is_min_rate_and_a_restarted_agents_count_is_new() {
        let rule = RateRule { min_rate: 50.0, ..RateRule::default() };
        let mut g = RateGovernor::new(rule, 100.0).unwrap();
        let mut counts = [0.0; 9];
        let down = drive(&mut g, (0.0, 5.0), 30.0, &mut counts, true);
        assert_eq!(down.len(), 1, "to 50 Hz, and 50 Hz is the floor: {down:?}");
        assert_eq!(g.rate(), 50.0);
        // agent 1's first report (500) is its baseline; it restarts: its count goes 0, 60, and
        // that is new lateness, not a negative
        let mut g = RateGovernor::new(RateRule::default(), 100.0).unwrap();
        g.on_report(0.0, 1, 500, 9);
        g.on_report(0.5, 1, 0, 9);
        assert!(g.on_report(1.0, 1, 60, 9).is_some_and(|a| a.to_divisor == 2), "60 new late of 900 agent-ticks: 6.7 %");
        let mut g = RateGovernor::new(RateRule::default(), 100.0).unwrap();
        g.on_report(0.0, 1, 0, 9);
        assert!(
            g.on_report(0.5, 2, 5000, 9).is_none() && g.on_report(1.0, 1, 0, 9).is_none(),
            "a first report is a baseline"
        );
    }

    #[test]
    fn a_rule_out_of_range_is_named() {
        let bad = |r: RateRule| RateGovernor::new(r, 100.0).unwrap_err().to_string();
        assert!(bad(RateRule { down_fraction: 1.5, ..RateRule::default() }).contains("down_fraction = 1.5"));
        assert!(bad(RateRule { up_fraction: 0.1, ..RateRule::default() })
            .contains("up_fraction = 0.1: must be below down_fraction"));
        assert!(bad(RateRule { window_s: f64::NAN, ..RateRule::default() }).contains("window_s = NaN"));
        assert!(RateGovernor::new(RateRule::default(), 5.0).unwrap_err().to_string().contains("nominal rate 5 Hz"));
    }

    #[test]
    fn a_tick_grid_keeps_the_nominal_numbering_and_maps_to_unit_steps() {
        let g = TickGrid::new(1000, 4);
        assert!(g.contains(1000) && g.contains(1004) && !g.contains(1002) && !g.contains(996));
        assert_eq!(
            (g.at_or_after(10), g.at_or_after(1001), g.at_or_after(1004), g.next(1004)),
            (1000, 1004, 1004, 1008)
        );
        assert_eq!((g.to_local(1008), g.to_local(1006), g.to_world(1002)), (Some(1002), None, 1008));
        for k in (1000..1100).step_by(4) {
            assert_eq!(g.to_world(g.to_local(k).unwrap()), k);
        }
        assert_eq!(TickGrid::default().next(7), 8);
        assert_eq!(
            (stride_of(100.0, 50.0), stride_of(100.0, 25.0), stride_of(100.0, 100.0)),
            (Some(2), Some(4), Some(1))
        );
        assert_eq!((stride_of(100.0, 30.0), stride_of(100.0, 200.0), stride_of(100.0, f64::NAN)), (None, None, None));
    }
}
