//! The leader's control step, without DDS.
//!
//! A leader knows its absolute pose (GPS), its nominal pose g̃_k, θ, and the planner's maneuver
//! parameters s(t), τ(t) (`/formation/maneuver`). Law equ_mluf, leader case:
//! ġ_k = −k_l (g_k − g_k*) + ġ_k*, with g_k* = S(θ, s) g̃_k + τ (equ_nc) and the yaw error wrapped.
//!
//! The planner's samples arrive at their own rate; the leader evaluates s, τ at the GPS stamp by
//! first-order extrapolation from the newest sample not after it. With `sync` (lockstep mode)
//! it waits for a sample stamped at the tick itself, so the run is deterministic.

use formation_core::geometry;
use formation_core::laws;
use formation_core::params::LeaderParams;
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
}

/// Tolerance when matching a sample stamp to a tick stamp.
const STAMP_EPS: f64 = 1e-6;

pub struct LeaderStep {
    p: LeaderParams,
    sync: bool,
    maneuvers: std::collections::VecDeque<Maneuver>,
    pending: Option<Fix>,
    pub counters: Counters,
}

impl LeaderStep {
    pub fn new(p: LeaderParams, sync: bool) -> Self {
        LeaderStep { p, sync, maneuvers: Default::default(), pending: None, counters: Counters::default() }
    }

    pub fn params(&self) -> &LeaderParams {
        &self.p
    }

    /// A new planner sample. Returns a command if a pending fix was waiting for it.
    pub fn on_maneuver(&mut self, m: Maneuver) -> Result<Option<Command>, String> {
        if !m.is_finite() {
            self.counters.rejected += 1;
            return Err("maneuver sample with a non-finite value".into());
        }
        self.maneuvers.push_back(m);
        while self.maneuvers.len() > 256 {
            self.maneuvers.pop_front();
        }
        if let Some(fix) = self.pending {
            if m.stamp + STAMP_EPS >= fix.stamp {
                self.pending = None;
                return Ok(self.compute(fix));
            }
        }
        Ok(None)
    }

    /// A GPS fix. Returns the command now, or None if it waits (sync) or has no maneuver yet.
    pub fn on_fix(&mut self, fix: Fix) -> Result<Option<Command>, String> {
        if !(fix.stamp.is_finite() && fix.pose.iter().all(|x| x.is_finite())) {
            self.counters.rejected += 1;
            return Err(format!("GPS fix for step {} with a non-finite value", fix.step));
        }
        let have_exact = self.maneuvers.iter().any(|m| m.stamp + STAMP_EPS >= fix.stamp);
        if self.sync && !have_exact {
            self.pending = Some(fix);
            return Ok(None);
        }
        Ok(self.compute(fix))
    }

    /// Give up waiting for the tick's maneuver sample (shell timeout): compute from the newest.
    pub fn flush(&mut self) -> Option<Command> {
        let fix = self.pending.take()?;
        self.counters.unsynced += 1;
        self.compute(fix)
    }

    pub fn has_pending(&self) -> bool {
        self.pending.is_some()
    }

    fn compute(&mut self, fix: Fix) -> Option<Command> {
        // newest sample not after the fix (or the oldest one if all are after it)
        let m = self
            .maneuvers
            .iter()
            .rev()
            .find(|m| m.stamp <= fix.stamp + STAMP_EPS)
            .or(self.maneuvers.front())
            .copied()?;
        let m_t = m.at(fix.stamp);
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
