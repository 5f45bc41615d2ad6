//! Obstacle planning (Section "Navigation in Complex Environments", eq:full_planning_problem):
//! choose s(t), τ(t) so that every target keeps ≥ r_a from every obstacle while the other
//! constraints hold, by shaping the straight minimum-jerk transition with smooth bumps
//! ([`Detour`]) on s_x, s_y, τ_x, τ_y — non-uniform scaling along θ is what lets the team pass a
//! gap narrower than it, and the bumps vanish at the end, so the goal shape is restored.
//!
//! The bump coefficients are found by COBYLA (crate `cobyla`, Powell's derivative-free
//! constrained optimizer, as in NLopt) at a fixed duration: the cost is the paper's
//! ∫ ‖ṡ‖² + ‖τ̇‖² + ‖s̈‖² + ‖τ̈‖² dt, the constraints are the windowed minima of each geometric
//! clearance on a coarse time grid, with a small extra margin. The planner then fits the
//! duration to the speed / acceleration limits (the paper's ρT term, taken to its limit: the
//! shortest duration that meets them) and checks the result against every constraint.
//!
//! Why COBYLA rather than OpEn (`optimization_engine`): the constraints are minima over samples
//! and agents — continuous but not differentiable — and COBYLA handles such inequality
//! constraints directly, without gradients; OpEn's PANOC/ALM needs the cost gradient and
//! constraint Jacobians (finite differences of a non-smooth function here) and a penalty or
//! augmented-Lagrangian outer loop to tune. The problem is small (≤ 41 variables), where
//! COBYLA's linear models converge in a few thousand cheap evaluations.

use std::cell::{Cell, RefCell};

use cobyla::{minimize, Func, RhoBeg, StopTols};
use nalgebra::Vector3;

use crate::constraints::{closest_pair, longest_edge, Checker};
use crate::error::{DetourAttempt, DetourError};
use crate::segment::{Detour, Kinematics, Quintic};

/// Settings of the obstacle optimizer.
#[derive(Debug, Clone, PartialEq)]
pub struct DetourSettings {
    /// Bumps per shaped component (K).
    pub bumps: usize,
    /// Time samples of the coarse grid the optimizer evaluates on.
    pub samples: usize,
    /// Windows of the grid, one constraint per window and kind.
    pub windows: usize,
    /// Most evaluations per optimizer run.
    pub max_evals: usize,
    /// Extra clearance the optimizer asks for, as a fraction of the margin / radius / limit.
    pub slack: f64,
}

impl Default for DetourSettings {
    fn default() -> Self {
        DetourSettings { bumps: 7, samples: 160, windows: 16, max_evals: 1500, slack: 0.03 }
    }
}

/// COBYLA's iterates approach the constraints from either side: a point within this of every
/// constraint (m, well inside the requested slack) counts as feasible; the full check decides.
const FEASIBLE_TOL: f64 = 2e-3;

/// One evaluation: the cost and every constraint value (≥ 0 feasible).
struct Eval {
    x: Vec<f64>,
    cost: f64,
    cons: Vec<f64>,
}

struct Problem<'a> {
    checker: &'a Checker<'a>,
    start: Kinematics,
    goal_s: Vector3<f64>,
    goal_tau: Vector3<f64>,
    t0: f64,
    /// The duration the shape is optimized at.
    duration: f64,
    /// Scale of the s and τ coefficients.
    scale: [f64; 4],
    k: usize,
    settings: &'a DetourSettings,
    cache: RefCell<Option<Eval>>,
    n_cons: usize,
    evals: Cell<usize>,
    /// Cost normalisation (the straight transition's cost).
    cost0: f64,
    /// The best feasible point seen (cost, x): COBYLA's last iterate need not be it.
    best: RefCell<Option<(f64, Vec<f64>)>>,
}

impl Problem<'_> {
    fn detour(&self, x: &[f64]) -> Detour {
        let k = self.k;
        let t = self.duration;
        let coef = std::array::from_fn(|c| (0..k).map(|j| x[c * k + j] * self.scale[c]).collect());
        Detour { base: Quintic::new(&self.start, self.goal_s, self.goal_tau, self.t0, t.max(1e-3)), coef }
    }

    fn evaluate(&self, x: &[f64]) -> Eval {
        let d = self.detour(x);
        let c = self.checker.constraints;
        let nom = self.checker.nominal;
        let n = self.settings.samples;
        let w = self.settings.windows;
        let slack = 1.0 + self.settings.slack;
        let t_total = d.base.duration;
        let dt = t_total / n as f64;
        let mut cost = 0.0;
        let kinds = self.n_cons / w;
        let mut cons = vec![f64::INFINITY; self.n_cons];
        for i in 0..=n {
            let t = self.t0 + dt * i as f64;
            let kin = d.eval(t);
            let wgt = if i == 0 || i == n { 0.5 } else { 1.0 };
            cost += wgt
                * dt
                * (kin.s_dot.norm_squared()
                    + kin.tau_dot.norm_squared()
                    + kin.s_ddot.norm_squared()
                    + kin.tau_ddot.norm_squared());
            let win = (i * w / (n + 1)).min(w - 1);
            let mut slot = 0;
            let mut put = |v: f64, cons: &mut Vec<f64>| {
                let idx = win * kinds + slot;
                cons[idx] = cons[idx].min(if v.is_nan() { -1e9 } else { v });
                slot += 1;
            };
            if !c.obstacles.is_empty() {
                // one constraint per agent and window: smoother than the minimum over agents
                for (_, g) in &nom.agents {
                    let p = nom.position(g, &kin.s, &kin.tau);
                    let d = c.obstacles.iter().map(|o| o.signed_distance(&p)).fold(f64::INFINITY, f64::min);
                    put(d - c.obstacle_margin * slack - 0.02, &mut cons);
                }
            }
            if let Some(r) = c.safety_radius {
                put(closest_pair(nom, &kin).map_or(0.0, |b| b.0 - 2.0 * r * slack), &mut cons);
            }
            if let Some(rmax) = c.sensing_range {
                put(longest_edge(nom, &kin).map_or(0.0, |b| rmax / slack - b.0), &mut cons);
            }
        }
        // smoothness (normalised by the straight transition's) plus the shape change: bumps on s
        // only where they are needed, so the goal shape is back as soon as the gap is passed
        let deform: f64 = x[..2 * self.k].iter().map(|c| c * c).sum();
        let cost = cost / self.cost0 + deform;
        if cons.iter().all(|c| *c >= -FEASIBLE_TOL) && self.best.borrow().as_ref().is_none_or(|b| cost < b.0) {
            *self.best.borrow_mut() = Some((cost, x.to_vec()));
        }
        Eval { x: x.to_vec(), cost, cons }
    }

    fn cached<R>(&self, x: &[f64], f: impl FnOnce(&Eval) -> R) -> R {
        let mut c = self.cache.borrow_mut();
        if c.as_ref().is_none_or(|e| e.x != x) {
            self.evals.set(self.evals.get() + 1);
            *c = Some(self.evaluate(x));
        }
        f(c.as_ref().expect("just set"))
    }
}

/// The starting guesses, in order: (s_x, s_y starting coefficient, whether s_x resp. s_y may
/// change) — the straight transition compressed along the θ-frame y axis, then along x (a gap
/// across either axis), then both ways.
const GUESSES: [(f64, f64, bool, bool); 4] =
    [(0.0, -0.7, false, true), (-0.7, 0.0, true, false), (0.0, 0.0, true, true), (-0.5, -0.5, true, true)];

impl<'a> Problem<'a> {
    /// The problem at a fixed duration, its cost normalised by the straight transition's.
    #[allow(clippy::too_many_arguments)]
    fn new(
        checker: &'a Checker<'a>,
        start: &Kinematics,
        goal_s: Vector3<f64>,
        goal_tau: Vector3<f64>,
        t0: f64,
        duration: f64,
        settings: &'a DetourSettings,
    ) -> Problem<'a> {
        let k = settings.bumps.max(1);
        let nom = checker.nominal;
        let c = checker.constraints;
        // formation extent (nominal positions) and path length set the coefficient scales
        let extent = nom.agents.iter().map(|(_, g)| g[0].hypot(g[1])).fold(1.0_f64, f64::max);
        let sc_s = start.s.xy().abs().max().max(goal_s.xy().abs().max()).max(0.5);
        let sc_tau = ((goal_tau - start.tau).xy().norm()).max(extent * sc_s).max(1.0);
        let kinds = if c.obstacles.is_empty() { 0 } else { nom.agents.len() }
            + usize::from(c.safety_radius.is_some())
            + usize::from(c.sensing_range.is_some());
        let mut problem = Problem {
            checker,
            start: *start,
            goal_s,
            goal_tau,
            t0,
            duration,
            scale: [sc_s, sc_s, sc_tau, sc_tau],
            k,
            settings,
            cache: RefCell::new(None),
            n_cons: kinds * settings.windows.max(1),
            evals: Cell::new(0),
            cost0: 1.0,
            best: RefCell::new(None),
        };
        problem.cost0 = problem.evaluate(&vec![0.0; 4 * k]).cost.max(1e-9);
        *problem.best.borrow_mut() = None;
        problem
    }

    /// The bumps (by index) where the straight transition comes too close to an obstacle (u of
    /// the samples, widened by one bump): the starting guesses compress there only.
    fn close_bumps(&self) -> Vec<bool> {
        let (k, nom, c) = (self.k, self.checker.nominal, self.checker.constraints);
        let straight = self.detour(&vec![0.0; 4 * k]);
        let mut close = vec![false; k];
        if c.obstacles.is_empty() {
            return close;
        }
        let w = 1.0 / (k as f64 + 1.0);
        let n = self.settings.samples.max(1);
        for i in 0..=n {
            let u = i as f64 / n as f64;
            let kin = straight.eval(self.t0 + self.duration * u);
            let bad = nom.agents.iter().any(|(_, g)| {
                let p = nom.position(g, &kin.s, &kin.tau);
                c.obstacles.iter().any(|o| o.signed_distance(&p) < c.obstacle_margin + 0.3)
            });
            if bad {
                for (j, flag) in close.iter_mut().enumerate() {
                    if (u - (j as f64 + 1.0) * w).abs() < w {
                        *flag = true;
                    }
                }
            }
        }
        close
    }

    /// Bounds of the coefficients: s_x (resp. s_y) bumps pinned at 0 unless `fx` (`fy`).
    fn bounds(&self, fx: bool, fy: bool) -> Vec<(f64, f64)> {
        let k = self.k;
        let mut bounds = vec![(-2.0, 2.0); 4 * k];
        for j in 0..k {
            if !fx {
                bounds[j] = (0.0, 0.0);
            }
            if !fy {
                bounds[k + j] = (0.0, 0.0);
            }
        }
        bounds
    }

    /// The starting point: s_x, s_y bumps at (cx, cy) where `close` (everywhere if nowhere is).
    fn start_point(&self, cx: f64, cy: f64, close: &[bool]) -> Vec<f64> {
        let k = self.k;
        let mut x0 = vec![0.0; 4 * k];
        let anywhere = !close.iter().any(|f| *f);
        for j in 0..k {
            if anywhere || close[j] {
                x0[j] = cx;
                x0[k + j] = cy;
            }
        }
        x0
    }

    /// One COBYLA run from a starting guess: the best feasible detour seen so far (by any run),
    /// or what this run ended with.
    fn run(&self, (cx, cy, fx, fy): (f64, f64, bool, bool), close: &[bool]) -> Result<Detour, DetourAttempt> {
        let nx = 4 * self.k;
        let cost = |x: &[f64], _: &mut ()| self.cached(x, |e| e.cost);
        let cons_fns: Vec<_> =
            (0..self.n_cons).map(|i| move |x: &[f64], _: &mut ()| self.cached(x, |e| e.cons[i])).collect();
        let cons: Vec<&dyn Func<()>> = cons_fns.iter().map(|f| f as &dyn Func<()>).collect();
        let (bounds, x0) = (self.bounds(fx, fy), self.start_point(cx, cy, close));
        let stop = StopTols { ftol_rel: 1e-8, xtol_abs: vec![1e-7; nx], ..StopTols::default() };
        let before = self.evals.get();
        let max_evals = self.settings.max_evals;
        let (status, x) = match minimize(cost, &x0, &bounds, &cons, (), max_evals, RhoBeg::All(0.3), Some(stop)) {
            Ok((st, x, _)) => (format!("{st:?}"), x),
            Err((st, x, _)) => (format!("{st:?}"), x),
        };
        let worst = self.cached(&x, |e| e.cons.iter().copied().fold(f64::INFINITY, f64::min));
        if let Some((_, xb)) = self.best.borrow().as_ref() {
            return Ok(self.detour(xb));
        }
        Err(DetourAttempt { start: (cx, cy), status, evaluations: self.evals.get() - before, worst })
    }
}

/// Find a detour from `start` at `t0` to (goal_s, goal_tau) over `duration`, meeting the
/// geometric constraints (obstacles, collision, sensing range); the caller fits the duration to
/// the speed and acceleration limits (from rest the shape in u = (t − t0)/T does not depend on
/// T). Err: why none was found (per starting guess: the optimizer's status and the worst
/// constraint value).
#[allow(clippy::too_many_arguments)]
pub fn plan_detour(
    checker: &Checker<'_>,
    start: &Kinematics,
    goal_s: Vector3<f64>,
    goal_tau: Vector3<f64>,
    t0: f64,
    duration: f64,
    settings: &DetourSettings,
) -> Result<Detour, DetourError> {
    let problem = Problem::new(checker, start, goal_s, goal_tau, t0, duration, settings);
    let close = problem.close_bumps();
    let mut attempts = vec![];
    for guess in GUESSES {
        match problem.run(guess, &close) {
            Ok(detour) => return Ok(detour),
            Err(attempt) => attempts.push(attempt),
        }
    }
    Err(DetourError { attempts })
}
