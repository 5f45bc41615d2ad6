//! Geometry of the nominal configuration (Section "Problem Statement" and
//! "Maximum Maneuverability"): R(θ), Θ, the diagonal weights w_uv of equ_vvc, S(θ, s),
//! targets g* (equ_nc), the matrix A (eq A) and the maneuver parameters from leader states
//! (Lemma lemma_leader_selection).
//!
//! Vectors are `(x, y, φ)`. The "θ-frame" of a vector v is Θᵀ v.

use nalgebra::{DMatrix, DVector, Matrix2, Matrix3, Vector3};

use crate::error::{FormationError, Result};

/// R(θ), the planar rotation (Section "Notations").
pub fn rot(theta: f64) -> Matrix2<f64> {
    let (s, c) = theta.sin_cos();
    Matrix2::new(c, -s, s, c)
}

/// Θ = blkdiag(R(θ), 1) (equ_nc).
pub fn big_theta(theta: f64) -> Matrix3<f64> {
    let (s, c) = theta.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Θᵀ v: a world-frame vector expressed in the θ-frame (g_{k,θ} of eq A).
pub fn to_theta_frame(theta: f64, v: &Vector3<f64>) -> Vector3<f64> {
    big_theta(theta).transpose() * v
}

/// Θ v: a θ-frame vector expressed in the world frame.
pub fn from_theta_frame(theta: f64, v: &Vector3<f64>) -> Vector3<f64> {
    big_theta(theta) * v
}

/// Diagonal of w_uv = diag(R(θ)ᵀ(p̃_u − p̃_v), φ̃_u − φ̃_v) (equ_vvc).
pub fn w_diag(g_u: &Vector3<f64>, g_v: &Vector3<f64>, theta: f64) -> Vector3<f64> {
    to_theta_frame(theta, &(g_u - g_v))
}

/// W_uv = w_uv Θᵀ (equ_vvc).
pub fn w_matrix(g_u: &Vector3<f64>, g_v: &Vector3<f64>, theta: f64) -> Matrix3<f64> {
    Matrix3::from_diagonal(&w_diag(g_u, g_v, theta)) * big_theta(theta).transpose()
}

/// S(θ, s) = Θ diag(s) Θᵀ (equ_nc).
pub fn s_matrix(theta: f64, s: &Vector3<f64>) -> Matrix3<f64> {
    let t = big_theta(theta);
    t * Matrix3::from_diagonal(s) * t.transpose()
}

/// g*_k = S(θ, s) g̃_k + τ (equ_nc).
pub fn target(nominal: &Vector3<f64>, theta: f64, s: &Vector3<f64>, tau: &Vector3<f64>) -> Vector3<f64> {
    s_matrix(theta, s) * nominal + tau
}

/// ġ*_k = S(θ, ṡ) g̃_k + τ̇ (time derivative of equ_nc; θ is fixed).
pub fn target_rate(nominal: &Vector3<f64>, theta: f64, s_dot: &Vector3<f64>, tau_dot: &Vector3<f64>) -> Vector3<f64> {
    s_matrix(theta, s_dot) * nominal + tau_dot
}

/// A(g̃, θ) of eq A: block row i = [Θ diag(Θᵀ g̃_i), I₃]; 3n × 6, so that g = A [s; τ].
pub fn a_matrix(nominals: &[Vector3<f64>], theta: f64) -> DMatrix<f64> {
    let t = big_theta(theta);
    let mut a = DMatrix::zeros(3 * nominals.len(), 6);
    for (i, g) in nominals.iter().enumerate() {
        let blk = t * Matrix3::from_diagonal(&(t.transpose() * g));
        a.fixed_view_mut::<3, 3>(3 * i, 0).copy_from(&blk);
        a.fixed_view_mut::<3, 3>(3 * i, 3).copy_from(&Matrix3::identity());
    }
    a
}

/// z = [s; τ] = (AᵀA)⁻¹Aᵀ g_l (Section "Leader Selection for Maximum Maneuverability").
/// Errors when the leaders' nominal configuration is singular (rank A(g̃_l, θ) < 6,
/// Lemma lem:equivalence / lemma_leader_selection).
pub fn maneuver_from_leaders(
    nominals_l: &[Vector3<f64>],
    theta: f64,
    g_l: &[Vector3<f64>],
) -> Result<(Vector3<f64>, Vector3<f64>)> {
    if nominals_l.len() != g_l.len() || nominals_l.len() < 2 {
        return Err(FormationError::Invalid {
            item: "maneuver_from_leaders".into(),
            message: format!(
                "{} nominal leader poses for {} leader states (need >= 2, equal)",
                nominals_l.len(),
                g_l.len()
            ),
        });
    }
    let a = a_matrix(nominals_l, theta);
    let b = DVector::from_iterator(3 * g_l.len(), g_l.iter().flat_map(|g| g.iter().copied()));
    let svd = a.clone().svd(true, true);
    let smax = svd.singular_values.max();
    let smin = svd.singular_values.min();
    if !(smin > 1e-10 * smax.max(1.0)) {
        return Err(FormationError::Numeric {
            item: "leaders".into(),
            message: format!(
                "singular leader configuration: rank A(g̃_l, θ) < 6 (σ_min = {smin:.3e}), Lemma leader_selection"
            ),
        });
    }
    let z =
        svd.solve(&b, 0.0).map_err(|m| FormationError::Numeric { item: "leaders".into(), message: m.to_string() })?;
    Ok((Vector3::new(z[0], z[1], z[2]), Vector3::new(z[3], z[4], z[5])))
}

/// Wrap an angle into (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let two_pi = 2.0 * std::f64::consts::PI;
    let r = a.rem_euclid(two_pi);
    if r > std::f64::consts::PI {
        r - two_pi
    } else {
        r
    }
}

/// Does the segment a–b meet the convex polygon `poly` (vertices in either order; interior or
/// boundary)? Cyrus–Beck: the segment clipped by each edge's half-plane is non-empty.
pub fn segment_meets_convex_polygon(a: [f64; 2], b: [f64; 2], poly: &[[f64; 2]]) -> bool {
    let n = poly.len();
    if n < 3 {
        return false;
    }
    // orientation: +1 counter-clockwise
    let area: f64 = (0..n).map(|i| poly[i][0] * poly[(i + 1) % n][1] - poly[(i + 1) % n][0] * poly[i][1]).sum();
    let orient = area.signum();
    let d = [b[0] - a[0], b[1] - a[1]];
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for i in 0..n {
        let (p, q) = (poly[i], poly[(i + 1) % n]);
        // inside: orient * cross(q - p, x - p) >= 0; along the segment x = a + t d
        let e = [q[0] - p[0], q[1] - p[1]];
        let f0 = orient * (e[0] * (a[1] - p[1]) - e[1] * (a[0] - p[0]));
        let df = orient * (e[0] * d[1] - e[1] * d[0]);
        if df == 0.0 {
            if f0 < 0.0 {
                return false; // parallel and outside
            }
            continue;
        }
        let t = -f0 / df;
        if df > 0.0 {
            t0 = t0.max(t);
        } else {
            t1 = t1.min(t);
        }
        if t0 > t1 {
            return false;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Independent: an endpoint inside, or the segment properly crossing an edge.
    fn meets_by_crossings(a: [f64; 2], b: [f64; 2], poly: &[[f64; 2]]) -> bool {
        let cross =
            |o: [f64; 2], p: [f64; 2], q: [f64; 2]| (p[0] - o[0]) * (q[1] - o[1]) - (p[1] - o[1]) * (q[0] - o[0]);
        let n = poly.len();
        let inside = |x: [f64; 2]| {
            let s: Vec<f64> = (0..n).map(|i| cross(poly[i], poly[(i + 1) % n], x)).collect();
            s.iter().all(|&v| v >= 0.0) || s.iter().all(|&v| v <= 0.0)
        };
        inside(a)
            || inside(b)
            || (0..n).any(|i| {
                let (p, q) = (poly[i], poly[(i + 1) % n]);
                cross(a, b, p) * cross(a, b, q) < 0.0 && cross(p, q, a) * cross(p, q, b) < 0.0
            })
    }

    #[test]
    fn a_segment_meets_a_convex_polygon_as_crossings_say() {
        let square = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let clockwise: Vec<[f64; 2]> = square.iter().rev().copied().collect();
        for poly in [&square[..], &clockwise[..]] {
            assert!(segment_meets_convex_polygon([-1.0, 0.5], [2.0, 0.5], poly), "through");
            assert!(segment_meets_convex_polygon([0.2, 0.2], [0.3, 0.4], poly), "inside");
            assert!(!segment_meets_convex_polygon([-1.0, 1.5], [2.0, 1.5], poly), "above");
            assert!(!segment_meets_convex_polygon([-1.0, 0.5], [-0.1, 0.5], poly), "short of it");
            assert!(!segment_meets_convex_polygon([1.5, -1.0], [2.5, 1.0], poly), "beside");
            assert!(segment_meets_convex_polygon([-0.5, 0.5], [0.5, -0.5], poly), "cuts a corner");
        }
        // random segments against a hexagon, away from grazing cases
        let hex: Vec<[f64; 2]> =
            (0..6).map(|i| i as f64 * PI / 3.0 + 0.2).map(|a| [1.0 + 0.8 * a.cos(), -0.5 + 0.8 * a.sin()]).collect();
        let mut x = 12345u64;
        let mut rnd = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x % 10_000) as f64 / 10_000.0 * 4.0 - 1.5
        };
        let (mut hits, mut misses) = (0, 0);
        for _ in 0..2000 {
            let (a, b) = ([rnd(), rnd()], [rnd(), rnd()]);
            let want = meets_by_crossings(a, b, &hex);
            assert_eq!(segment_meets_convex_polygon(a, b, &hex), want, "{a:?} {b:?}");
            if want {
                hits += 1
            } else {
                misses += 1
            }
        }
        assert!(hits > 200 && misses > 200, "{hits} {misses}");
    }

    #[test]
    fn wrap() {
        assert_eq!(wrap_angle(PI), PI);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!((wrap_angle(0.3) - 0.3).abs() < 1e-15);
    }

    #[test]
    fn theta_matrix_orthogonal() {
        let t = big_theta(0.7);
        assert!((t * t.transpose() - Matrix3::identity()).norm() < 1e-14);
        assert!((rot(0.7) - t.fixed_view::<2, 2>(0, 0)).norm() < 1e-15);
    }
}
