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

mod numerics;
mod pipeline;
mod report;
mod sweep_path;

pub use sweep_path::{PipelineDepth, SweepPath, SweepQuantity, DEFAULT_HOP_S};

pub use numerics::eig_dense;
use numerics::*;
pub use pipeline::choose_theta_from_directions;
use pipeline::*;
pub use report::{AssumptionReport, CheckReport, DepReport, DepSpectrum, Offending};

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
