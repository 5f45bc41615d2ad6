//! The offline design: every check of the paper (Theorem the:rankL, Assumptions ass_2rootrank,
//! ass_2rootstab, ass_c, Lemma lemma_leader_selection), θ = auto (Remark design_feasibility,
//! NOTES §6), the stabilizing D (Theorem the_dsm, Lemma lem:PathG / lem:DiagonalStability,
//! NOTES §2–3) scaled for the sampled law, the sweep gains, and the per-agent parameters.

use std::collections::{BTreeMap, BTreeSet};
use std::f64::consts::FRAC_PI_2;

use nalgebra::{DMatrix, Matrix2, Matrix3, Vector3};
use serde::Serialize;

use crate::config::{AgentId, FormationFile, Gains, LawKind, ThetaSpec};
use crate::error::{FormationError, Result, ThetaError};
use crate::geometry::{big_theta, target, w_diag};
use crate::graph::{Dep, SensingGraph};
use crate::laplacian::{dense_m, dep_block, sweep_gains, FollowerRow, Tridiag, REL_TOL};
use crate::params::{AgentParams, FollowerParams, LeaderParams};

/// Above this many agents the dense rank of M is skipped (per-DEP reasoning, Lemma lem:PathG).
pub const DENSE_LIMIT: usize = 200;

const COORD: [&str; 3] = ["x_theta", "y_theta", "phi"];

/// One offending item of an assumption: agents (a pair, a DEP...), θ-frame coordinate, value.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Offending {
    pub agents: Vec<AgentId>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub coord: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub value: Option<f64>,
    pub note: String,
}

/// Outcome of one named condition.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct AssumptionReport {
    pub ok: bool,
    pub offending: Vec<Offending>,
}

/// A DEP in the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DepReport {
    pub entries: [AgentId; 2],
    pub inner: Vec<AgentId>,
}

/// Spectrum of D·M̂_ff^{h,q} for one DEP h and coordinate q.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DepSpectrum {
    pub dep: usize,
    pub coord: String,
    /// How D was found: "closed_form_l1", "closed_form_l2", "closed_form_l2+improved", "fisher_fuller", "fisher_fuller_fallback".
    pub method: String,
    /// Eigenvalues [re, im] of D·M̂_ff^{h,q} before scaling.
    pub eigenvalues_unscaled: Vec<[f64; 2]>,
    /// The scale applied to D (slowest continuous rate ≈ k_f, sampled law stable).
    pub scale: f64,
    /// Eigenvalues [re, im] of the final D·M̂_ff^{h,q}.
    pub eigenvalues: Vec<[f64; 2]>,
    /// Spectral radius of I − h·D·M̂_ff^{h,q}, h = 1 / control_rate.
    pub sampled_spectral_radius: f64,
}

/// The result of [`check`]: serialisable, every failure named.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct CheckReport {
    pub n: usize,
    pub leaders: Vec<AgentId>,
    /// The θ used (chosen when `theta: auto`).
    pub theta: f64,
    pub theta_auto: bool,
    pub admissible: bool,
    pub deps: Vec<DepReport>,
    /// rank M (dense SVD for n < DENSE_LIMIT, else from the per-DEP determinants).
    pub rank_m: Option<usize>,
    pub rank_method: String,
    pub assumptions: BTreeMap<String, AssumptionReport>,
    /// Diagonal of D, 3 per follower in agent-id order (θ-frame coordinates).
    pub d: Vec<f64>,
    pub d_spectra: Vec<DepSpectrum>,
    /// 3n × 3n M (n ≤ 200), agents in id order, coordinates (x, y, φ).
    pub laplacian: Option<Vec<Vec<f64>>>,
    pub failures: Vec<String>,
}

impl CheckReport {
    /// A human-readable summary.
    pub fn to_human(&self) -> String {
        let mut s = String::new();
        s += &format!(
            "{} agents, leaders {:?}, theta = {:.6} rad{}\n",
            self.n,
            self.leaders,
            self.theta,
            if self.theta_auto { " (auto)" } else { "" }
        );
        for (h, d) in self.deps.iter().enumerate() {
            s += &format!("DEP {}: entries {:?}, inner {:?}\n", h + 1, d.entries, d.inner);
        }
        if let Some(r) = self.rank_m {
            s += &format!("rank M = {r} (3n-6 = {}, {})\n", (3 * self.n).saturating_sub(6), self.rank_method);
        }
        for (name, a) in &self.assumptions {
            s += &format!("  [{}] {name}\n", if a.ok { "ok" } else { "FAIL" });
        }
        for sp in &self.d_spectra {
            let eig: Vec<String> = sp.eigenvalues.iter().map(fmt_c).collect();
            s += &format!(
                "  D DEP {} {} ({}): eig(D M_ff) = [{}], rho(I - hDM) = {:.4}\n",
                sp.dep + 1,
                sp.coord,
                sp.method,
                eig.join(", "),
                sp.sampled_spectral_radius
            );
        }
        for f in &self.failures {
            s += &format!("FAILURE: {f}\n");
        }
        s += if self.admissible { "admissible\n" } else { "NOT admissible\n" };
        s
    }
}

fn fmt_c(e: &[f64; 2]) -> String {
    if e[1].abs() < 1e-12 {
        format!("{:.4}", e[0])
    } else {
        format!("{:.4}{:+.4}i", e[0], e[1])
    }
}

/// Per-follower design data.
#[derive(Debug, Clone, PartialEq)]
struct FollowerData {
    row: FollowerRow,
    d: Vector3<f64>,
    dep_index: usize,
    dep_position: usize,
    left: AgentId,
    right: AgentId,
    left_is_inner: bool,
    alpha: Vector3<f64>,
    pivot: Vector3<f64>,
}

/// An admissible design (Design::new refuses otherwise).
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    /// Agent ids, ascending.
    pub ids: Vec<AgentId>,
    pub leaders: [AgentId; 2],
    pub theta: f64,
    /// g̃_k by index in `ids`.
    pub nominal: Vec<Vector3<f64>>,
    pub gains: Gains,
    pub law: LawKind,
    pub control_rate: f64,
    pub deps: Vec<Dep>,
    followers: BTreeMap<AgentId, FollowerData>,
    /// The report the design was built from.
    pub report: CheckReport,
}

/// Run every design check; never panics.
pub fn check(file: &FormationFile) -> CheckReport {
    analyze(file).0
}

impl Design {
    /// Build the design, or `Err(NotAdmissible { reasons })` naming every failure.
    pub fn new(file: &FormationFile) -> Result<Design> {
        let (report, design) = analyze(file);
        match design {
            Some(mut d) if report.admissible => {
                d.report = report;
                Ok(d)
            }
            _ => Err(FormationError::NotAdmissible { reasons: report.failures.clone() }),
        }
    }

    pub fn index_of(&self, id: AgentId) -> Option<usize> {
        self.ids.binary_search(&id).ok()
    }

    pub fn is_leader(&self, id: AgentId) -> bool {
        self.leaders.contains(&id)
    }

    /// Follower ids, ascending.
    pub fn followers(&self) -> Vec<AgentId> {
        self.followers.keys().copied().collect()
    }

    /// g̃_k.
    pub fn nominal_of(&self, id: AgentId) -> Option<Vector3<f64>> {
        self.index_of(id).map(|i| self.nominal[i])
    }

    /// Row k of M̂ (C-triple and weights); None for leaders / unknown ids.
    pub fn row(&self, id: AgentId) -> Option<&FollowerRow> {
        self.followers.get(&id).map(|f| &f.row)
    }

    /// Non-zero 3×3 blocks of M (equ_mvl, NOTES §1): (row agent, column agent, M_row,col).
    pub fn laplacian_blocks(&self) -> Vec<(AgentId, AgentId, Matrix3<f64>)> {
        let mut out = Vec::with_capacity(3 * self.followers.len());
        for (&k, f) in &self.followers {
            for (c, b) in f.row.m_blocks(self.theta) {
                out.push((k, c, b));
            }
        }
        out
    }

    fn rows(&self) -> BTreeMap<AgentId, FollowerRow> {
        self.followers.iter().map(|(&k, f)| (k, f.row.clone())).collect()
    }

    /// Dense 3n×3n M, agents in id order.
    pub fn laplacian_dense(&self) -> DMatrix<f64> {
        dense_m(&self.ids, &self.rows(), self.theta)
    }

    /// Dense M̂ = M diag(Θ) (its blocks are the diagonal w's).
    pub fn m_hat_dense(&self) -> DMatrix<f64> {
        let n = self.ids.len();
        let mut big = DMatrix::zeros(3 * n, 3 * n);
        let t = big_theta(self.theta);
        for i in 0..n {
            big.fixed_view_mut::<3, 3>(3 * i, 3 * i).copy_from(&t);
        }
        self.laplacian_dense() * big
    }

    /// The parameters agent `id` needs (docs/DESIGN.md).
    pub fn agent_params(&self, id: AgentId) -> Result<AgentParams> {
        if self.is_leader(id) {
            let g = self.nominal_of(id).unwrap_or_default();
            return Ok(AgentParams::Leader(LeaderParams {
                agent_id: id,
                control_rate: self.control_rate,
                theta: self.theta,
                nominal: [g[0], g[1], g[2]],
                k_l: self.gains.k_l,
            }));
        }
        let f = self.followers.get(&id).ok_or_else(|| FormationError::Invalid {
            item: format!("agent {id}"),
            message: "is not an agent of this formation".into(),
        })?;
        let a = |v: &Vector3<f64>| [v[0], v[1], v[2]];
        Ok(AgentParams::Follower(FollowerParams {
            agent_id: id,
            law: self.law,
            control_rate: self.control_rate,
            theta: self.theta,
            neighbors: f.row.neighbors,
            w_jk: a(&f.row.w_jk),
            w_ki: a(&f.row.w_ki),
            k_f: self.gains.k_f,
            d: a(&f.d),
            sweep_left: f.left,
            sweep_left_is_inner: f.left_is_inner,
            sweep_right: f.right,
            sweep_alpha: a(&f.alpha),
            sweep_pivot: a(&f.pivot),
            dep_index: f.dep_index,
            dep_position: f.dep_position,
        }))
    }

    /// g* = (I ⊗ S) g̃ + 1 ⊗ τ (equ_nc), by index in `ids`.
    pub fn targets(&self, s: &Vector3<f64>, tau: &Vector3<f64>) -> Vec<Vector3<f64>> {
        self.nominal.iter().map(|g| target(g, self.theta, s, tau)).collect()
    }

    /// Maneuver parameters (s, τ) from the two leader states (Lemma lemma_leader_selection).
    pub fn maneuver_from_leaders(&self, g_l: &[Vector3<f64>; 2]) -> Result<(Vector3<f64>, Vector3<f64>)> {
        let nl: Vec<Vector3<f64>> = self.leaders.iter().map(|&l| self.nominal_of(l).unwrap_or_default()).collect();
        crate::geometry::maneuver_from_leaders(&nl, self.theta, g_l)
    }

    /// g_f = −diag(Θ) M̂_ff⁻¹ M̂_fl diag(Θᵀ) g_l (eq_gf), solved DEP by DEP (M̂_ff is block
    /// lower-triangular over DEPs, tridiagonal inside): per θ-frame coordinate each inner agent
    /// satisfies g_r = c_L g_L + c_R g_R, solved with the sweep gains. Returns (id, g) for
    /// every agent in id order (leaders as given).
    pub fn followers_from_leaders(&self, g_l: &[Vector3<f64>; 2]) -> Vec<(AgentId, Vector3<f64>)> {
        let tt = big_theta(self.theta).transpose();
        let mut x: BTreeMap<AgentId, Vector3<f64>> = BTreeMap::new();
        x.insert(self.leaders[0], tt * g_l[0]);
        x.insert(self.leaders[1], tt * g_l[1]);
        for dep in &self.deps {
            let xi = x.get(&dep.entries[0]).copied().unwrap_or_default();
            let xj = x.get(&dep.entries[1]).copied().unwrap_or_default();
            let mut beta = Vec::with_capacity(dep.inner.len());
            let mut prev = xi;
            for a in &dep.inner {
                let f = &self.followers[a];
                let (cl, _) = self.sweep_c(f);
                let b = cl.component_mul(&prev).component_div(&f.pivot);
                beta.push(b);
                prev = b;
            }
            let mut right = xj;
            for (r, a) in dep.inner.iter().enumerate().rev() {
                let f = &self.followers[a];
                let v = f.alpha.component_mul(&right) + beta[r];
                x.insert(*a, v);
                right = v;
            }
        }
        let t = big_theta(self.theta);
        self.ids.iter().map(|&k| (k, t * x.get(&k).copied().unwrap_or_default())).collect()
    }

    fn sweep_c(&self, f: &FollowerData) -> (Vector3<f64>, Vector3<f64>) {
        let s = f.row.w_jk + f.row.w_ki;
        let ci = f.row.w_jk.component_div(&s);
        let cj = f.row.w_ki.component_div(&s);
        if f.left == f.row.neighbors[0] {
            (ci, cj)
        } else {
            (cj, ci)
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Analysis

struct Ctx {
    nominal: BTreeMap<AgentId, Vector3<f64>>,
    tol_p: f64,
    tol_phi: f64,
}

impl Ctx {
    fn g(&self, id: AgentId) -> Vector3<f64> {
        self.nominal.get(&id).copied().unwrap_or_default()
    }

    /// Θᵀ(g̃_u − g̃_v) per coordinate.
    fn diff(&self, u: AgentId, v: AgentId, theta: f64) -> Vector3<f64> {
        w_diag(&self.g(u), &self.g(v), theta)
    }

    fn tol(&self, q: usize) -> f64 {
        if q < 2 {
            self.tol_p
        } else {
            self.tol_phi
        }
    }
}

fn report_of(ok_items: Vec<Offending>) -> AssumptionReport {
    AssumptionReport { ok: ok_items.is_empty(), offending: ok_items }
}

/// Every check, in the order of the paper's Algorithm 1 (each one a named function below);
/// the design when all pass.
fn analyze(file: &FormationFile) -> (CheckReport, Option<Design>) {
    let f = &file.formation;
    let mut rep = CheckReport {
        n: f.agents.len(),
        leaders: f.leaders.clone(),
        theta: if let ThetaSpec::Value(t) = f.theta { t } else { 0.0 },
        theta_auto: matches!(f.theta, ThetaSpec::Auto),
        ..Default::default()
    };
    check_two_neighbours(f, &mut rep);
    if !check_input_valid(file, &mut rep) {
        return (rep, None);
    }
    let nominal: BTreeMap<AgentId, Vector3<f64>> =
        f.agents.iter().map(|a| (a.id, Vector3::new(a.x.0, a.y.0, a.phi.0))).collect();
    let scale_p = nominal.values().map(|g| g[0].abs().max(g[1].abs())).fold(1.0, f64::max);
    let scale_phi = nominal.values().map(|g| g[2].abs()).fold(1.0, f64::max);
    let ctx = Ctx { nominal, tol_p: REL_TOL * scale_p, tol_phi: REL_TOL * scale_phi };
    let ids = file.agent_ids();
    let leaders = [f.leaders[0], f.leaders[1]];
    let sensing: BTreeMap<AgentId, [AgentId; 2]> =
        f.sensing.iter().map(|(&k, s)| (k, [s[0].min(s[1]), s[0].max(s[1])])).collect();
    let graph = SensingGraph { ids: ids.clone(), leaders, sensing: sensing.clone() };

    check_two_rooted(&graph, &mut rep);
    let auto_deps = f.deps.is_none();
    let mut deps = dep_decomposition(&graph, f.deps.as_deref(), &mut rep);
    let theta = choose_theta_of(&ctx, f.theta, leaders, &sensing, deps.as_deref(), &mut rep);
    rep.theta = theta;
    check_leader_selection(&ctx, leaders, theta, &mut rep);
    let rows: BTreeMap<AgentId, FollowerRow> =
        sensing.iter().map(|(&k, &s)| (k, FollowerRow::new(k, s, &|a| ctx.g(a), theta))).collect();
    check_ass_c(&ctx, &sensing, theta, &mut rep);
    if let (Some(ds), true) = (deps.as_mut(), auto_deps) {
        orient_for_rootstab(&ctx, ds, theta);
    }
    rep.deps = deps.iter().flatten().map(|d| DepReport { entries: d.entries, inner: d.inner.clone() }).collect();

    let mut followers: BTreeMap<AgentId, FollowerData> = BTreeMap::new();
    let mut m_ff_ok = false;
    if let Some(ds) = &deps {
        check_ass_2rootrank(&ctx, ds, theta, &mut rep);
        check_ass_2rootstab(&ctx, ds, theta, &mut rep);
        // The blocks M̂_ff^{h,q}, per DEP and coordinate (reused for D below).
        let blocks: Vec<[Tridiag; 3]> = ds.iter().map(|d| [0, 1, 2].map(|q| dep_block(d, &rows, q))).collect();
        let piv_ok;
        (m_ff_ok, piv_ok) = check_m_ff_blocks(ds, &blocks, &mut rep);
        let h_step = 1.0 / f.control_rate;
        let (dvals, mut s_off) = stabilizing_d(&ctx, ds, &blocks, theta, f.gains.k_f, h_step, piv_ok, &mut rep);
        check_sampled_stable(f.gains, h_step, &mut s_off, &mut rep);
        followers = follower_data(ds, &rows, &dvals);
        rep.d = followers.values().flat_map(|fd| fd.d.iter().copied().collect::<Vec<_>>()).collect();
    }
    check_rank_m(&ids, &rows, theta, m_ff_ok, &mut rep);

    rep.admissible = rep.failures.is_empty() && rep.assumptions.values().all(|a| a.ok);
    if !rep.admissible && rep.failures.is_empty() {
        rep.failures.push("a design condition failed (see assumptions)".into());
    }
    let design = match (rep.admissible, deps) {
        (true, Some(ds)) => Some(Design {
            ids: ids.clone(),
            leaders,
            theta,
            nominal: ids.iter().map(|&k| ctx.g(k)).collect(),
            gains: f.gains,
            law: f.law,
            control_rate: f.control_rate,
            deps: ds,
            followers,
            // Filled in by Design::new (saves cloning the report).
            report: CheckReport::default(),
        }),
        _ => None,
    };
    (rep, design)
}

/// Every follower senses exactly two agents (DEP-induced graph; recorded first, even if
/// validation fails elsewhere).
fn check_two_neighbours(f: &crate::config::FormationSpec, rep: &mut CheckReport) {
    let bad_count: Vec<Offending> = f
        .sensing
        .iter()
        .filter(|(_, s)| s.len() != 2)
        .map(|(k, s)| Offending {
            agents: vec![*k],
            coord: None,
            value: Some(s.len() as f64),
            note: format!("senses {s:?}"),
        })
        .collect();
    rep.assumptions.insert("two_neighbours".into(), report_of(bad_count));
}

/// Structural validity of the file (ids, references, finiteness); false stops the analysis.
fn check_input_valid(file: &FormationFile, rep: &mut CheckReport) -> bool {
    if let Err(e) = file.validate() {
        rep.failures.push(e.to_string());
        rep.assumptions.insert("input_valid".into(), AssumptionReport { ok: false, offending: vec![] });
        return false;
    }
    rep.assumptions.insert("input_valid".into(), AssumptionReport { ok: true, offending: vec![] });
    true
}

/// Definition def:2-rooted on the bidirectional closure with the leaders as roots (NOTES §5).
fn check_two_rooted(graph: &SensingGraph, rep: &mut CheckReport) {
    let leaders = graph.leaders;
    let tr = graph.two_rooted();
    let mut off = Vec::new();
    if !tr.unreachable.is_empty() {
        rep.failures.push(format!(
            "agents {:?} have no path to the leaders {leaders:?} (bidirectional closure not 2-rooted, Definition def:2-rooted)",
            tr.unreachable
        ));
        off.push(Offending {
            agents: tr.unreachable.clone(),
            coord: None,
            value: None,
            note: "unreachable from the leaders".into(),
        });
    }
    for (cut, lost) in &tr.cuts {
        rep.failures.push(format!(
            "removing agent {cut} disconnects agents {lost:?} from the leaders {leaders:?}: the bidirectional closure is not 2-rooted (Definition def:2-rooted)"
        ));
        let mut agents = vec![*cut];
        agents.extend(lost);
        off.push(Offending {
            agents,
            coord: None,
            value: None,
            note: format!("cut agent {cut}; the others lose every path to the leaders"),
        });
    }
    rep.assumptions.insert("2_rooted".into(), report_of(off));
}

/// The DEP decomposition (Definitions def:dual_entry_path, def:multi_dual_entry_graph): the
/// given `deps:` validated, or found from the graph.
fn dep_decomposition(
    graph: &SensingGraph,
    given: Option<&[crate::config::DepSpec]>,
    rep: &mut CheckReport,
) -> Option<Vec<Dep>> {
    let deps = match given {
        Some(given) => graph.validate_deps(given),
        None => graph.find_deps(),
    };
    match deps {
        Ok(d) => {
            rep.assumptions.insert("dep_decomposition".into(), AssumptionReport { ok: true, offending: vec![] });
            Some(d)
        }
        Err(errs) => {
            let off =
                errs.iter().map(|e| Offending { agents: vec![], coord: None, value: None, note: e.clone() }).collect();
            rep.assumptions.insert("dep_decomposition".into(), AssumptionReport { ok: false, offending: off });
            for e in errs {
                rep.failures.push(format!("DEP decomposition: {e}"));
            }
            None
        }
    }
}

/// θ as given, or `auto`: Remark design_feasibility, extended per NOTES §6.
fn choose_theta_of(
    ctx: &Ctx,
    spec: ThetaSpec,
    leaders: [AgentId; 2],
    sensing: &BTreeMap<AgentId, [AgentId; 2]>,
    deps: Option<&[Dep]>,
    rep: &mut CheckReport,
) -> f64 {
    match spec {
        ThetaSpec::Value(t) => t,
        ThetaSpec::Auto => match choose_theta(ctx, &all_pairs(leaders, sensing, deps)) {
            Ok(t) => t,
            Err(e) => {
                rep.failures.push(e.to_string());
                0.0
            }
        },
    }
}

/// Lemma lemma_leader_selection: the leaders differ in every θ-frame coordinate
/// (rank A(g̃_l, θ) = 6).
fn check_leader_selection(ctx: &Ctx, leaders: [AgentId; 2], theta: f64, rep: &mut CheckReport) {
    let mut off = Vec::new();
    let dl = ctx.diff(leaders[0], leaders[1], theta);
    for q in 0..3 {
        if dl[q].abs() <= ctx.tol(q) {
            off.push(Offending {
                agents: leaders.to_vec(),
                coord: Some(COORD[q].into()),
                value: Some(dl[q]),
                note: "leaders share this θ-frame coordinate".into(),
            });
            rep.failures.push(format!(
                "singular leader configuration: leaders {} and {} have equal {} (difference {:.3e}) at θ = {theta:.6} (Lemma lemma_leader_selection; s_{} would be ineffective)",
                leaders[0], leaders[1], COORD[q], dl[q], ["x", "y", "φ"][q]
            ));
        }
    }
    rep.assumptions.insert("leaders_nonsingular".into(), report_of(off));
}

/// Assumption ass_c: per C-triple (i, j, k), p̃_ji ≠ 0 in every coordinate (W_kk invertible).
fn check_ass_c(ctx: &Ctx, sensing: &BTreeMap<AgentId, [AgentId; 2]>, theta: f64, rep: &mut CheckReport) {
    let mut off = Vec::new();
    for (&k, s) in sensing {
        check_pair(ctx, s[1], s[0], theta, || format!("C-triple ({}, {}, {k})", s[0], s[1]), &mut off);
    }
    push_failures(rep, "ass_c", "Assumption ass_c (W_kk singular)", &off);
    rep.assumptions.insert("ass_c".into(), report_of(off));
}

/// Found DEPs are walked from the end whose entry meets Assumption ass_2rootstab, if only one does.
fn orient_for_rootstab(ctx: &Ctx, ds: &mut [Dep], theta: f64) {
    for d in ds.iter_mut() {
        if !rootstab_offending(ctx, d, theta).is_empty() && rootstab_offending(ctx, &d.reversed(), theta).is_empty() {
            *d = d.reversed();
        }
    }
}

/// Assumption ass_2rootrank (eq nondegeneracy condition): each DEP's entry pair and inner
/// edges differ in every θ-frame coordinate.
fn check_ass_2rootrank(ctx: &Ctx, ds: &[Dep], theta: f64, rep: &mut CheckReport) {
    let mut off = Vec::new();
    for (h, d) in ds.iter().enumerate() {
        check_pair(ctx, d.entries[0], d.entries[1], theta, || format!("DEP {} entry pair", h + 1), &mut off);
        for w in d.inner.windows(2) {
            check_pair(ctx, w[0], w[1], theta, || format!("DEP {} inner edge", h + 1), &mut off);
        }
    }
    push_failures(rep, "ass_2rootrank", "Assumption ass_2rootrank (M̂_ff singular)", &off);
    rep.assumptions.insert("ass_2rootrank".into(), report_of(off));
}

/// Assumption ass_2rootstab (eq stabilitycondition): entry i_h differs from a_l, l ≥ 2.
fn check_ass_2rootstab(ctx: &Ctx, ds: &[Dep], theta: f64, rep: &mut CheckReport) {
    let off: Vec<Offending> = ds
        .iter()
        .enumerate()
        .flat_map(|(h, d)| {
            rootstab_offending(ctx, d, theta).into_iter().map(move |mut o| {
                o.note = format!("DEP {} entry i_h with inner agent a_l, l >= 2", h + 1);
                o
            })
        })
        .collect();
    push_failures(rep, "ass_2rootstab", "Assumption ass_2rootstab (a leading minor of M̂_ff^h vanishes)", &off);
    rep.assumptions.insert("ass_2rootstab".into(), report_of(off));
}

/// Lemma lem:PathG: every block M̂_ff^{h,q} non-singular and its leading minors (the sweep
/// pivots) non-zero. Returns (M̂_ff non-singular, pivots non-zero).
fn check_m_ff_blocks(ds: &[Dep], blocks: &[[Tridiag; 3]], rep: &mut CheckReport) -> (bool, bool) {
    let mut off_ff = Vec::new();
    let mut off_piv = Vec::new();
    for (h, d) in ds.iter().enumerate() {
        for (q, t) in blocks[h].iter().enumerate() {
            if !t.is_nonsingular() {
                off_ff.push(Offending {
                    agents: d.inner.clone(),
                    coord: Some(COORD[q].into()),
                    value: None,
                    note: format!("DEP {} block M̂_ff^(h,{}) singular", h + 1, COORD[q]),
                });
            }
            for (r, p) in t.normalized_pivots().iter().enumerate() {
                if !(p.is_finite() && p.abs() > REL_TOL) {
                    off_piv.push(Offending {
                        agents: vec![d.inner[r]],
                        coord: Some(COORD[q].into()),
                        value: Some(*p),
                        note: format!("DEP {} sweep pivot at position {} (leading minor {} zero)", h + 1, r + 1, r + 1),
                    });
                    break;
                }
            }
        }
    }
    let m_ff_ok = off_ff.is_empty();
    push_failures(rep, "m_ff_nonsingular", "M̂_ff singular (Theorem the:rankL)", &off_ff);
    rep.assumptions.insert("m_ff_nonsingular".into(), report_of(off_ff));
    push_failures(rep, "sweep_pivots", "zero sweep pivot (leading principal minor, Lemma lem:PathG)", &off_piv);
    let piv_ok = off_piv.is_empty();
    rep.assumptions.insert("sweep_pivots".into(), report_of(off_piv));
    (m_ff_ok, piv_ok)
}

/// Theorem the_dsm / Lemma lem:DiagonalStability: a stabilizing diagonal D per DEP and
/// coordinate, scaled for the sampled gain law (spectra recorded). Returns D per follower and the
/// sampled-stability offenders found on the way.
#[allow(clippy::too_many_arguments)]
fn stabilizing_d(
    ctx: &Ctx,
    ds: &[Dep],
    blocks: &[[Tridiag; 3]],
    theta: f64,
    k_f: f64,
    h_step: f64,
    piv_ok: bool,
    rep: &mut CheckReport,
) -> (BTreeMap<AgentId, Vector3<f64>>, Vec<Offending>) {
    let mut d_off = Vec::new();
    let mut s_off = Vec::new();
    let mut dvals: BTreeMap<AgentId, Vector3<f64>> = BTreeMap::new();
    if piv_ok {
        for (h, dep) in ds.iter().enumerate() {
            for (q, t) in blocks[h].iter().enumerate() {
                match design_d(ctx, dep, t, q, theta) {
                    Some((dv, method, known)) => match scale_d(t, &dv, known, k_f, h_step) {
                        Some((scale, eig0, eig, rho)) => {
                            for (r, a) in dep.inner.iter().enumerate() {
                                dvals.entry(*a).or_default()[q] = scale * dv[r];
                            }
                            if !(rho < 1.0) {
                                s_off.push(Offending {
                                    agents: dep.inner.clone(),
                                    coord: Some(COORD[q].into()),
                                    value: Some(rho),
                                    note: format!("DEP {} gain law: spectral radius of I − hDM̂_ff", h + 1),
                                });
                            }
                            rep.d_spectra.push(DepSpectrum {
                                dep: h,
                                coord: COORD[q].into(),
                                method,
                                eigenvalues_unscaled: eig0,
                                scale,
                                eigenvalues: eig,
                                sampled_spectral_radius: rho,
                            });
                        }
                        None => d_off.push(Offending {
                            agents: dep.inner.clone(),
                            coord: Some(COORD[q].into()),
                            value: None,
                            note: format!("DEP {} ({method}): an eigenvalue of D·M̂_ff has Re <= 0", h + 1),
                        }),
                    },
                    None => d_off.push(Offending {
                        agents: dep.inner.clone(),
                        coord: Some(COORD[q].into()),
                        value: None,
                        note: format!("DEP {}: no stabilizing diagonal D found", h + 1),
                    }),
                }
            }
        }
    } else {
        d_off.push(Offending {
            agents: vec![],
            coord: None,
            value: None,
            note: "not attempted: a leading minor is zero".into(),
        });
    }
    push_failures(rep, "d_stable", "stabilizing D (problem computing D)", &d_off);
    rep.assumptions.insert("d_stable".into(), report_of(d_off));
    (dvals, s_off)
}

/// The sampled laws are stable at h = 1 / control_rate: ρ(I − hDM̂_ff) < 1 (gain law, from
/// [`stabilizing_d`]) and h·k < 2 for the tracking gains.
fn check_sampled_stable(gains: Gains, h_step: f64, s_off: &mut Vec<Offending>, rep: &mut CheckReport) {
    for (name, k) in [("k_f", gains.k_f), ("k_l", gains.k_l)] {
        if !(h_step * k < 2.0) {
            s_off.push(Offending {
                agents: vec![],
                coord: None,
                value: Some(h_step * k),
                note: format!(
                    "h·{name} = {:.4} >= 2: the sampled tracking law diverges; lower {name} or raise control_rate",
                    h_step * k
                ),
            });
        }
    }
    push_failures(rep, "sampled_stable", "sampled law unstable", s_off);
    rep.assumptions.insert("sampled_stable".into(), report_of(std::mem::take(s_off)));
}

/// Per follower: its row, D, DEP position and sweep gains (DESIGN.md).
fn follower_data(
    ds: &[Dep],
    rows: &BTreeMap<AgentId, FollowerRow>,
    dvals: &BTreeMap<AgentId, Vector3<f64>>,
) -> BTreeMap<AgentId, FollowerData> {
    let mut followers = BTreeMap::new();
    for (h, dep) in ds.iter().enumerate() {
        let gains = sweep_gains(dep, rows);
        for (r, a) in dep.inner.iter().enumerate() {
            let (l, rr) = dep.partners(r);
            let (alpha, pivot) = gains.get(r).copied().unwrap_or_default();
            if let Some(row) = rows.get(a) {
                followers.insert(
                    *a,
                    FollowerData {
                        row: row.clone(),
                        d: dvals.get(a).copied().unwrap_or_default(),
                        dep_index: h,
                        dep_position: r + 1,
                        left: l,
                        right: rr,
                        left_is_inner: r > 0,
                        alpha,
                        pivot,
                    },
                );
            }
        }
    }
    followers
}

/// Theorem the:rankL (Lemma LaplacianProperties): rank M = 3n − 6 (dense SVD below
/// DENSE_LIMIT agents, else from the per-DEP determinants of Lemma lem:PathG).
///
/// The rank is exact algebra: the leaders' rows of M are zero and the six vectors of A(g̃, θ)
/// span a kernel whose leader part has full rank (Lemma lemma_leader_selection), so
/// rank M = 3n − 6 exactly when M̂_ff is non-singular. The dense SVD is an independent numerical
/// cross-check of that, not a conditioning test: a singular value counts as zero when it is
/// within the SVD's own rounding of zero, 3n·ε·σ_max (see [`dense_rank`]). An ill-conditioned but
/// non-singular M (long chains of DEPs that extrapolate) keeps its rank; how ill-conditioned it is
/// is reported in `rank_method` (σ_{3n−6} / σ_max).
fn check_rank_m(
    ids: &[AgentId],
    rows: &BTreeMap<AgentId, FollowerRow>,
    theta: f64,
    m_ff_ok: bool,
    rep: &mut CheckReport,
) {
    let n = ids.len();
    let want = (3 * n).saturating_sub(6);
    if n <= DENSE_LIMIT {
        let m = dense_m(ids, rows, theta);
        rep.laplacian = Some((0..m.nrows()).map(|r| m.row(r).iter().copied().collect()).collect());
        if n < DENSE_LIMIT {
            let r = dense_rank(&m);
            rep.rank_m = Some(r.rank);
            let ratio = |k: usize| r.sv.get(k.wrapping_sub(1)).map_or(0.0, |s| s / r.sv[0].max(f64::MIN_POSITIVE));
            rep.rank_method = format!(
                "dense SVD (zero below 3n·ε·σ_max = {:.1e}; σ_{want}/σ_max = {:.1e}, σ_{}/σ_max = {:.1e})",
                r.tol,
                ratio(want),
                want + 1,
                ratio(want + 1)
            );
        }
    }
    if n >= DENSE_LIMIT {
        rep.rank_method = "per-DEP determinants (Lemma lem:PathG)".into();
        rep.rank_m = if m_ff_ok { Some(want) } else { None };
    }
    let rank_ok = rep.rank_m == Some(want);
    let off = if rank_ok {
        vec![]
    } else {
        vec![Offending {
            agents: vec![],
            coord: None,
            value: rep.rank_m.map(|r| r as f64),
            note: format!("rank M != 3n-6 = {want}"),
        }]
    };
    if !rank_ok {
        rep.failures.push(format!(
            "rank M = {} but maximum maneuverability needs 3n-6 = {want} (Theorem the:rankL)",
            rep.rank_m.map(|r| r.to_string()).unwrap_or("< 3n-6".into())
        ));
    }
    rep.assumptions.insert("rank_m".into(), report_of(off));
}

/// The numerical rank of a dense matrix, the tolerance used and the singular values (descending).
struct DenseRank {
    rank: usize,
    tol: f64,
    sv: Vec<f64>,
}

/// Numerical rank by SVD: singular values above tol = N·ε·σ_max, N = max(rows, cols) (the
/// tolerance of LAPACK's and NumPy's `matrix_rank`). A backward-stable SVD returns every singular
/// value within a small multiple of ε·σ_max of the exact one, and the entries of M carry rounding
/// of the same relative size: an exact zero lands below tol, and a value well above it is not a
/// rounded zero.
///
/// A larger, arbitrary tolerance (the earlier 1e-9·√N·σ_max) turns conditioning into rank: it
/// declared the n = 91 design of `tests/sensing_design.rs` rank deficient although its smallest
/// non-zero singular value, 6.9e-9, is four million times ε·σ_max (exact rank 3n − 6).
fn dense_rank(m: &DMatrix<f64>) -> DenseRank {
    if m.is_empty() {
        return DenseRank { rank: 0, tol: 0.0, sv: Vec::new() };
    }
    let mut sv: Vec<f64> = m.clone().singular_values().iter().copied().collect();
    sv.sort_by(|a, b| b.total_cmp(a));
    let tol = m.nrows().max(m.ncols()) as f64 * f64::EPSILON * sv[0].max(f64::MIN_POSITIVE);
    let rank = sv.iter().filter(|&&s| s > tol).count();
    DenseRank { rank, tol, sv }
}

fn push_failures(rep: &mut CheckReport, _name: &str, what: &str, off: &[Offending]) {
    for o in off {
        let mut s = format!("{what}: {}", o.note);
        if !o.agents.is_empty() {
            s += &format!(" agents {:?}", o.agents);
        }
        if let Some(c) = &o.coord {
            s += &format!(", {c}");
        }
        if let Some(v) = o.value {
            s += &format!(" = {v:.3e}");
        }
        rep.failures.push(s);
    }
}

/// Add an offending item for each θ-frame coordinate where g̃_u − g̃_v vanishes.
fn check_pair(ctx: &Ctx, u: AgentId, v: AgentId, theta: f64, note: impl Fn() -> String, off: &mut Vec<Offending>) {
    let d = ctx.diff(u, v, theta);
    for q in 0..3 {
        if d[q].abs() <= ctx.tol(q) {
            off.push(Offending { agents: vec![u, v], coord: Some(COORD[q].into()), value: Some(d[q]), note: note() });
        }
    }
}

/// Assumption ass_2rootstab offending pairs (i_h, a_l), l = 2..ℓ.
fn rootstab_offending(ctx: &Ctx, d: &Dep, theta: f64) -> Vec<Offending> {
    let mut off = Vec::new();
    for &a in d.inner.iter().skip(1) {
        check_pair(ctx, d.entries[0], a, theta, || "ass_2rootstab".into(), &mut off);
    }
    off
}

/// Every pair the three assumptions and Lemma leader_selection use (NOTES §6).
fn all_pairs(
    leaders: [AgentId; 2],
    sensing: &BTreeMap<AgentId, [AgentId; 2]>,
    deps: Option<&[Dep]>,
) -> BTreeSet<(AgentId, AgentId)> {
    let mut p = BTreeSet::new();
    let mut add = |a: AgentId, b: AgentId| {
        p.insert((a.min(b), a.max(b)));
    };
    add(leaders[0], leaders[1]);
    for s in sensing.values() {
        add(s[0], s[1]);
    }
    for d in deps.into_iter().flatten() {
        add(d.entries[0], d.entries[1]);
        for w in d.inner.windows(2) {
            add(w[0], w[1]);
        }
        for &a in d.inner.iter().skip(1) {
            add(d.entries[0], a);
        }
    }
    p
}

/// θ = midpoint of the largest gap of the forbidden set {ψ_uv mod π/2} (Remark
/// design_feasibility; the forbidden set is π/2-periodic, NOTES §6). Ties: the smallest θ.
pub fn choose_theta_from_directions(psi: &[f64]) -> f64 {
    let mut r: Vec<f64> = psi.iter().map(|p| p.rem_euclid(FRAC_PI_2)).collect();
    if r.is_empty() {
        return 0.0;
    }
    r.sort_by(|a, b| a.total_cmp(b));
    r.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    let mut best = (f64::NEG_INFINITY, 0.0);
    for k in 0..r.len() {
        let (a, b) = if k + 1 < r.len() { (r[k], r[k + 1]) } else { (r[k], r[0] + FRAC_PI_2) };
        let gap = b - a;
        let mid = ((a + b) / 2.0).rem_euclid(FRAC_PI_2);
        if gap > best.0 + 1e-12 || ((gap - best.0).abs() <= 1e-12 && mid < best.1) {
            best = (gap, mid);
        }
    }
    best.1
}

fn choose_theta(ctx: &Ctx, pairs: &BTreeSet<(AgentId, AgentId)>) -> std::result::Result<f64, ThetaError> {
    let mut psi = Vec::new();
    for &(u, v) in pairs {
        let d = ctx.g(u) - ctx.g(v);
        if d[0].hypot(d[1]) <= ctx.tol_p {
            return Err(ThetaError { u, v });
        }
        psi.push(d[1].atan2(d[0]));
    }
    Ok(choose_theta_from_directions(&psi))
}

/// A candidate D (per inner position) for one DEP block and coordinate, the method used, and the
/// eigenvalues of diag(D)·T when they were already computed (exactly what [`eig_of`] returns).
fn design_d(ctx: &Ctx, dep: &Dep, t: &Tridiag, q: usize, theta: f64) -> Option<(Vec<f64>, String, Option<Eigs>)> {
    let l = t.len();
    if l == 1 {
        // Theorem the_dsm, ℓ = 1: D = w_ijᵀ with (i, j) C-ordered, i.e. d = M̂_kk.
        return Some((vec![t.diag[0]], "closed_form_l1".into(), None));
    }
    if l == 2 {
        // Theorem the_dsm, ℓ = 2, with the row-sign fix of NOTES §2: the closed form holds for the
        // oriented rows (L first); the actual row r is σ_r times it, so d_r = σ_r d_r^paper.
        let (k, lk) = (dep.inner[0], dep.inner[1]);
        let (i, j) = (dep.entries[0], dep.entries[1]);
        let w = |u: AgentId, v: AgentId| ctx.diff(u, v, theta)[q];
        let (w_il, w_kl, w_ij, w_kj) = (w(i, lk), w(k, lk), w(i, j), w(k, j));
        let d1 = w_il.signum() * (w_kl * w_ij * w_kj).abs() + w_il;
        let d2 = w_kl * w_ij * w_il;
        let s1 = if i < lk { 1.0 } else { -1.0 };
        let s2 = if k < j { 1.0 } else { -1.0 };
        let dv = vec![s1 * d1, s2 * d2];
        let e = eig_of(t, &dv);
        if min_re(e.as_slice()) > 0.0 {
            // Badly conditioned closed forms (slow sampled decay) are improved numerically.
            let j0 = conditioning_of(e.as_slice());
            if j0 < 0.1 {
                let mut dv = dv;
                let e = improve(t, &mut dv, j0, e);
                return Some((dv, "closed_form_l2+improved".into(), Some(e)));
            }
            return Some((dv, "closed_form_l2".into(), Some(e)));
        }
        return fisher_fuller(t).map(|(d, e)| (d, "fisher_fuller_fallback".into(), e));
    }
    fisher_fuller(t).map(|(mut d, e)| {
        let e = if l <= 40 {
            let e = e.unwrap_or_else(|| eig_of(t, &d));
            let j0 = conditioning_of(e.as_slice());
            Some(improve(t, &mut d, j0, e))
        } else {
            e
        };
        (d, "fisher_fuller".into(), e)
    })
}

/// Eigenvalues as [re, im]: up to 3 inline (no allocation), else on the heap.
#[derive(Debug, Clone)]
enum Eigs {
    Inline([[f64; 2]; 3], usize),
    Heap(Vec<[f64; 2]>),
}

impl Eigs {
    fn as_slice(&self) -> &[[f64; 2]] {
        match self {
            Eigs::Inline(a, n) => &a[..*n],
            Eigs::Heap(v) => v,
        }
    }
}

/// Eigenvalues of diag(d)·T as [re, im].
fn eig_of(t: &Tridiag, d: &[f64]) -> Eigs {
    eig_lead(&t.diag, &t.sub, &t.sup, d)
}

/// Eigenvalues of diag(d)·T_ℓ as [re, im], T_ℓ the leading ℓ×ℓ block (ℓ = d.len()) of the
/// tridiagonal (diag, sub, sup). The same values in the same order as [`eig_dense`] of the dense
/// product (same Schur iteration); ℓ ≤ 3 with fixed-size matrices, without allocating.
fn eig_lead(diag: &[f64], sub: &[f64], sup: &[f64], d: &[f64]) -> Eigs {
    let l = d.len();
    if l > 3 {
        let t = Tridiag { diag: diag[..l].to_vec(), sub: sub[..l].to_vec(), sup: sup[..l].to_vec() };
        let m = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(d)) * t.to_dense();
        return Eigs::Heap(eig_dense(&m));
    }
    // The dense tridiagonal B and the product diag(d)·B summed exactly as the dense product does
    // (Σ_k A_rk B_kc in k order, zeros included), so signed zeros and non-finite entries match.
    let mut b = [[0.0f64; 3]; 3];
    for r in 0..l {
        b[r][r] = diag[r];
        if r > 0 {
            b[r][r - 1] = sub[r];
        }
        if r + 1 < l {
            b[r][r + 1] = sup[r];
        }
    }
    let mut m = [[0.0f64; 3]; 3];
    for r in 0..l {
        let a = |k: usize| if k == r { d[r] } else { 0.0 };
        for c in 0..l {
            let mut s = a(0) * b[0][c];
            for (k, bk) in b.iter().enumerate().take(l).skip(1) {
                s += a(k) * bk[c];
            }
            m[r][c] = s;
        }
    }
    let mut out = [[f64::NAN, 0.0]; 3];
    if m.iter().take(l).any(|row| row.iter().take(l).any(|x| !x.is_finite())) {
        return Eigs::Inline(out, l);
    }
    let ok = match l {
        0 => true,
        1 => {
            out[0] = [m[0][0], 0.0];
            true
        }
        2 => Matrix2::new(m[0][0], m[0][1], m[1][0], m[1][1])
            .try_schur(1e-14, 100_000)
            .map(|s| {
                for (o, c) in out.iter_mut().zip(s.complex_eigenvalues().iter()) {
                    *o = [c.re, c.im];
                }
            })
            .is_some(),
        _ => Matrix3::new(m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2], m[2][0], m[2][1], m[2][2])
            .try_schur(1e-14, 100_000)
            .map(|s| {
                for (o, c) in out.iter_mut().zip(s.complex_eigenvalues().iter()) {
                    *o = [c.re, c.im];
                }
            })
            .is_some(),
    };
    if !ok {
        out = [[f64::NAN, 0.0]; 3];
    }
    Eigs::Inline(out, l)
}

/// Eigenvalues of a small dense real matrix as [re, im] (Schur; NaN if it fails to converge).
pub fn eig_dense(m: &DMatrix<f64>) -> Vec<[f64; 2]> {
    if m.iter().any(|x| !x.is_finite()) {
        return vec![[f64::NAN, 0.0]; m.nrows()];
    }
    match m.clone().try_schur(1e-14, 100_000) {
        Some(s) => s.complex_eigenvalues().iter().map(|c| [c.re, c.im]).collect(),
        None => vec![[f64::NAN, 0.0]; m.nrows()],
    }
}

fn min_re(e: &[[f64; 2]]) -> f64 {
    e.iter().map(|x| x[0]).fold(f64::INFINITY, |a, b| if b.is_nan() { f64::NEG_INFINITY } else { a.min(b) })
}

fn max_abs(e: &[[f64; 2]]) -> f64 {
    e.iter().map(|x| x[0].hypot(x[1])).fold(0.0, f64::max)
}

/// Constructive proof of Lemma lem:DiagonalStability (Fisher–Fuller): add rows one at a time;
/// sign(d_r) = sign(f_r / f_{r−1}), magnitude shrunk until every eigenvalue of the growing
/// leading block of D·T has a positive real part. Also returns the eigenvalues of diag(d)·T
/// when computed (ℓ ≥ 2).
fn fisher_fuller(t: &Tridiag) -> Option<(Vec<f64>, Option<Eigs>)> {
    let ratios = t.minor_ratios();
    if ratios.iter().any(|p| !(p.is_finite() && *p != 0.0)) {
        return None;
    }
    let mut d = Vec::with_capacity(t.len());
    d.push(1.0 / ratios[0]);
    // Eigenvalues of the accepted leading block diag(d)·T_r (eig_lead is deterministic, so
    // reusing them is the same as recomputing them).
    let mut e_acc: Option<Eigs> = None;
    for &ratio in &ratios[1..] {
        let e_prev = match e_acc.take() {
            Some(e) => e,
            None => eig_lead(&t.diag, &t.sub, &t.sup, &d),
        };
        let mut mag = min_re(e_prev.as_slice()) / ratio.abs();
        let mut found = false;
        for _ in 0..80 {
            d.push(ratio.signum() * mag);
            let e = eig_lead(&t.diag, &t.sub, &t.sup, &d);
            if min_re(e.as_slice()) > 0.0 {
                e_acc = Some(e);
                found = true;
                break;
            }
            d.pop();
            mag *= 0.25;
        }
        if !found {
            return None;
        }
    }
    Some((d, e_acc))
}

/// Conditioning J = min Re λ / max |λ| of diag(d)·T (scale invariant).
#[cfg(test)]
fn conditioning(t: &Tridiag, d: &[f64]) -> f64 {
    conditioning_of(eig_of(t, d).as_slice())
}

/// J from the eigenvalues.
fn conditioning_of(e: &[[f64; 2]]) -> f64 {
    let m = min_re(e);
    if m > 0.0 {
        m / max_abs(e)
    } else {
        f64::NEG_INFINITY
    }
}

/// Improve J by multiplicative coordinate search (keeps Re λ > 0). `best` = J of the given d and
/// `e` its eigenvalues; returns the eigenvalues of the final d.
fn improve(t: &Tridiag, d: &mut [f64], mut best: f64, mut e: Eigs) -> Eigs {
    for _ in 0..12 {
        let mut changed = false;
        for r in 0..d.len() {
            for f in [3.0, 1.0 / 3.0, 1.3, 1.0 / 1.3] {
                let old = d[r];
                d[r] = old * f;
                if surely_not_better(t, d, best * (1.0 + 1e-9)) {
                    d[r] = old;
                    continue;
                }
                let ej = eig_of(t, d);
                let j = conditioning_of(ej.as_slice());
                if j > best * (1.0 + 1e-9) {
                    best = j;
                    e = ej;
                    changed = true;
                } else {
                    d[r] = old;
                }
            }
        }
        if !changed {
            break;
        }
    }
    e
}

/// Cheap, conservative pre-test for [`improve`]: true only when J(diag(d)·T) ≤ `bar` (bar > 0)
/// is certain, so the exact (Schur) evaluation would reject the trial too. ℓ = 3 only: the
/// eigenvalues from the characteristic cubic, trusted when J is below the bar by a margin of 0.01
/// (J ≤ 1) and the block is not strongly non-normal (‖M‖_F ≤ 10 max |λ|), where both methods agree
/// to ~1e-5 max |λ| even for a defective triple eigenvalue. Anything else is left to Schur.
fn surely_not_better(t: &Tridiag, d: &[f64], bar: f64) -> bool {
    if d.len() != 3 {
        return false;
    }
    let (a0, a1, a2) = (d[0] * t.diag[0], d[1] * t.diag[1], d[2] * t.diag[2]);
    let (b0, b1) = (d[0] * t.sup[0], d[1] * t.sup[1]);
    let (c1, c2) = (d[1] * t.sub[1], d[2] * t.sub[2]);
    let fro2 = a0 * a0 + a1 * a1 + a2 * a2 + b0 * b0 + b1 * b1 + c1 * c1 + c2 * c2;
    // det(μI − (M − τI)) = μ³ + pμ + q with τ = tr M / 3.
    let tau = (a0 + a1 + a2) / 3.0;
    let (m0, m1, m2) = (a0 - tau, a1 - tau, a2 - tau);
    let (bc0, bc1) = (b0 * c1, b1 * c2);
    let p = m0 * m1 + m0 * m2 + m1 * m2 - bc0 - bc1;
    let q = -(m0 * (m1 * m2 - bc1) - bc0 * m2);
    let disc = (q / 2.0) * (q / 2.0) + (p / 3.0) * (p / 3.0) * (p / 3.0);
    // (min Re λ, max |λ|²)
    let (min_re, max_abs2) = if disc > 0.0 {
        // One real root μ1 and a complex pair −μ1/2 ± iω.
        let u = (-q / 2.0 - q.signum() * disc.sqrt()).cbrt();
        let mu1 = if u != 0.0 { u - p / (3.0 * u) } else { 0.0 };
        let w2 = 0.75 * mu1 * mu1 + p; // ω² = −(−3μ1²/4 − p)
        let (r1, rc) = (mu1 + tau, tau - mu1 / 2.0);
        if w2 >= 0.0 {
            (r1.min(rc), (r1 * r1).max(rc * rc + w2))
        } else {
            // Rounding put the pair on the real axis: real roots rc ± √(−ω²).
            let s = (-w2).sqrt();
            (r1.min(rc - s), (r1 * r1).max((rc.abs() + s) * (rc.abs() + s)))
        }
    } else {
        // Three real roots (trigonometric form).
        let r = 2.0 * (-p / 3.0).max(0.0).sqrt();
        if r == 0.0 {
            (tau, tau * tau)
        } else {
            let arg = (3.0 * q / (p * r)).clamp(-1.0, 1.0);
            let phi = arg.acos() / 3.0;
            let mut lo = f64::INFINITY;
            let mut hi: f64 = 0.0;
            for k in 0..3 {
                let x = tau + r * (phi - 2.0 * std::f64::consts::PI * k as f64 / 3.0).cos();
                lo = lo.min(x);
                hi = hi.max(x * x);
            }
            (lo, hi)
        }
    };
    if !(min_re.is_finite() && max_abs2.is_finite() && fro2.is_finite() && max_abs2 > 0.0) {
        return false;
    }
    if fro2 > 100.0 * max_abs2 {
        return false;
    }
    min_re / max_abs2.sqrt() < bar - 0.01
}

/// What [`scale_d`] returns: (c, unscaled eigenvalues, scaled eigenvalues, sampled spectral radius).
type ScaledD = (f64, Vec<[f64; 2]>, Vec<[f64; 2]>, f64);

/// Scale c for D: slowest continuous rate = k_f if the sampled law x⁺ = (I − h c D T) x is then
/// stable, else the c ∈ (0, k_f / min Re λ] minimising its spectral radius (golden section; the
/// radius is convex in c). Returns (c, unscaled eig, scaled eig, radius), None if Re λ ≤ 0.
fn scale_d(t: &Tridiag, d: &[f64], known: Option<Eigs>, k_f: f64, h: f64) -> Option<ScaledD> {
    let e0 = known.unwrap_or_else(|| eig_of(t, d)).as_slice().to_vec();
    let m = min_re(&e0);
    if !(m > 0.0) {
        return None;
    }
    let rho = |c: f64| e0.iter().map(|x| (1.0 - h * c * x[0]).hypot(h * c * x[1])).fold(0.0, f64::max);
    let c_norm = k_f / m;
    let mut c = c_norm;
    if !(rho(c) < 1.0 - 1e-12) {
        let (mut a, mut b) = (0.0, c_norm);
        let g = (5f64.sqrt() - 1.0) / 2.0;
        for _ in 0..200 {
            let x1 = b - g * (b - a);
            let x2 = a + g * (b - a);
            if rho(x1) < rho(x2) {
                b = x2;
            } else {
                a = x1;
            }
        }
        c = (a + b) / 2.0;
    }
    let e = e0.iter().map(|x| [c * x[0], c * x[1]]).collect();
    let r = rho(c);
    Some((c, e0, e, r))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn reference(t: &Tridiag, d: &[f64]) -> Vec<[f64; 2]> {
        eig_dense(&(DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(d)) * t.to_dense()))
    }

    /// The stack path for ℓ ≤ 3 runs the same Schur iteration on the same entries as the dense
    /// path: bit-identical values in the same order (NaN in the same cases), zeros of both signs.
    #[test]
    fn small_eigenvalues_match_dense_schur() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for case in 0..30_000 {
            let l = 1 + case % 5;
            let mut x = || -> f64 {
                match rng.gen_range(0..12) {
                    0 => 0.0,
                    1 => -0.0,
                    2 => 1.0,
                    3 => rng.gen_range(-1e3..1e3),
                    4 => rng.gen_range(-1e-3..1e-3),
                    _ => rng.gen_range(-5.0..5.0),
                }
            };
            let t = Tridiag {
                diag: (0..l).map(|_| x()).collect(),
                sub: (0..l).map(|r| if r == 0 { 0.0 } else { x() }).collect(),
                sup: (0..l).map(|r| if r + 1 == l { 0.0 } else { x() }).collect(),
            };
            let d: Vec<f64> = (0..l).map(|_| x()).collect();
            let want = reference(&t, &d);
            let got = eig_of(&t, &d);
            let bits = |e: &[[f64; 2]]| e.iter().map(|v| [v[0].to_bits(), v[1].to_bits()]).collect::<Vec<_>>();
            assert_eq!(bits(got.as_slice()), bits(&want), "{t:?} {d:?}: {:?} vs {want:?}", got.as_slice());
        }
    }

    /// The pre-test of `improve` never rejects a trial the exact evaluation would accept: random,
    /// near-defective and strongly non-normal 3×3 blocks, bars just below the exact J.
    #[test]
    fn improve_pretest_is_conservative() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut hits = 0usize;
        for case in 0..200_000 {
            let kind = case % 4;
            let mut x = |s: f64| rng.gen_range(-s..s);
            let (t, d) = match kind {
                // Generic.
                0 | 1 => (
                    Tridiag {
                        diag: vec![x(5.0), x(5.0), x(5.0)],
                        sub: vec![0.0, x(5.0), x(5.0)],
                        sup: vec![x(5.0), x(5.0), 0.0],
                    },
                    vec![x(3.0), x(3.0), x(3.0)],
                ),
                // Nearly a triple eigenvalue (Jordan-like: equal diagonal, tiny sub-diagonal).
                2 => {
                    let a = x(2.0) + 3.0;
                    let e = 10f64.powf(x(8.0) - 8.0);
                    (
                        Tridiag {
                            diag: vec![a, a + e * x(1.0), a],
                            sub: vec![0.0, e, e * x(1.0)],
                            sup: vec![x(2.0), x(2.0), 0.0],
                        },
                        vec![1.0, 1.0, 1.0],
                    )
                }
                // Strongly non-normal.
                _ => {
                    let big = 10f64.powf(x(3.0) + 1.0);
                    (
                        Tridiag {
                            diag: vec![x(2.0), x(2.0), x(2.0)],
                            sub: vec![0.0, x(1.0) / big, x(1.0)],
                            sup: vec![big * x(1.0), x(1.0), 0.0],
                        },
                        vec![x(2.0), x(2.0), x(2.0)],
                    )
                }
            };
            let j = conditioning(&t, &d);
            let base = if j.is_finite() { j } else { 0.5 };
            for bar in [base - 1e-12, base - 1e-6, base - 0.005, base - 0.0099, base + 0.02, 0.05, 0.5, 1.0] {
                if !(bar > 0.0) {
                    continue;
                }
                if surely_not_better(&t, &d, bar) {
                    hits += 1;
                    assert!(
                        !(j > bar),
                        "kind {kind}: {t:?} {d:?}: J = {j}, bar = {bar}, eig {:?}",
                        eig_of(&t, &d).as_slice()
                    );
                }
            }
        }
        assert!(hits > 100_000, "the pre-test should usually decide ({hits})");
    }

    #[test]
    fn non_finite_blocks_give_nan() {
        let t = Tridiag { diag: vec![1.0, f64::INFINITY], sub: vec![0.0, 1.0], sup: vec![1.0, 0.0] };
        assert!(eig_of(&t, &[1.0, 1.0]).as_slice().iter().all(|e| e[0].is_nan()));
        assert!(eig_of(&t, &[f64::NAN]).as_slice()[0][0].is_nan());
        assert!(
            eig_of(&t, &[1e300, 1.0]).as_slice().iter().all(|e| e[0].is_nan())
                == reference(&t, &[1e300, 1.0]).iter().all(|e| e[0].is_nan())
        );
        let _ = conditioning(&t, &[1.0]);
    }
}
