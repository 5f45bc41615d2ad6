//! Trajectory segments of the maneuver parameters s(t), τ(t): holds, tables, goal transitions
//! (quintics built on formation_core's minimum-jerk [`smooth_transition`]), obstacle detours
//! (a transition plus smooth bumps chosen by the optimizer) and splices (the old plan until a
//! junction, a new one after).

use formation_core::maneuver::{smooth_transition, ManeuverSample, ManeuverTrajectory, SmoothTransition};
use nalgebra::Vector3;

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
    pub fn hold(s: Vector3<f64>, tau: Vector3<f64>) -> Self {
        let z = Vector3::zeros();
        Kinematics { s, tau, s_dot: z, tau_dot: z, s_ddot: z, tau_ddot: z }
    }

    pub fn sample(&self) -> ManeuverSample {
        ManeuverSample { s: self.s, tau: self.tau, s_dot: self.s_dot, tau_dot: self.tau_dot }
    }

    pub fn is_finite(&self) -> bool {
        [self.s, self.tau, self.s_dot, self.tau_dot, self.s_ddot, self.tau_ddot]
            .iter()
            .all(|v| v.iter().all(|x| x.is_finite()))
    }

    /// Whether every rate and acceleration is exactly zero.
    pub fn at_rest(&self) -> bool {
        [self.s_dot, self.tau_dot, self.s_ddot, self.tau_ddot].iter().all(|v| v.norm() == 0.0)
    }
}

/// The minimum-jerk quintic from (x0, v0, a0) at t0 to (x1, 0, 0) at t0 + T, per component of
/// (s, τ): x(u) = x0 + (x1 − x0) σ(u) + v0 T h_v(u) + a0 T² h_a(u), u = (t − t0)/T, with σ the
/// rest-to-rest blend of formation_core's [`smooth_transition`] and the Hermite corrections
/// h_v(u) = u (1 − u)³ (1 + 3u), h_a(u) = u² (1 − u)³ / 2 (zero value, rate and acceleration at
/// u = 1; unit rate resp. acceleration at u = 0). From rest it *is* the core's segment.
#[derive(Debug, Clone, PartialEq)]
pub struct Quintic {
    base: SmoothTransition,
    pub t0: f64,
    pub duration: f64,
    /// v0·T and a0·T² for (s, τ).
    v_s: Vector3<f64>,
    v_tau: Vector3<f64>,
    a_s: Vector3<f64>,
    a_tau: Vector3<f64>,
    goal_s: Vector3<f64>,
    goal_tau: Vector3<f64>,
}

impl Quintic {
    /// Minimum-jerk quintic with the given boundary conditions (`duration` > 0).
    pub fn new(start: &Kinematics, goal_s: Vector3<f64>, goal_tau: Vector3<f64>, t0: f64, duration: f64) -> Self {
        let t = duration;
        Quintic {
            base: smooth_transition((start.s, start.tau), (goal_s, goal_tau), t0, duration),
            t0,
            duration,
            v_s: start.s_dot * t,
            v_tau: start.tau_dot * t,
            a_s: start.s_ddot * (t * t),
            a_tau: start.tau_ddot * (t * t),
            goal_s,
            goal_tau,
        }
    }

    pub fn end(&self) -> f64 {
        self.t0 + self.duration
    }

    pub fn goal(&self) -> (Vector3<f64>, Vector3<f64>) {
        (self.goal_s, self.goal_tau)
    }

    pub fn eval(&self, t: f64) -> Kinematics {
        if t >= self.end() {
            return Kinematics::hold(self.goal_s, self.goal_tau);
        }
        let b = self.base.eval(t);
        let (s_dd, tau_dd) = self.base.eval_accel(t);
        let mut k =
            Kinematics { s: b.s, tau: b.tau, s_dot: b.s_dot, tau_dot: b.tau_dot, s_ddot: s_dd, tau_ddot: tau_dd };
        let u = ((t - self.t0) / self.duration).max(0.0);
        let w = 1.0 - u;
        // h_v = u w³ (1 + 3u) = u − 6u³ + 8u⁴ − 3u⁵; h_a = u² w³ / 2.
        let hv = u * w * w * w * (1.0 + 3.0 * u);
        let dhv = 1.0 + u * u * (-18.0 + u * (32.0 - 15.0 * u));
        let ddhv = u * (-36.0 + u * (96.0 - 60.0 * u));
        let ha = 0.5 * u * u * w * w * w;
        let dha = u * (1.0 + u * (-4.5 + u * (6.0 - 2.5 * u)));
        let ddha = 1.0 + u * (-9.0 + u * (18.0 - 10.0 * u));
        let (inv, inv2) = (1.0 / self.duration, 1.0 / (self.duration * self.duration));
        k.s += self.v_s * hv + self.a_s * ha;
        k.tau += self.v_tau * hv + self.a_tau * ha;
        k.s_dot += (self.v_s * dhv + self.a_s * dha) * inv;
        k.tau_dot += (self.v_tau * dhv + self.a_tau * dha) * inv;
        k.s_ddot += (self.v_s * ddhv + self.a_s * ddha) * inv2;
        k.tau_ddot += (self.v_tau * ddhv + self.a_tau * ddha) * inv2;
        k
    }
}

/// The compact C² bump b(x) = (1 − x²)³ on |x| < 1 (value, b', b''); zero with its first two
/// derivatives at |x| = 1, so adding bumps keeps a transition's C² junctions and rest ends.
pub fn bump(x: f64) -> (f64, f64, f64) {
    if !(x.abs() < 1.0) {
        return (0.0, 0.0, 0.0);
    }
    let q = 1.0 - x * x;
    (q * q * q, -6.0 * x * q * q, q * (30.0 * x * x - 6.0))
}

/// A goal transition plus Σ_j c_{c,j} b((u − u_j)/w) on the components c = s_x, s_y, τ_x, τ_y:
/// the shape of s(t), τ(t) the obstacle planner optimizes (Section "Navigation in Complex
/// Environments"). Bump centres u_j = (j + 1)/(K + 1), half-width w = 1/(K + 1), inside [0, 1].
#[derive(Debug, Clone, PartialEq)]
pub struct Detour {
    pub base: Quintic,
    /// coef[c][j], c = s_x, s_y, τ_x, τ_y.
    pub coef: [Vec<f64>; 4],
}

impl Detour {
    pub fn bumps(&self) -> usize {
        self.coef[0].len()
    }

    pub fn eval(&self, t: f64) -> Kinematics {
        let mut k = self.base.eval(t);
        let q = &self.base;
        if t >= q.end() || t < q.t0 {
            return k;
        }
        let n = self.bumps();
        let w = 1.0 / (n as f64 + 1.0);
        let u = (t - q.t0) / q.duration;
        let (d1, d2) = (1.0 / (w * q.duration), 1.0 / (w * q.duration).powi(2));
        for j in 0..n {
            let uj = (j as f64 + 1.0) * w;
            let (b, db, ddb) = bump((u - uj) / w);
            if b == 0.0 && db == 0.0 {
                continue;
            }
            for (c, coef) in self.coef.iter().enumerate() {
                let (v, dv, ddv) = (coef[j] * b, coef[j] * db * d1, coef[j] * ddb * d2);
                let (x, dx, ddx) = if c < 2 {
                    (&mut k.s, &mut k.s_dot, &mut k.s_ddot)
                } else {
                    (&mut k.tau, &mut k.tau_dot, &mut k.tau_ddot)
                };
                x[c % 2] += v;
                dx[c % 2] += dv;
                ddx[c % 2] += ddv;
            }
        }
        k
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
    /// A goal transition shaped around obstacles.
    Detour(Detour),
    /// `before` until `at`, `after` from `at` on (a plan swapped in at a future junction).
    Spliced { before: Box<Segment>, at: f64, after: Box<Segment> },
}

impl Segment {
    pub fn eval(&self, t: f64) -> Kinematics {
        match self {
            Segment::Hold { s, tau } => Kinematics::hold(*s, *tau),
            Segment::Table { traj, t0 } => {
                let m = traj.eval(t - t0);
                let (s_ddot, tau_ddot) = traj.eval_accel(t - t0);
                Kinematics { s: m.s, tau: m.tau, s_dot: m.s_dot, tau_dot: m.tau_dot, s_ddot, tau_ddot }
            }
            Segment::Transition(q) => q.eval(t),
            Segment::Detour(d) => d.eval(t),
            Segment::Spliced { before, at, after } => {
                if t < *at {
                    before.eval(t)
                } else {
                    after.eval(t)
                }
            }
        }
    }

    /// The interval on which the segment moves (None for a hold).
    pub fn span(&self) -> Option<(f64, f64)> {
        match self {
            Segment::Hold { .. } => None,
            Segment::Table { traj, t0 } => Some((t0 + traj.start(), t0 + traj.end())),
            Segment::Transition(q) => Some((q.t0, q.end())),
            Segment::Detour(d) => Some((d.base.t0, d.base.end())),
            Segment::Spliced { after, .. } => after.span(),
        }
    }

    /// Times inside (a, b) where the acceleration may jump (PCHIP knots), for the peak search.
    pub fn kinks(&self) -> Vec<f64> {
        match self {
            Segment::Table { traj, t0 } => traj.times().iter().map(|k| t0 + k).collect(),
            Segment::Spliced { before, at, after } => {
                let mut v = before.kinks();
                v.push(*at);
                v.extend(after.kinks());
                v
            }
            _ => vec![],
        }
    }

    /// What is still relevant from `t` on: a splice whose junction has passed is its `after`.
    pub fn from_time(self, t: f64) -> Segment {
        match self {
            Segment::Spliced { at, after, .. } if at <= t => after.from_time(t),
            Segment::Spliced { before, at, after } => {
                Segment::Spliced { before: Box::new(before.from_time(t)), at, after }
            }
            s => s,
        }
    }
}
