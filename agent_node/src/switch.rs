//! A follower across a design switch (issue 19; docs/DESIGN.md "Reconfiguration"): pure, inputs
//! in, outputs out. [`FollowerSwitch`] runs the current design's [`FollowerStep`]. A
//! `/formation/design` announcement checked by
//! [`Announcement::accept_for`](formation_core::reconfig::Announcement::accept_for) makes the new
//! parameters' step pending. The first input of a step at or after the apply tick switches to it:
//! new neighbours, new weights and sweep partners, an empty sweep state. Inputs of earlier steps
//! still go to the previous design's step, because ahead timings have earlier steps in progress
//! at the switch. A follower that is not a member of the new design, or a team that stops,
//! commands nothing more.

use formation_core::config::AgentId;
use formation_core::params::AgentParams;
use formation_core::rate::TickGrid;
use formation_core::reconfig::{Announcement, Rejection, Role};
use formation_node::Timing;

use crate::{FollowerStep, Input, Output, Rejected, SweepKind};

/// Why a follower does not take an announcement (it keeps its design and logs this).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SwitchError {
    #[error(transparent)]
    Rejected(#[from] Rejection),
    #[error(
        "the new design makes follower {0} a leader: a FollowerSwitch runs followers only (agent_node::promote::Promotable carries a promotion)"
    )]
    Promoted(AgentId),
    #[error("spare {agent} is not a member of the design of epoch {epoch}: it waits for one that adds it")]
    NotAdded { agent: AgentId, epoch: u32 },
    #[error("the design of epoch {epoch} runs at {rate} Hz, which is not this follower's nominal {nominal} Hz divided by a whole number")]
    Rate { epoch: u32, rate: f64, nominal: f64 },
}

/// What an accepted announcement did.
#[derive(Debug, Clone, PartialEq)]
pub enum Switch {
    /// The new step runs from `apply_tick` on, sensing `neighbours`, every `stride`-th tick.
    Pending { epoch: u32, apply_tick: u64, neighbours: [AgentId; 2], stride: u64 },
    /// Not a member of the new design: stopped for good.
    Dropped { epoch: u32 },
}

/// The follower with its design epochs.
pub struct FollowerSwitch {
    timing: Timing,
    follow_clock: bool,
    epoch: u32,
    current: FollowerStep,
    /// The current step's control ticks (issue 21, the rate step): a step keeps its unit-step
    /// arithmetic in its own numbering, mapped to the world's ticks by its grid.
    grid: TickGrid,
    /// The previous design's step, its grid and the apply tick: it takes the steps before it.
    previous: Option<(u64, FollowerStep, TickGrid)>,
    /// The accepted design's step and its grid, from its apply tick on.
    pending: Option<(u64, u32, FollowerStep, TickGrid)>,
    /// The rate the world numbers its ticks at (the design as launched: its `control_rate`).
    nominal_rate: f64,
    /// Why it stopped for good (dropped from the design, or the team stopped).
    stopped: Option<String>,
    /// Inputs ignored: while stopped, and a new neighbour's messages of steps before the switch.
    pub ignored: u64,
    /// A joined spare's first step: inputs of earlier ones are ignored (0 for a launched member).
    from_step: u64,
}

impl FollowerSwitch {
    /// Epoch 0: the design the node was started with.
    pub fn new(step: FollowerStep, timing: Timing, follow_clock: bool) -> FollowerSwitch {
        FollowerSwitch {
            timing,
            follow_clock,
            epoch: 0,
            nominal_rate: step.params().control_rate,
            current: step,
            grid: TickGrid::default(),
            previous: None,
            pending: None,
            stopped: None,
            ignored: 0,
            from_step: 0,
        }
    }

    /// A spare joining (issue 19): its first design is `a`'s, checked as every member checks it
    /// ([`Announcement::accept_for`]), which must make it a follower; it runs from the apply tick
    /// on (inputs of earlier steps are ignored).
    pub fn join(
        a: &Announcement,
        own: AgentId,
        now: u64,
        timing: Timing,
        follow_clock: bool,
    ) -> Result<FollowerSwitch, SwitchError> {
        match a.accept_for(own, 0, now)? {
            Role::Dropped => Err(SwitchError::NotAdded { agent: own, epoch: a.epoch }),
            Role::Member(AgentParams::Leader(_)) => Err(SwitchError::Promoted(own)),
            Role::Member(AgentParams::Follower(p)) => {
                let mut step = FollowerStep::with_timing(p, timing);
                if follow_clock {
                    step.follow_clock();
                }
                Ok(FollowerSwitch::new(step, timing, follow_clock).joined_at(a.epoch, a.apply_tick))
            }
        }
    }

    /// A spare that joined: running the design of `epoch` from step `from_step` on (inputs of
    /// earlier steps ignored).
    pub fn joined_at(mut self, epoch: u32, from_step: u64) -> FollowerSwitch {
        self.epoch = epoch;
        self.from_step = from_step;
        self
    }

    pub fn id(&self) -> AgentId {
        self.current.params().agent_id
    }

    /// The epoch of the design running now.
    pub fn epoch(&self) -> u32 {
        self.epoch
    }

    /// The step running now.
    pub fn current(&self) -> &FollowerStep {
        &self.current
    }

    pub fn current_mut(&mut self) -> &mut FollowerStep {
        &mut self.current
    }

    pub fn stopped(&self) -> Option<&str> {
        self.stopped.as_deref()
    }

    /// An announcement at tick `now`: checked, then the new step pending (or dropped).
    pub fn on_design(&mut self, a: &Announcement, now: u64) -> Result<Switch, SwitchError> {
        let have = self.pending.as_ref().map(|p| p.1).unwrap_or(self.epoch);
        let nominal = self.nominal_rate;
        match a.accept_for(self.id(), have, now)? {
            Role::Dropped => {
                self.stopped = Some(format!("not a member of the design of epoch {}", a.epoch));
                self.pending = None;
                Ok(Switch::Dropped { epoch: a.epoch })
            }
            Role::Member(AgentParams::Leader(_)) => Err(SwitchError::Promoted(self.id())),
            Role::Member(AgentParams::Follower(p)) => {
                let neighbours = p.neighbors;
                let stride = formation_core::rate::stride_of(nominal, p.control_rate).ok_or(SwitchError::Rate {
                    epoch: a.epoch,
                    rate: p.control_rate,
                    nominal,
                })?;
                let grid = TickGrid::new(a.apply_tick, stride);
                let mut step = FollowerStep::with_timing(p, self.timing);
                step.set_max_input_age(self.current.max_input_age());
                if self.follow_clock {
                    step.follow_clock();
                }
                self.pending = Some((a.apply_tick, a.epoch, step, grid));
                Ok(Switch::Pending { epoch: a.epoch, apply_tick: a.apply_tick, neighbours, stride })
            }
        }
    }

    /// The team stops (no admissible design): nothing more is commanded.
    pub fn on_stop(&mut self, epoch: u32, reason: &str) {
        self.stopped = Some(format!("the team stopped at epoch {epoch}: {reason}"));
        self.pending = None;
    }

    /// Switch when `step` reaches the pending design's apply tick.
    fn maybe_switch(&mut self, step: u64) {
        if self.pending.as_ref().is_some_and(|p| step >= p.0) {
            let (at, epoch, new, grid) = self.pending.take().expect("checked");
            let old = std::mem::replace(&mut self.current, new);
            let old_grid = std::mem::replace(&mut self.grid, grid);
            self.previous = Some((at, old, old_grid));
            self.epoch = epoch;
        }
    }

    /// One input (the step it belongs to decides which design takes it).
    pub fn handle(&mut self, input: Input) -> Result<Vec<Output>, Rejected> {
        if self.stopped.is_some() {
            self.ignored += 1;
            return Ok(vec![]);
        }
        let step = match &input {
            Input::Relative { step, .. } | Input::Sweep { step, .. } => *step,
        };
        if step < self.from_step {
            self.ignored += 1;
            return Ok(vec![]);
        }
        self.maybe_switch(step);
        match &mut self.previous {
            Some((at, prev, grid)) if step < *at => {
                // a new neighbour's history from before the switch (a late-joining reader is
                // replayed it): nothing the previous design uses
                let used = match &input {
                    Input::Sweep { sender, kind, .. } => prev.sweep_inputs().contains(&(*sender, *kind)),
                    Input::Relative { target, .. } => prev.neighbours().contains(target),
                };
                if !used {
                    self.ignored += 1;
                    return Ok(vec![]);
                }
                let (at, grid) = (*at, *grid);
                let Some(input) = local(input, &grid) else {
                    self.ignored += 1;
                    return Ok(vec![]);
                };
                let out = prev.handle(input).map(|o| world(o, &grid))?;
                if grid.stride == self.grid.stride {
                    return Ok(out);
                }
                // a rate step: the previous design's predictions past the apply tick assume its
                // own period; the new design computes those ticks. The apply tick's command is
                // kept (on time; the new design's replaces it), its sweep messages are not: the
                // new design's sweep of that tick starts from the tick's measurements, and a
                // neighbour's predicted β mixed with a measured one is no consistent sweep
                Ok(out
                    .into_iter()
                    .filter(|o| match o {
                        Output::Command { step, .. } => *step <= at,
                        Output::Sweep { step, .. } => *step < at,
                    })
                    .collect())
            }
            _ => {
                let grid = self.grid;
                let Some(input) = local(input, &grid) else {
                    // not a control tick of the running rate (a message of the old rate's
                    // ticks after the step): nothing this step machine has
                    self.ignored += 1;
                    return Ok(vec![]);
                };
                self.current.handle(input).map(|o| world(o, &grid))
            }
        }
    }

    /// The current step's control ticks (issue 21).
    pub fn grid(&self) -> TickGrid {
        self.grid
    }

    /// The node's clock moved (sim time): both designs' steps follow it.
    pub fn clock(&mut self, now: f64) -> Vec<Output> {
        if self.stopped.is_some() {
            return vec![];
        }
        let mut out = world(self.current.clock(now), &self.grid);
        if let Some((_, prev, grid)) = &mut self.previous {
            out.extend(world(prev.clock(now), grid));
        }
        out
    }

    /// The sweep messages of the running design and of the pending one (what the shell reads
    /// between an announcement and its apply tick, so that the new topics have matched when the
    /// switch comes).
    pub fn sweep_inputs_with_pending(&self) -> Vec<(AgentId, SweepKind)> {
        let mut v = self.sweep_inputs();
        if let Some((_, _, p, _)) = &self.pending {
            v.extend(p.sweep_inputs());
        }
        v.sort_by_key(|&(n, k)| (n, k == SweepKind::Velocity));
        v.dedup();
        v
    }

    /// The sweep messages the running design uses (what the shell subscribes to now).
    pub fn sweep_inputs(&self) -> Vec<(AgentId, SweepKind)> {
        if self.stopped.is_some() {
            return vec![];
        }
        self.current.sweep_inputs()
    }
}

/// An input in the step machine's own numbering (`None`: not a control tick of `grid`).
fn local(input: Input, grid: &TickGrid) -> Option<Input> {
    Some(match input {
        Input::Relative { step, stamp, target, g_rel } => {
            Input::Relative { step: grid.to_local(step)?, stamp, target, g_rel }
        }
        Input::Sweep { step, stamp, sender, kind, value } => {
            Input::Sweep { step: grid.to_local(step)?, stamp, sender, kind, value }
        }
    })
}

/// Outputs back in the world's numbering.
fn world(outputs: Vec<Output>, grid: &TickGrid) -> Vec<Output> {
    outputs
        .into_iter()
        .map(|o| match o {
            Output::Sweep { step, stamp, kind, value } => {
                Output::Sweep { step: grid.to_world(step), stamp, kind, value }
            }
            Output::Command { step, stamp, velocity } => Output::Command { step: grid.to_world(step), stamp, velocity },
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use formation_core::config::FormationFile;
    use formation_core::reconfig::{Decision, Evidence, Supervisor, SupervisorConfig};
    use formation_core::Design;
    use nalgebra::Vector3;
    use std::path::Path;

    fn paper() -> FormationFile {
        FormationFile::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_example.yaml")).unwrap()
    }

    fn follower(id: AgentId) -> FollowerSwitch {
        match Design::new(&paper()).unwrap().agent_params(id).unwrap() {
            AgentParams::Follower(p) => FollowerSwitch::new(FollowerStep::new(p), Timing::Reactive, false),
            _ => panic!(),
        }
    }

    fn lose5(at: u64) -> Announcement {
        let mut s = Supervisor::new(paper(), SupervisorConfig { switch_margin_ticks: 0 }).unwrap();
        match s.on_evidence(Evidence::Silent { id: 5 }, at) {
            Decision::Switch(a) => *a,
            d => panic!("{d:?}"),
        }
    }

    #[test]
    fn the_step_of_the_input_decides_the_design() {
        // follower 4 senses [3, 5]; without 5 it senses [3, 6] (formation redesign --lose 5)
        let mut f = follower(4);
        assert_eq!(f.current().neighbours(), [3, 5]);
        let a = lose5(100);
        assert_eq!(
            f.on_design(&a, 90).unwrap(),
            Switch::Pending { epoch: 1, apply_tick: 100, neighbours: [3, 6], stride: 1 }
        );
        let rel = |step, target| Input::Relative {
            step,
            stamp: step as f64 * 0.01,
            target,
            g_rel: Vector3::new(1.0, 0.0, 0.0),
        };
        // before the apply tick: the old design (5 is a neighbour)
        f.handle(rel(99, 5)).unwrap();
        assert_eq!((f.epoch(), f.current().neighbours()), (0, [3, 5]));
        // the apply tick: the new design, its neighbour 6
        f.handle(rel(100, 6)).unwrap();
        assert_eq!((f.epoch(), f.current().neighbours()), (1, [3, 6]));
        assert!(f.sweep_inputs().iter().all(|(a, _)| *a != 5), "{:?}", f.sweep_inputs());
        // a late input of step 99 still goes to the old design's step (no rejection)
        assert!(f.handle(rel(99, 3)).is_ok());
        // the new neighbour's history from before the switch: ignored, not rejected
        let old6 =
            Input::Sweep { step: 98, stamp: 0.98, sender: 6, kind: SweepKind::Velocity, value: Vector3::zeros() };
        assert_eq!(f.handle(old6), Ok(vec![]));
        assert_eq!(f.ignored, 1);
        // the same announcement again: stale epoch
        assert!(matches!(f.on_design(&a, 101), Err(SwitchError::Rejected(Rejection::StaleEpoch { got: 1, have: 1 }))));
    }

    #[test]
    fn a_spare_joins_from_the_apply_tick_only_when_the_design_adds_it() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_with_spare.yaml");
        let mut s = Supervisor::new(FormationFile::load(&path).unwrap(), SupervisorConfig::default()).unwrap();
        let Decision::Switch(a) = s.on_join(10, None, 200) else { panic!("spare 10 joins") };
        let mut f = FollowerSwitch::join(&a, 10, 200, Timing::Reactive, false).unwrap();
        let AgentParams::Follower(p) = &a.params[&10] else { panic!("10 joins as a follower") };
        assert_eq!((f.id(), f.epoch(), f.current().neighbours()), (10, 1, p.neighbors));
        let n = p.neighbors[0];
        let rel = |step: u64| Input::Relative { step, stamp: step as f64 * 0.01, target: n, g_rel: Vector3::zeros() };
        // a neighbour's history from before the apply tick (210): ignored, not rejected
        assert_eq!(f.handle(rel(209)), Ok(vec![]));
        assert_eq!(f.ignored, 1);
        assert!(f.handle(rel(210)).is_ok());
        assert_eq!(f.ignored, 1, "the apply tick's input is taken");
        // an announcement that does not add it (spare 10 lost again: epoch 2 of nine), and a
        // forged one: refused by name
        let Decision::Switch(b) = s.on_evidence(Evidence::Silent { id: 10 }, 300) else { panic!() };
        assert_eq!(
            FollowerSwitch::join(&b, 10, 300, Timing::Reactive, false).err(),
            Some(SwitchError::NotAdded { agent: 10, epoch: 2 })
        );
        let mut forged = (*a).clone();
        forged.fingerprint ^= 1;
        assert!(matches!(
            FollowerSwitch::join(&forged, 10, 200, Timing::Reactive, false),
            Err(SwitchError::Rejected(Rejection::WrongFingerprint { .. }))
        ));
    }

    #[test]
    fn a_follower_left_out_or_a_stopped_team_commands_nothing() {
        let mut f = follower(5);
        assert_eq!(f.on_design(&lose5(10), 5).unwrap(), Switch::Dropped { epoch: 1 });
        let rel = Input::Relative { step: 11, stamp: 0.11, target: 4, g_rel: Vector3::zeros() };
        assert_eq!(f.handle(rel).unwrap(), vec![]);
        assert_eq!(f.ignored, 1);
        let mut g = follower(6);
        g.on_stop(3, "2 agent(s) would be left");
        assert!(g.stopped().unwrap().contains("epoch 3"));
        assert!(g.sweep_inputs().is_empty());
    }

    #[test]
    fn a_promotion_is_refused_by_a_follower_process() {
        let mut file = paper();
        for a in &mut file.formation.agents {
            a.gps = a.id == 6;
        }
        let mut s = Supervisor::new(file.clone(), SupervisorConfig::default()).unwrap();
        let Decision::Switch(a) = s.on_evidence(Evidence::Silent { id: 1 }, 10) else { panic!() };
        let p = match Design::new(&file).unwrap().agent_params(6).unwrap() {
            AgentParams::Follower(p) => p,
            _ => panic!(),
        };
        let mut f = FollowerSwitch::new(FollowerStep::new(p), Timing::Reactive, false);
        assert_eq!(f.on_design(&a, 10).unwrap_err(), SwitchError::Promoted(6));
    }
}
