//! The constraints of the paper's Section "Discussions for Practical Scenarios", checked along a
//! whole plan: collision avoidance (eq:collision_constraint), sensing range
//! (eq:range_constraint), speed and acceleration (eq:vel_constraint, eq:acc_constraint), static
//! obstacles (eq:obstacle_constraint) and the attitude range (Section "Scaling and Translation of
//! an Attitude Formation"). A failure is a [`Violation`] naming the constraint, the agents / edge
//! / obstacle, the time and the value.
//!
//! Distances are checked on samples h apart with a margin covering the values between samples:
//! f(t) ≥ f(t_k) − (h/2)|f'(t_k)| − (h²/8)·f''_max (f''_max bounded from the samples, factor
//! 1.25), so a plan accepted here meets the constraint at every instant, not only at the samples.
//! Speed and acceleration peaks are found by sampling plus golden-section refinement.
//!
//! Physical constraints by default ([`constraints_of_file`]): a formation file always gets a
//! safety radius r and a sensing range r_max. A parameter > 0 wins; then the scenario's
//! `constraints:`; then (r only) a footprint radius declared in the file's `platform:`; else the
//! documented default of formation_core::shapes::physical_constraints, with a warning: r = the
//! platform footprint radius (formation_core::platform::DEFAULT_FOOTPRINT_RADIUS = 0.25 m),
//! reduced to 0.4 × the closest nominal pair when the nominal shape is tighter; r_max = 1.25 ×
//! the longest sensing edge of the file's own maneuver (nominal edges, scenario table, scenario
//! goal). So a goal collapsing the team or stretching its sensing edges beyond what the file's
//! own maneuver needs is always rejected; never "no check".

// `!(x < bound)` is deliberate: it rejects NaN, which `x >= bound` would let through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use std::fmt;

use formation_core::config::FormationFile;
use formation_core::shapes::physical_constraints;
use nalgebra::Vector2;

use crate::error::{PlannerError, Result as PlannerResult};
use crate::nominal::Nominal;
use crate::obstacles::ConvexPolygon;
use crate::segment::{Kinematics, Segment};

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

/// Every constraint a plan must meet (unset = not enforced).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Constraints {
    pub limits: Limits,
    /// r of eq:collision_constraint: every pair of targets stays ≥ 2r apart.
    pub safety_radius: Option<f64>,
    /// r_max of eq:range_constraint: every sensing edge stays ≤ r_max long.
    pub sensing_range: Option<f64>,
    /// r_a of eq:obstacle_constraint: every target stays ≥ r_a from every obstacle.
    pub obstacle_margin: f64,
    pub obstacles: Vec<ConvexPolygon>,
}

impl Constraints {
    /// Whether a duration-independent geometric constraint is set (collision, range, obstacles).
    pub fn geometric(&self) -> bool {
        self.safety_radius.is_some() || self.sensing_range.is_some() || !self.obstacles.is_empty()
    }
}

/// Constraint values given as node parameters (each wins over the file when set).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ConstraintOverrides {
    pub limits: Limits,
    pub safety_radius: Option<f64>,
    pub sensing_range: Option<f64>,
    pub obstacle_margin: Option<f64>,
}

/// The planner's constraints for `file` with scaling direction `theta` (the resolved θ): every
/// value from `overrides`, else from the scenario's `constraints:` and `obstacles:`, else the
/// defaults of the module documentation. The second value lists one warning per default used
/// (for the node's log).
pub fn constraints_of_file(
    file: &FormationFile,
    theta: f64,
    overrides: &ConstraintOverrides,
) -> PlannerResult<(Constraints, Vec<String>)> {
    let sc = file.scenario.as_ref().and_then(|s| s.constraints).unwrap_or_default();
    let obstacles = match &file.scenario {
        Some(s) => s
            .obstacles
            .iter()
            .enumerate()
            .map(|(k, o)| ConvexPolygon::from_spec(k, o))
            .collect::<PlannerResult<Vec<_>>>()?,
        None => vec![],
    };
    let mut warnings = Vec::new();
    let declared_r = overrides
        .safety_radius
        .or(sc.safety_radius)
        .or_else(|| file.platform.footprint_declared().then(|| file.platform.footprint_radius(&file.agent_ids())));
    let declared_range = overrides.sensing_range.or(sc.sensing_range);
    let (safety_radius, sensing_range) = match (declared_r, declared_range) {
        (Some(r), Some(rmax)) => (r, rmax),
        _ => {
            let pc = physical_constraints(file, theta)
                .map_err(|e| PlannerError::Config(format!("default physical constraints: {e}")))?;
            let r = declared_r.unwrap_or_else(|| {
                warnings.push(format!(
                    "the formation file declares no safety radius (scenario.constraints.safety_radius, platform footprint_radius or -p safety_radius): using r = {} m for eq:collision_constraint (the default footprint radius {} m{})",
                    fmt_num(pc.safety_radius),
                    fmt_num(pc.footprint_radius),
                    if pc.radius_reduced() {
                        format!(", reduced to 0.4 x the closest nominal pair {}", fmt_num(pc.closest_pair))
                    } else {
                        String::new()
                    }
                ));
                pc.safety_radius
            });
            let rmax = declared_range.unwrap_or_else(|| {
                warnings.push(format!(
                    "the formation file declares no sensing range (scenario.constraints.sensing_range or -p sensing_range): using r_max = {} m for eq:range_constraint (1.25 x the longest sensing edge of its own maneuver, {})",
                    fmt_num(pc.sensing_range),
                    fmt_num(pc.longest_edge)
                ));
                pc.sensing_range
            });
            (r, rmax)
        }
    };
    let constraints = Constraints {
        limits: Limits {
            max_speed: overrides.limits.max_speed.or(sc.max_speed),
            max_accel: overrides.limits.max_accel.or(sc.max_accel),
        },
        safety_radius: Some(safety_radius),
        sensing_range: Some(sensing_range),
        obstacle_margin: overrides.obstacle_margin.or(sc.obstacle_margin).unwrap_or(0.0),
        obstacles,
    };
    Ok((constraints, warnings))
}

/// Which constraint failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConstraintKind {
    Finite,
    Attitude,
    Collision,
    SensingRange,
    Obstacle,
    Speed,
    Accel,
}

impl ConstraintKind {
    /// The name used in messages and the paper's label.
    pub fn name(self) -> &'static str {
        match self {
            ConstraintKind::Finite => "finite",
            ConstraintKind::Attitude => "attitude range",
            ConstraintKind::Collision => "collision (eq:collision_constraint)",
            ConstraintKind::SensingRange => "sensing range (eq:range_constraint)",
            ConstraintKind::Obstacle => "obstacle (eq:obstacle_constraint)",
            ConstraintKind::Speed => "max_speed",
            ConstraintKind::Accel => "max_accel",
        }
    }
}

/// A failed constraint: which, who (agents / edge / obstacle), when (s after the reference
/// time), the value and the bound; `message` is the full human-readable reason.
#[derive(Debug, Clone, PartialEq)]
pub struct Violation {
    pub kind: ConstraintKind,
    pub subject: String,
    pub t: f64,
    pub value: f64,
    pub bound: f64,
    pub message: String,
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

pub(crate) fn fmt_num(x: f64) -> String {
    if x == x.round() && x.abs() < 1e15 {
        format!("{x:.1}")
    } else {
        format!("{x:.6}").trim_end_matches('0').to_string()
    }
}

/// eq:collision_constraint at one instant: the closest pair of targets,
/// ‖p*_i − p*_j‖ = ‖diag(s_x, s_y) p̃_ij,θ‖, with its rate and acceleration bounds.
/// Returns (distance, rate, accel, i, j).
pub fn closest_pair(nom: &Nominal, k: &Kinematics) -> Option<(f64, f64, f64, u32, u32)> {
    let mut best: Option<(f64, f64, f64, u32, u32)> = None;
    for (a, (i, gi)) in nom.agents.iter().enumerate() {
        for (j, gj) in nom.agents.iter().skip(a + 1) {
            let d = nom.offset_theta(gi, gj);
            let p = Vector2::new(k.s[0] * d[0], k.s[1] * d[1]);
            let v = Vector2::new(k.s_dot[0] * d[0], k.s_dot[1] * d[1]);
            let acc = Vector2::new(k.s_ddot[0] * d[0], k.s_ddot[1] * d[1]);
            let dist = p.norm();
            if best.is_none_or(|b| dist < b.0) || dist.is_nan() {
                best = Some((dist, v.norm(), acc.norm(), *i, *j));
            }
        }
    }
    best
}

/// eq:range_constraint at one instant: the longest sensing edge (i, k) (k senses i).
/// Returns (length, rate, accel, i, k).
pub fn longest_edge(nom: &Nominal, kin: &Kinematics) -> Option<(f64, f64, f64, u32, u32)> {
    let mut best: Option<(f64, f64, f64, u32, u32)> = None;
    for &(i, k) in &nom.edges {
        let (Some(gi), Some(gk)) = (nom.agent(i), nom.agent(k)) else { continue };
        let d = nom.offset_theta(gi, gk);
        let p = Vector2::new(kin.s[0] * d[0], kin.s[1] * d[1]);
        let v = Vector2::new(kin.s_dot[0] * d[0], kin.s_dot[1] * d[1]);
        let acc = Vector2::new(kin.s_ddot[0] * d[0], kin.s_ddot[1] * d[1]);
        let len = p.norm();
        if best.is_none_or(|b| len > b.0) || len.is_nan() {
            best = Some((len, v.norm(), acc.norm(), i, k));
        }
    }
    best
}

/// eq:obstacle_constraint at one instant: the target closest to an obstacle (signed distance,
/// negative inside). Returns (distance, rate, accel, agent, obstacle index).
pub fn closest_obstacle(
    nom: &Nominal,
    obstacles: &[ConvexPolygon],
    k: &Kinematics,
) -> Option<(f64, f64, f64, u32, usize)> {
    let mut best: Option<(f64, f64, f64, u32, usize)> = None;
    for (id, g) in &nom.agents {
        let p = nom.position(g, &k.s, &k.tau);
        let v = nom.position(g, &k.s_dot, &k.tau_dot).norm();
        let a = nom.position(g, &k.s_ddot, &k.tau_ddot).norm();
        for (o, poly) in obstacles.iter().enumerate() {
            let d = poly.signed_distance(&p);
            if best.is_none_or(|b| d < b.0) || d.is_nan() {
                best = Some((d, v, a, *id, o));
            }
        }
    }
    best
}

/// The part of a sampled distance that the values between samples h apart may lose:
/// (h/2)|f'| + (h²/8)(|f''| bound), times 1.25; f'' ≤ relative acceleration + rate²/distance.
fn sample_margin(h: f64, rate: f64, acc: f64, dist: f64) -> f64 {
    let curv = if dist.abs() > 1e-9 { rate * rate / dist.abs() } else { 0.0 };
    1.25 * (0.5 * h * rate + 0.125 * h * h * (acc + curv))
}

/// Peak of a scalar function on [a, b]: `n` uniform samples, then golden-section refinement
/// around each sampled local maximum. Returns (peak, argmax); NaN counts as +∞.
pub(crate) fn peak_of(f: &dyn Fn(f64) -> f64, a: f64, b: f64, n: usize) -> (f64, f64) {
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

/// A checker of one plan against the constraints, over [a, b] with `n` samples; times in
/// messages are relative to `now`.
pub struct Checker<'a> {
    pub nominal: &'a Nominal,
    pub constraints: &'a Constraints,
}

impl Checker<'_> {
    fn violation(
        &self,
        kind: ConstraintKind,
        subject: String,
        t: f64,
        value: f64,
        bound: f64,
        message: String,
    ) -> Violation {
        Violation { kind, subject, t, value, bound, message }
    }

    /// Finiteness, attitude range, collision, sensing range and obstacles at every sample of
    /// [a, b] (n + 1 samples), first failure in time.
    pub fn check_geometry(&self, seg: &Segment, a: f64, b: f64, n: usize, now: f64) -> Result<(), Violation> {
        let n = n.max(1);
        let h = (b - a) / n as f64;
        for k in 0..=n {
            let t = if k == n { b } else { a + h * k as f64 };
            self.check_sample(&seg.eval(t), t - now, h)?;
        }
        Ok(())
    }

    /// Every geometric constraint at one sample (`rel` = its time from now, `h` the sample
    /// spacing the margins cover).
    fn check_sample(&self, kin: &Kinematics, rel: f64, h: f64) -> Result<(), Violation> {
        if !kin.is_finite() {
            return Err(self.violation(
                ConstraintKind::Finite,
                "s, tau".into(),
                rel,
                f64::NAN,
                0.0,
                format!("the planned maneuver is not finite at t = now + {rel:.3} s (values too large)"),
            ));
        }
        if let Err(e) = self.nominal.check_attitude(kin.s[2], kin.tau[2]) {
            return Err(self.violation(
                ConstraintKind::Attitude,
                "s[2], tau[2]".into(),
                rel,
                kin.s[2],
                0.0,
                format!("the planned maneuver leaves the attitude range at t = now + {rel:.3} s: {e}"),
            ));
        }
        self.check_collision(kin, rel, h)?;
        self.check_sensing_range(kin, rel, h)?;
        self.check_obstacles(kin, rel, h)
    }

    /// eq:collision_constraint at one sample: the closest pair at least 2r apart.
    fn check_collision(&self, kin: &Kinematics, rel: f64, h: f64) -> Result<(), Violation> {
        let Some(r) = self.constraints.safety_radius else { return Ok(()) };
        let Some((d, rate, acc, i, j)) = closest_pair(self.nominal, kin) else { return Ok(()) };
        if d - sample_margin(h, rate, acc, d) >= 2.0 * r {
            return Ok(());
        }
        Err(self.violation(
            ConstraintKind::Collision,
            format!("agents {i} and {j}"),
            rel,
            d,
            2.0 * r,
            format!(
                "collision (eq:collision_constraint): agents {i} and {j} are {} apart at t = now + {rel:.3} s (s_x = {}, s_y = {}), less than 2r = {} (safety_radius r = {})",
                fmt_num(d), fmt_num(kin.s[0]), fmt_num(kin.s[1]), fmt_num(2.0 * r), fmt_num(r)
            ),
        ))
    }

    /// eq:range_constraint at one sample: the longest sensing edge within r_max.
    fn check_sensing_range(&self, kin: &Kinematics, rel: f64, h: f64) -> Result<(), Violation> {
        let Some(rmax) = self.constraints.sensing_range else { return Ok(()) };
        let Some((len, rate, acc, i, j)) = longest_edge(self.nominal, kin) else { return Ok(()) };
        if len + sample_margin(h, rate, acc, 0.0) <= rmax {
            return Ok(());
        }
        Err(self.violation(
            ConstraintKind::SensingRange,
            format!("edge ({i}, {j})"),
            rel,
            len,
            rmax,
            format!(
                "sensing range (eq:range_constraint): edge ({i}, {j}) (agent {j} senses {i}) is {} long at t = now + {rel:.3} s (s_x = {}, s_y = {}), more than sensing_range r_max = {}",
                fmt_num(len), fmt_num(kin.s[0]), fmt_num(kin.s[1]), fmt_num(rmax)
            ),
        ))
    }

    /// eq:obstacle_constraint at one sample: every target at least r_a from every obstacle.
    fn check_obstacles(&self, kin: &Kinematics, rel: f64, h: f64) -> Result<(), Violation> {
        let c = self.constraints;
        if c.obstacles.is_empty() {
            return Ok(());
        }
        let Some((d, rate, acc, i, o)) = closest_obstacle(self.nominal, &c.obstacles, kin) else { return Ok(()) };
        if d - sample_margin(h, rate, acc, d) >= c.obstacle_margin {
            return Ok(());
        }
        let p = self.nominal.position(self.nominal.agent(i).unwrap(), &kin.s, &kin.tau);
        Err(self.violation(
            ConstraintKind::Obstacle,
            format!("agent {i} and obstacle {}", c.obstacles[o].name),
            rel,
            d,
            c.obstacle_margin,
            format!(
                "obstacle (eq:obstacle_constraint): agent {i}'s target ({}, {}) is {} from obstacle {} at t = now + {rel:.3} s, less than obstacle_margin r_a = {}",
                fmt_num(p[0]), fmt_num(p[1]), fmt_num(d), c.obstacles[o].name, fmt_num(c.obstacle_margin)
            ),
        ))
    }

    /// Peak agent speed and acceleration (eq:vel_constraint / eq:acc_constraint) of `seg` over
    /// [a, b]: ((peak, t), (peak, t)).
    pub fn peaks(&self, seg: &Segment, a: f64, b: f64, n: usize) -> ((f64, f64), (f64, f64)) {
        let speed = |t: f64| {
            let k = seg.eval(t);
            self.nominal.peak_rate(&k.s_dot, &k.tau_dot).0
        };
        let accel = |t: f64| {
            let k = seg.eval(t);
            self.nominal.peak_rate(&k.s_ddot, &k.tau_ddot).0
        };
        let sp = peak_of(&speed, a, b, n);
        let mut ac = peak_of(&accel, a, b, n);
        // Piecewise-cubic tables have acceleration jumps at the knots (PCHIP): take both sides.
        for t in seg.kinks() {
            if t > a && t < b {
                for tt in [t - 1e-9, t + 1e-9] {
                    let v = accel(tt);
                    if v > ac.0 {
                        ac = (v, tt);
                    }
                }
            }
        }
        (sp, ac)
    }

    /// Speed and acceleration limits over [a, b]; `extra` is appended to the message.
    pub fn check_limits(
        &self,
        seg: &Segment,
        a: f64,
        b: f64,
        n: usize,
        now: f64,
        extra: &str,
    ) -> Result<(), Violation> {
        let lim = self.constraints.limits;
        if !lim.any() {
            return Ok(());
        }
        let (sp, ac) = self.peaks(seg, a, b, n);
        if let Some(vmax) = lim.max_speed {
            self.limit(seg, now, extra, ConstraintKind::Speed, "max_speed", "speed", sp, vmax, |k| {
                self.nominal.peak_rate(&k.s_dot, &k.tau_dot).1
            })?;
        }
        if let Some(amax) = lim.max_accel {
            self.limit(seg, now, extra, ConstraintKind::Accel, "max_accel", "acceleration", ac, amax, |k| {
                self.nominal.peak_rate(&k.s_ddot, &k.tau_ddot).1
            })?;
        }
        Ok(())
    }

    /// One limit: the peak (value, time) against `bound`; the violation names the agent that
    /// peaks (`agent_at` on the segment's kinematics at the peak time).
    #[allow(clippy::too_many_arguments)]
    fn limit(
        &self,
        seg: &Segment,
        now: f64,
        extra: &str,
        kind: ConstraintKind,
        param: &str,
        what: &str,
        (peak, at): (f64, f64),
        bound: f64,
        agent_at: impl Fn(&Kinematics) -> u32,
    ) -> Result<(), Violation> {
        if peak <= bound * (1.0 + 1e-9) {
            return Ok(());
        }
        let id = agent_at(&seg.eval(at));
        Err(self.violation(
            kind,
            format!("agent {id}"),
            at - now,
            peak,
            bound,
            format!(
                "{param}: peak target {what} {} (agent {id} at t = now + {:.3} s) exceeds {param} = {}{extra}",
                fmt_num(peak),
                at - now,
                fmt_num(bound)
            ),
        ))
    }

    /// Every constraint over [a, b]: geometry (n_geo samples) then limits (n_lim samples).
    #[allow(clippy::too_many_arguments)]
    pub fn check(
        &self,
        seg: &Segment,
        a: f64,
        b: f64,
        n_geo: usize,
        n_lim: usize,
        now: f64,
        extra: &str,
    ) -> Result<(), Violation> {
        self.check_geometry(seg, a, b, n_geo, now).map_err(|mut v| {
            v.message.push_str(extra);
            v
        })?;
        self.check_limits(seg, a, b, n_lim, now, extra)
    }
}
