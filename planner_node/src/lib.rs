//! planner_node — the maneuver planner's logic, without DDS.
//!
//! The planner holds the current plan of the maneuver parameters s(t), τ(t) of the paper's target
//! formation (eq. equ_nc, g*_k = S(θ, s) g̃_k + τ) as a function of (clock) time, and answers
//! `ManeuverGoal` and `Mission` requests by replacing it:
//!
//! * initially the scenario table of the formation file (natural cubic spline or PCHIP, via
//!   [`ManeuverTrajectory`]), started at `start_time`; without a scenario a constant (s, τ);
//! * a goal replaces it by a quintic from the current state at `now` to the goal: value, velocity
//!   **and acceleration** match the previous plan at `now` (C² junction), and the goal is reached
//!   exactly, with zero velocity and acceleration, at `now + duration`. From rest this is the
//!   minimum-jerk segment of `formation_core::maneuver::smooth_transition`; with a non-zero initial
//!   velocity/acceleration it is the minimum-jerk quintic with those boundary conditions.
//! * a mission replaces it by a waypoint table (times relative to `now`).
//!
//! Every request is validated first (finiteness, duration, attitude range of Section "Scaling and
//! Translation of an Attitude Formation", optional velocity/acceleration limits eq:vel_constraint
//! and eq:acc_constraint of Section "Velocity and Acceleration Limits"); a rejected request leaves
//! the plan untouched and yields a reason naming the offending field or limit and its value.
//!
//! Nothing here panics on any input: every message field may be NaN, huge or negative.

// `!(x < bound)` is deliberate throughout: it rejects NaN, which `x >= bound` would let through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use std::f64::consts::PI;

use formation_core::config::{FormationFile, Interpolation, ThetaSpec};
use formation_core::maneuver::{ManeuverSample, ManeuverTrajectory};
use nalgebra::Vector3;

/// PlannerStatus codes (same values as `formation_msgs/msg/PlannerStatus`).
pub const STATUS_IDLE: u8 = 0;
pub const STATUS_ACCEPTED: u8 = 1;
pub const STATUS_EXECUTING: u8 = 2;
pub const STATUS_DONE: u8 = 3;
pub const STATUS_REJECTED: u8 = 4;

/// Shortest accepted explicit goal duration (s). Shorter ones would be a jump in all but name.
pub const MIN_DURATION: f64 = 1e-3;
/// Longest duration the shortest-duration search tries (s).
pub const MAX_SEARCH_DURATION: f64 = 1e5;

/// The nominal configuration (g̃, θ) the limits and the attitude range depend on.
#[derive(Debug, Clone, PartialEq)]
pub struct Nominal {
    /// Scaling direction θ (rad).
    pub theta: f64,
    /// (agent id, g̃_k = (x, y, φ)).
    pub agents: Vec<(u32, Vector3<f64>)>,
}

impl Nominal {
    /// From a formation file. `theta_override` is used when given (required when the file says
    /// `theta: auto`, which needs the design step to resolve).
    pub fn from_file(file: &FormationFile, theta_override: Option<f64>) -> Result<Self, String> {
        let theta = match (theta_override, file.formation.theta) {
            (Some(t), _) => t,
            (None, ThetaSpec::Value(t)) => t,
            (None, ThetaSpec::Auto) => {
                return Err("formation.theta is `auto`: pass the resolved θ with -p theta:=VALUE".into())
            }
        };
        if !theta.is_finite() {
            return Err(format!("theta = {theta} is not finite"));
        }
        let agents =
            file.formation.agents.iter().map(|a| (a.id, Vector3::new(a.x.0, a.y.0, a.phi.0))).collect();
        Ok(Nominal { theta, agents })
    }

    /// Δ = max φ̃ − min φ̃.
    pub fn attitude_spread(&self) -> f64 {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for (_, g) in &self.agents {
            lo = lo.min(g[2]);
            hi = hi.max(g[2]);
        }
        if self.agents.is_empty() {
            0.0
        } else {
            hi - lo
        }
    }

    /// The bound 2π/Δ on |s_φ| (infinite when Δ = 0).
    pub fn s_phi_bound(&self) -> f64 {
        let d = self.attitude_spread();
        if d > 0.0 {
            2.0 * PI / d
        } else {
            f64::INFINITY
        }
    }

    /// The admissible τ_φ interval [max_i(−π − s_φ φ̃_i), min_i(π − s_φ φ̃_i)) for this s_φ.
    pub fn tau_phi_interval(&self, s_phi: f64) -> (f64, f64) {
        let mut lo = f64::NEG_INFINITY;
        let mut hi = f64::INFINITY;
        for (_, g) in &self.agents {
            lo = lo.max(-PI - s_phi * g[2]);
            hi = hi.min(PI - s_phi * g[2]);
        }
        (lo, hi)
    }

    /// The attitude-range condition: |s_φ| < 2π/Δ and every φ*_i = s_φ φ̃_i + τ_φ in [−π, π).
    /// The error names the field (`s[2]`, `tau[2]`), the value and the bound.
    pub fn check_attitude(&self, s_phi: f64, tau_phi: f64) -> Result<(), String> {
        let bound = self.s_phi_bound();
        if !(s_phi.abs() < bound) {
            return Err(format!(
                "s[2] (s_phi) = {s_phi}: |s_phi| must be < 2*pi/Delta = {bound:.6} (Delta = max - min nominal attitude = {:.6} rad)",
                self.attitude_spread()
            ));
        }
        for (id, g) in &self.agents {
            let phi = s_phi * g[2] + tau_phi;
            if !(phi >= -PI && phi < PI) {
                let (lo, hi) = self.tau_phi_interval(s_phi);
                return Err(format!(
                    "tau[2] (tau_phi) = {tau_phi} with s_phi = {s_phi}: agent {id} attitude phi* = {phi:.6} leaves [-pi, pi) (tau_phi must lie in [{lo:.6}, {hi:.6}))"
                ));
            }
        }
        Ok(())
    }

    /// Θ diag(v) Θᵀ g̃ + w: the rate (or acceleration) of target g*_i for parameter rates v of s and
    /// w of τ (eq:vel_constraint / eq:acc_constraint).
    pub fn agent_rate(&self, g: &Vector3<f64>, ds: &Vector3<f64>, dtau: &Vector3<f64>) -> Vector3<f64> {
        let (sn, cs) = self.theta.sin_cos();
        // Θᵀ g (θ-frame), scale, rotate back.
        let a = cs * g[0] + sn * g[1];
        let b = -sn * g[0] + cs * g[1];
        let (a, b) = (ds[0] * a, ds[1] * b);
        Vector3::new(cs * a - sn * b + dtau[0], sn * a + cs * b + dtau[1], ds[2] * g[2] + dtau[2])
    }

    /// max_i ‖Θ diag(ds) Θᵀ g̃_i + dτ‖ and the agent attaining it.
    pub fn peak_rate(&self, ds: &Vector3<f64>, dtau: &Vector3<f64>) -> (f64, u32) {
        let mut best = (0.0_f64, self.agents.first().map(|a| a.0).unwrap_or(0));
        for (id, g) in &self.agents {
            let n = self.agent_rate(g, ds, dtau).norm();
            if n > best.0 || n.is_nan() {
                best = (if n.is_nan() { f64::INFINITY } else { n }, *id);
                if n.is_nan() {
                    break;
                }
            }
        }
        best
    }
}

/// Optional physical limits (eq:vel_constraint, eq:acc_constraint): the Euclidean norm of the
/// 3-vector ġ*_i = (ẋ, ẏ, φ̇) (resp. g̈*_i), as the paper writes it, over the nominal agents.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Limits {
    pub max_speed: Option<f64>,
    pub max_accel: Option<f64>,
}

impl Limits {
    pub fn any(&self) -> bool {
        self.max_speed.is_some() || self.max_accel.is_some()
    }
}

/// Planner settings.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannerConfig {
    pub limits: Limits,
    /// Duration used for a goal with `duration = 0` when no limit is set (s).
    pub default_duration: f64,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        PlannerConfig { limits: Limits::default(), default_duration: 5.0 }
    }
}

/// A maneuver goal (the fields of `ManeuverGoal`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Goal {
    pub s: [f64; 3],
    pub tau: [f64; 3],
    pub duration: f64,
}

/// One mission waypoint (the fields of `ManeuverWaypoint`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Waypoint {
    pub t: f64,
    pub s: [f64; 3],
    pub tau: [f64; 3],
}

/// A mission (the fields of `Mission`).
#[derive(Debug, Clone, PartialEq)]
pub struct MissionRequest {
    pub interpolation: String,
    pub waypoints: Vec<Waypoint>,
}

/// A status report (the fields of `PlannerStatus` but the header).
#[derive(Debug, Clone, PartialEq)]
pub struct Status {
    pub status: u8,
    pub reason: String,
    pub s_goal: [f64; 3],
    pub tau_goal: [f64; 3],
    /// Planned end time (clock seconds).
    pub t_end: f64,
}

/// Full kinematics of the plan at one instant (second derivatives for the C² junction).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kinematics {
    pub s: Vector3<f64>,
    pub tau: Vector3<f64>,
    pub s_dot: Vector3<f64>,
    pub tau_dot: Vector3<f64>,
    pub s_ddot: Vector3<f64>,
    pub tau_ddot: Vector3<f64>,
}

impl Kinematics {
    pub fn sample(&self) -> ManeuverSample {
        ManeuverSample { s: self.s, tau: self.tau, s_dot: self.s_dot, tau_dot: self.tau_dot }
    }

    fn is_finite(&self) -> bool {
        [self.s, self.tau, self.s_dot, self.tau_dot, self.s_ddot, self.tau_ddot]
            .iter()
            .all(|v| v.iter().all(|x| x.is_finite()))
    }
}

/// A quintic from (x0, v0, a0) at t0 to (x1, 0, 0) at t0 + T, per component of (s, τ).
/// Stored in the normalised variable u = (t − t0)/T: x(u) = Σ b_k u^k.
#[derive(Debug, Clone, PartialEq)]
pub struct Quintic {
    pub t0: f64,
    pub duration: f64,
    /// b[c] for components c = s_x, s_y, s_φ, τ_x, τ_y, τ_φ.
    b: [[f64; 6]; 6],
    goal_s: Vector3<f64>,
    goal_tau: Vector3<f64>,
}

impl Quintic {
    /// Minimum-jerk quintic with the given boundary conditions (`duration` > 0).
    pub fn new(start: &Kinematics, goal_s: Vector3<f64>, goal_tau: Vector3<f64>, t0: f64, duration: f64) -> Self {
        let t = duration;
        let mut b = [[0.0; 6]; 6];
        for c in 0..6 {
            let (x0, v0, a0, x1) = if c < 3 {
                (start.s[c], start.s_dot[c], start.s_ddot[c], goal_s[c])
            } else {
                (start.tau[c - 3], start.tau_dot[c - 3], start.tau_ddot[c - 3], goal_tau[c - 3])
            };
            let d = x1 - x0;
            let v = v0 * t;
            let a = a0 * t * t;
            b[c] = [x0, v, 0.5 * a, 10.0 * d - 6.0 * v - 1.5 * a, -15.0 * d + 8.0 * v + 1.5 * a, 6.0 * d - 3.0 * v - 0.5 * a];
        }
        Quintic { t0, duration, b, goal_s, goal_tau }
    }

    pub fn end(&self) -> f64 {
        self.t0 + self.duration
    }

    pub fn eval(&self, t: f64) -> Kinematics {
        if t >= self.end() {
            let z = Vector3::zeros();
            return Kinematics { s: self.goal_s, tau: self.goal_tau, s_dot: z, tau_dot: z, s_ddot: z, tau_ddot: z };
        }
        let u = ((t - self.t0) / self.duration).max(0.0);
        let inv = 1.0 / self.duration;
        let mut out = [[0.0; 3]; 6]; // per component: value, d/dt, d²/dt²
        for c in 0..6 {
            let b = &self.b[c];
            let x = b[0] + u * (b[1] + u * (b[2] + u * (b[3] + u * (b[4] + u * b[5]))));
            let dx = b[1] + u * (2.0 * b[2] + u * (3.0 * b[3] + u * (4.0 * b[4] + u * 5.0 * b[5])));
            let ddx = 2.0 * b[2] + u * (6.0 * b[3] + u * (12.0 * b[4] + u * 20.0 * b[5]));
            out[c] = [x, dx * inv, ddx * inv * inv];
        }
        let v = |k: usize, off: usize| Vector3::new(out[off][k], out[off + 1][k], out[off + 2][k]);
        Kinematics { s: v(0, 0), tau: v(0, 3), s_dot: v(1, 0), tau_dot: v(1, 3), s_ddot: v(2, 0), tau_ddot: v(2, 3) }
    }
}

/// The current plan's shape.
#[derive(Debug, Clone, PartialEq)]
pub enum Segment {
    /// Constant (s, τ).
    Hold { s: Vector3<f64>, tau: Vector3<f64> },
    /// A table evaluated at t − t0 (held constant outside it).
    Table { traj: ManeuverTrajectory, t0: f64 },
    /// A goal transition.
    Transition(Quintic),
}

impl Segment {
    pub fn eval(&self, t: f64) -> Kinematics {
        match self {
            Segment::Hold { s, tau } => {
                let z = Vector3::zeros();
                Kinematics { s: *s, tau: *tau, s_dot: z, tau_dot: z, s_ddot: z, tau_ddot: z }
            }
            Segment::Table { traj, t0 } => {
                let m = traj.eval(t - t0);
                let (s_ddot, tau_ddot) = traj.eval_accel(t - t0);
                Kinematics { s: m.s, tau: m.tau, s_dot: m.s_dot, tau_dot: m.tau_dot, s_ddot, tau_ddot }
            }
            Segment::Transition(q) => q.eval(t),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    /// Nothing reported yet for this plan.
    New,
    Accepted,
    Executing,
    Done,
    /// A hold with nothing to execute (reported as IDLE).
    Idle,
}

/// A plan: its shape, its end, its goal and what to say about it.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    pub segment: Segment,
    pub t_end: f64,
    pub s_goal: Vector3<f64>,
    pub tau_goal: Vector3<f64>,
    pub description: String,
    phase: Phase,
    /// Report ACCEPTED first (goals and missions) rather than starting at EXECUTING.
    announce_accept: bool,
}

impl Plan {
    fn status(&self, code: u8, reason: String) -> Status {
        Status {
            status: code,
            reason,
            s_goal: self.s_goal.into(),
            tau_goal: self.tau_goal.into(),
            t_end: self.t_end,
        }
    }
}

/// What the planner starts with.
#[derive(Debug, Clone, PartialEq)]
pub enum InitialPlan {
    /// Hold (s, τ).
    Hold { s: [f64; 3], tau: [f64; 3] },
    /// Run a table starting at clock time `start_time`; `duration` (≥ last table time) is
    /// reported as the end.
    Table { traj: ManeuverTrajectory, start_time: f64, duration: f64, origin: String },
}

/// The planner.
#[derive(Debug, Clone)]
pub struct Planner {
    nominal: Nominal,
    config: PlannerConfig,
    plan: Plan,
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

fn fmt3(v: &Vector3<f64>) -> String {
    format!("[{}, {}, {}]", fmt_num(v[0]), fmt_num(v[1]), fmt_num(v[2]))
}

fn fmt_num(x: f64) -> String {
    if x == x.round() && x.abs() < 1e15 {
        format!("{x:.1}")
    } else {
        format!("{x:.6}").trim_end_matches('0').to_string()
    }
}

/// Peak of a scalar function on [a, b]: `n` uniform samples, then golden-section refinement
/// around each sampled local maximum. Returns (peak, argmax); NaN counts as +∞.
fn peak_of(f: &dyn Fn(f64) -> f64, a: f64, b: f64, n: usize) -> (f64, f64) {
    let g = |t: f64| {
        let v = f(t);
        if v.is_nan() {
            f64::INFINITY
        } else {
            v
        }
    };
    let n = n.max(2);
    let h = (b - a) / n as f64;
    let ts: Vec<f64> = (0..=n).map(|k| if k == n { b } else { a + h * k as f64 }).collect();
    let vs: Vec<f64> = ts.iter().map(|&t| g(t)).collect();
    let mut best = (vs[0], ts[0]);
    for k in 0..=n {
        if vs[k] > best.0 {
            best = (vs[k], ts[k]);
        }
    }
    if !best.0.is_finite() || h <= 0.0 {
        return best;
    }
    let gr = 0.5 * (5.0_f64.sqrt() - 1.0);
    for k in 1..n {
        if vs[k] >= vs[k - 1] && vs[k] >= vs[k + 1] && vs[k] > 0.0 {
            let (mut lo, mut hi) = (ts[k - 1], ts[k + 1]);
            let mut x1 = hi - gr * (hi - lo);
            let mut x2 = lo + gr * (hi - lo);
            let (mut f1, mut f2) = (g(x1), g(x2));
            let tol = 1e-9 * (hi - lo);
            for _ in 0..60 {
                if f1 > f2 {
                    hi = x2;
                    x2 = x1;
                    f2 = f1;
                    x1 = hi - gr * (hi - lo);
                    f1 = g(x1);
                } else {
                    lo = x1;
                    x1 = x2;
                    f1 = f2;
                    x2 = lo + gr * (hi - lo);
                    f2 = g(x2);
                }
                if hi - lo < tol {
                    break;
                }
            }
            for (v, t) in [(f1, x1), (f2, x2)] {
                if v > best.0 {
                    best = (v, t);
                }
            }
        }
    }
    best
}

/// Result of checking a candidate segment over a window.
#[derive(Debug, Clone, PartialEq)]
struct Peaks {
    speed: (f64, f64),
    accel: (f64, f64),
}

impl Planner {
    pub fn new(nominal: Nominal, config: PlannerConfig, initial: InitialPlan) -> Result<Self, String> {
        for (name, lim) in [("max_speed", config.limits.max_speed), ("max_accel", config.limits.max_accel)] {
            if let Some(v) = lim {
                if !(v.is_finite() && v > 0.0) {
                    return Err(format!("{name} = {v} must be a finite positive number (or unset / <= 0 for no limit)"));
                }
            }
        }
        if !(config.default_duration.is_finite() && config.default_duration >= MIN_DURATION) {
            return Err(format!("default_duration = {} must be a finite number >= {MIN_DURATION} s", config.default_duration));
        }
        let plan = match initial {
            InitialPlan::Hold { s, tau } => {
                for (k, v) in s.iter().chain(tau.iter()).enumerate() {
                    if !v.is_finite() {
                        let f = if k < 3 { format!("initial_s[{k}]") } else { format!("initial_tau[{}]", k - 3) };
                        return Err(format!("{f} = {v} is not finite"));
                    }
                }
                nominal.check_attitude(s[2], tau[2]).map_err(|e| format!("initial state: {e}"))?;
                Plan {
                    segment: Segment::Hold { s: v3(s), tau: v3(tau) },
                    t_end: 0.0,
                    s_goal: v3(s),
                    tau_goal: v3(tau),
                    description: format!("holding s = {}, tau = {}", fmt3(&v3(s)), fmt3(&v3(tau))),
                    phase: Phase::New,
                    announce_accept: false,
                }
            }
            InitialPlan::Table { traj, start_time, duration, origin } => {
                if !start_time.is_finite() {
                    return Err(format!("start_time = {start_time} is not finite"));
                }
                let last = traj.end();
                let end = traj.eval(last + 1.0); // clamped: exactly the last row
                let seg = Segment::Table { traj, t0: start_time };
                let t_end = start_time + duration.max(last);
                Plan {
                    segment: seg,
                    t_end,
                    s_goal: end.s,
                    tau_goal: end.tau,
                    description: format!("scenario table of {origin} from t = {}", fmt_num(start_time)),
                    phase: Phase::New,
                    announce_accept: false,
                }
            }
        };
        Ok(Planner { nominal, config, plan })
    }

    pub fn nominal(&self) -> &Nominal {
        &self.nominal
    }

    pub fn config(&self) -> &PlannerConfig {
        &self.config
    }

    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// The maneuver parameters and their derivatives at clock time t.
    pub fn sample(&self, t: f64) -> ManeuverSample {
        self.plan.segment.eval(t).sample()
    }

    /// Full kinematics (with second derivatives) at t.
    pub fn kinematics(&self, t: f64) -> Kinematics {
        self.plan.segment.eval(t)
    }

    /// The next status report due at `now`, if any (call until `None`): IDLE for a hold, or
    /// ACCEPTED → EXECUTING → DONE for a plan.
    pub fn poll_status(&mut self, now: f64) -> Option<Status> {
        let p = &mut self.plan;
        let finished = now >= p.t_end;
        let (next, code, reason) = match p.phase {
            Phase::New if p.announce_accept => (Phase::Accepted, STATUS_ACCEPTED, format!("accepted: {}", p.description)),
            Phase::New if matches!(p.segment, Segment::Hold { .. }) => (Phase::Idle, STATUS_IDLE, p.description.clone()),
            Phase::New | Phase::Accepted => (Phase::Executing, STATUS_EXECUTING, format!("executing: {}", p.description)),
            Phase::Executing if finished => (Phase::Done, STATUS_DONE, format!("done: {}", p.description)),
            Phase::Executing | Phase::Done | Phase::Idle => return None,
        };
        p.phase = next;
        Some(p.status(code, reason))
    }

    fn reject(&self, reason: String) -> Status {
        Status {
            status: STATUS_REJECTED,
            reason,
            s_goal: self.plan.s_goal.into(),
            tau_goal: self.plan.tau_goal.into(),
            t_end: self.plan.t_end,
        }
    }

    /// Peak agent speed and acceleration (eq:vel_constraint / eq:acc_constraint) of `seg` over
    /// [a, b], with `n` samples plus refinement.
    fn peaks(&self, seg: &Segment, a: f64, b: f64, n: usize) -> Peaks {
        let speed = |t: f64| {
            let k = seg.eval(t);
            self.nominal.peak_rate(&k.s_dot, &k.tau_dot).0
        };
        let accel = |t: f64| {
            let k = seg.eval(t);
            self.nominal.peak_rate(&k.s_ddot, &k.tau_ddot).0
        };
        let mut p = Peaks { speed: peak_of(&speed, a, b, n), accel: peak_of(&accel, a, b, n) };
        // Piecewise-cubic tables have acceleration jumps at the knots (PCHIP): take both sides.
        if let Segment::Table { traj, t0 } = seg {
            for &k in traj.times() {
                let t = t0 + k;
                if t > a && t < b {
                    for tt in [t - 1e-9, t + 1e-9] {
                        let v = accel(tt);
                        if v > p.accel.0 {
                            p.accel = (v, tt);
                        }
                    }
                }
            }
        }
        p
    }

    /// Limits over [a, b]; `Err` names the violated limit, the value, where, and `extra`.
    fn check_limits(&self, seg: &Segment, a: f64, b: f64, n: usize, now: f64, extra: &str) -> Result<(), String> {
        let lim = self.config.limits;
        if !lim.any() {
            return Ok(());
        }
        let p = self.peaks(seg, a, b, n);
        let tol = 1.0 + 1e-9;
        if let Some(vmax) = lim.max_speed {
            if !(p.speed.0 <= vmax * tol) {
                let k = seg.eval(p.speed.1);
                let (_, id) = self.nominal.peak_rate(&k.s_dot, &k.tau_dot);
                return Err(format!(
                    "max_speed: peak target speed {} (agent {id} at t = now + {:.3} s) exceeds max_speed = {}{extra}",
                    fmt_num(p.speed.0),
                    p.speed.1 - now,
                    fmt_num(vmax)
                ));
            }
        }
        if let Some(amax) = lim.max_accel {
            if !(p.accel.0 <= amax * tol) {
                let k = seg.eval(p.accel.1);
                let (_, id) = self.nominal.peak_rate(&k.s_ddot, &k.tau_ddot);
                return Err(format!(
                    "max_accel: peak target acceleration {} (agent {id} at t = now + {:.3} s) exceeds max_accel = {}{extra}",
                    fmt_num(p.accel.0),
                    p.accel.1 - now,
                    fmt_num(amax)
                ));
            }
        }
        Ok(())
    }

    /// Attitude range and finiteness along `seg` over [a, b] (sampled, n + 1 points and the end).
    fn check_path(&self, seg: &Segment, a: f64, b: f64, n: usize, now: f64) -> Result<(), String> {
        let n = n.max(1);
        for k in 0..=n {
            let t = if k == n { b } else { a + (b - a) * k as f64 / n as f64 };
            let kin = seg.eval(t);
            if !kin.is_finite() {
                return Err(format!("the planned maneuver is not finite at t = now + {:.3} s (values too large)", t - now));
            }
            if let Err(e) = self.nominal.check_attitude(kin.s[2], kin.tau[2]) {
                return Err(format!("the planned maneuver leaves the attitude range at t = now + {:.3} s: {e}", t - now));
            }
        }
        Ok(())
    }

    /// Samples for a quintic: its shape in u = (t − t0)/T does not depend on T, and the speed and
    /// acceleration norms of a degree-5 polynomial have few local maxima (each refined).
    const QUINTIC_SAMPLES: usize = 256;
    /// Samples per interval of a piecewise-cubic table.
    const TABLE_SAMPLES_PER_INTERVAL: usize = 32;

    /// Check a transition of `duration` from `start`: path, then limits.
    fn check_transition(&self, q: &Quintic, now: f64, extra: &str) -> Result<(), String> {
        let seg = Segment::Transition(q.clone());
        let n = Self::QUINTIC_SAMPLES;
        self.check_path(&seg, now, q.end(), n, now)?;
        self.check_limits(&seg, now, q.end(), n, now, extra)
    }

    /// The shortest duration (on a geometric scan refined by bisection) whose transition meets
    /// the limits and stays in range.
    fn shortest_duration(&self, start: &Kinematics, s: Vector3<f64>, tau: Vector3<f64>, now: f64) -> Result<f64, String> {
        let feasible = |t: f64| self.check_transition(&Quintic::new(start, s, tau, now, t), now, "");
        let mut prev = MIN_DURATION;
        let mut t = MIN_DURATION;
        loop {
            let err = match feasible(t) {
                Ok(()) => break,
                Err(e) => e,
            };
            if t >= MAX_SEARCH_DURATION {
                return Err(format!("no duration up to {MAX_SEARCH_DURATION} s meets the limits: {err}"));
            }
            prev = t;
            t = (t * 1.5).min(MAX_SEARCH_DURATION);
        }
        if t == MIN_DURATION {
            return Ok(t);
        }
        let (mut lo, mut hi) = (prev, t);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if feasible(mid).is_ok() {
                hi = mid;
            } else {
                lo = mid;
            }
            if hi - lo < 1e-7 * hi {
                break;
            }
        }
        Ok(hi)
    }

    /// Problems of the current plan against the attitude range and the limits over [from, its
    /// end] (for a start-up warning about the initial scenario; the plan is kept either way).
    pub fn plan_warnings(&self, from: f64) -> Vec<String> {
        let seg = &self.plan.segment;
        let (a, b) = match seg {
            Segment::Hold { .. } => return vec![],
            Segment::Table { traj, t0 } => (t0 + traj.start(), t0 + traj.end()),
            Segment::Transition(q) => (q.t0, q.end()),
        };
        let a = a.max(from);
        if !(b > a) {
            return vec![];
        }
        let n = match seg {
            Segment::Table { traj, .. } => (Self::TABLE_SAMPLES_PER_INTERVAL * traj.times().len()).clamp(64, 64_000),
            _ => Self::QUINTIC_SAMPLES,
        };
        [self.check_path(seg, a, b, n, a), self.check_limits(seg, a, b, n, a, "")]
            .into_iter()
            .filter_map(|r| r.err())
            .collect()
    }

    /// Handle a ManeuverGoal at clock time `now`: `Ok(ACCEPTED status)` with the plan replaced,
    /// or `Err(REJECTED status)` with the plan unchanged.
    pub fn on_goal(&mut self, goal: &Goal, now: f64) -> Result<Status, Status> {
        self.plan_goal(goal, now).map_err(|e| {
            // a rejection names the request it answers: its s, tau (t_end = now)
            let mut st = self.reject(format!("goal rejected: {e}"));
            st.s_goal = goal.s;
            st.tau_goal = goal.tau;
            st.t_end = now;
            st
        })
    }

    fn plan_goal(&mut self, goal: &Goal, now: f64) -> Result<Status, String> {
        for (name, arr) in [("s", &goal.s), ("tau", &goal.tau)] {
            for (i, v) in arr.iter().enumerate() {
                if !v.is_finite() {
                    return Err(format!("{name}[{i}] = {v} is not finite"));
                }
            }
        }
        if !goal.duration.is_finite() {
            return Err(format!("duration = {} is not finite", goal.duration));
        }
        if goal.duration < 0.0 {
            return Err(format!("duration = {} s is negative", goal.duration));
        }
        if goal.duration > 0.0 && goal.duration < MIN_DURATION {
            return Err(format!("duration = {} s is shorter than the minimum {MIN_DURATION} s (0 = as fast as the limits allow)", goal.duration));
        }
        self.nominal.check_attitude(goal.s[2], goal.tau[2])?;
        let (s, tau) = (v3(goal.s), v3(goal.tau));
        let start = self.kinematics(now);
        let lim = self.config.limits;
        // The limits apply from now on; the current state itself may already exceed them.
        if lim.any() {
            let (v0, _) = self.nominal.peak_rate(&start.s_dot, &start.tau_dot);
            let (a0, _) = self.nominal.peak_rate(&start.s_ddot, &start.tau_ddot);
            if let Some(vmax) = lim.max_speed {
                if !(v0 <= vmax * (1.0 + 1e-9)) {
                    return Err(format!("max_speed: the current maneuver already moves at {} > max_speed = {}", fmt_num(v0), fmt_num(vmax)));
                }
            }
            if let Some(amax) = lim.max_accel {
                if !(a0 <= amax * (1.0 + 1e-9)) {
                    return Err(format!("max_accel: the current maneuver already accelerates at {} > max_accel = {}", fmt_num(a0), fmt_num(amax)));
                }
            }
        }
        let at_rest = [start.s_dot, start.tau_dot, start.s_ddot, start.tau_ddot].iter().all(|v| v.norm() == 0.0);
        let description;
        let segment;
        let t_end;
        if at_rest && start.s == s && start.tau == tau {
            segment = Segment::Hold { s, tau };
            t_end = now;
            description = format!("already at s = {}, tau = {}", fmt3(&s), fmt3(&tau));
        } else {
            let duration = if goal.duration > 0.0 {
                let q = Quintic::new(&start, s, tau, now, goal.duration);
                if let Err(e) = self.check_transition(&q, now, &format!(" over duration = {} s", fmt_num(goal.duration))) {
                    let hint = if lim.any() {
                        match self.shortest_duration(&start, s, tau, now) {
                            Ok(t) => format!(" (shortest feasible duration: {t:.3} s)"),
                            Err(_) => String::new(),
                        }
                    } else {
                        String::new()
                    };
                    return Err(format!("{e}{hint}"));
                }
                goal.duration
            } else if lim.any() {
                self.shortest_duration(&start, s, tau, now)?
            } else {
                let d = self.config.default_duration;
                let q = Quintic::new(&start, s, tau, now, d);
                self.check_transition(&q, now, "")?;
                d
            };
            let how = if goal.duration > 0.0 {
                "".to_string()
            } else if lim.any() {
                " (shortest meeting the limits)".to_string()
            } else {
                " (default)".to_string()
            };
            segment = Segment::Transition(Quintic::new(&start, s, tau, now, duration));
            t_end = now + duration;
            description = format!("transition to s = {}, tau = {} over {duration:.3} s{how}", fmt3(&s), fmt3(&tau));
        }
        self.plan = Plan {
            segment,
            t_end,
            s_goal: s,
            tau_goal: tau,
            description,
            phase: Phase::New,
            announce_accept: true,
        };
        Ok(self.poll_status(now).expect("a new plan reports ACCEPTED"))
    }

    /// Handle a Mission at clock time `now` (waypoint times relative to `now`).
    pub fn on_mission(&mut self, mission: &MissionRequest, now: f64) -> Result<Status, Status> {
        self.plan_mission(mission, now).map_err(|e| self.reject(format!("mission rejected: {e}")))
    }

    fn plan_mission(&mut self, mission: &MissionRequest, now: f64) -> Result<Status, String> {
        let interpolation: Interpolation = mission
            .interpolation
            .parse()
            .map_err(|e: String| format!("interpolation = {:?}: {e}", mission.interpolation))?;
        let w = &mission.waypoints;
        if w.is_empty() {
            return Err("waypoints: empty (at least one waypoint, with t = 0)".into());
        }
        for (r, p) in w.iter().enumerate() {
            if !p.t.is_finite() {
                return Err(format!("waypoints[{r}].t = {} is not finite", p.t));
            }
            for (name, arr) in [("s", &p.s), ("tau", &p.tau)] {
                for (i, v) in arr.iter().enumerate() {
                    if !v.is_finite() {
                        return Err(format!("waypoints[{r}].{name}[{i}] = {v} is not finite"));
                    }
                }
            }
        }
        if w[0].t != 0.0 {
            return Err(format!("waypoints[0].t = {}: the first waypoint must have t = 0", w[0].t));
        }
        for r in 1..w.len() {
            if !(w[r].t > w[r - 1].t) {
                return Err(format!(
                    "waypoints[{r}].t = {} does not increase (waypoints[{}].t = {})",
                    w[r].t,
                    r - 1,
                    w[r - 1].t
                ));
            }
        }
        if w.last().unwrap().t > MAX_SEARCH_DURATION {
            return Err(format!("waypoints[{}].t = {} s is longer than {MAX_SEARCH_DURATION} s", w.len() - 1, w.last().unwrap().t));
        }
        for (r, p) in w.iter().enumerate() {
            self.nominal.check_attitude(p.s[2], p.tau[2]).map_err(|e| format!("waypoints[{r}]: {e}"))?;
        }
        let times: Vec<f64> = w.iter().map(|p| p.t).collect();
        let s: Vec<Vector3<f64>> = w.iter().map(|p| v3(p.s)).collect();
        let tau: Vec<Vector3<f64>> = w.iter().map(|p| v3(p.tau)).collect();
        let traj = ManeuverTrajectory::from_waypoints(&times, &s, &tau, interpolation).map_err(|e| e.to_string())?;
        let total = traj.end();
        let seg = Segment::Table { traj, t0: now };
        let n = (Self::TABLE_SAMPLES_PER_INTERVAL * w.len().saturating_sub(1)).clamp(64, 64_000);
        if total > 0.0 {
            self.check_path(&seg, now, now + total, n, now)?;
            self.check_limits(&seg, now, now + total, n, now, "")?;
        }
        let cur = self.kinematics(now);
        let jump = ((cur.s - s[0]).norm_squared() + (cur.tau - tau[0]).norm_squared()).sqrt();
        let mut description = format!(
            "mission of {} waypoints ({interpolation}) over {} s",
            w.len(),
            fmt_num(total)
        );
        if jump > 1e-9 {
            description.push_str(&format!(
                "; note: starts with a jump of {jump:.6} in (s, tau) from the current state"
            ));
        }
        self.plan = Plan {
            segment: seg,
            t_end: now + total,
            s_goal: *s.last().unwrap(),
            tau_goal: *tau.last().unwrap(),
            description,
            phase: Phase::New,
            announce_accept: true,
        };
        Ok(self.poll_status(now).expect("a new plan reports ACCEPTED"))
    }
}

#[cfg(test)]
mod tests;
