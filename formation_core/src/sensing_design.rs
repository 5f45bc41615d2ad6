//! `formation design`: build the sensing graph for a shape (step 1 of the paper's Algorithm 1,
//! which the paper leaves to the user).
//!
//! Input: a [`ShapeFile`] (nominal poses g̃_k, the two leaders, θ or `auto`, optional
//! `max_range`). Output: a DEP-induced sensing graph (Definition def:multi_dual_entry_graph:
//! every follower senses exactly two agents; each DEP's entries are leaders or inner agents of
//! earlier DEPs, its inner agents are chained), hence 2-rooted at the leaders (an open ear
//! decomposition of the bidirectional closure plus a virtual root adjacent to both leaders), that
//! meets Assumptions ass_c, ass_2rootrank and ass_2rootstab at the chosen θ, checked in full
//! by [`crate::design::check`] before it is returned.
//!
//! ## Objective and method
//! Short sensing edges (distance of nominal positions): minimise the longest edge, then the total
//! (the sum, over followers, of the lengths of their two edges).
//!
//! * **Lower bound on the longest edge.** Every DEP-induced graph whose edges are ≤ r is an open
//!   ear decomposition of G_r + root (G_r: agents, pairs at distance ≤ r; the root adjacent to
//!   both leaders), so G_r + root must be 2-vertex-connected (Whitney). The least such r,
//!   r_2c, is found by binary search over the sorted pair distances with a linear
//!   articulation-point test. For n ≤ [`EXACT_LIMIT`] all pairs are used and r_2c is the exact
//!   optimum of the geometric problem (ignoring the algebraic pair conditions); above, only the
//!   [`NEIGHBOURS`] nearest neighbours are candidates and the bound reported is the weaker but
//!   exact max over followers of the distance to the second-nearest agent (every follower
//!   senses two distinct agents).
//! * **Construction at a threshold r** (only edges ≤ r): grow the set of placed agents from
//!   the leaders. Greedy, cheapest first: a follower k with two placed agents i, j within r
//!   (ℓ = 1 DEP, cost |ki| + |kj|). When no follower has two placed agents in range, an ear:
//!   a chain of at most [`MAX_EAR`] unplaced agents from one placed agent to another (multi-source
//!   Dijkstra over the unplaced agents, shortest total first). Every DEP is accepted only if its
//!   pairs meet the Assumptions (see [`Problem::dep_ok`]); r is searched (exponential, then
//!   binary) over the candidate edge lengths from the lower bound up, the least r whose
//!   construction succeeds and whose full check passes is kept.
//! * **Optimality gap.** The longest edge found is ≥ the bound; [`DesignStats`] reports both. When
//!   they are equal the longest edge is optimal. For n ≤ MAX_EAR + 2 every chain fits in one ear,
//!   so at r_2c the construction fails only if the algebraic pair conditions (or the cap on
//!   pairs of non-neighbours) forbid it. Shapes that need long chains for short edges (a ring, a
//!   line with the leaders at its ends) get up to about twice the bound. The total length is a
//!   greedy heuristic; its lower bound Σ_k (nearest + second-nearest distance) is reported.
//!
//! Cost: k-nearest neighbours from an R*-tree (`rstar`), O(n log n); each construction is
//! O(n K²) plus the ears; about log₂(n K) constructions.

use std::cmp::Reverse;
use std::collections::{BTreeMap, BTreeSet, BinaryHeap};

use nalgebra::Vector3;
use rstar::primitives::GeomWithData;
use rstar::RTree;
use serde::Serialize;

use crate::config::{AgentId, DepSpec, FormationFile, ShapeFile, ThetaSpec};
use crate::design::{check, CheckReport};
use crate::error::{FormationError, Result};
use crate::geometry::w_diag;
use crate::graph::{articulation_points, unreachable_without};

/// Nearest neighbours per agent that are candidate sensing partners.
pub const NEIGHBOURS: usize = 16;
/// Up to this many agents the lower bound uses every pair (exact 2-connectivity threshold).
pub const EXACT_LIMIT: usize = 1500;
/// Pairs closer than this (relative to the largest coordinate) in a θ-frame coordinate are not
/// used where an Assumption needs them to differ (the check's own tolerance is REL_TOL).
pub const SEP_MARGIN: f64 = 1e-4;
/// Longest chain (inner agents) of one ear.
pub const MAX_EAR: usize = 12;

const COORD: [&str; 3] = ["x_theta", "y_theta", "phi"];

/// What the design achieved, and the bounds it is measured against.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignStats {
    pub n: usize,
    pub theta: f64,
    pub longest_edge: f64,
    pub total_length: f64,
    /// Lower bound on the longest edge of any DEP-induced graph of this shape.
    pub lower_bound_longest: f64,
    pub lower_bound_method: String,
    /// Σ over followers of the distances to the nearest and second-nearest agents.
    pub lower_bound_total: f64,
    pub deps: usize,
    pub longest_dep: usize,
    /// Thresholds r for which a construction was attempted.
    pub constructions: usize,
}

impl DesignStats {
    pub fn to_human(&self) -> String {
        format!(
            "{} agents, theta = {:.6} rad, {} DEPs (longest {} inner agents); longest edge {:.4} (lower bound {:.4}, {}; ratio {:.3}); total {:.4} (lower bound {:.4}); {} constructions",
            self.n,
            self.theta,
            self.deps,
            self.longest_dep,
            self.longest_edge,
            self.lower_bound_longest,
            self.lower_bound_method,
            if self.lower_bound_longest > 0.0 { self.longest_edge / self.lower_bound_longest } else { 1.0 },
            self.total_length,
            self.lower_bound_total,
            self.constructions
        )
    }
}

/// A designed formation: the complete file, its check report, the statistics.
#[derive(Debug, Clone)]
pub struct GraphDesign {
    pub file: FormationFile,
    pub report: CheckReport,
    pub stats: DesignStats,
}

/// One DEP by agent index: a_1 senses entries[0], a_ℓ senses entries[1].
#[derive(Debug, Clone, PartialEq)]
struct Ear {
    entries: [usize; 2],
    inner: Vec<usize>,
}

/// Dijkstra tree of [`Problem::find_ear`]: per agent the path length from the placed agents,
/// the placed root, the parent and the hop count.
struct EarTree {
    dist: Vec<f64>,
    root: Vec<usize>,
    parent: Vec<usize>,
    hops: Vec<usize>,
}

/// The shape, by agent index (ids ascending).
struct Problem {
    ids: Vec<AgentId>,
    g: Vec<Vector3<f64>>,
    leaders: [usize; 2],
    /// None: θ = auto (position conditions are met by the θ chosen afterwards).
    theta: Option<f64>,
    tol: [f64; 3],
    /// Candidate partners, ascending distance, symmetric (avoided pairs removed).
    nbr: Vec<Vec<(usize, f64)>>,
    /// Pairs (lower index first) that must not be a sensing edge.
    avoid: BTreeSet<(usize, usize)>,
}

fn not_admissible(reason: String) -> FormationError {
    FormationError::NotAdmissible { reasons: vec![reason] }
}

impl Problem {
    fn dist(&self, a: usize, b: usize) -> f64 {
        (self.g[a][0] - self.g[b][0]).hypot(self.g[a][1] - self.g[b][1])
    }

    /// The pair may appear in an Assumption: g̃_a − g̃_b non-zero in every θ-frame coordinate
    /// (for θ = auto: distinct positions and yaws; θ is then chosen off every pair's direction).
    fn sep(&self, a: usize, b: usize) -> bool {
        match self.theta {
            Some(t) => {
                let w = w_diag(&self.g[a], &self.g[b], t);
                (0..3).all(|q| w[q].abs() > self.tol[q])
            }
            None => self.dist(a, b) > self.tol[0] && (self.g[a][2] - self.g[b][2]).abs() > self.tol[2],
        }
    }

    /// The DEP i → a_1 ↔ … ↔ a_ℓ ← j meets the Assumptions (oriented so ass_2rootstab holds,
    /// reversed if needed): every edge and the entry pair separated (ass_2rootrank; the entry
    /// edges too, so no weight vanishes), each agent's two sensed agents separated (ass_c), and
    /// the entry i_h separated from a_l, l ≥ 2 (ass_2rootstab).
    fn dep_ok(&self, ear: Ear) -> Option<Ear> {
        let [i, j] = ear.entries;
        let l = ear.inner.len();
        if i == j || l == 0 || !self.sep(i, j) {
            return None;
        }
        let seq: Vec<usize> = std::iter::once(i).chain(ear.inner.iter().copied()).chain(std::iter::once(j)).collect();
        if !seq.windows(2).all(|w| self.sep(w[0], w[1])) {
            return None;
        }
        if l == 1 {
            return Some(ear);
        }
        if !seq.windows(3).all(|w| self.sep(w[0], w[2])) {
            return None;
        }
        if ear.inner[1..].iter().all(|&a| self.sep(i, a)) {
            return Some(ear);
        }
        if ear.inner[..l - 1].iter().all(|&a| self.sep(j, a)) {
            let mut inner = ear.inner;
            inner.reverse();
            return Some(Ear { entries: [j, i], inner });
        }
        None
    }

    /// Best ℓ = 1 option of unplaced k within r: two placed, separated partners of least total.
    fn best_single(&self, k: usize, r: f64, placed: &[bool]) -> Option<(f64, usize, usize)> {
        let cand: Vec<(usize, f64)> =
            self.nbr[k].iter().copied().filter(|&(b, d)| d <= r && placed[b] && self.sep(k, b)).collect();
        let mut best: Option<(f64, usize, usize)> = None;
        for a in 0..cand.len() {
            if best.is_some_and(|b| 2.0 * cand[a].1 >= b.0) {
                break;
            }
            for b in a + 1..cand.len() {
                let s = cand[a].1 + cand[b].1;
                if best.is_some_and(|x| s >= x.0) {
                    break;
                }
                if self.sep(cand[a].0, cand[b].0) {
                    best = Some((s, cand[a].0, cand[b].0));
                    break;
                }
            }
        }
        best
    }

    /// An ear of ≤ MAX_EAR unplaced agents between two distinct placed agents, edges ≤ r,
    /// shortest total first among the Dijkstra tree paths.
    fn find_ear(&self, r: f64, placed: &[bool]) -> Option<Ear> {
        let tree = self.ear_tree(r, placed);
        let path = |mut u: usize| -> Vec<usize> {
            let mut p = Vec::new();
            while !placed[u] {
                p.push(u);
                u = tree.parent[u];
            }
            p.reverse();
            p
        };
        for (_, u, q) in self.closing_edges(r, placed, &tree) {
            if !self.sep(u, q) {
                continue;
            }
            let mut inner = path(u);
            let j = if placed[q] {
                q
            } else {
                let mut back = path(q);
                back.reverse();
                inner.extend(back);
                tree.root[q]
            };
            if let Some(e) = self.dep_ok(Ear { entries: [tree.root[u], j], inner }) {
                return Some(e);
            }
        }
        None
    }

    /// Shortest paths (≤ MAX_EAR hops, edges ≤ r, separated pairs) from the placed agents
    /// through the unplaced ones.
    fn ear_tree(&self, r: f64, placed: &[bool]) -> EarTree {
        let n = self.g.len();
        let mut t = EarTree {
            dist: vec![f64::INFINITY; n],
            root: vec![usize::MAX; n],
            parent: vec![usize::MAX; n],
            hops: vec![0usize; n],
        };
        let mut heap: BinaryHeap<Reverse<(u64, usize)>> = BinaryHeap::new();
        for p in (0..n).filter(|&p| placed[p]) {
            for &(u, d) in &self.nbr[p] {
                if !placed[u] && d <= r && d < t.dist[u] && self.sep(p, u) {
                    t.dist[u] = d;
                    t.root[u] = p;
                    t.parent[u] = p;
                    t.hops[u] = 1;
                    heap.push(Reverse((d.to_bits(), u)));
                }
            }
        }
        while let Some(Reverse((du, u))) = heap.pop() {
            let du = f64::from_bits(du);
            if du > t.dist[u] || t.hops[u] >= MAX_EAR {
                continue;
            }
            for &(v, d) in &self.nbr[u] {
                if !placed[v] && d <= r && du + d < t.dist[v] && self.sep(u, v) {
                    t.dist[v] = du + d;
                    t.root[v] = t.root[u];
                    t.parent[v] = u;
                    t.hops[v] = t.hops[u] + 1;
                    heap.push(Reverse(((du + d).to_bits(), v)));
                }
            }
        }
        t
    }

    /// Closing edges of the tree, shortest ear first: u–q with q placed (not u's root), or u–v
    /// with different roots.
    fn closing_edges(&self, r: f64, placed: &[bool], t: &EarTree) -> Vec<(f64, usize, usize)> {
        let mut closing: Vec<(f64, usize, usize)> = Vec::new();
        for u in (0..self.g.len()).filter(|&u| t.dist[u].is_finite()) {
            for &(q, d) in &self.nbr[u] {
                if d > r {
                    continue;
                }
                if placed[q] && q != t.root[u] {
                    closing.push((t.dist[u] + d, u, q));
                } else if !placed[q]
                    && u < q
                    && t.dist[q].is_finite()
                    && t.root[q] != t.root[u]
                    && t.hops[u] + t.hops[q] <= MAX_EAR
                {
                    closing.push((t.dist[u] + d + t.dist[q], u, q));
                }
            }
        }
        closing.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
        closing
    }

    /// Construct a DEP-induced graph with edges ≤ r, or return the agents left unplaced.
    fn build(&self, r: f64) -> std::result::Result<Vec<Ear>, Vec<usize>> {
        let n = self.g.len();
        let mut placed = vec![false; n];
        let mut count = 0;
        let mut ears = Vec::new();
        let mut heap: BinaryHeap<Reverse<(u64, usize, usize, usize)>> = BinaryHeap::new();
        let place = |a: usize, placed: &mut Vec<bool>, heap: &mut BinaryHeap<Reverse<(u64, usize, usize, usize)>>| {
            placed[a] = true;
            for &(m, d) in &self.nbr[a] {
                if d <= r && !placed[m] {
                    if let Some((s, i, j)) = self.best_single(m, r, placed) {
                        heap.push(Reverse((s.to_bits(), m, i, j)));
                    }
                }
            }
        };
        for l in self.leaders {
            place(l, &mut placed, &mut heap);
            count += 1;
        }
        while count < n {
            if let Some(Reverse((_, k, i, j))) = heap.pop() {
                if !placed[k] {
                    ears.push(Ear { entries: [i, j], inner: vec![k] });
                    place(k, &mut placed, &mut heap);
                    count += 1;
                }
                continue;
            }
            match self.find_ear(r, &placed) {
                Some(e) => {
                    for &a in &e.inner {
                        place(a, &mut placed, &mut heap);
                        count += 1;
                    }
                    ears.push(e);
                }
                None => return Err((0..n).filter(|&a| !placed[a]).collect()),
            }
        }
        Ok(ears)
    }

    /// Undirected adjacency of G_r (edges from `edges`, ascending length, first `m`) plus the
    /// root (index n) adjacent to both leaders.
    fn adjacency(&self, edges: &[(f64, usize, usize)], m: usize) -> Vec<Vec<usize>> {
        let n = self.g.len();
        let mut adj = vec![Vec::new(); n + 1];
        for &(_, a, b) in &edges[..m] {
            adj[a].push(b);
            adj[b].push(a);
        }
        for l in self.leaders {
            adj[n].push(l);
            adj[l].push(n);
        }
        adj
    }

    /// G + root 2-vertex-connected (so an open ear decomposition from the leaders exists).
    fn two_connected(&self, adj: &[Vec<usize>]) -> bool {
        let n = self.g.len();
        let (disc, arts) = articulation_points(adj, n);
        if !arts.is_empty() || disc.contains(&usize::MAX) {
            return false;
        }
        // The root is no cut either: G itself connected.
        let mut seen = vec![false; n + 1];
        seen[n] = true;
        let mut stack = vec![self.leaders[0]];
        seen[self.leaders[0]] = true;
        let mut reached = 1;
        while let Some(v) = stack.pop() {
            for &w in &adj[v] {
                if !seen[w] {
                    seen[w] = true;
                    reached += 1;
                    stack.push(w);
                }
            }
        }
        reached == n
    }

    /// Why G (edges ≤ cap) + root is not 2-connected: agents without a path, cut agents.
    fn explain_cut(&self, adj: &[Vec<usize>], cap: f64) -> String {
        let n = self.g.len();
        let (disc, arts) = articulation_points(adj, n);
        let unreachable: Vec<AgentId> = (0..n).filter(|&v| disc[v] == usize::MAX).map(|v| self.ids[v]).collect();
        let mut parts = Vec::new();
        if !unreachable.is_empty() {
            parts.push(format!("agents {unreachable:?} have no chain of candidate edges <= {cap} to the leaders"));
        }
        for v in arts.into_iter().take(10) {
            let lost: Vec<AgentId> = unreachable_without(adj, n, v)
                .into_iter()
                .filter(|&u| u < n && disc[u] != usize::MAX)
                .map(|u| self.ids[u])
                .collect();
            parts.push(format!("agents {lost:?} reach the leaders only through agent {}", self.ids[v]));
        }
        if parts.is_empty() {
            parts.push(format!(
                "leaders {} and {} are joined by no chain of followers with edges <= {cap}",
                self.ids[self.leaders[0]], self.ids[self.leaders[1]]
            ));
        }
        format!(
            "no DEP-induced (2-rooted) sensing graph with every edge <= {cap}: {} (Definition def:2-rooted: every follower needs two agent-disjoint chains to the leaders)",
            parts.join("; ")
        )
    }

    /// Least r with G_r + root 2-connected over `edges` (ascending), or None.
    fn two_connected_threshold(&self, edges: &[(f64, usize, usize)]) -> Option<f64> {
        if edges.is_empty() || !self.two_connected(&self.adjacency(edges, edges.len())) {
            return None;
        }
        let (mut lo, mut hi) = (0usize, edges.len()); // predicate false at lo (0 edges), true at hi
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if self.two_connected(&self.adjacency(edges, mid)) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        Some(edges[hi - 1].0)
    }
}

/// k nearest neighbours (excluding itself) of every point, ascending distance, symmetrised.
fn neighbours(g: &[Vector3<f64>], k: usize) -> Vec<Vec<(usize, f64)>> {
    let pts: Vec<GeomWithData<[f64; 2], usize>> =
        g.iter().enumerate().map(|(i, p)| GeomWithData::new([p[0], p[1]], i)).collect();
    let tree = RTree::bulk_load(pts);
    let n = g.len();
    let mut nbr: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    for (a, p) in g.iter().enumerate() {
        for q in tree.nearest_neighbor_iter([p[0], p[1]]).filter(|q| q.data != a).take(k) {
            let b = q.data;
            let d = (p[0] - g[b][0]).hypot(p[1] - g[b][1]);
            nbr[a].push((b, d));
            nbr[b].push((a, d));
        }
    }
    for l in &mut nbr {
        l.sort_by(|x, y| x.1.total_cmp(&y.1).then(x.0.cmp(&y.0)));
        l.dedup_by_key(|x| x.0);
    }
    nbr
}

/// Refusals that need no search: too few agents, leaders at one point or with one yaw, a
/// coordinate shared by every agent (collinear along a θ-frame axis, or one yaw for all).
fn precheck(p: &Problem) -> Result<()> {
    let n = p.g.len();
    if n < 3 {
        return Err(FormationError::Invalid {
            item: "formation.agents".into(),
            message: format!("{n} agents: a formation needs at least 3 (the two leaders and a follower sensing both)"),
        });
    }
    let [l0, l1] = p.leaders;
    let (a, b) = (p.ids[l0], p.ids[l1]);
    if p.dist(l0, l1) <= p.tol[0] {
        return Err(not_admissible(format!(
            "leaders {a} and {b} are at the same nominal position ({}, {}): the maneuver parameters are not determined by the leaders (Lemma lemma_leader_selection); choose leaders at different points",
            p.g[l0][0], p.g[l0][1]
        )));
    }
    let coords: Vec<(usize, Vec<f64>)> = match p.theta {
        Some(t) => (0..3).map(|q| (q, p.g.iter().map(|g| w_diag(g, &Vector3::zeros(), t)[q]).collect())).collect(),
        None => vec![(2, p.g.iter().map(|g| g[2]).collect())],
    };
    for (q, v) in coords {
        let (lo, hi) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
        if hi - lo <= p.tol[q] {
            let what = if q == 2 {
                "all agents have the same nominal yaw phi".to_string()
            } else {
                format!(
                    "the shape is collinear along the θ-frame {} axis (θ = {}): all agents have the same {}",
                    COORD[1 - q],
                    p.theta.unwrap_or(0.0),
                    COORD[q]
                )
            };
            return Err(not_admissible(format!(
                "{what} = {lo:.6}: every block of M̂_ff in coordinate {} is zero, M̂_ff is singular (Theorem the:rankL, Assumption ass_2rootrank){}",
                COORD[q],
                if q < 2 { "; choose another theta or `theta: auto`" } else { "" }
            )));
        }
        if let Some(t) = p.theta {
            let d = w_diag(&p.g[l0], &p.g[l1], t)[q];
            if d.abs() <= p.tol[q] {
                return Err(not_admissible(format!(
                    "leaders {a} and {b} have the same {} to within {:.1e} (difference {d:.3e}) at θ = {t}: singular leader configuration (Lemma lemma_leader_selection; the designer's margin is {SEP_MARGIN:e} of the largest coordinate); choose another theta or `theta: auto`",
                    COORD[q], p.tol[q]
                )));
            }
        } else if q == 2 && (p.g[l0][2] - p.g[l1][2]).abs() <= p.tol[2] {
            return Err(not_admissible(format!(
                "leaders {a} and {b} have the same nominal yaw to within {:.1e} (difference {:.3e}): singular leader configuration (Lemma lemma_leader_selection; the designer's margin is {SEP_MARGIN:e} of the largest yaw, at least 1 rad)",
                p.tol[2],
                p.g[l0][2] - p.g[l1][2]
            )));
        }
    }
    Ok(())
}

/// The design problem of `shape` (agents by index, ids ascending; no neighbour lists yet).
fn problem_of(shape: &ShapeFile) -> Problem {
    let f = &shape.formation;
    let mut agents: Vec<_> = f.agents.iter().map(|a| (a.id, Vector3::new(a.x.0, a.y.0, a.phi.0))).collect();
    agents.sort_by_key(|a| a.0);
    let ids: Vec<AgentId> = agents.iter().map(|a| a.0).collect();
    let g: Vec<Vector3<f64>> = agents.iter().map(|a| a.1).collect();
    let idx = |id: AgentId| ids.binary_search(&id).unwrap_or(0);
    let scale_p = g.iter().map(|v| v[0].abs().max(v[1].abs())).fold(1.0, f64::max);
    let scale_phi = g.iter().map(|v| v[2].abs()).fold(1.0, f64::max);
    Problem {
        ids: ids.clone(),
        leaders: [idx(f.leaders[0]), idx(f.leaders[1])],
        theta: match f.theta {
            ThetaSpec::Value(t) => Some(t),
            ThetaSpec::Auto => None,
        },
        // a margin above the check's tolerance: nearly coincident coordinates make M̂ ill-conditioned
        tol: [SEP_MARGIN * scale_p, SEP_MARGIN * scale_p, SEP_MARGIN * scale_phi],
        nbr: Vec::new(),
        avoid: BTreeSet::new(),
        g,
    }
}

/// Candidate edges within `cap`, ascending length: all pairs (`exact`) or the neighbour lists.
fn candidate_edges(p: &Problem, cap: f64, exact: bool) -> Vec<(f64, usize, usize)> {
    let n = p.g.len();
    let mut edges: Vec<(f64, usize, usize)> = if exact {
        (0..n)
            .flat_map(|a| (a + 1..n).map(move |b| (a, b)))
            .filter(|ab| !p.avoid.contains(ab))
            .map(|(a, b)| (p.dist(a, b), a, b))
            .filter(|e| e.0 <= cap)
            .collect()
    } else {
        p.nbr
            .iter()
            .enumerate()
            .flat_map(|(a, l)| l.iter().filter(move |x| x.0 > a).map(move |&(b, d)| (d, a, b)))
            .filter(|e| e.0 <= cap)
            .collect()
    };
    edges.sort_by(|x, y| x.0.total_cmp(&y.0));
    edges
}

/// The least threshold of `rs` (ascending) whose construction succeeds, by exponential then
/// binary search: its index and ears. `constructions` counts the constructions tried.
fn least_threshold(p: &Problem, rs: &[f64], cap: f64, constructions: &mut usize) -> Result<(usize, Vec<Ear>)> {
    let mut attempt = |r: f64| -> Option<Vec<Ear>> {
        *constructions += 1;
        p.build(r).ok()
    };
    let (mut lo, mut hi) = (None::<usize>, None::<(usize, Vec<Ear>)>);
    let mut step = 1usize;
    let mut i = 0usize;
    while i < rs.len() {
        match attempt(rs[i]) {
            Some(e) => {
                hi = Some((i, e));
                break;
            }
            None => {
                lo = Some(i);
                i += step;
                step *= 2;
            }
        }
    }
    if hi.is_none() && lo != Some(rs.len() - 1) {
        let last = rs.len() - 1;
        match attempt(rs[last]) {
            Some(e) => hi = Some((last, e)),
            None => lo = Some(last),
        }
    }
    let Some((mut hi_i, mut ears)) = hi else {
        let unplaced = p.build(*rs.last().unwrap_or(&cap)).err().unwrap_or_default();
        let list: Vec<AgentId> = unplaced.iter().map(|&a| p.ids[a]).collect();
        return Err(not_admissible(format!(
            "no DEP-induced sensing graph meeting Assumptions ass_c, ass_2rootrank, ass_2rootstab found{}: agents {list:?} could not be attached (their candidate partners coincide with each other in some θ-frame coordinate, or need a chain longer than {MAX_EAR})",
            if cap.is_finite() { format!(" within max_range = {cap}") } else { String::new() }
        )));
    };
    let mut lo_i = lo.map(|l| l as isize).unwrap_or(-1);
    while hi_i as isize - lo_i > 1 {
        let mid = ((lo_i + hi_i as isize) / 2) as usize;
        match attempt(rs[mid]) {
            Some(e) => {
                hi_i = mid;
                ears = e;
            }
            None => lo_i = mid as isize,
        }
    }
    Ok((hi_i, ears))
}

/// Lower bounds on the longest edge and the total length, for [`DesignStats`].
struct LowerBounds {
    longest: f64,
    method: String,
    total: f64,
}

/// Design the sensing graph for `shape` (see the module documentation).
pub fn design_graph(shape: &ShapeFile) -> Result<GraphDesign> {
    design_graph_avoiding(shape, &BTreeSet::new())
}

/// A sensing pair by agent id, the lower id first ([`edge`]).
pub type Edge = [AgentId; 2];

/// The pair {a, b} as an [`Edge`] (order-free).
pub fn edge(a: AgentId, b: AgentId) -> Edge {
    [a.min(b), a.max(b)]
}

/// [`design_graph`] with no sensing edge between the pairs in `avoid` (neither senses the other:
/// a line of sight lost, a link out of range). Pairs naming an agent not in `shape` are an error.
pub fn design_graph_avoiding(shape: &ShapeFile, avoid: &BTreeSet<Edge>) -> Result<GraphDesign> {
    shape.validate()?;
    let f = &shape.formation;
    let mut p = problem_of(shape);
    let n = p.ids.len();
    let mut avoid_idx = BTreeSet::new();
    for &[a, b] in avoid {
        match (p.ids.binary_search(&a), p.ids.binary_search(&b)) {
            (Ok(i), Ok(j)) if i != j => {
                avoid_idx.insert((i.min(j), i.max(j)));
            }
            _ => {
                return Err(FormationError::Invalid {
                    item: format!("avoided edge {a}-{b}"),
                    message: "names an agent that is not in the shape (or the same agent twice)".into(),
                })
            }
        }
    }
    precheck(&p)?;
    let cap = f.max_range.unwrap_or(f64::INFINITY);
    let exact = n <= EXACT_LIMIT;
    p.nbr = neighbours(&p.g, (n - 1).min(NEIGHBOURS));
    for (a, l) in p.nbr.iter_mut().enumerate() {
        l.retain(|&(b, _)| !avoid_idx.contains(&(a.min(b), a.max(b))));
    }
    p.avoid = avoid_idx;
    // Every follower senses two distinct agents: Σ (nearest + second nearest) bounds the total,
    // the largest second-nearest distance the longest edge.
    let followers: Vec<usize> = (0..n).filter(|a| !p.leaders.contains(a)).collect();
    let second = |a: usize| p.nbr[a].get(1).map(|x| x.1).unwrap_or(f64::INFINITY);
    let first = |a: usize| p.nbr[a].first().map(|x| x.1).unwrap_or(f64::INFINITY);
    let lower_bound_total: f64 = followers.iter().map(|&a| first(a) + second(a)).sum();
    let second_nn = followers.iter().map(|&a| second(a)).fold(0.0, f64::max);
    let edges = candidate_edges(&p, cap, exact);
    let Some(r2c) = p.two_connected_threshold(&edges) else {
        let adj = p.adjacency(&edges, edges.len());
        let mut msg = p.explain_cut(&adj, cap);
        if !exact {
            msg += &format!(" (candidates: the {NEIGHBOURS} nearest neighbours of each agent)");
        }
        return Err(not_admissible(msg));
    };
    let (longest, method) = if exact {
        (r2c, "2-connectivity threshold over all pairs".to_string())
    } else {
        (second_nn, "largest second-nearest-neighbour distance".to_string())
    };
    let bounds = LowerBounds { longest, method, total: lower_bound_total };
    drop(edges);
    // Candidate thresholds: the neighbour-list edge lengths in [r2c, cap].
    let mut rs: Vec<f64> = p.nbr.iter().flatten().map(|x| x.1).filter(|&d| d >= r2c && d <= cap).collect();
    rs.push(r2c);
    rs.sort_by(|a, b| a.total_cmp(b));
    rs.dedup();
    let mut constructions = 0;
    let (hi_i, ears) = least_threshold(&p, &rs, cap, &mut constructions)?;
    checked_design(shape, &p, &rs, hi_i, ears, bounds, constructions)
}

/// The full check of the construction at `rs[hi_i]`; on a (numerical) failure, larger thresholds.
fn checked_design(
    shape: &ShapeFile,
    p: &Problem,
    rs: &[f64],
    mut hi_i: usize,
    mut ears: Vec<Ear>,
    bounds: LowerBounds,
    mut constructions: usize,
) -> Result<GraphDesign> {
    let mut tries = 0;
    loop {
        let file = to_file(shape, p, &ears);
        let report = check(&file);
        if report.admissible {
            let mut file = file;
            file.formation.theta = ThetaSpec::Value(report.theta);
            let stats = stats_of(p, &ears, report.theta, bounds.longest, bounds.method, bounds.total, constructions);
            return Ok(GraphDesign { file, report, stats });
        }
        tries += 1;
        let next = hi_i + (1usize << tries).min(rs.len());
        if tries > 6 || next >= rs.len() {
            return Err(FormationError::NotAdmissible { reasons: report.failures });
        }
        hi_i = next;
        constructions += 1;
        match p.build(rs[hi_i]) {
            Ok(e) => ears = e,
            Err(_) => return Err(FormationError::NotAdmissible { reasons: report.failures }),
        }
    }
}

fn to_file(shape: &ShapeFile, p: &Problem, ears: &[Ear]) -> FormationFile {
    let mut sensing = BTreeMap::new();
    let mut deps = Vec::with_capacity(ears.len());
    for e in ears {
        let l = e.inner.len();
        for (r, &a) in e.inner.iter().enumerate() {
            let left = if r == 0 { e.entries[0] } else { e.inner[r - 1] };
            let right = if r + 1 == l { e.entries[1] } else { e.inner[r + 1] };
            sensing.insert(p.ids[a], vec![p.ids[left], p.ids[right]]);
        }
        deps.push(DepSpec {
            entries: [p.ids[e.entries[0]], p.ids[e.entries[1]]],
            inner: e.inner.iter().map(|&a| p.ids[a]).collect(),
        });
    }
    shape.with_graph(sensing, Some(deps), shape.formation.theta)
}

fn stats_of(
    p: &Problem,
    ears: &[Ear],
    theta: f64,
    lb: f64,
    lb_method: String,
    lb_total: f64,
    constructions: usize,
) -> DesignStats {
    let mut longest: f64 = 0.0;
    let mut total = 0.0;
    for e in ears {
        let seq: Vec<usize> =
            std::iter::once(e.entries[0]).chain(e.inner.iter().copied()).chain(std::iter::once(e.entries[1])).collect();
        for r in 1..seq.len() - 1 {
            for nb in [seq[r - 1], seq[r + 1]] {
                let d = p.dist(seq[r], nb);
                longest = longest.max(d);
                total += d;
            }
        }
    }
    DesignStats {
        n: p.g.len(),
        theta,
        longest_edge: longest,
        total_length: total,
        lower_bound_longest: lb,
        lower_bound_method: lb_method,
        lower_bound_total: lb_total,
        deps: ears.len(),
        longest_dep: ears.iter().map(|e| e.inner.len()).max().unwrap_or(0),
        constructions,
    }
}
