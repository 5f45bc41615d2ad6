//! When an agent's command for a tick is computed (parameter `timing` of agent_node, leader_node
//! and world_node).
//!
//! * `reactive` — the step-k sweep starts when the measurements of t_k arrive; the command is
//!   applied when it is ready (after the whole chain of messages), i.e. late by the loop latency.
//! * `predictive` — one tick ahead. Under the zero-order hold g_i(t_{k+1}) = g_i(t_k) + T·u_i(k)
//!   exactly, so once the step-k sweep is done each agent predicts its step-(k+1) inputs
//!   (relative measurements from its neighbours' u_j(k), a leader's pose from its own u(k) and the
//!   planner's sample for t_{k+1}) and runs the step-(k+1) sweep during period k. Each new
//!   measurement replaces the prediction (a one-step predictor, never open loop). The command for
//!   t_{k+1} is published on `cmd_vel_stamped` stamped t_{k+1} at once and on `cmd_vel` when the
//!   node's clock reaches t_{k+1}; the world applies it at its stamp.
//! * `pipelined` — two ticks ahead: the measurement of t_k and everyone's u(k), u(k+1) (already
//!   computed) give the step-(k+2) inputs, g(t_{k+2}) = g(t_k) + T·(u(k) + u(k+1)), so the
//!   step-(k+2) sweep has two periods to finish instead of one (the planner must publish two
//!   ticks ahead: `lookahead_ticks:=2`). A two-step predictor: with noise or model error its
//!   correction comes one tick later than `predictive`'s.
//! * `pipelined_3`, `pipelined_4` — the same three or four ticks ahead, for a sweep whose critical
//!   path (`formation_core::Design::sweep_critical_path`) does not fit in two periods; the
//!   planner publishes as many ticks ahead. Each tick deeper delays a measurement's correction by
//!   one more tick.

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Timing {
    #[default]
    Reactive,
    Predictive,
    Pipelined,
    #[serde(rename = "pipelined_3")]
    Pipelined3,
    #[serde(rename = "pipelined_4")]
    Pipelined4,
}

impl Timing {
    pub const ALL: [Timing; 5] =
        [Timing::Reactive, Timing::Predictive, Timing::Pipelined, Timing::Pipelined3, Timing::Pipelined4];

    /// How many ticks ahead of the measurement a command is computed (0 to 4): the periods a
    /// step's sweep has to finish in (reactive: none, it answers late).
    pub fn lookahead(self) -> u64 {
        match self {
            Timing::Reactive => 0,
            Timing::Predictive => 1,
            Timing::Pipelined => 2,
            Timing::Pipelined3 => 3,
            Timing::Pipelined4 => 4,
        }
    }

    /// The ahead timing with `lookahead` ticks (1 to 4), or none.
    pub fn with_lookahead(lookahead: u64) -> Option<Timing> {
        Timing::ALL.into_iter().find(|t| t.lookahead() == lookahead && t.is_ahead())
    }

    /// Commands computed ahead of their tick (published on `cmd_vel` when the clock reaches it).
    pub fn is_ahead(self) -> bool {
        self.lookahead() > 0
    }
}

formation_core::impl_names!(Timing, "timing");

/// `t + h` rounded to whole nanoseconds (what a `builtin_interfaces/Time` can carry), so every
/// agent derives the same stamp for the next tick.
pub fn next_stamp(t: f64, h: f64) -> f64 {
    ((t + h) * 1e9).round() * 1e-9
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_prints() {
        for t in Timing::ALL {
            assert_eq!(t.to_string().parse::<Timing>().unwrap(), t);
            assert_eq!(serde_json::to_value(t).unwrap(), serde_json::json!(t.to_string()), "one spelling");
        }
        assert_eq!(
            ["reactive", "predictive", "pipelined", "pipelined_3", "pipelined_4"].map(|s| s.parse::<Timing>().unwrap()),
            Timing::ALL
        );
        let e = "ahead".parse::<Timing>().unwrap_err().to_string();
        assert_eq!(e, "unknown timing `ahead` (expected reactive, predictive, pipelined, pipelined_3 or pipelined_4)");
        assert_eq!(Timing::Predictive.lookahead(), 1);
        assert_eq!(Timing::Pipelined.lookahead(), 2);
        for n in 1..=4 {
            assert_eq!(Timing::with_lookahead(n).map(Timing::lookahead), Some(n));
        }
        assert_eq!(Timing::with_lookahead(0), None);
        assert_eq!(Timing::with_lookahead(5), None);
        assert!((next_stamp(0.29, 0.01) - 0.3).abs() < 1e-12);
    }
}
