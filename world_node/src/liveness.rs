//! Lockstep without hanging on a dead agent: the world counts, per agent, the TOTAL time it has
//! waited for that agent's commands; past `give_up` s in total the agent is declared dead (said
//! once, reported in summary.json) and no longer waited for — its last command stays held, as a
//! robot whose controller died. It is alive again as soon as it answers a tick.
//! So a dead agent costs a run at most `give_up` s plus one step timeout, not one timeout per tick.

use std::collections::{BTreeMap, BTreeSet};

use formation_core::config::AgentId;
use serde::Serialize;

/// A change of an agent's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Change {
    /// Declared dead after waiting `waited` s for it in total.
    Dead { id: AgentId, waited: f64 },
    /// Answered again.
    Alive { id: AgentId },
}

/// One declaration, for the summary.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Declared {
    pub agent: AgentId,
    /// Sim time of the declaration (s).
    pub t: f64,
    pub waited_s: f64,
}

#[derive(Debug, Clone)]
pub struct Liveness {
    give_up: f64,
    waited: BTreeMap<AgentId, f64>,
    dead: BTreeSet<AgentId>,
    pub declared: Vec<Declared>,
    pub revived: u64,
}

impl Liveness {
    /// `give_up`: total seconds of waiting one agent may cost the run.
    pub fn new(give_up: f64) -> Self {
        Liveness { give_up, waited: BTreeMap::new(), dead: BTreeSet::new(), declared: Vec::new(), revived: 0 }
    }

    pub fn is_dead(&self, id: AgentId) -> bool {
        self.dead.contains(&id)
    }

    pub fn dead(&self) -> Vec<AgentId> {
        self.dead.iter().copied().collect()
    }

    /// Total time waited for `id` so far.
    pub fn waited(&self, id: AgentId) -> f64 {
        self.waited.get(&id).copied().unwrap_or(0.0)
    }

    /// The world waited `secs` for `id` at sim time `t` (it did not answer in time).
    pub fn waited_for(&mut self, id: AgentId, secs: f64, t: f64) -> Option<Change> {
        if self.dead.contains(&id) {
            return None;
        }
        let w = self.waited.entry(id).or_default();
        *w += secs;
        if *w >= self.give_up {
            let waited = *w;
            self.dead.insert(id);
            self.declared.push(Declared { agent: id, t, waited_s: waited });
            return Some(Change::Dead { id, waited });
        }
        None
    }

    /// `id` answered a tick.
    pub fn answered(&mut self, id: AgentId) -> Option<Change> {
        if self.dead.remove(&id) {
            self.revived += 1;
            return Some(Change::Alive { id });
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn total_wait_is_bounded_and_agents_come_back() {
        let mut l = Liveness::new(10.0);
        // one 5 s timeout per tick: dead after the second, never waited for again
        assert_eq!(l.waited_for(5, 5.0, 1.0), None);
        assert_eq!(l.waited_for(5, 5.0, 1.01), Some(Change::Dead { id: 5, waited: 10.0 }));
        assert!(l.is_dead(5));
        for k in 0..1000 {
            assert_eq!(l.waited_for(5, 5.0, 2.0 + k as f64), None, "said once");
        }
        assert_eq!(l.waited(5), 10.0, "no more waiting is charged");
        assert_eq!(l.answered(4), None);
        assert_eq!(l.answered(5), Some(Change::Alive { id: 5 }));
        assert!(!l.is_dead(5));
        assert_eq!(l.declared, vec![Declared { agent: 5, t: 1.01, waited_s: 10.0 }]);
        assert_eq!(l.revived, 1);
        // the total is over the run, not per episode: the next miss declares it again
        assert!(matches!(l.waited_for(5, 0.1, 50.0), Some(Change::Dead { .. })));
    }
}
