//! The leader's control step, without DDS.
//!
//! A leader knows its absolute pose (GPS), its nominal pose g̃_k, θ, and the planner's maneuver
//! parameters s(t), τ(t) (`/formation/maneuver`). Law equ_mluf, leader case:
//! ġ_k = −k_l (g_k − g_k*) + ġ_k*, with g_k* = S(θ, s) g̃_k + τ (equ_nc) and the yaw error wrapped.
//!
//! The planner's samples arrive at their own rate; the leader evaluates s, τ at the GPS stamp by
//! first-order extrapolation from the newest sample not after it. With `sync` (lockstep mode)
//! it waits for a sample stamped at the tick itself, so the run is deterministic.
//!
//! With [`Timing::Predictive`] the leader also computes the command for t_{k+1} as soon as the
//! fix of t_k is in: g(t_{k+1}) = g(t_k) + T·u(k) exactly under the zero-order hold, and the
//! planner publishes its sample for t_{k+1} at t_k. Each measured fix replaces the prediction
//! (one step ahead only). A fix with no command yet for its own tick (step 0, or after a gap)
//! is answered reactively first. [`Timing::Pipelined`]: the same two ticks ahead, from the fix
//! of t_k and the commands u(k), u(k+1) already computed.

use formation_core::geometry;
use formation_core::laws;
use formation_core::params::LeaderParams;
pub use formation_node::timing::{next_stamp, Timing};
use nalgebra::Vector3;

/// One planner sample (ManeuverState), extrapolated to the GPS stamp with [`Maneuver::at`].
pub use formation_core::maneuver::StampedManeuver as Maneuver;

/// A GPS fix for a sensor tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fix {
    pub step: u64,
    pub stamp: f64,
    pub pose: Vector3<f64>,
}

/// A command for a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    pub step: u64,
    pub stamp: f64,
    pub velocity: Vector3<f64>,
    pub target: Vector3<f64>,
    /// How far (s) the maneuver sample used was extrapolated.
    pub extrapolated: f64,
}

#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Counters {
    pub commands: u64,
    /// Ticks computed from an extrapolated (older) maneuver sample although `sync` was on.
    pub unsynced: u64,
    pub rejected: u64,
    /// Commands computed from a predicted pose (predictive timing).
    pub predicted: u64,
    /// Times the planner fell silent for longer than the hold horizon (the state was held).
    pub holds: u64,
    /// New world sessions: a fix stamped before the newest one (the world restarted, its clock
    /// and steps start again), each forgetting the old session's commands and waiting fixes.
    pub sessions: u64,
}

/// Default hold horizon (s): a planner sample is extrapolated at most this long, then held.
pub const DEFAULT_HOLD_S: f64 = 0.5;
/// Default time (s) to blend back onto a returning planner.
pub const DEFAULT_REJOIN_S: f64 = 2.0;

pub mod node;
pub mod wire;

/// Tolerance when matching a sample stamp to a tick stamp.
const STAMP_EPS: f64 = 1e-6;

/// At most this many fixes wait for their planner sample.
const MAX_PENDING: usize = 64;

#[derive(Debug, Clone, Copy)]
struct Target {
    fix: Fix,
    /// 0: a measured fix; n: predicted n ticks ahead of one (at most the timing's lookahead)
    ahead: u64,
}

pub struct LeaderStep {
    p: LeaderParams,
    sync: bool,
    timing: Timing,
    /// Control period T = 1 / control_rate.
    h: f64,
    maneuvers: std::collections::VecDeque<Maneuver>,
    pending: std::collections::VecDeque<Target>,
    /// Recent own commands (step, velocity), newest last.
    own: std::collections::VecDeque<(u64, Vector3<f64>)>,
    /// Extrapolate a planner sample at most this long (s), then hold it.
    hold: f64,
    /// Blend back onto a returning planner over this long (s).
    rejoin_s: f64,
    holding: Option<Maneuver>,
    rejoin: Option<formation_core::maneuver::Rejoin>,
    /// Stamp of the newest fix (one world publishes them in order: an older one is a new world).
    newest_fix: Option<f64>,
    /// The world's steps: a fix far from the newest step is taken only as a consistent new
    /// session (a lone stray step, e.g. u64::MAX, is rejected).
    session: formation_node::wire::SessionWatch,
    /// The control ticks (issue 21, the rate step), by origin: the newest at or before a tick is
    /// its grid. The numbering stays nominal; a prediction holds a command to the next tick.
    grids: formation_core::rate::TickGrids,
    pub counters: Counters,
}

/// How far (steps) from the newest fix's step a fix is normal; further, it must be one of
/// [`formation_node::wire::EVIDENCE`] consistent fixes of a new world session.
pub const STEP_WINDOW: u64 = 64;

/// An input [`LeaderStep`] rejects (counted in its counters; the node logs it and goes on).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LeaderError {
    #[error("maneuver sample with a non-finite value")]
    NonFiniteManeuver,
    #[error("GPS fix for step {step} with a non-finite value")]
    NonFiniteFix { step: u64 },
    #[error("GPS fix for step {step} is more than {STEP_WINDOW} steps from the newest step {newest} (a new world session takes {} consistent fixes)", formation_node::wire::EVIDENCE)]
    FarStep { step: u64, newest: u64 },
}

impl LeaderStep {
    /// Reactive timing.
    pub fn new(p: LeaderParams, sync: bool) -> Self {
        Self::with_timing(p, sync, Timing::Reactive)
    }

    /// With the given timing; T = 1 / `p.control_rate`.
    pub fn with_timing(p: LeaderParams, sync: bool, timing: Timing) -> Self {
        let h = 1.0 / p.control_rate;
        LeaderStep {
            p,
            sync,
            timing,
            h,
            maneuvers: Default::default(),
            pending: Default::default(),
            own: Default::default(),
            hold: DEFAULT_HOLD_S,
            rejoin_s: DEFAULT_REJOIN_S,
            holding: None,
            rejoin: None,
            newest_fix: None,
            session: Default::default(),
            grids: Default::default(),
            counters: Counters::default(),
        }
    }

    /// From tick `grid.origin` on, the control ticks are `grid`'s (a rate step, issue 21;
    /// `grid.origin` a control tick of the grid before it). Grids from that origin on are
    /// replaced.
    pub fn set_grid(&mut self, grid: formation_core::rate::TickGrid) {
        self.grids.set(grid);
    }

    /// The control tick after tick `k`.
    pub fn next_tick(&self, k: u64) -> u64 {
        self.grids.next(k)
    }

    /// Hold a planner sample after `hold` s without a newer one; blend back over `rejoin` s.
    pub fn set_hold(&mut self, hold: f64, rejoin: f64) {
        self.hold = hold.max(0.0);
        self.rejoin_s = rejoin.max(1e-3);
    }

    /// Holding the last maneuver state (the planner is silent)?
    pub fn is_holding(&self) -> bool {
        self.holding.is_some()
    }

    pub fn params(&self) -> &LeaderParams {
        &self.p
    }

    pub fn timing(&self) -> Timing {
        self.timing
    }

    /// A new planner sample. Returns the commands of the fixes that were waiting for it.
    pub fn on_maneuver(&mut self, m: Maneuver) -> Result<Vec<Command>, LeaderError> {
        if !m.is_finite() {
            self.counters.rejected += 1;
            return Err(LeaderError::NonFiniteManeuver);
        }
        // keep the samples ordered by stamp (the planner publishes ahead; any order is accepted)
        formation_node::stamped::insert_by_stamp(&mut self.maneuvers, m, |o| o.stamp);
        while self.maneuvers.len() > 256 {
            self.maneuvers.pop_front();
        }
        Ok(self.drain())
    }

    /// A GPS fix. Returns the commands computed now (none if it waits (sync) or has no maneuver
    /// yet; predictive: the next tick's, and this tick's first if it had none).
    pub fn on_fix(&mut self, fix: Fix) -> Result<Vec<Command>, LeaderError> {
        if !(fix.stamp.is_finite() && fix.pose.iter().all(|x| x.is_finite())) {
            self.counters.rejected += 1;
            return Err(LeaderError::NonFiniteFix { step: fix.step });
        }
        // The world restarted: its GPS fixes go back in time (the shell rejects fixes older than
        // the window before its clock, so a stray old stamp is not taken for this), or its steps
        // jump, consistently ([`formation_node::wire::SessionWatch`]). A lone far step
        // (u64::MAX) is rejected.
        let back = self.newest_fix.is_some_and(|n| fix.stamp + 0.5 * self.h < n);
        let far = self.session.newest().filter(|n| fix.step.abs_diff(*n) > STEP_WINDOW);
        let jumped = !back && self.session.observe(fix.step, STEP_WINDOW);
        if let (Some(newest), false, false) = (far, back, jumped) {
            self.counters.rejected += 1;
            return Err(LeaderError::FarStep { step: fix.step, newest });
        }
        // A new session: the old one's own commands would stop the prediction (it never predicts
        // a step it has already computed), its waiting fixes and hold state mean nothing any more.
        if back || jumped {
            self.session = Default::default();
            self.session.observe(fix.step, STEP_WINDOW);
            self.own.clear();
            self.pending.clear();
            self.holding = None;
            self.rejoin = None;
            // the old session's planner samples, stamped far after the new fixes: with `sync`
            // they would count as "the tick's sample is in", and then be dropped as stale by
            // compute, losing the new world's first fix (which the world waits for)
            self.maneuvers.retain(|m| m.stamp <= fix.stamp + formation_node::wire::MAX_AHEAD_S);
            self.counters.sessions += 1;
        }
        self.newest_fix = Some(fix.stamp);
        // ahead timing: g(t_(k+n)) = g(t_k) + T·(u(k) + … + u(k+n−1)) from the commands already
        // computed, n up to the lookahead; a fix with no command yet for its own tick is
        // answered reactively first
        let own_of = |s: u64| self.own.iter().rev().find(|(o, _)| *o == s).map(|(_, v)| *v);
        let mut target = Target { fix, ahead: 0 };
        while target.ahead < self.timing.lookahead() {
            let Some(u) = own_of(target.fix.step) else { break };
            let Some(next) = self.advance(&target, u) else { break };
            target = next;
        }
        if target.ahead == 0 || !self.computed_or_waiting(target.fix.step) {
            self.pending.push_back(target);
        }
        while self.pending.len() > MAX_PENDING {
            self.pending.pop_front();
        }
        Ok(self.drain())
    }

    /// Give up waiting for the ticks' maneuver samples (shell timeout): compute from the newest.
    pub fn flush(&mut self) -> Vec<Command> {
        let mut out = Vec::new();
        if self.maneuvers.is_empty() {
            return out; // nothing to compute from: the fixes wait for the first sample
        }
        while let Some(t) = self.pending.pop_front() {
            self.counters.unsynced += 1;
            out.extend(self.process(t));
        }
        out
    }

    pub fn has_pending(&self) -> bool {
        !self.pending.is_empty()
    }

    /// The pose at the next control tick, g(t_k) + (t_next − t_k)·u(k) (exact under the
    /// zero-order hold; t_next − t_k = T but across and after a rate step).
    fn advance(&self, t: &Target, u: Vector3<f64>) -> Option<Target> {
        let step = t.fix.step.checked_add(1).map(|_| self.next_tick(t.fix.step))?;
        let hold = (step - t.fix.step) as f64 * self.h;
        Some(Target {
            fix: Fix { step, stamp: next_stamp(t.fix.stamp, hold), pose: t.fix.pose + u * hold },
            ahead: t.ahead + 1,
        })
    }

    /// That tick (or a later one) is already computed or waiting.
    fn computed_or_waiting(&self, step: u64) -> bool {
        self.own.iter().any(|(s, _)| *s >= step) || self.pending.iter().any(|t| t.fix.step >= step)
    }

    /// The prediction of the next tick, unless it is already computed or waiting.
    fn prediction(&self, t: &Target, u: Vector3<f64>) -> Option<Target> {
        let next = self.advance(t, u)?;
        (!self.computed_or_waiting(next.fix.step)).then_some(next)
    }

    /// Compute every waiting fix whose sample is in (all of them without sync), in order.
    fn drain(&mut self) -> Vec<Command> {
        let mut out = Vec::new();
        while let Some(t) = self.pending.front().copied() {
            // no sample at all (start, or a new world session): the fix waits for the first one
            // (computed without one it would be lost, and the world waits for tick 0's answer)
            if self.maneuvers.is_empty() {
                break;
            }
            if self.sync && !self.maneuvers.iter().any(|m| m.stamp + STAMP_EPS >= t.fix.stamp) {
                break;
            }
            self.pending.pop_front();
            out.extend(self.process(t));
        }
        out
    }

    fn process(&mut self, t: Target) -> Vec<Command> {
        let Some(c) = self.compute(t.fix) else { return vec![] };
        if t.ahead > 0 {
            self.counters.predicted += 1;
        }
        self.own.push_back((c.step, c.velocity));
        while self.own.len() > 8 {
            self.own.pop_front();
        }
        let mut out = vec![c];
        if t.ahead < self.timing.lookahead() {
            if let Some(next) = self.prediction(&t, c.velocity) {
                if !self.sync || self.maneuvers.iter().any(|m| m.stamp + STAMP_EPS >= next.fix.stamp) {
                    out.extend(self.process(next));
                } else {
                    self.pending.push_front(next);
                }
            }
        }
        out
    }

    fn compute(&mut self, fix: Fix) -> Option<Command> {
        // samples stamped far after the fix belong to an old session (the world restarted)
        while self.maneuvers.back().is_some_and(|m| m.stamp > fix.stamp + formation_node::wire::MAX_AHEAD_S) {
            self.maneuvers.pop_back();
        }
        // newest sample not after the fix (or the oldest one if all are after it)
        let m = self
            .maneuvers
            .iter()
            .rev()
            .find(|m| m.stamp <= fix.stamp + STAMP_EPS)
            .or(self.maneuvers.front())
            .copied()?;
        // hold the last maneuver state when the planner is silent (no drift on an old rate);
        // blend back onto it when it returns (no jump of g*)
        let raw = m.at_held(fix.stamp, self.hold);
        let mut m_t = raw;
        if fix.stamp - m.stamp > self.hold {
            if self.holding.is_none() {
                self.holding = Some(raw);
                self.counters.holds += 1;
            }
        } else if let Some(h) = self.holding.take() {
            // The plan moved on while the planner was silent (a restarted planner resumes its
            // timeline at the clock's time): catch up over twice the outage, at least rejoin_s,
            // instead of a jump. For a plan moving at speed v the blended target then moves at
            // most ≈ 2.6 v (max over u of (½ + u)·30u²(1−u)² + σ(u), σ the minimum-jerk
            // profile), whatever the outage. Both leaders see the same outage (the same
            // samples), so they blend in step.
            let duration = self.rejoin_s.max(2.0 * (fix.stamp - h.stamp + self.hold));
            self.rejoin = Some(formation_core::maneuver::Rejoin { from: h, t0: fix.stamp, duration });
        }
        if let Some(r) = self.rejoin {
            if r.done(fix.stamp) || fix.stamp < r.t0 {
                self.rejoin = None;
            } else {
                m_t = r.blend(&raw);
            }
        }
        let nominal = Vector3::from(self.p.nominal);
        let g_star = geometry::target(&nominal, self.p.theta, &m_t.s, &m_t.tau);
        let g_star_dot = geometry::target_rate(&nominal, self.p.theta, &m_t.s_dot, &m_t.tau_dot);
        // compare headings modulo 2π: the pose yaw is wrapped, the target need not be
        let mut g = fix.pose;
        g[2] = g_star[2] + geometry::wrap_angle(fix.pose[2] - g_star[2]);
        let velocity = laws::leader_law(&g, &g_star, &g_star_dot, self.p.k_l);
        self.counters.commands += 1;
        // drop samples older than the one used
        while self.maneuvers.len() > 1 && self.maneuvers[1].stamp <= m.stamp {
            self.maneuvers.pop_front();
        }
        Some(Command { step: fix.step, stamp: fix.stamp, velocity, target: g_star, extrapolated: fix.stamp - m.stamp })
    }
}
