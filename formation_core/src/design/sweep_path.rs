//! The sweep's critical path (issue 21): the longest chain of sequential messages of one control
//! step, from the world's sensor publication to the last command it receives. A leader's
//! velocity needs its GPS fix (one hop); an inner agent's β needs its measurement (one hop) and
//! its left partner's β or, at the DEP's start, the entry's velocity (one hop more); its velocity
//! needs its own β and its right partner's velocity (one hop); every command goes back to the
//! world (one hop). Nested DEPs chain: an entry that is another DEP's inner agent gives its
//! velocity only when that DEP's backward pass reached it.

use std::collections::BTreeMap;

use super::Design;
use crate::config::AgentId;

/// What an agent sends (or computes) on the path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum SweepQuantity {
    /// The forward pass's β (inner agents).
    Beta,
    /// The agent's velocity u_k (its command, and the backward pass).
    Velocity,
}

impl std::fmt::Display for SweepQuantity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            SweepQuantity::Beta => "β",
            SweepQuantity::Velocity => "velocity",
        })
    }
}

/// The critical path of a design's sweep ([`Design::sweep_critical_path`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SweepPath {
    /// Sequential messages from the world's sensor publication to the last command's arrival.
    pub hops: usize,
    /// The agents along it, in order, with what each passes on (the last one's velocity goes
    /// to the world).
    pub chain: Vec<(AgentId, SweepQuantity)>,
}

impl std::fmt::Display for SweepPath {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} hops: world", self.hops)?;
        for (n, &(k, q)) in self.chain.iter().enumerate() {
            // β then velocity on the same agent: no message between them; say what it sends
            if self.chain.get(n + 1).is_some_and(|&(next, _)| next == k) {
                continue;
            }
            write!(f, " → {k} ({q})")?;
        }
        write!(f, " → world")
    }
}

/// Arrival time (in hops) of each quantity, with the quantity it waited for last.
type Times = BTreeMap<(AgentId, SweepQuantity), (usize, Option<(AgentId, SweepQuantity)>)>;

impl Design {
    /// The sweep's critical path: its number of sequential messages per control step and the
    /// chain that sets it (module documentation). The pipelined loop gives a step's sweep two
    /// periods, whatever this is (issue 21).
    pub fn sweep_critical_path(&self) -> SweepPath {
        let mut times = Times::new();
        for &k in &self.ids {
            self.time_of(k, SweepQuantity::Velocity, &mut times, 0);
        }
        let last = self
            .ids
            .iter()
            .map(|&k| (k, SweepQuantity::Velocity))
            .max_by_key(|q| (times.get(q).map_or(0, |t| t.0), std::cmp::Reverse(q.0)))
            .expect("a design has agents");
        let hops = times.get(&last).map_or(0, |t| t.0) + 1;
        let mut chain = vec![last];
        while let Some(&(_, Some(prev))) = times.get(chain.last().expect("non-empty")) {
            chain.push(prev);
        }
        chain.reverse();
        SweepPath { hops, chain }
    }

    fn time_of(&self, k: AgentId, q: SweepQuantity, times: &mut Times, depth: usize) -> usize {
        if let Some(&(t, _)) = times.get(&(k, q)) {
            return t;
        }
        // an admissible design's sweep is acyclic; the guard only keeps a broken one finite
        let (t, via) = match self.followers.get(&k) {
            _ if depth > 4 * self.ids.len() + 4 => (1, None),
            None => (1, None), // a leader's velocity: after its GPS fix
            Some(f) => match q {
                SweepQuantity::Beta => {
                    let from = (f.left, if f.left_is_inner { SweepQuantity::Beta } else { SweepQuantity::Velocity });
                    (self.time_of(from.0, from.1, times, depth + 1) + 1, Some(from))
                }
                SweepQuantity::Velocity => {
                    let own = self.time_of(k, SweepQuantity::Beta, times, depth + 1);
                    let right = self.time_of(f.right, SweepQuantity::Velocity, times, depth + 1) + 1;
                    if right > own {
                        (right, Some((f.right, SweepQuantity::Velocity)))
                    } else {
                        (own, Some((k, SweepQuantity::Beta)))
                    }
                }
            },
        };
        // an inner agent's β also waits for its own measurement (one hop), in parallel
        let t = t.max(1);
        times.insert((k, q), (t, via));
        t
    }
}

/// The per-hop sense→act latency the pipeline depth is chosen with by default (s): p99 of one
/// message hop of the loop on this project's reference machine, idle (tools/bench.sh, release:
/// the paper example's p99 2.67 ms over its 10 hops; a 29-hop chain's 6.6–8.0 ms over 29).
pub const DEFAULT_HOP_S: f64 = 0.27e-3;

/// How many ticks ahead the loop should compute ([`SweepPath::pipeline_depth`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PipelineDepth {
    /// Ticks ahead, 2 (pipelined) to 4.
    pub lookahead: u64,
    /// Time the sweep needs: hops × per-hop latency × 2 (margin for load) (s).
    pub needed_s: f64,
    /// The control period (s).
    pub period_s: f64,
    /// `needed_s` ≤ `lookahead` periods; false: even four ticks ahead do not give the sweep the
    /// time it needs at this rate (lower the rate).
    pub fits: bool,
}

impl SweepPath {
    /// The pipeline depth for `rate` (Hz) and a per-hop latency `hop_s` (s): the fewest ticks
    /// ahead (at least 2, at most 4) whose periods hold this path at twice the per-hop latency.
    pub fn pipeline_depth(&self, rate: f64, hop_s: f64) -> PipelineDepth {
        let period_s = 1.0 / rate;
        let needed_s = self.hops as f64 * hop_s * 2.0;
        let lookahead = ((needed_s / period_s).ceil() as u64).clamp(2, 4);
        PipelineDepth { lookahead, needed_s, period_s, fits: needed_s <= lookahead as f64 * period_s }
    }
}
