//! Numerics of the design: eigenvalues of diag(D)·T, the D search (closed forms, Fisher–Fuller,
//! improvement) and its scaling for the sampled law.

use super::*;

/// A candidate D (per inner position) for one DEP block and coordinate, the method used, and the
/// eigenvalues of diag(D)·T when they were already computed (exactly what [`eig_of`] returns).
pub(super) fn design_d(
    ctx: &Ctx,
    dep: &Dep,
    t: &Tridiag,
    q: usize,
    theta: f64,
) -> Option<(Vec<f64>, String, Option<Eigs>)> {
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
pub(super) enum Eigs {
    Inline([[f64; 2]; 3], usize),
    Heap(Vec<[f64; 2]>),
}

impl Eigs {
    pub(super) fn as_slice(&self) -> &[[f64; 2]] {
        match self {
            Eigs::Inline(a, n) => &a[..*n],
            Eigs::Heap(v) => v,
        }
    }
}

/// Eigenvalues of diag(d)·T as [re, im].
pub(super) fn eig_of(t: &Tridiag, d: &[f64]) -> Eigs {
    eig_lead(&t.diag, &t.sub, &t.sup, d)
}

/// Eigenvalues of diag(d)·T_ℓ as [re, im], T_ℓ the leading ℓ×ℓ block (ℓ = d.len()) of the
/// tridiagonal (diag, sub, sup). The same values in the same order as [`eig_dense`] of the dense
/// product (same Schur iteration); ℓ ≤ 3 with fixed-size matrices, without allocating.
pub(super) fn eig_lead(diag: &[f64], sub: &[f64], sup: &[f64], d: &[f64]) -> Eigs {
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

pub(super) fn min_re(e: &[[f64; 2]]) -> f64 {
    e.iter().map(|x| x[0]).fold(f64::INFINITY, |a, b| if b.is_nan() { f64::NEG_INFINITY } else { a.min(b) })
}

pub(super) fn max_abs(e: &[[f64; 2]]) -> f64 {
    e.iter().map(|x| x[0].hypot(x[1])).fold(0.0, f64::max)
}

/// Constructive proof of Lemma lem:DiagonalStability (Fisher–Fuller): add rows one at a time;
/// sign(d_r) = sign(f_r / f_{r−1}), magnitude shrunk until every eigenvalue of the growing
/// leading block of D·T has a positive real part. Also returns the eigenvalues of diag(d)·T
/// when computed (ℓ ≥ 2).
pub(super) fn fisher_fuller(t: &Tridiag) -> Option<(Vec<f64>, Option<Eigs>)> {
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
pub(super) fn conditioning(t: &Tridiag, d: &[f64]) -> f64 {
    conditioning_of(eig_of(t, d).as_slice())
}

/// J from the eigenvalues.
pub(super) fn conditioning_of(e: &[[f64; 2]]) -> f64 {
    let m = min_re(e);
    if m > 0.0 {
        m / max_abs(e)
    } else {
        f64::NEG_INFINITY
    }
}

/// Improve J by multiplicative coordinate search (keeps Re λ > 0). `best` = J of the given d and
/// `e` its eigenvalues; returns the eigenvalues of the final d.
pub(super) fn improve(t: &Tridiag, d: &mut [f64], mut best: f64, mut e: Eigs) -> Eigs {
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
pub(super) fn surely_not_better(t: &Tridiag, d: &[f64], bar: f64) -> bool {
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
pub(super) type ScaledD = (f64, Vec<[f64; 2]>, Vec<[f64; 2]>, f64);

/// Scale c for D: slowest continuous rate = k_f if the sampled law x⁺ = (I − h c D T) x is then
/// stable, else the c ∈ (0, k_f / min Re λ] minimising its spectral radius (golden section; the
/// radius is convex in c). Returns (c, unscaled eig, scaled eig, radius), None if Re λ ≤ 0.
pub(super) fn scale_d(t: &Tridiag, d: &[f64], known: Option<Eigs>, k_f: f64, h: f64) -> Option<ScaledD> {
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
