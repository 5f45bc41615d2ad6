//! Sensing-graph structure (Section "Graph Theory"): 2-rootedness of the bidirectional closure
//! with the leaders as roots (Definition def:2-rooted, NOTES §5) and the DEP decomposition of the
//! graph itself (Definitions def:dual_entry_path, def:multi_dual_entry_graph).
//!
//! Edge (i, k): k senses i. Every follower senses exactly two agents.

use std::cmp::Reverse;
use std::collections::{BTreeMap, BTreeSet, BinaryHeap, HashMap};

use serde::Serialize;

use crate::config::{AgentId, DepSpec};
use crate::error::DepError;

/// A dual-entry path: a_1 senses entries[0] (= i), a_ℓ senses entries[1] (= j); inner a_1..a_ℓ.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Dep {
    pub entries: [AgentId; 2],
    pub inner: Vec<AgentId>,
}

impl Dep {
    /// The same DEP walked from the other end.
    pub fn reversed(&self) -> Dep {
        let mut inner = self.inner.clone();
        inner.reverse();
        Dep { entries: [self.entries[1], self.entries[0]], inner }
    }

    /// (L, R) of inner position r (0-based): L = a_{r−1} or i, R = a_{r+1} or j.
    pub fn partners(&self, r: usize) -> (AgentId, AgentId) {
        let l = if r == 0 { self.entries[0] } else { self.inner[r - 1] };
        let rr = if r + 1 == self.inner.len() { self.entries[1] } else { self.inner[r + 1] };
        (l, rr)
    }
}

/// The sensing graph: ids (sorted), the two leaders, follower → the two sensed agents.
#[derive(Debug, Clone)]
pub struct SensingGraph {
    pub ids: Vec<AgentId>,
    pub leaders: [AgentId; 2],
    pub sensing: BTreeMap<AgentId, [AgentId; 2]>,
}

/// Result of the 2-rootedness test on the bidirectional closure.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct TwoRootedReport {
    pub ok: bool,
    /// Agents with no bidirectional-closure path to any leader.
    pub unreachable: Vec<AgentId>,
    /// (cut agent, agents that lose every path to the leaders when it is removed); at most 10.
    pub cuts: Vec<(AgentId, Vec<AgentId>)>,
}

impl SensingGraph {
    pub fn is_leader(&self, id: AgentId) -> bool {
        self.leaders.contains(&id)
    }

    pub fn followers(&self) -> Vec<AgentId> {
        self.ids.iter().copied().filter(|&k| !self.is_leader(k)).collect()
    }

    fn senses(&self, k: AgentId, i: AgentId) -> bool {
        self.sensing.get(&k).is_some_and(|s| s.contains(&i))
    }

    /// Undirected adjacency of the bidirectional closure, by index in `ids`.
    fn closure_adjacency(&self) -> Vec<Vec<usize>> {
        let idx: HashMap<AgentId, usize> = self.ids.iter().enumerate().map(|(i, &a)| (a, i)).collect();
        let mut adj = vec![Vec::new(); self.ids.len()];
        for (&k, s) in &self.sensing {
            for i in s {
                if let (Some(&a), Some(&b)) = (idx.get(&k), idx.get(i)) {
                    adj[a].push(b);
                    adj[b].push(a);
                }
            }
        }
        adj
    }

    /// 2-rootedness of the bidirectional closure with the leaders as roots (Definition
    /// def:2-rooted; NOTES §5). Linear: articulation points (iterative Tarjan) of the closure
    /// plus a virtual source adjacent to both leaders; a cut agent is an articulation point.
    pub fn two_rooted(&self) -> TwoRootedReport {
        let n = self.ids.len();
        let mut adj = self.closure_adjacency();
        let src = n;
        adj.push(Vec::new());
        for l in self.leaders {
            if let Some(i) = self.ids.iter().position(|&a| a == l) {
                adj[src].push(i);
                adj[i].push(src);
            }
        }
        let (disc, articulation) = articulation_points(&adj, src);
        let unreachable: Vec<AgentId> = (0..n).filter(|&v| disc[v] == usize::MAX).map(|v| self.ids[v]).collect();
        let mut cuts = Vec::new();
        for v in articulation.into_iter().take(10) {
            let lost = unreachable_without(&adj, src, v);
            let lost: Vec<AgentId> = lost.into_iter().filter(|&u| disc[u] != usize::MAX).map(|u| self.ids[u]).collect();
            cuts.push((self.ids[v], lost));
        }
        TwoRootedReport { ok: unreachable.is_empty() && cuts.is_empty(), unreachable, cuts }
    }

    /// Find the DEP decomposition (Definition def:multi_dual_entry_graph). Mutual sensing between
    /// followers only happens inside a DEP, so the DEPs are the components of the mutual-sensing
    /// graph; each must be a bidirectional path whose two ends each sense one agent outside it
    /// (or, ℓ = 1, one agent sensing two), with distinct entries. DEPs are then ordered so every
    /// entry is a leader or an inner agent of an earlier DEP (ties: smallest inner id first).
    /// Orientation: a_1 is the end with the smaller id; for ℓ = 1 entries are ascending.
    pub fn find_deps(&self) -> std::result::Result<Vec<Dep>, Vec<String>> {
        let followers = self.followers();
        let unsensed: Vec<AgentId> = followers.iter().copied().filter(|k| !self.sensing.contains_key(k)).collect();
        if !unsensed.is_empty() {
            return Err(vec![format!("followers {unsensed:?} sense no agents")]);
        }
        let mutual = |k: AgentId| -> Vec<AgentId> {
            let s = self.sensing.get(&k).copied().unwrap_or([0, 0]);
            s.into_iter().filter(|&a| a != 0 && !self.is_leader(a) && self.senses(a, k)).collect()
        };
        let mut comp_of: HashMap<AgentId, usize> = HashMap::new();
        let mut deps: Vec<Dep> = Vec::new();
        let mut errors = Vec::new();
        for &k in &followers {
            if comp_of.contains_key(&k) {
                continue;
            }
            // Component of k under mutual sensing.
            let mut comp = vec![k];
            comp_of.insert(k, usize::MAX);
            let mut q = 0;
            while q < comp.len() {
                for a in mutual(comp[q]) {
                    if let std::collections::hash_map::Entry::Vacant(e) = comp_of.entry(a) {
                        e.insert(usize::MAX);
                        comp.push(a);
                    }
                }
                q += 1;
            }
            let h = deps.len();
            for &a in &comp {
                comp_of.insert(a, h);
            }
            match self.path_of_component(&comp, &mutual) {
                Ok(dep) => deps.push(dep),
                Err(e) => {
                    errors.push(e.to_string());
                    deps.push(Dep { entries: [0, 0], inner: comp });
                }
            }
        }
        if !errors.is_empty() {
            return Err(errors);
        }
        self.order_deps(deps, &comp_of)
    }

    fn path_of_component(
        &self,
        comp: &[AgentId],
        mutual: &dyn Fn(AgentId) -> Vec<AgentId>,
    ) -> std::result::Result<Dep, DepError> {
        let set: BTreeSet<AgentId> = comp.iter().copied().collect();
        let outside = |k: AgentId| -> Vec<AgentId> {
            let m = mutual(k);
            let s = self.sensing.get(&k).copied().unwrap_or([0, 0]);
            s.into_iter().filter(|a| !m.contains(a)).collect()
        };
        if comp.len() == 1 {
            let k = comp[0];
            let mut e = self.sensing.get(&k).copied().unwrap_or([0, 0]);
            e.sort_unstable();
            return Ok(Dep { entries: e, inner: vec![k] });
        }
        let ends: Vec<AgentId> = set.iter().copied().filter(|&a| mutual(a).len() == 1).collect();
        if ends.len() != 2 {
            return Err(DepError::Cycle { followers: set.iter().copied().collect() });
        }
        let mut inner = vec![ends[0]];
        let mut prev = 0;
        let mut cur = ends[0];
        while cur != ends[1] {
            let next = mutual(cur).into_iter().find(|&a| a != prev && !inner.contains(&a));
            match next {
                Some(a) => {
                    inner.push(a);
                    prev = cur;
                    cur = a;
                }
                None => return Err(DepError::NotAPath { followers: set.iter().copied().collect() }),
            }
        }
        let (Some(&i), Some(&j)) = (outside(ends[0]).first(), outside(ends[1]).first()) else {
            return Err(DepError::NoEntry { path: inner });
        };
        for (end, e) in [(ends[0], i), (ends[1], j)] {
            if set.contains(&e) {
                return Err(DepError::OneWay { end, entry: e });
            }
        }
        if i == j {
            return Err(DepError::SameEntries { path: inner, entry: i });
        }
        Ok(Dep { entries: [i, j], inner })
    }

    fn order_deps(
        &self,
        deps: Vec<Dep>,
        comp_of: &HashMap<AgentId, usize>,
    ) -> std::result::Result<Vec<Dep>, Vec<String>> {
        let m = deps.len();
        let mut indeg = vec![0usize; m];
        let mut users: Vec<Vec<usize>> = vec![Vec::new(); m];
        for (h, d) in deps.iter().enumerate() {
            for e in d.entries {
                if let Some(&g) = comp_of.get(&e) {
                    indeg[h] += 1;
                    users[g].push(h);
                }
            }
        }
        let key = |h: usize| deps[h].inner.iter().copied().min().unwrap_or(0);
        let mut heap: BinaryHeap<Reverse<(AgentId, usize)>> =
            (0..m).filter(|&h| indeg[h] == 0).map(|h| Reverse((key(h), h))).collect();
        let mut order = Vec::with_capacity(m);
        while let Some(Reverse((_, h))) = heap.pop() {
            order.push(h);
            for &u in &users[h] {
                indeg[u] -= 1;
                if indeg[u] == 0 {
                    heap.push(Reverse((key(u), u)));
                }
            }
        }
        if order.len() < m {
            let stuck: Vec<String> = (0..m).filter(|&h| indeg[h] > 0).map(|h| format!("{:?}", deps[h].inner)).collect();
            return Err(vec![format!(
                "the paths {} depend on each other through their entry agents in a cycle: no DEP order attaches them to the leaders",
                stuck.join(", ")
            )]);
        }
        let mut slots: Vec<Option<Dep>> = deps.into_iter().map(Some).collect();
        Ok(order.into_iter().map(|h| slots[h].take().unwrap_or(Dep { entries: [0, 0], inner: vec![] })).collect())
    }

    /// Validate a given DEP list: attached in order to leaders / earlier inner agents, each
    /// follower in exactly one DEP, the sensing exactly as Definition def:dual_entry_path.
    pub fn validate_deps(&self, given: &[DepSpec]) -> std::result::Result<Vec<Dep>, Vec<String>> {
        let mut assigned: BTreeSet<AgentId> = self.leaders.iter().copied().collect();
        let mut errors = Vec::new();
        let mut out = Vec::new();
        for (h, spec) in given.iter().enumerate() {
            let dep = Dep { entries: spec.entries, inner: spec.inner.clone() };
            let [i, j] = dep.entries;
            if i == j {
                errors.push(format!("deps[{h}]: entry agents must be distinct (both {i})"));
            }
            for e in [i, j] {
                if !assigned.contains(&e) {
                    errors.push(format!(
                        "deps[{h}]: entry agent {e} is neither a leader nor an inner agent of an earlier DEP"
                    ));
                }
            }
            let mut seen = BTreeSet::new();
            for &a in &dep.inner {
                if self.is_leader(a) {
                    errors.push(format!("deps[{h}]: leader {a} cannot be an inner agent"));
                } else if assigned.contains(&a) || !seen.insert(a) {
                    errors.push(format!("deps[{h}]: agent {a} already belongs to a DEP"));
                }
            }
            for r in 0..dep.inner.len() {
                let a = dep.inner[r];
                let (l, rr) = dep.partners(r);
                let want: BTreeSet<AgentId> = [l, rr].into_iter().collect();
                let have: BTreeSet<AgentId> =
                    self.sensing.get(&a).map(|s| s.iter().copied().collect()).unwrap_or_default();
                if want != have && !self.is_leader(a) {
                    errors.push(format!("deps[{h}]: inner agent {a} must sense {want:?} but senses {have:?}"));
                }
            }
            assigned.extend(dep.inner.iter().copied());
            out.push(dep);
        }
        let missing: Vec<AgentId> = self.followers().into_iter().filter(|k| !assigned.contains(k)).collect();
        if !missing.is_empty() {
            errors.push(format!("followers {missing:?} are in no DEP of `deps`"));
        }
        if errors.is_empty() {
            Ok(out)
        } else {
            Err(errors)
        }
    }
}

/// Iterative Tarjan from `root`: discovery times (usize::MAX = unreached) and the articulation
/// points other than the root, ascending.
pub(crate) fn articulation_points(adj: &[Vec<usize>], root: usize) -> (Vec<usize>, Vec<usize>) {
    let n = adj.len();
    let mut disc = vec![usize::MAX; n];
    let mut low = vec![0usize; n];
    let mut is_art = vec![false; n];
    let mut time = 0;
    // Stack of (vertex, parent, next neighbour index).
    let mut stack: Vec<(usize, usize, usize)> = vec![(root, usize::MAX, 0)];
    disc[root] = 0;
    low[root] = 0;
    while let Some(&mut (v, parent, ref mut it)) = stack.last_mut() {
        if *it < adj[v].len() {
            let w = adj[v][*it];
            *it += 1;
            if disc[w] == usize::MAX {
                time += 1;
                disc[w] = time;
                low[w] = time;
                stack.push((w, v, 0));
            } else if w != parent {
                low[v] = low[v].min(disc[w]);
            }
        } else {
            stack.pop();
            if parent != usize::MAX {
                low[parent] = low[parent].min(low[v]);
                if parent != root && low[v] >= disc[parent] {
                    is_art[parent] = true;
                }
            }
        }
    }
    let arts = (0..n).filter(|&v| is_art[v]).collect();
    (disc, arts)
}

/// Vertices that cannot be reached from `root` once `removed` is deleted (excluding `removed`).
pub(crate) fn unreachable_without(adj: &[Vec<usize>], root: usize, removed: usize) -> Vec<usize> {
    let mut seen = vec![false; adj.len()];
    seen[removed] = true;
    seen[root] = true;
    let mut stack = vec![root];
    while let Some(v) = stack.pop() {
        for &w in &adj[v] {
            if !seen[w] {
                seen[w] = true;
                stack.push(w);
            }
        }
    }
    (0..adj.len()).filter(|&v| !seen[v] && v != removed).collect()
}
