//! The Algorithm-1 pipeline: validation, DEPs, θ, each assumption, D, the sampled check and the
//! per-follower data of the [`super::Design`].

use super::*;

// ---------------------------------------------------------------------------------------------
// Analysis

pub(super) struct Ctx {
    nominal: BTreeMap<AgentId, Vector3<f64>>,
    tol_p: f64,
    tol_phi: f64,
}

impl Ctx {
    pub(super) fn g(&self, id: AgentId) -> Vector3<f64> {
        self.nominal.get(&id).copied().unwrap_or_default()
    }

    /// Θᵀ(g̃_u − g̃_v) per coordinate.
    pub(super) fn diff(&self, u: AgentId, v: AgentId, theta: f64) -> Vector3<f64> {
        w_diag(&self.g(u), &self.g(v), theta)
    }

    pub(super) fn tol(&self, q: usize) -> f64 {
        if q < 2 {
            self.tol_p
        } else {
            self.tol_phi
        }
    }
}

pub(super) fn report_of(ok_items: Vec<Offending>) -> AssumptionReport {
    AssumptionReport { ok: ok_items.is_empty(), offending: ok_items }
}

/// Every check, in the order of the paper's Algorithm 1 (each one a named function below);
/// the design when all pass.
pub(super) fn analyze(file: &FormationFile) -> (CheckReport, Option<Design>) {
    let f = &file.formation;
    let mut rep = CheckReport {
        n: f.agents.len(),
        leaders: f.leaders.clone(),
        theta: if let ThetaSpec::Value(t) = f.theta { t } else { 0.0 },
        theta_auto: matches!(f.theta, ThetaSpec::Auto),
        spares: f.spares.iter().map(|s| s.id).collect(),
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
pub(super) fn check_two_neighbours(f: &crate::config::FormationSpec, rep: &mut CheckReport) {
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
pub(super) fn check_input_valid(file: &FormationFile, rep: &mut CheckReport) -> bool {
    if let Err(e) = file.validate() {
        rep.failures.push(e.to_string());
        rep.assumptions.insert("input_valid".into(), AssumptionReport { ok: false, offending: vec![] });
        return false;
    }
    rep.assumptions.insert("input_valid".into(), AssumptionReport { ok: true, offending: vec![] });
    true
}

/// Definition def:2-rooted on the bidirectional closure with the leaders as roots (NOTES §5).
pub(super) fn check_two_rooted(graph: &SensingGraph, rep: &mut CheckReport) {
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
pub(super) fn dep_decomposition(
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
pub(super) fn choose_theta_of(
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
pub(super) fn check_leader_selection(ctx: &Ctx, leaders: [AgentId; 2], theta: f64, rep: &mut CheckReport) {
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
pub(super) fn check_ass_c(ctx: &Ctx, sensing: &BTreeMap<AgentId, [AgentId; 2]>, theta: f64, rep: &mut CheckReport) {
    let mut off = Vec::new();
    for (&k, s) in sensing {
        check_pair(ctx, s[1], s[0], theta, || format!("C-triple ({}, {}, {k})", s[0], s[1]), &mut off);
    }
    push_failures(rep, "ass_c", "Assumption ass_c (W_kk singular)", &off);
    rep.assumptions.insert("ass_c".into(), report_of(off));
}

/// Found DEPs are walked from the end whose entry meets Assumption ass_2rootstab, if only one does.
pub(super) fn orient_for_rootstab(ctx: &Ctx, ds: &mut [Dep], theta: f64) {
    for d in ds.iter_mut() {
        if !rootstab_offending(ctx, d, theta).is_empty() && rootstab_offending(ctx, &d.reversed(), theta).is_empty() {
            *d = d.reversed();
        }
    }
}

/// Assumption ass_2rootrank (eq nondegeneracy condition): each DEP's entry pair and inner
/// edges differ in every θ-frame coordinate.
pub(super) fn check_ass_2rootrank(ctx: &Ctx, ds: &[Dep], theta: f64, rep: &mut CheckReport) {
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
pub(super) fn check_ass_2rootstab(ctx: &Ctx, ds: &[Dep], theta: f64, rep: &mut CheckReport) {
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
pub(super) fn check_m_ff_blocks(ds: &[Dep], blocks: &[[Tridiag; 3]], rep: &mut CheckReport) -> (bool, bool) {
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
pub(super) fn stabilizing_d(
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
pub(super) fn check_sampled_stable(gains: Gains, h_step: f64, s_off: &mut Vec<Offending>, rep: &mut CheckReport) {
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
pub(super) fn follower_data(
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
pub(super) fn check_rank_m(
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
pub(super) struct DenseRank {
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
pub(super) fn dense_rank(m: &DMatrix<f64>) -> DenseRank {
    if m.is_empty() {
        return DenseRank { rank: 0, tol: 0.0, sv: Vec::new() };
    }
    let mut sv: Vec<f64> = m.clone().singular_values().iter().copied().collect();
    sv.sort_by(|a, b| b.total_cmp(a));
    let tol = m.nrows().max(m.ncols()) as f64 * f64::EPSILON * sv[0].max(f64::MIN_POSITIVE);
    let rank = sv.iter().filter(|&&s| s > tol).count();
    DenseRank { rank, tol, sv }
}

pub(super) fn push_failures(rep: &mut CheckReport, _name: &str, what: &str, off: &[Offending]) {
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
pub(super) fn check_pair(
    ctx: &Ctx,
    u: AgentId,
    v: AgentId,
    theta: f64,
    note: impl Fn() -> String,
    off: &mut Vec<Offending>,
) {
    let d = ctx.diff(u, v, theta);
    for q in 0..3 {
        if d[q].abs() <= ctx.tol(q) {
            off.push(Offending { agents: vec![u, v], coord: Some(COORD[q].into()), value: Some(d[q]), note: note() });
        }
    }
}

/// Assumption ass_2rootstab offending pairs (i_h, a_l), l = 2..ℓ.
pub(super) fn rootstab_offending(ctx: &Ctx, d: &Dep, theta: f64) -> Vec<Offending> {
    let mut off = Vec::new();
    for &a in d.inner.iter().skip(1) {
        check_pair(ctx, d.entries[0], a, theta, || "ass_2rootstab".into(), &mut off);
    }
    off
}

/// Every pair the three assumptions and Lemma leader_selection use (NOTES §6).
pub(super) fn all_pairs(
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

pub(super) fn choose_theta(ctx: &Ctx, pairs: &BTreeSet<(AgentId, AgentId)>) -> std::result::Result<f64, ThetaError> {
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
