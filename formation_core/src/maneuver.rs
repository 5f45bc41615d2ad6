//! Maneuver parameters s(t), τ(t) over time (Section "A Simulation Example", Table "Key maneuver
//! parameters").
//!
//! A maneuver table has rows `t, s_x, τ_x, s_y, τ_y, s_φ, τ_φ` (the paper's column order);
//! internally s = (s_x, s_y, s_φ) and τ = (τ_x, τ_y, τ_φ). Each of the six columns is interpolated
//! on its own, either by a **natural cubic spline** (the paper's "cubic spline interpolation";
//! C², zero second derivative at both ends) or by **PCHIP** (Fritsch–Carlson monotone piecewise
//! cubic Hermite, exactly as scipy's `PchipInterpolator`, including its one-sided three-point
//! end-slope rule). NOTES.md: the natural spline overshoots the table (s_x(27.5) < 0), PCHIP does
//! not.
//!
//! Outside the table the parameters are held constant (value of the first/last row) with zero
//! derivative. A one-row table is a constant maneuver (stationary leaders).
//!
//! [`smooth_transition`] builds a quintic (minimum-jerk) segment between two maneuver states with
//! zero velocity and acceleration at both ends, for the planner's `ManeuverGoal` transitions.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::config::{Interpolation, ScenarioSpec};
use crate::error::{FormationError, Result};

/// The maneuver parameters and their time derivatives at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ManeuverSample {
    /// s = (s_x, s_y, s_φ)
    pub s: Vector3<f64>,
    /// τ = (τ_x, τ_y, τ_φ)
    pub tau: Vector3<f64>,
    pub s_dot: Vector3<f64>,
    pub tau_dot: Vector3<f64>,
}

impl ManeuverSample {
    /// A maneuver held at (s, τ): zero derivatives.
    pub fn constant(s: Vector3<f64>, tau: Vector3<f64>) -> Self {
        ManeuverSample { s, tau, s_dot: Vector3::zeros(), tau_dot: Vector3::zeros() }
    }
}

/// Anything that yields maneuver parameters over time (a table, a transition, a planner's mix).
pub trait Maneuver {
    fn eval(&self, t: f64) -> ManeuverSample;
}

/// A planner sample as the nodes receive it (formation_msgs/ManeuverState): s, τ and their rates
/// valid at `stamp` (seconds).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StampedManeuver {
    pub stamp: f64,
    pub s: Vector3<f64>,
    pub tau: Vector3<f64>,
    pub s_dot: Vector3<f64>,
    pub tau_dot: Vector3<f64>,
}

impl StampedManeuver {
    /// The sample carried to time `t` by first-order extrapolation (rates held).
    pub fn at(&self, t: f64) -> StampedManeuver {
        let dt = t - self.stamp;
        StampedManeuver { stamp: t, s: self.s + self.s_dot * dt, tau: self.tau + self.tau_dot * dt, ..*self }
    }

    pub fn is_finite(&self) -> bool {
        self.stamp.is_finite()
            && [self.s, self.tau, self.s_dot, self.tau_dot].iter().all(|v| v.iter().all(|x| x.is_finite()))
    }

    /// The sample carried to `t` when the planner may be silent: first-order extrapolation for at
    /// most `horizon` s past the stamp, then held (s, τ constant, rates zero) — the formation holds
    /// the last maneuver state instead of drifting on an old rate.
    pub fn at_held(&self, t: f64, horizon: f64) -> StampedManeuver {
        if t - self.stamp <= horizon {
            return self.at(t);
        }
        let end = self.at(self.stamp + horizon.max(0.0));
        StampedManeuver { stamp: t, s_dot: Vector3::zeros(), tau_dot: Vector3::zeros(), ..end }
    }
}

/// Re-joining a planner after holding: from the held state `from` (constant) to the planner's
/// samples along a minimum-jerk blend over `duration` s starting at `t0`, so that g* and ġ*
/// stay continuous when a restarted planner's trajectory is elsewhere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rejoin {
    pub from: StampedManeuver,
    pub t0: f64,
    pub duration: f64,
}

impl Rejoin {
    /// The blended sample at `to.stamp` (`to`: the planner's sample carried to that time).
    pub fn blend(&self, to: &StampedManeuver) -> StampedManeuver {
        let u = ((to.stamp - self.t0) / self.duration).clamp(0.0, 1.0);
        let sigma = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
        let dsigma = if u >= 1.0 { 0.0 } else { 30.0 * u * u * (1.0 - u) * (1.0 - u) / self.duration };
        let (ds, dtau) = (to.s - self.from.s, to.tau - self.from.tau);
        StampedManeuver {
            stamp: to.stamp,
            s: self.from.s + ds * sigma,
            tau: self.from.tau + dtau * sigma,
            s_dot: ds * dsigma + to.s_dot * sigma,
            tau_dot: dtau * dsigma + to.tau_dot * sigma,
        }
    }

    pub fn done(&self, t: f64) -> bool {
        t >= self.t0 + self.duration
    }
}

/// One interpolated column: a piecewise cubic `y = a + b·dt + c·dt² + d·dt³` on `[x_i, x_{i+1}]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    x: Vec<f64>,
    /// coef[i] = [a, b, c, d] of interval i (empty for a one-point curve)
    coef: Vec<[f64; 4]>,
    /// y at the knots (the table values)
    y: Vec<f64>,
}

impl Curve {
    /// Natural cubic spline through (x, y) (second derivative zero at both ends). Two points give
    /// the straight line, one point a constant. `x` strictly increasing, same length as `y`.
    pub fn natural_cubic(x: &[f64], y: &[f64]) -> Curve {
        let n = x.len();
        assert_eq!(n, y.len());
        if n < 2 {
            return Curve { x: x.to_vec(), coef: vec![], y: y.to_vec() };
        }
        let h: Vec<f64> = (0..n - 1).map(|i| x[i + 1] - x[i]).collect();
        let m: Vec<f64> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / h[i]).collect();
        // Second derivatives M_0..M_{n-1}, M_0 = M_{n-1} = 0; interior rows:
        // h_{i-1} M_{i-1} + 2(h_{i-1}+h_i) M_i + h_i M_{i+1} = 6 (m_i − m_{i-1}).
        let mut mm = vec![0.0; n];
        if n > 2 {
            let k = n - 2;
            let mut diag = vec![0.0; k];
            let mut rhs = vec![0.0; k];
            let mut sup = vec![0.0; k];
            let mut sub = vec![0.0; k];
            for r in 0..k {
                let i = r + 1;
                diag[r] = 2.0 * (h[i - 1] + h[i]);
                rhs[r] = 6.0 * (m[i] - m[i - 1]);
                sub[r] = h[i - 1];
                sup[r] = h[i];
            }
            // Thomas algorithm (diagonally dominant: stable without pivoting).
            for r in 1..k {
                let f = sub[r] / diag[r - 1];
                diag[r] -= f * sup[r - 1];
                rhs[r] -= f * rhs[r - 1];
            }
            let mut sol = vec![0.0; k];
            sol[k - 1] = rhs[k - 1] / diag[k - 1];
            for r in (0..k - 1).rev() {
                sol[r] = (rhs[r] - sup[r] * sol[r + 1]) / diag[r];
            }
            mm[1..(k + 1)].copy_from_slice(&sol);
        }
        let coef = (0..n - 1)
            .map(|i| {
                let b = m[i] - h[i] * (2.0 * mm[i] + mm[i + 1]) / 6.0;
                [y[i], b, mm[i] / 2.0, (mm[i + 1] - mm[i]) / (6.0 * h[i])]
            })
            .collect();
        Curve { x: x.to_vec(), coef, y: y.to_vec() }
    }

    /// PCHIP (Fritsch–Carlson), slopes exactly as scipy.interpolate.PchipInterpolator:
    /// interior slope 0 where the secants change sign or one is zero, else the weighted harmonic
    /// mean `(w1+w2)/d = w1/m_{k-1} + w2/m_k`, w1 = 2h_k + h_{k-1}, w2 = h_k + 2h_{k-1};
    /// end slopes by the one-sided three-point formula `((2h0+h1)m0 − h0 m1)/(h0+h1)`, set to 0 if
    /// its sign differs from m0's, and to 3·m0 if m0, m1 differ in sign and |d| > 3|m0|.
    /// Two points give the straight line, one point a constant.
    pub fn pchip(x: &[f64], y: &[f64]) -> Curve {
        let n = x.len();
        assert_eq!(n, y.len());
        if n < 2 {
            return Curve { x: x.to_vec(), coef: vec![], y: y.to_vec() };
        }
        let h: Vec<f64> = (0..n - 1).map(|i| x[i + 1] - x[i]).collect();
        let m: Vec<f64> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / h[i]).collect();
        let mut d = vec![0.0; n];
        if n == 2 {
            d[0] = m[0];
            d[1] = m[0];
        } else {
            let sign = |v: f64| -> i8 {
                if v > 0.0 {
                    1
                } else if v < 0.0 {
                    -1
                } else {
                    0
                }
            };
            for k in 1..n - 1 {
                let (m0, m1) = (m[k - 1], m[k]);
                if sign(m0) != sign(m1) || m0 == 0.0 || m1 == 0.0 {
                    d[k] = 0.0;
                } else {
                    let w1 = 2.0 * h[k] + h[k - 1];
                    let w2 = h[k] + 2.0 * h[k - 1];
                    d[k] = (w1 + w2) / (w1 / m0 + w2 / m1);
                }
            }
            let edge = |h0: f64, h1: f64, m0: f64, m1: f64| -> f64 {
                let dd = ((2.0 * h0 + h1) * m0 - h0 * m1) / (h0 + h1);
                if sign(dd) != sign(m0) {
                    0.0
                } else if sign(m0) != sign(m1) && dd.abs() > 3.0 * m0.abs() {
                    3.0 * m0
                } else {
                    dd
                }
            };
            d[0] = edge(h[0], h[1], m[0], m[1]);
            d[n - 1] = edge(h[n - 2], h[n - 3], m[n - 2], m[n - 3]);
        }
        let coef = (0..n - 1)
            .map(|i| {
                let c = (3.0 * m[i] - 2.0 * d[i] - d[i + 1]) / h[i];
                let dd = (d[i] + d[i + 1] - 2.0 * m[i]) / (h[i] * h[i]);
                [y[i], d[i], c, dd]
            })
            .collect();
        Curve { x: x.to_vec(), coef, y: y.to_vec() }
    }

    pub fn build(kind: Interpolation, x: &[f64], y: &[f64]) -> Curve {
        match kind {
            Interpolation::NaturalCubic => Curve::natural_cubic(x, y),
            Interpolation::Pchip => Curve::pchip(x, y),
        }
    }

    fn locate(&self, t: f64) -> Option<(usize, f64)> {
        // None: outside (or a constant curve).
        if self.coef.is_empty() || t.is_nan() || t < self.x[0] || t > *self.x.last().unwrap() {
            return None;
        }
        // Interval i with x[i] <= t (the last interval includes its right end).
        let i = match self.x.partition_point(|&xi| xi <= t) {
            0 => 0,
            p => (p - 1).min(self.coef.len() - 1),
        };
        Some((i, t - self.x[i]))
    }

    fn clamp_value(&self, t: f64) -> f64 {
        if t > *self.x.last().unwrap() {
            *self.y.last().unwrap()
        } else {
            self.y[0]
        }
    }

    /// Value at t (held constant outside the knots).
    pub fn value(&self, t: f64) -> f64 {
        self.eval(t).0
    }

    /// (value, first derivative, second derivative) at t; derivatives are zero outside the knots.
    pub fn eval(&self, t: f64) -> (f64, f64, f64) {
        match self.locate(t) {
            None => (self.clamp_value(t), 0.0, 0.0),
            Some((i, dt)) => {
                let [a, b, c, d] = self.coef[i];
                (a + dt * (b + dt * (c + dt * d)), b + dt * (2.0 * c + 3.0 * dt * d), 2.0 * c + 6.0 * d * dt)
            }
        }
    }

    /// Third derivative inside interval `i` (constant there).
    pub fn third_derivative(&self, i: usize) -> f64 {
        6.0 * self.coef[i][3]
    }

    pub fn knots(&self) -> &[f64] {
        &self.x
    }
}

/// s(t), τ(t) interpolated from a maneuver table.
#[derive(Debug, Clone, PartialEq)]
pub struct ManeuverTrajectory {
    interpolation: Interpolation,
    /// s_x, s_y, s_φ
    s: [Curve; 3],
    /// τ_x, τ_y, τ_φ
    tau: [Curve; 3],
    times: Vec<f64>,
}

impl ManeuverTrajectory {
    /// From a scenario's table (`t, s_x, τ_x, s_y, τ_y, s_φ, τ_φ` per row).
    pub fn from_scenario(scenario: &ScenarioSpec) -> Result<Self> {
        let times: Vec<f64> = scenario.table.iter().map(|r| r[0].0).collect();
        let s: Vec<Vector3<f64>> = scenario.table.iter().map(|r| Vector3::new(r[1].0, r[3].0, r[5].0)).collect();
        let tau: Vec<Vector3<f64>> = scenario.table.iter().map(|r| Vector3::new(r[2].0, r[4].0, r[6].0)).collect();
        Self::from_waypoints(&times, &s, &tau, scenario.interpolation).map_err(|e| match e {
            FormationError::Invalid { item, message } => {
                FormationError::Invalid { item: format!("scenario.table: {item}"), message }
            }
            other => other,
        })
    }

    /// From waypoints: strictly increasing finite times, one (s, τ) per time.
    pub fn from_waypoints(
        times: &[f64],
        s: &[Vector3<f64>],
        tau: &[Vector3<f64>],
        interpolation: Interpolation,
    ) -> Result<Self> {
        let bad = |item: String, message: String| Err(FormationError::Invalid { item, message });
        if times.is_empty() {
            return bad("waypoints".into(), "no waypoints".into());
        }
        if s.len() != times.len() || tau.len() != times.len() {
            return bad(
                "waypoints".into(),
                format!("{} times but {} s and {} tau values", times.len(), s.len(), tau.len()),
            );
        }
        for (r, &t) in times.iter().enumerate() {
            if !t.is_finite() || s[r].iter().chain(tau[r].iter()).any(|v| !v.is_finite()) {
                return bad(format!("row {r}"), "not finite".into());
            }
            if r > 0 && t <= times[r - 1] {
                return bad(format!("row {r}"), format!("time {t} does not increase"));
            }
        }
        let col = |v: &[Vector3<f64>], c: usize| -> Curve {
            let y: Vec<f64> = v.iter().map(|p| p[c]).collect();
            Curve::build(interpolation, times, &y)
        };
        Ok(ManeuverTrajectory {
            interpolation,
            s: [col(s, 0), col(s, 1), col(s, 2)],
            tau: [col(tau, 0), col(tau, 1), col(tau, 2)],
            times: times.to_vec(),
        })
    }

    /// A constant maneuver.
    pub fn constant(s: Vector3<f64>, tau: Vector3<f64>) -> Self {
        Self::from_waypoints(&[0.0], &[s], &[tau], Interpolation::NaturalCubic).expect("finite constant")
    }

    pub fn eval(&self, t: f64) -> ManeuverSample {
        let mut out = ManeuverSample::constant(Vector3::zeros(), Vector3::zeros());
        for c in 0..3 {
            let (v, dv, _) = self.s[c].eval(t);
            out.s[c] = v;
            out.s_dot[c] = dv;
            let (v, dv, _) = self.tau[c].eval(t);
            out.tau[c] = v;
            out.tau_dot[c] = dv;
        }
        out
    }

    /// Second derivatives (s̈, τ̈) at t (zero outside the table).
    pub fn eval_accel(&self, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let mut a = (Vector3::zeros(), Vector3::zeros());
        for c in 0..3 {
            a.0[c] = self.s[c].eval(t).2;
            a.1[c] = self.tau[c].eval(t).2;
        }
        a
    }

    /// First table time.
    pub fn start(&self) -> f64 {
        self.times[0]
    }

    /// Last table time.
    pub fn end(&self) -> f64 {
        *self.times.last().unwrap()
    }

    pub fn times(&self) -> &[f64] {
        &self.times
    }

    pub fn interpolation(&self) -> Interpolation {
        self.interpolation
    }

    /// The column curves: `s[c]` for s_x, s_y, s_φ; `tau[c]` for τ_x, τ_y, τ_φ.
    pub fn s_curve(&self, c: usize) -> &Curve {
        &self.s[c]
    }
    pub fn tau_curve(&self, c: usize) -> &Curve {
        &self.tau[c]
    }
}

impl Maneuver for ManeuverTrajectory {
    fn eval(&self, t: f64) -> ManeuverSample {
        ManeuverTrajectory::eval(self, t)
    }
}

/// A quintic (minimum-jerk) transition from (s, τ) to (s', τ') over [t0, t0 + duration]:
/// p(t) = from + (to − from)·σ(u), u = (t − t0)/duration, σ(u) = 10u³ − 15u⁴ + 6u⁵ (zero velocity
/// and acceleration at both ends). Before t0 it holds `from`, after the end `to`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SmoothTransition {
    pub from_s: Vector3<f64>,
    pub from_tau: Vector3<f64>,
    pub to_s: Vector3<f64>,
    pub to_tau: Vector3<f64>,
    pub t0: f64,
    pub duration: f64,
}

/// See [`SmoothTransition`]. A non-positive duration jumps to `to` at t0.
pub fn smooth_transition(
    from: (Vector3<f64>, Vector3<f64>),
    to: (Vector3<f64>, Vector3<f64>),
    t0: f64,
    duration: f64,
) -> SmoothTransition {
    SmoothTransition { from_s: from.0, from_tau: from.1, to_s: to.0, to_tau: to.1, t0, duration }
}

impl SmoothTransition {
    /// (σ, σ'/T, σ''/T²) at t.
    fn blend(&self, t: f64) -> (f64, f64, f64) {
        if t < self.t0 {
            return (0.0, 0.0, 0.0);
        }
        if !(self.duration > 0.0) || t >= self.t0 + self.duration {
            return (1.0, 0.0, 0.0);
        }
        let dur = self.duration;
        let u = (t - self.t0) / dur;
        let u2 = u * u;
        let sigma = u2 * u * (10.0 - 15.0 * u + 6.0 * u2);
        let dsigma = 30.0 * u2 * (1.0 - u) * (1.0 - u) / dur;
        let ddsigma = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (dur * dur);
        (sigma, dsigma, ddsigma)
    }

    pub fn eval(&self, t: f64) -> ManeuverSample {
        let (b, db, _) = self.blend(t);
        let ds = self.to_s - self.from_s;
        let dt = self.to_tau - self.from_tau;
        ManeuverSample { s: self.from_s + ds * b, tau: self.from_tau + dt * b, s_dot: ds * db, tau_dot: dt * db }
    }

    /// Second derivatives (s̈, τ̈) at t.
    pub fn eval_accel(&self, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let (_, _, dd) = self.blend(t);
        ((self.to_s - self.from_s) * dd, (self.to_tau - self.from_tau) * dd)
    }

    pub fn end(&self) -> f64 {
        self.t0 + self.duration.max(0.0)
    }
}

impl Maneuver for SmoothTransition {
    fn eval(&self, t: f64) -> ManeuverSample {
        SmoothTransition::eval(self, t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn example() -> ScenarioSpec {
        let text =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../config/paper_example.yaml")).unwrap();
        // Only the table matters here: read the scenario section without its `initial` entry.
        let mut v: serde_yaml::Value = serde_yaml::from_str(&text).unwrap();
        let sc = v.get_mut("scenario").unwrap().as_mapping_mut().unwrap();
        sc.remove("initial");
        serde_yaml::from_value(serde_yaml::Value::Mapping(sc.clone())).unwrap()
    }

    fn traj(kind: Interpolation) -> ManeuverTrajectory {
        let mut sc = example();
        sc.interpolation = kind;
        ManeuverTrajectory::from_scenario(&sc).unwrap()
    }

    #[test]
    fn both_interpolate_the_table() {
        let sc = example();
        for kind in [Interpolation::NaturalCubic, Interpolation::Pchip] {
            let tr = traj(kind);
            for row in &sc.table {
                let m = tr.eval(row[0].0);
                let want_s = Vector3::new(row[1].0, row[3].0, row[5].0);
                let want_t = Vector3::new(row[2].0, row[4].0, row[6].0);
                assert!((m.s - want_s).norm() < 1e-12, "{kind} s at {}", row[0].0);
                assert!((m.tau - want_t).norm() < 1e-12, "{kind} tau at {}", row[0].0);
            }
        }
    }

    #[test]
    fn natural_spline_is_c2_with_natural_ends() {
        let tr = traj(Interpolation::NaturalCubic);
        let eps = 1e-9;
        for c in 0..3 {
            for curve in [tr.s_curve(c), tr.tau_curve(c)] {
                let x = curve.knots();
                for &k in &x[1..x.len() - 1] {
                    let (v0, d0, a0) = curve.eval(k - eps);
                    let (v1, d1, a1) = curve.eval(k + eps);
                    assert!((v0 - v1).abs() < 1e-7, "C0 at {k}");
                    assert!((d0 - d1).abs() < 1e-6, "C1 at {k}: {d0} vs {d1}");
                    assert!((a0 - a1).abs() < 1e-6, "C2 at {k}: {a0} vs {a1}");
                }
                let (_, _, a_start) = curve.eval(x[0]);
                let (_, _, a_end) = curve.eval(*x.last().unwrap());
                assert!(a_start.abs() < 1e-12 && a_end.abs() < 1e-12, "natural ends");
                // not trivially linear: some third derivative jump exists for a non-constant column
            }
        }
    }

    #[test]
    fn derivative_matches_finite_difference() {
        for kind in [Interpolation::NaturalCubic, Interpolation::Pchip] {
            let tr = traj(kind);
            for &t in &[0.3, 4.9, 7.2, 12.5, 27.5, 33.3, 44.0] {
                let h = 1e-6;
                let fd_s = (tr.eval(t + h).s - tr.eval(t - h).s) / (2.0 * h);
                let fd_t = (tr.eval(t + h).tau - tr.eval(t - h).tau) / (2.0 * h);
                let m = tr.eval(t);
                assert!((fd_s - m.s_dot).norm() < 1e-5, "{kind} s_dot at {t}");
                assert!((fd_t - m.tau_dot).norm() < 1e-5, "{kind} tau_dot at {t}");
            }
        }
    }

    #[test]
    fn clamped_outside_the_table() {
        let tr = traj(Interpolation::NaturalCubic);
        let a = tr.eval(-3.0);
        assert_eq!(a.s, Vector3::new(5.0, 2.5, 1.0));
        assert_eq!(a.tau, Vector3::new(-47.0, 4.0, 0.0));
        assert_eq!(a.s_dot, Vector3::zeros());
        let b = tr.eval(100.0);
        assert_eq!(b.s, Vector3::new(2.0, 2.0, 1.0));
        assert_eq!(b.tau_dot, Vector3::zeros());
        assert_eq!((tr.start(), tr.end()), (0.0, 45.0));
    }

    #[test]
    fn single_row_is_constant() {
        let s = Vector3::new(1.0, 2.0, 0.5);
        let tau = Vector3::new(3.0, -1.0, 0.1);
        for kind in [Interpolation::NaturalCubic, Interpolation::Pchip] {
            let tr = ManeuverTrajectory::from_waypoints(&[2.0], &[s], &[tau], kind).unwrap();
            for t in [-1.0, 2.0, 5.0] {
                let m = tr.eval(t);
                assert_eq!((m.s, m.tau, m.s_dot, m.tau_dot), (s, tau, Vector3::zeros(), Vector3::zeros()));
            }
        }
    }

    #[test]
    fn rejects_bad_waypoints() {
        let v = Vector3::zeros();
        assert!(ManeuverTrajectory::from_waypoints(&[], &[], &[], Interpolation::Pchip).is_err());
        assert!(ManeuverTrajectory::from_waypoints(&[1.0, 1.0], &[v, v], &[v, v], Interpolation::Pchip).is_err());
        assert!(ManeuverTrajectory::from_waypoints(&[1.0, 2.0], &[v], &[v, v], Interpolation::Pchip).is_err());
        let nan = Vector3::new(f64::NAN, 0.0, 0.0);
        assert!(ManeuverTrajectory::from_waypoints(&[1.0], &[nan], &[v], Interpolation::Pchip).is_err());
    }

    #[test]
    fn pchip_is_monotone_and_does_not_overshoot() {
        // monotone data (uneven spacing)
        let x = [0.0, 1.0, 1.5, 4.0, 5.0, 9.0];
        let y = [0.0, 0.1, 3.0, 3.2, 7.0, 7.0];
        let c = Curve::pchip(&x, &y);
        let mut last = f64::NEG_INFINITY;
        for i in 0..=9000 {
            let t = i as f64 * 1e-3;
            let (v, d, _) = c.eval(t);
            assert!(v >= last - 1e-12, "not monotone at {t}");
            assert!(d >= -1e-12, "negative slope at {t}");
            last = v;
        }
        // no overshoot on the paper's table: every interval stays between its end values
        let tr = traj(Interpolation::Pchip);
        for col in 0..3 {
            for curve in [tr.s_curve(col), tr.tau_curve(col)] {
                let x = curve.knots();
                for w in x.windows(2) {
                    let (a, b) = (curve.value(w[0]), curve.value(w[1]));
                    let (lo, hi) = (a.min(b), a.max(b));
                    for i in 0..=200 {
                        let t = w[0] + (w[1] - w[0]) * i as f64 / 200.0;
                        let v = curve.value(t);
                        assert!(v >= lo - 1e-12 && v <= hi + 1e-12, "overshoot at {t}: {v} not in [{lo},{hi}]");
                    }
                }
            }
        }
        // linear data is reproduced exactly, including the end slopes
        let c = Curve::pchip(&[0.0, 1.0, 3.0], &[1.0, 3.0, 7.0]);
        for t in [0.0, 0.4, 2.2, 3.0] {
            let (v, d, _) = c.eval(t);
            assert!((v - (1.0 + 2.0 * t)).abs() < 1e-12 && (d - 2.0).abs() < 1e-12);
        }
    }

    #[test]
    fn pchip_matches_scipy() {
        // scipy.interpolate.PchipInterpolator([0, 1, 2, 4, 5], [0, 1, 0, 2, 2.5]) derivatives at
        // the knots, worked by hand from scipy's rules: interior k=1: m=(1,-1) → 0; k=2: m=(-1,1)
        // → 0; k=3: m=(1, 0.5), h=(2,1): w1=2+2=4, w2=1+4=5, 9/(4/1+5/0.5)=9/14.
        // ends: d0 = ((2+1)·1 − 1·(−1))/2 = 2 (same sign as m0, m0 m1 differ in sign, |2| ≤ 3) → 2;
        // d4 = ((2·1+2)·0.5 − 1·1)/3 = 1/3 → 1/3.
        let c = Curve::pchip(&[0.0, 1.0, 2.0, 4.0, 5.0], &[0.0, 1.0, 0.0, 2.0, 2.5]);
        let want = [2.0, 0.0, 0.0, 9.0 / 14.0, 1.0 / 3.0];
        for (k, &x) in [0.0, 1.0, 2.0, 4.0, 5.0].iter().enumerate() {
            // right-side derivative at the knot (the left end of interval k) and left-side at the end
            let d = if k < 4 { c.coef[k][1] } else { c.eval(5.0).1 };
            assert!((d - want[k]).abs() < 1e-12, "slope at {x}: {d} vs {}", want[k]);
        }
        // end rule with the 3·m0 limiter: m0 = 1, m1 = −10, h = (1, 1): d = (3 + 10)/2 = 6.5 > 3 → 3
        let c = Curve::pchip(&[0.0, 1.0, 2.0], &[0.0, 1.0, -9.0]);
        assert!((c.coef[0][1] - 3.0).abs() < 1e-12);
        // end rule sign flip: m0 = 1, m1 = 5: d = (3 − 5)/2 = −1 → 0
        let c = Curve::pchip(&[0.0, 1.0, 2.0], &[0.0, 1.0, 6.0]);
        assert!(c.coef[0][1].abs() < 1e-12);
    }

    #[test]
    fn notes_claim_natural_overshoots_pchip_does_not() {
        let nat = traj(Interpolation::NaturalCubic).eval(27.5).s.x;
        let pch = traj(Interpolation::Pchip).eval(27.5).s.x;
        assert!(nat < 0.0, "natural s_x(27.5) = {nat}");
        assert!(pch.abs() < 1e-12, "pchip s_x(27.5) = {pch}");
        // s_x during the "pure translation" (5..10 s) reaches ~0.4 with the natural spline
        let tr = traj(Interpolation::NaturalCubic);
        let peak = (0..=500).map(|i| tr.eval(5.0 + i as f64 * 0.01).s.x.abs()).fold(0.0, f64::max);
        assert!(peak > 0.3, "natural spline peak |s_x| on [5,10] = {peak}");
        let tp = traj(Interpolation::Pchip);
        let peak = (0..=500).map(|i| tp.eval(5.0 + i as f64 * 0.01).s.x.abs()).fold(0.0, f64::max);
        assert!(peak < 1e-12);
    }

    #[test]
    fn smooth_transition_has_zero_rate_and_accel_at_ends() {
        let from = (Vector3::new(1.0, 2.0, 0.0), Vector3::new(0.0, 0.0, 0.5));
        let to = (Vector3::new(3.0, -1.0, 1.0), Vector3::new(10.0, 5.0, -0.5));
        let tr = smooth_transition(from, to, 2.0, 4.0);
        for t in [0.0, 2.0] {
            let m = tr.eval(t);
            assert!((m.s - from.0).norm() < 1e-14 && (m.tau - from.1).norm() < 1e-14);
            assert!(m.s_dot.norm() < 1e-14 && m.tau_dot.norm() < 1e-14);
            let (a, b) = tr.eval_accel(t);
            assert!(a.norm() < 1e-14 && b.norm() < 1e-14);
        }
        for t in [6.0, 9.0] {
            let m = tr.eval(t);
            assert!((m.s - to.0).norm() < 1e-14 && (m.tau - to.1).norm() < 1e-14);
            assert!(m.s_dot.norm() < 1e-14);
            let (a, _) = tr.eval_accel(t);
            assert!(a.norm() < 1e-14);
        }
        let mid = tr.eval(4.0);
        assert!((mid.s - (from.0 + to.0) / 2.0).norm() < 1e-12);
        // peak speed of a minimum-jerk segment: 15/8 · Δ / T at the middle
        assert!((mid.tau_dot.x - 15.0 / 8.0 * 10.0 / 4.0).abs() < 1e-12);
        // derivative consistent with finite differences
        for t in [2.5, 3.7, 5.9] {
            let h = 1e-6;
            let fd = (tr.eval(t + h).tau - tr.eval(t - h).tau) / (2.0 * h);
            assert!((fd - tr.eval(t).tau_dot).norm() < 1e-6);
            let fd = (tr.eval(t + h).s_dot - tr.eval(t - h).s_dot) / (2.0 * h);
            assert!((fd - tr.eval_accel(t).0).norm() < 1e-5);
        }
        assert_eq!(tr.end(), 6.0);
    }
}
