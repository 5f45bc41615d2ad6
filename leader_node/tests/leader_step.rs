//! The leader's step: the law against a hand computation, lockstep synchronisation with the
//! planner's samples, extrapolation, and bad input.

use formation_core::params::LeaderParams;
use leader_node::{Fix, LeaderStep, Maneuver};
use nalgebra::Vector3;

fn params() -> LeaderParams {
    LeaderParams { agent_id: 1, control_rate: 100.0, theta: 0.3, nominal: [-4.0, -2.0, 0.4], k_l: 3.0 }
}

fn maneuver(stamp: f64) -> Maneuver {
    Maneuver {
        stamp,
        s: Vector3::new(2.0, 0.5, -1.0),
        tau: Vector3::new(1.0, -3.0, 0.2),
        s_dot: Vector3::new(0.1, 0.2, 0.3),
        tau_dot: Vector3::new(-1.0, 0.5, 0.0),
    }
}

/// g* = Θ diag(s) Θᵀ g̃ + τ and ġ* likewise, written out by hand.
fn by_hand(t: f64, m: &Maneuver) -> (Vector3<f64>, Vector3<f64>) {
    let (c, s) = (0.3f64.cos(), 0.3f64.sin());
    let (x, y, phi) = (-4.0, -2.0, 0.4);
    // θ-frame nominal
    let (xt, yt) = (c * x + s * y, -s * x + c * y);
    let dt = t - m.stamp;
    let sv = m.s + m.s_dot * dt;
    let tau = m.tau + m.tau_dot * dt;
    let back = |a: f64, b: f64| (c * a - s * b, s * a + c * b);
    let (px, py) = back(sv[0] * xt, sv[1] * yt);
    let (vx, vy) = back(m.s_dot[0] * xt, m.s_dot[1] * yt);
    (
        Vector3::new(px + tau[0], py + tau[1], sv[2] * phi + tau[2]),
        Vector3::new(vx + m.tau_dot[0], vy + m.tau_dot[1], m.s_dot[2] * phi + m.tau_dot[2]),
    )
}

#[test]
fn law_matches_hand_computation_with_extrapolation() {
    let mut l = LeaderStep::new(params(), false);
    let m = maneuver(1.0);
    assert!(l.on_maneuver(m).unwrap().is_empty());
    let pose = Vector3::new(3.0, 1.0, 0.5);
    let c = l.on_fix(Fix { step: 102, stamp: 1.02, pose }).unwrap().pop().expect("computes at once without sync");
    let (g_star, g_star_dot) = by_hand(1.02, &m);
    let want = -3.0 * (pose - g_star) + g_star_dot;
    assert!((c.velocity - want).norm() < 1e-12, "{:?} vs {:?}", c.velocity, want);
    assert!((c.extrapolated - 0.02).abs() < 1e-12);
    assert_eq!(c.step, 102);
}

#[test]
fn yaw_error_is_taken_modulo_two_pi() {
    let mut l = LeaderStep::new(params(), false);
    let m = maneuver(0.0);
    l.on_maneuver(m).unwrap();
    let (g_star, _) = by_hand(0.0, &m);
    let mut pose = g_star;
    pose[2] += 2.0 * std::f64::consts::PI; // same heading
    let c = l.on_fix(Fix { step: 0, stamp: 0.0, pose }).unwrap().pop().unwrap();
    let (_, g_star_dot) = by_hand(0.0, &m);
    assert!((c.velocity - g_star_dot).norm() < 1e-9, "a full turn is no error: {:?}", c.velocity);
}

#[test]
fn sync_waits_for_the_tick_sample() {
    let mut l = LeaderStep::new(params(), true);
    l.on_maneuver(maneuver(0.99)).unwrap();
    // the fix for t = 1.00 arrives before the planner's sample for 1.00: wait
    assert!(l.on_fix(Fix { step: 100, stamp: 1.0, pose: Vector3::zeros() }).unwrap().is_empty());
    assert!(l.has_pending());
    let m = maneuver(1.0);
    let c = l.on_maneuver(m).unwrap().pop().expect("the awaited sample releases the command");
    assert_eq!(c.extrapolated, 0.0);
    let (g_star, g_star_dot) = by_hand(1.0, &m);
    assert!((c.velocity - (-3.0 * (-g_star) + g_star_dot)).norm() < 1e-12);
    assert_eq!(l.counters.unsynced, 0);
    // timeout path: flush computes from the newest sample and counts it
    assert!(l.on_fix(Fix { step: 101, stamp: 1.01, pose: Vector3::zeros() }).unwrap().is_empty());
    let c = l.flush().pop().expect("flush computes");
    assert!((c.extrapolated - 0.01).abs() < 1e-9);
    assert_eq!(l.counters.unsynced, 1);
}

#[test]
fn rejects_non_finite_input_and_keeps_going() {
    let mut l = LeaderStep::new(params(), false);
    let mut bad = maneuver(0.0);
    bad.s[1] = f64::NAN;
    assert!(l.on_maneuver(bad).is_err());
    assert!(l.on_fix(Fix { step: 0, stamp: 0.0, pose: Vector3::new(f64::INFINITY, 0.0, 0.0) }).is_err());
    // no maneuver yet: nothing to compute, no panic
    assert!(l.on_fix(Fix { step: 0, stamp: 0.0, pose: Vector3::zeros() }).unwrap().is_empty());
    l.on_maneuver(maneuver(0.0)).unwrap();
    assert!(l.on_fix(Fix { step: 1, stamp: 0.01, pose: Vector3::zeros() }).unwrap().len() == 1);
    assert_eq!(l.counters.rejected, 2);
}

/// The planner silent from 15 s to 20 s (killed, restarted: it resumes its timeline at the clock's
/// time) on a plan moving at 2 m/s: the leader holds its target, then catches up with the plan
/// without a jump: its speed (the simulated leader integrating its own commands) stays within
/// 2.6 times the plan's (the catch-up blend over twice the outage, leader_node::LeaderStep), g* is
/// continuous, and it is back on the plan once the blend is over.
#[test]
fn holds_then_catches_up_without_a_jump() {
    let h = 0.01;
    let plan = |t: f64| Maneuver {
        stamp: t,
        s: Vector3::new(1.5, 1.0, 1.0),
        tau: Vector3::new(2.0 * t, 0.0, 0.0),
        s_dot: Vector3::zeros(),
        tau_dot: Vector3::new(2.0, 0.0, 0.0),
    };
    let mut step = LeaderStep::new(params(), false);
    let mut g = None;
    let (mut max_speed_after, mut max_jump, mut last_target): (f64, f64, Option<Vector3<f64>>) = (0.0, 0.0, None);
    let mut end_target = Vector3::zeros();
    for k in 0..4000u64 {
        let t = k as f64 * h;
        if !(15.0..20.0).contains(&t) {
            step.on_maneuver(plan(t)).unwrap();
        }
        let pose = g.unwrap_or_else(Vector3::zeros);
        let cmds = step.on_fix(Fix { step: k, stamp: t, pose }).unwrap();
        let c = cmds.iter().find(|c| c.step == k).copied().expect("a command every tick");
        if g.is_none() {
            g = Some(c.target); // start on the target
            continue;
        }
        if (16.0..19.9).contains(&t) {
            assert!(step.is_holding(), "holding at {t}");
        }
        if let Some(l) = last_target {
            max_jump = max_jump.max((c.target - l).norm());
        }
        last_target = Some(c.target);
        if t >= 15.0 {
            max_speed_after = max_speed_after.max(c.velocity.xy().norm());
        }
        g = Some(pose + c.velocity * h);
        end_target = c.target;
    }
    // the plan's g* moves 2 cm per tick: a continuous target moves at most a few times that
    assert!(max_jump < 0.1, "g* jumped by {max_jump} m in one tick");
    assert!(
        max_speed_after <= 2.6 * 2.0 + 0.1,
        "leader speed {max_speed_after} m/s after the planner came back (plan 2 m/s)"
    );
    // back on the plan: the target at t = 39.99 is the plan's (the blend lasted 2 × 5 s, from 20 s)
    let want = plan(39.99);
    let (g_star, _) = {
        let (c, s) = (0.3f64.cos(), 0.3f64.sin());
        let (x, y, phi) = (-4.0, -2.0, 0.4);
        let (xt, yt) = (c * x + s * y, -s * x + c * y);
        let (px, py) = (c * 1.5 * xt - s * 1.0 * yt, s * 1.5 * xt + c * 1.0 * yt);
        (Vector3::new(px + want.tau[0], py, phi), ())
    };
    assert!((end_target - g_star).norm() < 1e-9, "not back on the plan: {end_target:?} vs {g_star:?}");
}

/// The world restarts (its fixes start again at step 0, t = 0): the predictive leader answers
/// the new world's tick 0 with the commands of t_0 and t_1 (the world waits for both before its
/// clock runs), as on a fresh start — the old session's commands must not stop the prediction.
#[test]
fn world_restart_starts_a_new_session() {
    // sync (what run_example.sh sets with predictive timing): the fix waits for the planner's
    // sample of its tick; the planner publishes t_(k+1) at tick k
    let mut step = LeaderStep::with_timing(params(), true, leader_node::Timing::Predictive);
    let fix = |k: u64| Fix { step: k, stamp: k as f64 * 0.01, pose: Vector3::new(1.0, 2.0, 0.3) };
    step.on_maneuver(maneuver(0.0)).unwrap();
    let mut first: Vec<u64> = step.on_fix(fix(0)).unwrap().iter().map(|c| c.step).collect();
    first.extend(step.on_maneuver(maneuver(0.01)).unwrap().iter().map(|c| c.step));
    assert_eq!(first, vec![0, 1], "a fresh start answers t_0 and t_1");
    for k in 1..1000u64 {
        step.on_maneuver(maneuver((k + 1) as f64 * 0.01)).unwrap();
        step.on_fix(fix(k)).unwrap();
    }
    // the world restarts: its first fix comes before the planner (which follows /clock back)
    // publishes the sample of t_1; the old session's samples (stamped ~10 s) are still held
    let mut again: Vec<u64> = step.on_fix(fix(0)).unwrap().iter().map(|c| c.step).collect();
    // the shell's maneuver_timeout passes before the planner's sample comes: nothing to compute
    // from yet, the fix keeps waiting
    again.extend(step.flush().iter().map(|c| c.step));
    again.extend(step.on_maneuver(maneuver(0.01)).unwrap().iter().map(|c| c.step));
    assert_eq!(again, vec![0, 1], "the restarted world's tick 0 is answered as a fresh start");
    assert_eq!(step.counters.sessions, 1);
}

/// Steps from the wire: a lone far step (u64::MAX, a stray small one) is rejected and changes
/// nothing — no overflow, no new session; a consistent jump ahead (the link was down for longer
/// than the window) is followed after the evidence.
#[test]
fn far_steps_are_rejected_unless_consistent() {
    let mut step = LeaderStep::with_timing(params(), false, leader_node::Timing::Predictive);
    let fix = |k: u64| Fix { step: k, stamp: k as f64 * 0.01, pose: Vector3::new(1.0, 2.0, 0.3) };
    step.on_maneuver(maneuver(0.0)).unwrap();
    for k in 0..500u64 {
        step.on_fix(fix(k)).unwrap();
    }
    let stray = |k: u64| Fix { step: k, stamp: 4.995, pose: Vector3::new(9.0, 9.0, 0.0) };
    for k in [u64::MAX, u64::MAX, 3, 100_000] {
        let e = step.on_fix(stray(k)).unwrap_err();
        assert!(e.to_string().contains("steps from the newest step 499"), "{e}");
    }
    assert_eq!(step.counters.sessions, 0);
    assert_eq!(step.counters.rejected, 4);
    // the next real fix is answered as before (predictive: the command for step 501)
    let got: Vec<u64> = step.on_fix(fix(500)).unwrap().iter().map(|c| c.step).collect();
    assert_eq!(got, vec![501]);
    // a jump 1000 steps ahead, consistent: EVIDENCE fixes, then a new session
    let mut answered = Vec::new();
    for k in 1500..1500 + formation_node::wire::EVIDENCE as u64 + 1 {
        answered.push(step.on_fix(fix(k)).is_ok());
    }
    let n = formation_node::wire::EVIDENCE as usize;
    assert_eq!(answered, [vec![false; n - 1], vec![true; 2]].concat());
    assert_eq!(step.counters.sessions, 1);
}

/// A rate step (issue 21): from tick 4 on every second tick is a control tick. Pipelined, the fix
/// of t_3 and the commands u(3), u(4) give the pose at t_6 = t_3 + 0.01 + 0.02 (u(3) held one
/// tick, u(4) two): the commands go out for ticks 4 and 6, each from the pose a hand-held
/// zero-order hold gives.
#[test]
fn pipelined_across_a_rate_step_predicts_to_the_next_tick_of_the_new_grid() {
    let mut l = LeaderStep::with_timing(params(), false, leader_node::Timing::Pipelined);
    l.set_grid(formation_core::rate::TickGrid::new(4, 2));
    assert_eq!((l.next_tick(2), l.next_tick(3), l.next_tick(4), l.next_tick(6)), (3, 4, 6, 8));
    let m = maneuver(0.0);
    l.on_maneuver(m).unwrap();
    let law = |t: f64, pose: Vector3<f64>| {
        let (g_star, g_star_dot) = by_hand(t, &m);
        -3.0 * (pose - g_star) + g_star_dot
    };
    let g2 = Vector3::new(3.0, 1.0, 0.5);
    let mut got: Vec<(u64, f64, Vector3<f64>)> = vec![];
    for c in l.on_fix(Fix { step: 2, stamp: 0.02, pose: g2 }).unwrap() {
        got.push((c.step, c.stamp, c.velocity));
    }
    // the ZOH by hand: 2 → 3 → 4 one tick each
    let u2 = law(0.02, g2);
    let g3 = g2 + 0.01 * u2;
    let u3 = law(0.03, g3);
    let g4 = g3 + 0.01 * u3;
    let u4 = law(0.04, g4);
    assert_eq!(got.iter().map(|c| c.0).collect::<Vec<_>>(), vec![2, 3, 4]);
    assert!((got[2].2 - u4).norm() < 1e-12);
    // the fix of t_3 (as predicted): the next prediction holds u(4) over two ticks, to t_6
    let out = l.on_fix(Fix { step: 3, stamp: 0.03, pose: g3 }).unwrap();
    let c = out.last().expect("a command for tick 6");
    let g6 = g4 + 0.02 * u4;
    assert_eq!(c.step, 6);
    assert!((c.stamp - 0.06).abs() < 1e-12, "stamped t_6: {}", c.stamp);
    assert!((c.velocity - law(0.06, g6)).norm() < 1e-12, "{:?} vs {:?}", c.velocity, law(0.06, g6));
}

/// Issue 21, back up: 50 Hz from tick 1000, 100 Hz again from 2000, in lockstep (sync) with
/// the planner's samples published up to the lookahead-th control tick (planner_node's
/// PublishSchedule): every fix gets its commands, up to two control ticks ahead.
#[test]
fn pipelined_sync_across_a_step_back_up_commands_two_control_ticks_ahead() {
    use formation_core::rate::TickGrid;
    let mut l = LeaderStep::with_timing(params(), true, leader_node::Timing::Pipelined);
    l.set_grid(TickGrid::new(1000, 2));
    l.set_grid(TickGrid::new(2000, 1));
    let mut published = 0u64;
    let mut newest = 0u64;
    let pose = Vector3::new(3.0, 1.0, 0.5);
    for k in (1990..2000).step_by(2).chain(2000..2006) {
        // the planner at clock k: samples up to the 2nd control tick after k
        let horizon = l.next_tick(l.next_tick(k));
        let mut out = vec![];
        while published < horizon {
            published = if published == 0 { k } else { published + 1 };
            out.extend(l.on_maneuver(maneuver(published as f64 / 100.0)).unwrap());
        }
        out.extend(l.on_fix(Fix { step: k, stamp: k as f64 / 100.0, pose }).unwrap());
        newest = newest.max(out.iter().map(|c| c.step).max().unwrap_or(0));
        assert!(newest >= l.next_tick(l.next_tick(k)).min(k + 4) || k == 1990, "at tick {k}: newest command {newest}");
    }
}
