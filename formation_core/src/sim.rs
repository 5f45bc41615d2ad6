//! The centralized reference simulator: ground truth for the distributed system's tests.
//!
//! It deliberately shares nothing with the distributed implementation beyond the per-agent
//! `laws::leader_law` and `laws::gain_law`: the moving-leader (tracking) law is resolved
//! globally, not by the sweep. The global M is assembled from `Design::laplacian_blocks()`
//! (dense, agents in id order), partitioned into follower/leader rows and columns, and M_ff is
//! LU-factored once. Then (NOTES.md, "Exact resolution"; stacking equ_mluf over the followers
//! gives M_f ġ = −k_f M_f g; the products M_ff⁻¹M_fl and M_ff⁻¹M_f are formed once from the LU
//! factors, so each step costs two dense mat-vec products):
//!
//! - leaders: ġ_l = −k_l (g_l − g_l*(t)) + ġ_l*(t)  (`leader_law`);
//! - tracking law: ġ_f = −M_ff⁻¹ (M_fl ġ_l + k_f M_f g);
//! - gain law (uk): ġ_k = `gain_law(params_k, g_i − g_k, g_j − g_k)` per follower, leaders as above.
//!
//! Modes: [`SimMode::Sampled`] — zero-order hold at `rate`: u_k computed at t_k from the states at
//! t_k, g_{k+1} = g_k + h u_k (exact for single integrators with held commands), recorded at
//! every control step; [`SimMode::Continuous`] — classical RK4 with `step` (default 1e-3 s),
//! recorded every ~0.01 s.
//!
//! Yaw ([`YawModel`]): by default the simulator models what the world node measures — every
//! relative yaw φ_i − φ_k wrapped to (−π, π] (a real sensor cannot tell φ from φ + 2π) and each
//! leader's yaw error φ_l − φ*_l wrapped likewise (the leader node compares headings modulo 2π);
//! the tracking law then uses the stacked residuals r_k = w_jk∘Θᵀg̃_ik + w_ki∘Θᵀg̃_jk of the
//! wrapped measurements in place of M_f g: ġ_f = −M_ff⁻¹ (M_fl ġ_l + k_f r). Recorded yaws are
//! shifted by a multiple of 2π to the branch nearest the target, as the world records them (the
//! wrapped system converges to the formation modulo 2π per agent, docs/PAPER_NOTES.md).
//! [`YawModel::Linear`] is the paper's law verbatim: plain differences of the unwrapped states.
//!
//! Platforms ([`Simulator::run_platforms`], crate::platform): each agent's law command u_k is
//! converted to its base's command (`platform::command`: the model's map, then its limits),
//! held over the control period and integrated exactly (`platform::integrate`); the law sees
//! the formation states g_k = `platform::formation_state` of the bases. For single integrators
//! without limits this is the same arithmetic as [`Simulator::run`] (bit for bit); the
//! continuous mode integrates the platform states by RK4 with the command re-evaluated at each
//! stage.

use nalgebra::{DMatrix, Vector3};
use serde::{Deserialize, Serialize};

use crate::config::{AgentId, LawKind};
use crate::design::Design;
use crate::error::{FormationError, Result};
use crate::geometry::{big_theta, target, target_rate, wrap_angle};
use crate::laws::{gain_law, leader_law};
use crate::maneuver::Maneuver;
use crate::params::{AgentParams, FollowerParams};
use crate::platform::{command, formation_state, integrate, state_rate, Platform, PlatformState};

/// Default RK4 step of the continuous mode (s).
pub const DEFAULT_STEP: f64 = 1e-3;
/// Recording interval of the continuous mode (s).
pub const CONTINUOUS_RECORD_INTERVAL: f64 = 0.01;

/// How relative yaw is measured (module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum YawModel {
    /// Relative yaws and leader yaw errors wrapped to (−π, π], as the world node does.
    #[default]
    Wrapped,
    /// The paper's linear law on unwrapped states.
    Linear,
}

impl YawModel {
    pub const ALL: [YawModel; 2] = [YawModel::Wrapped, YawModel::Linear];
}

// `FromStr::Err` stays `String`: world_node's settings keep the message as a string.
crate::impl_names!(YawModel, "yaw model");

/// g_i − g_k with the yaw component wrapped to (−π, π] (the relative-yaw sensor).
pub fn wrapped_relative(g_i: &Vector3<f64>, g_k: &Vector3<f64>) -> Vector3<f64> {
    let mut d = g_i - g_k;
    d[2] = wrap_angle(d[2]);
    d
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SimMode {
    /// Zero-order hold at `rate` Hz.
    Sampled { rate: f64 },
    /// RK4 with `step` seconds.
    Continuous { step: f64 },
}

impl SimMode {
    pub fn continuous() -> Self {
        SimMode::Continuous { step: DEFAULT_STEP }
    }
}

/// A recorded run: `g[i][a]` is the pose of agent `ids[a]` at `t[i]`, `g_star` the target.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trajectory {
    pub ids: Vec<AgentId>,
    pub t: Vec<f64>,
    pub g: Vec<Vec<Vector3<f64>>>,
    pub g_star: Vec<Vec<Vector3<f64>>>,
}

impl Trajectory {
    /// max over agents of ‖g_k − g*_k‖ at each recorded time.
    pub fn max_errors(&self) -> Vec<f64> {
        self.g.iter().zip(&self.g_star).map(|(g, s)| crate::summary::max_error(g, s)).collect()
    }

    /// ‖g_k − g*_k‖ per agent (outer: time, inner: agent).
    pub fn errors(&self) -> Vec<Vec<f64>> {
        self.g.iter().zip(&self.g_star).map(|(g, s)| g.iter().zip(s).map(|(a, b)| (a - b).norm()).collect()).collect()
    }
}

/// A run of platform models ([`Simulator::run_platforms`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlatformRun {
    /// The formation states g_k (recorded as [`Simulator::run`] records them) and targets.
    pub traj: Trajectory,
    /// `states[i][a]`: the platform state of agent `traj.ids[a]` at `traj.t[i]` (as integrated).
    pub states: Vec<Vec<PlatformState>>,
    /// Control ticks (sampled) or RK4 steps (continuous) at which some agent's command was
    /// saturated.
    pub saturated_ticks: usize,
    /// Per agent (index in ids): the ticks at which its command was saturated.
    pub saturated_by_agent: Vec<usize>,
    /// Control ticks (sampled) or RK4 steps (continuous) of the run.
    pub ticks: usize,
}

fn add_state(x: &PlatformState, k: &PlatformState, c: f64) -> PlatformState {
    PlatformState { x: x.x + c * k.x, y: x.y + c * k.y, psi: x.psi + c * k.psi, phi: x.phi + c * k.phi }
}

/// The assembled global system.
pub struct Simulator<'a> {
    design: &'a Design,
    law: LawKind,
    leaders_idx: [usize; 2],
    followers_idx: Vec<usize>,
    /// −M_ff⁻¹ M_fl (3n_f × 6) and −k_f M_ff⁻¹ M_f (3n_f × 3n), row-major, obtained once from
    /// the LU factors of M_ff (solving for the columns), so that each evaluation is two
    /// mat-vec products: ġ_f = A ġ_l + B g.
    a_fl: Vec<f64>,
    b_f: Vec<f64>,
    /// gain law: per follower (index, index of i, index of j, params)
    gain: Vec<(usize, usize, usize, FollowerParams)>,
    yaw: YawModel,
    /// Wrapped tracking law: −k_f M_ff⁻¹ (3n_f × 3n_f, row-major) and per follower row
    /// (index of i, index of j, w_jk, w_ki).
    c_f: Vec<f64>,
    rows: Vec<(usize, usize, Vector3<f64>, Vector3<f64>)>,
}

impl<'a> Simulator<'a> {
    /// Assemble M from the design's Laplacian blocks and factor M_ff.
    // `!(a > b)` is deliberate: a NaN pivot ratio must count as singular.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    pub fn new(design: &'a Design, law: LawKind) -> Result<Self> {
        let n = design.ids.len();
        let idx = |id: AgentId| -> Result<usize> {
            design.index_of(id).ok_or_else(|| FormationError::Invalid {
                item: format!("agent {id}"),
                message: "appears in the Laplacian but is not an agent".into(),
            })
        };
        let mut m = DMatrix::<f64>::zeros(3 * n, 3 * n);
        for (r, c, b) in design.laplacian_blocks() {
            let (r, c) = (idx(r)?, idx(c)?);
            let mut view = m.fixed_view_mut::<3, 3>(3 * r, 3 * c);
            view += b;
        }
        let leaders_idx = [idx(design.leaders[0])?, idx(design.leaders[1])?];
        let followers_idx: Vec<usize> = (0..n).filter(|a| !leaders_idx.contains(a)).collect();
        let nf = followers_idx.len();
        let rows: Vec<usize> = followers_idx.iter().flat_map(|&a| 3 * a..3 * a + 3).collect();
        let lcols: Vec<usize> = leaders_idx.iter().flat_map(|&a| 3 * a..3 * a + 3).collect();
        let m_f = m.select_rows(rows.iter());
        let m_ff = m_f.select_columns(rows.iter());
        let m_fl = m_f.select_columns(lcols.iter());
        let lu_ff = m_ff.lu();
        if nf > 0 {
            // Singular (or numerically singular) M_ff: refuse rather than integrate garbage.
            let u = lu_ff.u();
            let (mx, mn) =
                u.diagonal().iter().fold((0.0f64, f64::INFINITY), |(a, b), &d| (a.max(d.abs()), b.min(d.abs())));
            if !(mn > 1e-12 * mx.max(1e-300)) {
                return Err(FormationError::Numeric {
                    item: "M_ff".into(),
                    message: format!(
                        "singular (pivot ratio {:e}); the follower states are not determined by the leaders",
                        mn / mx
                    ),
                });
            }
        }
        let ncols = 3 * n;
        let (a_fl, b_f) = if nf > 0 {
            let a = lu_ff.solve(&m_fl).expect("checked non-singular") * -1.0;
            let b = lu_ff.solve(&m_f).expect("checked non-singular") * -design.gains.k_f;
            let row_major = |m: &DMatrix<f64>| -> Vec<f64> {
                (0..m.nrows()).flat_map(|r| (0..m.ncols()).map(move |c| (r, c))).map(|(r, c)| m[(r, c)]).collect()
            };
            (row_major(&a), row_major(&b))
        } else {
            (vec![], vec![])
        };
        debug_assert_eq!(b_f.len(), 3 * nf * ncols);
        let mut gain = Vec::new();
        if law == LawKind::Gain {
            for &a in &followers_idx {
                match design.agent_params(design.ids[a])? {
                    AgentParams::Follower(p) => {
                        let (i, j) = (idx(p.neighbors[0])?, idx(p.neighbors[1])?);
                        gain.push((a, i, j, p));
                    }
                    AgentParams::Leader(_) => unreachable!("followers have follower params"),
                }
            }
        }
        let mut rows = Vec::with_capacity(nf);
        for &a in &followers_idx {
            let row = design.row(design.ids[a]).ok_or_else(|| FormationError::Invalid {
                item: format!("agent {}", design.ids[a]),
                message: "follower without a row of M".into(),
            })?;
            rows.push((idx(row.neighbors[0])?, idx(row.neighbors[1])?, row.w_jk, row.w_ki));
        }
        let c_f = if nf > 0 && law == LawKind::Tracking {
            let c = lu_ff.solve(&DMatrix::<f64>::identity(3 * nf, 3 * nf)).expect("checked non-singular")
                * -design.gains.k_f;
            (0..c.nrows()).flat_map(|r| (0..c.ncols()).map(move |col| (r, col))).map(|(r, col)| c[(r, col)]).collect()
        } else {
            vec![]
        };
        Ok(Simulator { design, law, leaders_idx, followers_idx, a_fl, b_f, gain, yaw: YawModel::default(), c_f, rows })
    }

    /// The same system with relative yaw measured per `yaw` (default [`YawModel::Wrapped`]).
    pub fn with_yaw(mut self, yaw: YawModel) -> Self {
        self.yaw = yaw;
        self
    }

    pub fn yaw(&self) -> YawModel {
        self.yaw
    }

    /// A state as recorded: wrapped model, yaw shifted by 2πm to the branch nearest the target.
    fn recorded(&self, g: &[Vector3<f64>], targets: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        match self.yaw {
            YawModel::Linear => g.to_vec(),
            YawModel::Wrapped => g
                .iter()
                .zip(targets)
                .map(|(x, gs)| Vector3::new(x[0], x[1], gs[2] + wrap_angle(x[2] - gs[2])))
                .collect(),
        }
    }

    /// Targets g*(t) (by index in ids) for a maneuver sample.
    pub fn targets(&self, maneuver: &dyn Maneuver, t: f64) -> Vec<Vector3<f64>> {
        let m = maneuver.eval(t);
        self.design.nominal.iter().map(|g| target(g, self.design.theta, &m.s, &m.tau)).collect()
    }

    /// ġ for all agents (by index in ids) at state `g`, time `t`.
    pub fn velocity(&self, maneuver: &dyn Maneuver, t: f64, g: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        let d = self.design;
        let m = maneuver.eval(t);
        let mut u = vec![Vector3::zeros(); g.len()];
        for &l in &self.leaders_idx {
            let gs = target(&d.nominal[l], d.theta, &m.s, &m.tau);
            let gsd = target_rate(&d.nominal[l], d.theta, &m.s_dot, &m.tau_dot);
            let mut gl = g[l];
            if self.yaw == YawModel::Wrapped {
                gl[2] = gs[2] + wrap_angle(g[l][2] - gs[2]);
            }
            u[l] = leader_law(&gl, &gs, &gsd, d.gains.k_l);
        }
        match self.law {
            LawKind::Tracking => {
                if self.followers_idx.is_empty() {
                    return u;
                }
                let gl: [f64; 6] = {
                    let (a, b) = (u[self.leaders_idx[0]], u[self.leaders_idx[1]]);
                    [a[0], a[1], a[2], b[0], b[1], b[2]]
                };
                if self.yaw == YawModel::Wrapped {
                    // r_k = w_jk∘Θᵀ g̃_ik + w_ki∘Θᵀ g̃_jk (wrapped measurements), ġ_f = A ġ_l + C r.
                    let tt = big_theta(d.theta).transpose();
                    let r: Vec<f64> = self
                        .followers_idx
                        .iter()
                        .zip(&self.rows)
                        .flat_map(|(&a, (i, j, w_jk, w_ki))| {
                            let v = w_jk.component_mul(&(tt * wrapped_relative(&g[*i], &g[a])))
                                + w_ki.component_mul(&(tt * wrapped_relative(&g[*j], &g[a])));
                            [v[0], v[1], v[2]]
                        })
                        .collect();
                    let nr = r.len();
                    for (row_f, &a) in self.followers_idx.iter().enumerate() {
                        let mut v = [0.0; 3];
                        for (q, vq) in v.iter_mut().enumerate() {
                            let row = 3 * row_f + q;
                            let ar = &self.a_fl[6 * row..6 * row + 6];
                            let cr = &self.c_f[nr * row..nr * row + nr];
                            let mut acc: f64 = ar.iter().zip(&gl).map(|(x, y)| x * y).sum();
                            acc += cr.iter().zip(&r).map(|(x, y)| x * y).sum::<f64>();
                            *vq = acc;
                        }
                        u[a] = Vector3::new(v[0], v[1], v[2]);
                    }
                    return u;
                }
                // plain slices: this is the hot loop of every test (keep it cheap in debug builds)
                let flat: Vec<f64> = g.iter().flat_map(|v| [v.x, v.y, v.z]).collect();
                let ncols = flat.len();
                for (r, &a) in self.followers_idx.iter().enumerate() {
                    let mut v = [0.0; 3];
                    for (q, vq) in v.iter_mut().enumerate() {
                        let row = 3 * r + q;
                        let ar = &self.a_fl[6 * row..6 * row + 6];
                        let br = &self.b_f[ncols * row..ncols * row + ncols];
                        let mut acc: f64 = ar.iter().zip(&gl).map(|(x, y)| x * y).sum();
                        acc += br.iter().zip(&flat).map(|(x, y)| x * y).sum::<f64>();
                        *vq = acc;
                    }
                    u[a] = Vector3::new(v[0], v[1], v[2]);
                }
            }
            LawKind::Gain => {
                for (a, i, j, p) in &self.gain {
                    u[*a] = match self.yaw {
                        YawModel::Linear => gain_law(p, &(g[*i] - g[*a]), &(g[*j] - g[*a])),
                        YawModel::Wrapped => {
                            gain_law(p, &wrapped_relative(&g[*i], &g[*a]), &wrapped_relative(&g[*j], &g[*a]))
                        }
                    };
                }
            }
        }
        u
    }

    /// Simulate from `g0` (by index in ids) over [0, duration].
    pub fn run(
        &self,
        maneuver: &dyn Maneuver,
        g0: &[Vector3<f64>],
        mode: SimMode,
        duration: f64,
    ) -> Result<Trajectory> {
        let bad = |message: String| Err(FormationError::Invalid { item: "simulation".into(), message });
        if g0.len() != self.design.ids.len() {
            return bad(format!("{} initial states for {} agents", g0.len(), self.design.ids.len()));
        }
        if !(duration.is_finite() && duration >= 0.0) {
            return bad(format!("duration {duration} must be finite and >= 0"));
        }
        let mut traj = Trajectory { ids: self.design.ids.clone(), ..Default::default() };
        let record = |t: f64, g: &[Vector3<f64>], traj: &mut Trajectory| {
            let targets = self.targets(maneuver, t);
            traj.t.push(t);
            traj.g.push(self.recorded(g, &targets));
            traj.g_star.push(targets);
        };
        let mut g = g0.to_vec();
        match mode {
            SimMode::Sampled { rate } => {
                if !(rate.is_finite() && rate > 0.0) {
                    return bad(format!("rate {rate} must be a finite positive number of Hz"));
                }
                let h = 1.0 / rate;
                let steps = (duration * rate - 1e-9).ceil().max(0.0) as usize;
                for k in 0..steps {
                    let t = k as f64 * h;
                    record(t, &g, &mut traj);
                    let u = self.velocity(maneuver, t, &g);
                    for (x, v) in g.iter_mut().zip(&u) {
                        *x += h * v;
                    }
                }
                record(steps as f64 * h, &g, &mut traj);
            }
            SimMode::Continuous { step } => {
                if !(step.is_finite() && step > 0.0) {
                    return bad(format!("step {step} must be a finite positive number of seconds"));
                }
                let steps = (duration / step - 1e-9).ceil().max(0.0) as usize;
                let every = ((CONTINUOUS_RECORD_INTERVAL / step).round() as usize).max(1);
                let add = |a: &[Vector3<f64>], b: &[Vector3<f64>], c: f64| -> Vec<Vector3<f64>> {
                    a.iter().zip(b).map(|(x, y)| x + c * y).collect()
                };
                for k in 0..steps {
                    let t = k as f64 * step;
                    if k % every == 0 {
                        record(t, &g, &mut traj);
                    }
                    let k1 = self.velocity(maneuver, t, &g);
                    let k2 = self.velocity(maneuver, t + step / 2.0, &add(&g, &k1, step / 2.0));
                    let k3 = self.velocity(maneuver, t + step / 2.0, &add(&g, &k2, step / 2.0));
                    let k4 = self.velocity(maneuver, t + step, &add(&g, &k3, step));
                    for a in 0..g.len() {
                        g[a] += step / 6.0 * (k1[a] + 2.0 * k2[a] + 2.0 * k3[a] + k4[a]);
                    }
                }
                record(steps as f64 * step, &g, &mut traj);
            }
        }
        Ok(traj)
    }
}

impl Simulator<'_> {
    /// Simulate the platforms `platforms` (by index in ids) from the platform states `x0` over
    /// [0, duration] (module documentation): the law's u from the formation states, converted
    /// and saturated per agent, held over each period and integrated exactly (sampled), or RK4
    /// of the platform states with the command evaluated at each stage (continuous).
    pub fn run_platforms(
        &self,
        maneuver: &dyn Maneuver,
        platforms: &[Platform],
        x0: &[PlatformState],
        mode: SimMode,
        duration: f64,
    ) -> Result<PlatformRun> {
        let bad = |message: String| Err(FormationError::Invalid { item: "simulation".into(), message });
        let n = self.design.ids.len();
        if platforms.len() != n || x0.len() != n {
            return bad(format!("{} platforms and {} initial states for {n} agents", platforms.len(), x0.len()));
        }
        for (p, &k) in platforms.iter().zip(&self.design.ids) {
            p.validate(k)?;
        }
        if !(duration.is_finite() && duration >= 0.0) {
            return bad(format!("duration {duration} must be finite and >= 0"));
        }
        let mut run = PlatformRun {
            traj: Trajectory { ids: self.design.ids.clone(), ..Default::default() },
            saturated_by_agent: vec![0; n],
            ..Default::default()
        };
        let on = PlatformRunner { sim: self, maneuver, platforms };
        match mode {
            SimMode::Sampled { rate } => {
                if !(rate.is_finite() && rate > 0.0) {
                    return bad(format!("rate {rate} must be a finite positive number of Hz"));
                }
                on.sampled(x0.to_vec(), rate, duration, &mut run);
            }
            SimMode::Continuous { step } => {
                if !(step.is_finite() && step > 0.0) {
                    return bad(format!("step {step} must be a finite positive number of seconds"));
                }
                on.continuous(x0.to_vec(), step, duration, &mut run);
            }
        }
        Ok(run)
    }
}

/// One [`Simulator::run_platforms`]: the simulator, the maneuver and the platforms.
struct PlatformRunner<'a, 'd> {
    sim: &'a Simulator<'d>,
    maneuver: &'a dyn Maneuver,
    platforms: &'a [Platform],
}

impl PlatformRunner<'_, '_> {
    /// The formation states g_k of the platform states `x`.
    fn formation(&self, x: &[PlatformState]) -> Vec<Vector3<f64>> {
        self.platforms.iter().zip(x).map(|(p, s)| formation_state(p, s)).collect()
    }

    /// Record the states `x` at `t`.
    fn record(&self, t: f64, x: &[PlatformState], run: &mut PlatformRun) {
        let targets = self.sim.targets(self.maneuver, t);
        run.traj.t.push(t);
        run.traj.g.push(self.sim.recorded(&self.formation(x), &targets));
        run.traj.g_star.push(targets);
        run.states.push(x.to_vec());
    }

    /// The platform states' rates at (t, x); marks the agents whose command saturated.
    fn rates(&self, t: f64, x: &[PlatformState], saturated: &mut Vec<bool>) -> Vec<PlatformState> {
        let u = self.sim.velocity(self.maneuver, t, &self.formation(x));
        saturated.clear();
        self.platforms
            .iter()
            .zip(x)
            .zip(&u)
            .map(|((p, s), u)| {
                let c = command(p, s, u);
                saturated.push(c.saturated);
                state_rate(p, s, &c.command)
            })
            .collect()
    }

    /// Zero-order hold at `rate` Hz, each held command integrated exactly.
    fn sampled(&self, mut x: Vec<PlatformState>, rate: f64, duration: f64, run: &mut PlatformRun) {
        let h = 1.0 / rate;
        let steps = (duration * rate - 1e-9).ceil().max(0.0) as usize;
        for k in 0..steps {
            let t = k as f64 * h;
            self.record(t, &x, run);
            let g = self.formation(&x);
            let u = self.sim.velocity(self.maneuver, t, &g);
            let mut any = false;
            for (a, (s, p)) in x.iter_mut().zip(self.platforms).enumerate() {
                let c = command(p, s, &u[a]);
                if c.saturated {
                    any = true;
                    run.saturated_by_agent[a] += 1;
                }
                *s = integrate(p, s, &c.command, h);
            }
            run.saturated_ticks += usize::from(any);
        }
        run.ticks = steps;
        self.record(steps as f64 * h, &x, run);
    }

    /// RK4 of the platform states with `step`, the command re-evaluated at each stage.
    fn continuous(&self, mut x: Vec<PlatformState>, step: f64, duration: f64, run: &mut PlatformRun) {
        let n = x.len();
        let steps = (duration / step - 1e-9).ceil().max(0.0) as usize;
        let every = ((CONTINUOUS_RECORD_INTERVAL / step).round() as usize).max(1);
        let add = |a: &[PlatformState], b: &[PlatformState], c: f64| -> Vec<PlatformState> {
            a.iter().zip(b).map(|(x, k)| add_state(x, k, c)).collect()
        };
        let mut sat = Vec::with_capacity(n);
        let mut ignore = Vec::with_capacity(n);
        for k in 0..steps {
            let t = k as f64 * step;
            if k % every == 0 {
                self.record(t, &x, run);
            }
            let k1 = self.rates(t, &x, &mut sat);
            let k2 = self.rates(t + step / 2.0, &add(&x, &k1, step / 2.0), &mut ignore);
            let k3 = self.rates(t + step / 2.0, &add(&x, &k2, step / 2.0), &mut ignore);
            let k4 = self.rates(t + step, &add(&x, &k3, step), &mut ignore);
            for a in 0..n {
                let sum = add_state(&add_state(&add_state(&k1[a], &k2[a], 2.0), &k3[a], 2.0), &k4[a], 1.0);
                x[a] = add_state(&x[a], &sum, step / 6.0);
                if sat[a] {
                    run.saturated_by_agent[a] += 1;
                }
            }
            run.saturated_ticks += usize::from(sat.iter().any(|&b| b));
        }
        run.ticks = steps;
        self.record(steps as f64 * step, &x, run);
    }
}

/// One call: assemble, and run from `g0`.
pub fn simulate(
    design: &Design,
    law: LawKind,
    maneuver: &dyn Maneuver,
    g0: &[Vector3<f64>],
    mode: SimMode,
    duration: f64,
) -> Result<Trajectory> {
    Simulator::new(design, law)?.run(maneuver, g0, mode, duration)
}
