//! The per-agent control laws, pure functions. Inputs and outputs are in the world frame;
//! internally each law works per θ-frame coordinate (v_θ = Θᵀ v), where every weight is diagonal.
//! g_ik = g_i − g_k is a relative measurement taken by agent k.

use nalgebra::Vector3;

use crate::geometry::big_theta;
use crate::params::FollowerParams;

fn v3(a: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

/// Leader law (equ_mluf, k ∈ V_l): ġ_k = −k_l (g_k − g*_k) + ġ*_k.
///
/// Pure formula: a caller with wrapped yaw should wrap the yaw error before calling.
pub fn leader_law(g: &Vector3<f64>, g_star: &Vector3<f64>, g_star_dot: &Vector3<f64>, k_l: f64) -> Vector3<f64> {
    -k_l * (g - g_star) + g_star_dot
}

/// Moving-leader follower law (equ_mluf, k ∈ V_f), direct form:
/// ġ_k = W_kk⁻¹[W_jk(k_f g_ik + ġ_i) + W_ki(k_f g_jk + ġ_j)], W_kk = W_jk + W_ki; per θ-frame
/// coordinate v_k = c_i (k_f g_ik + v_i) + c_j (k_f g_jk + v_j), c_i = w_jk/(w_jk + w_ki).
/// i = neighbors[0], j = neighbors[1].
pub fn tracking_law(
    p: &FollowerParams,
    g_ik: &Vector3<f64>,
    g_jk: &Vector3<f64>,
    v_i: &Vector3<f64>,
    v_j: &Vector3<f64>,
) -> Vector3<f64> {
    let t = big_theta(p.theta);
    let tt = t.transpose();
    let (ci, cj) = p.coefficients();
    let a = tt * (p.k_f * g_ik + v_i);
    let b = tt * (p.k_f * g_jk + v_j);
    t * (v3(&ci).component_mul(&a) + v3(&cj).component_mul(&b))
}

/// Stationary-leader law (uk): ġ_k = −Θ D_k (w_jk Θᵀ g_ik + w_ki Θᵀ g_jk).
pub fn gain_law(p: &FollowerParams, g_ik: &Vector3<f64>, g_jk: &Vector3<f64>) -> Vector3<f64> {
    let t = big_theta(p.theta);
    let tt = t.transpose();
    let e = v3(&p.w_jk).component_mul(&(tt * g_ik)) + v3(&p.w_ki).component_mul(&(tt * g_jk));
    -(t * v3(&p.d).component_mul(&e))
}

/// The local constraint residual of agent k, W_jk g_ik + W_ki g_jk (equ_vvc), θ-frame.
/// It vanishes exactly on the target formation (Lemma lem:2).
pub fn constraint_residual(p: &FollowerParams, g_ik: &Vector3<f64>, g_jk: &Vector3<f64>) -> Vector3<f64> {
    let tt = big_theta(p.theta).transpose();
    v3(&p.w_jk).component_mul(&(tt * g_ik)) + v3(&p.w_ki).component_mul(&(tt * g_jk))
}

/// Sweep, forward pass at a_r (DESIGN.md; NOTES "Exact resolution"):
/// e_r = k_f (c_L g_Lr + c_R g_Rr), β_r = (c_L x_L + e_r) / pivot_r, per θ-frame coordinate.
/// `g_left_rel` = g_L − g_k, `g_right_rel` = g_R − g_k, `x_left` = β_{r−1} (L inner) or v_i
/// (L = entry); all world frame. Returns β_r in the world frame.
pub fn sweep_forward(
    p: &FollowerParams,
    g_left_rel: &Vector3<f64>,
    g_right_rel: &Vector3<f64>,
    x_left: &Vector3<f64>,
) -> Vector3<f64> {
    let t = big_theta(p.theta);
    let tt = t.transpose();
    let (cl, cr) = p.sweep_coefficients();
    let (cl, cr) = (v3(&cl), v3(&cr));
    let e = p.k_f * (cl.component_mul(&(tt * g_left_rel)) + cr.component_mul(&(tt * g_right_rel)));
    let beta = (cl.component_mul(&(tt * x_left)) + e).component_div(&v3(&p.sweep_pivot));
    t * beta
}

/// Sweep, backward pass at a_r: v_r = α_r v_R + β_r per θ-frame coordinate; `beta_r` and
/// `v_right` (velocity of a_{r+1} or of entry j) in the world frame. Returns v_r (world frame).
pub fn sweep_backward(p: &FollowerParams, beta_r: &Vector3<f64>, v_right: &Vector3<f64>) -> Vector3<f64> {
    let t = big_theta(p.theta);
    let tt = t.transpose();
    t * (v3(&p.sweep_alpha).component_mul(&(tt * v_right)) + tt * beta_r)
}
