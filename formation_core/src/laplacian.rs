//! The matrix-valued Laplacian M (equ_M, equ_mvl with the diagonal of NOTES §1), M̂ = M diag(Θ),
//! its per-DEP per-coordinate tridiagonal blocks M̂_ff^{h,q} (proof of Lemma lem:PathG) and
//! the offline sweep gains.

use std::collections::BTreeMap;

use nalgebra::{DMatrix, Matrix3, Vector3};

use crate::config::AgentId;
use crate::geometry::{big_theta, w_diag};
use crate::graph::Dep;

/// Relative tolerance for "non-zero" tests (pivots, assumption products).
pub const REL_TOL: f64 = 1e-9;

/// Row k of M̂ for follower k with C-triple (i, j, k), i = neighbors[0] < j = neighbors[1]:
/// M̂_ki = w_jk, M̂_kj = w_ki, M̂_kk = −(w_jk + w_ki) (equ_mvl; NOTES §1).
#[derive(Debug, Clone, PartialEq)]
pub struct FollowerRow {
    pub agent: AgentId,
    pub neighbors: [AgentId; 2],
    pub w_jk: Vector3<f64>,
    pub w_ki: Vector3<f64>,
}

impl FollowerRow {
    /// Build row k from the nominal poses (equ_vvc).
    pub fn new(k: AgentId, sensed: [AgentId; 2], nominal: &dyn Fn(AgentId) -> Vector3<f64>, theta: f64) -> Self {
        let (i, j) = (sensed[0].min(sensed[1]), sensed[0].max(sensed[1]));
        let (gi, gj, gk) = (nominal(i), nominal(j), nominal(k));
        FollowerRow { agent: k, neighbors: [i, j], w_jk: w_diag(&gj, &gk, theta), w_ki: w_diag(&gk, &gi, theta) }
    }

    /// Diagonal of M̂_kk = −(w_jk + w_ki) = w_ij.
    pub fn diag(&self) -> Vector3<f64> {
        -(self.w_jk + self.w_ki)
    }

    /// Diagonal of the M̂ block of column `col` in this row (zero if not a neighbour or k).
    pub fn m_hat(&self, col: AgentId) -> Vector3<f64> {
        if col == self.agent {
            self.diag()
        } else if col == self.neighbors[0] {
            self.w_jk
        } else if col == self.neighbors[1] {
            self.w_ki
        } else {
            Vector3::zeros()
        }
    }

    /// The three non-zero 3×3 blocks of M in this row: (col, M_k,col = M̂_k,col Θᵀ).
    pub fn m_blocks(&self, theta: f64) -> [(AgentId, Matrix3<f64>); 3] {
        let tt = big_theta(theta).transpose();
        let b = |v: Vector3<f64>| Matrix3::from_diagonal(&v) * tt;
        [(self.neighbors[0], b(self.w_jk)), (self.agent, b(self.diag())), (self.neighbors[1], b(self.w_ki))]
    }
}

/// A tridiagonal ℓ×ℓ matrix: `sub[r]` = entry (r, r−1) (sub[0] unused = 0), `sup[r]` = (r, r+1).
#[derive(Debug, Clone, PartialEq)]
pub struct Tridiag {
    pub diag: Vec<f64>,
    pub sub: Vec<f64>,
    pub sup: Vec<f64>,
}

impl Tridiag {
    pub fn len(&self) -> usize {
        self.diag.len()
    }

    pub fn is_empty(&self) -> bool {
        self.diag.is_empty()
    }

    /// Ratios f_r / f_{r−1} of consecutive leading principal minors (three-term recurrence of the
    /// proof of Lemma lem:PathG, f_r = m_rr f_{r−1} − m_{r,r−1} m_{r−1,r} f_{r−2}). A zero ratio
    /// means a zero leading minor; later ratios are then infinite/NaN.
    pub fn minor_ratios(&self) -> Vec<f64> {
        let mut p = Vec::with_capacity(self.len());
        for r in 0..self.len() {
            let v = if r == 0 { self.diag[0] } else { self.diag[r] - self.sub[r] * self.sup[r - 1] / p[r - 1] };
            p.push(v);
        }
        p
    }

    /// Same ratios for the row-normalised matrix diag(m_rr)⁻¹ T (dimensionless; the sweep pivots).
    pub fn normalized_pivots(&self) -> Vec<f64> {
        let n = Tridiag {
            diag: vec![1.0; self.len()],
            sub: (0..self.len()).map(|r| self.sub[r] / self.diag[r]).collect(),
            sup: (0..self.len()).map(|r| self.sup[r] / self.diag[r]).collect(),
        };
        n.minor_ratios()
    }

    pub fn to_dense(&self) -> DMatrix<f64> {
        let l = self.len();
        let mut m = DMatrix::zeros(l, l);
        for r in 0..l {
            m[(r, r)] = self.diag[r];
            if r > 0 {
                m[(r, r - 1)] = self.sub[r];
            }
            if r + 1 < l {
                m[(r, r + 1)] = self.sup[r];
            }
        }
        m
    }

    /// Non-singular? Via the pivots when none is tiny, else a dense SVD of the block.
    pub fn is_nonsingular(&self) -> bool {
        let piv = self.normalized_pivots();
        if piv.iter().all(|p| p.is_finite() && p.abs() > REL_TOL) {
            return true;
        }
        let sv = self.to_dense().singular_values();
        sv.min() > REL_TOL * sv.max().max(f64::MIN_POSITIVE)
    }
}

/// M̂_ff^{h,q}: the block of DEP `dep` for θ-frame coordinate q (0 = x_θ, 1 = y_θ, 2 = φ), in
/// inner-path order a_1..a_ℓ.
pub fn dep_block(dep: &Dep, rows: &BTreeMap<AgentId, FollowerRow>, q: usize) -> Tridiag {
    let l = dep.inner.len();
    let mut t = Tridiag { diag: vec![0.0; l], sub: vec![0.0; l], sup: vec![0.0; l] };
    for (r, a) in dep.inner.iter().enumerate() {
        let Some(row) = rows.get(a) else { continue };
        t.diag[r] = row.diag()[q];
        if r > 0 {
            t.sub[r] = row.m_hat(dep.inner[r - 1])[q];
        }
        if r + 1 < l {
            t.sup[r] = row.m_hat(dep.inner[r + 1])[q];
        }
    }
    t
}

/// Offline sweep gains of a DEP (DESIGN.md): per inner position r and coordinate,
/// α_0 = 0, pivot_r = 1 − c_L,r α_{r−1}, α_r = c_R,r / pivot_r; c_L, c_R the tracking-law
/// coefficients of L and R. Returns (α, pivot) per r.
pub fn sweep_gains(dep: &Dep, rows: &BTreeMap<AgentId, FollowerRow>) -> Vec<(Vector3<f64>, Vector3<f64>)> {
    let mut out: Vec<(Vector3<f64>, Vector3<f64>)> = Vec::with_capacity(dep.inner.len());
    let mut alpha_prev = Vector3::zeros();
    for (r, a) in dep.inner.iter().enumerate() {
        let (l, rr) = dep.partners(r);
        let Some(row) = rows.get(a) else { continue };
        let s = row.w_jk + row.w_ki;
        let c =
            |x: AgentId| if x == row.neighbors[0] { row.w_jk.component_div(&s) } else { row.w_ki.component_div(&s) };
        let (cl, cr) = (c(l), c(rr));
        let pivot = Vector3::repeat(1.0) - cl.component_mul(&alpha_prev);
        let alpha = cr.component_div(&pivot);
        out.push((alpha, pivot));
        alpha_prev = alpha;
    }
    out
}

/// Dense 3n×3n M (equ_M), agents in `ids` order, coordinates (x, y, φ).
pub fn dense_m(ids: &[AgentId], rows: &BTreeMap<AgentId, FollowerRow>, theta: f64) -> DMatrix<f64> {
    let idx: BTreeMap<AgentId, usize> = ids.iter().enumerate().map(|(i, &a)| (a, i)).collect();
    let n = ids.len();
    let mut m = DMatrix::zeros(3 * n, 3 * n);
    for row in rows.values() {
        let Some(&k) = idx.get(&row.agent) else { continue };
        for (col, blk) in row.m_blocks(theta) {
            if let Some(&c) = idx.get(&col) {
                let mut v = m.fixed_view_mut::<3, 3>(3 * k, 3 * c);
                v += blk;
            }
        }
    }
    m
}

/// Numerical rank by SVD with relative tolerance.
pub fn numeric_rank(m: &DMatrix<f64>) -> usize {
    if m.is_empty() {
        return 0;
    }
    let sv = m.clone().singular_values();
    let tol = REL_TOL * sv.max().max(f64::MIN_POSITIVE) * (m.nrows().max(m.ncols()) as f64).sqrt();
    sv.iter().filter(|&&s| s > tol).count()
}
