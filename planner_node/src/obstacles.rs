//! Static convex polygon obstacles O_k and the distance of a target disc to them
//! (eq:obstacle_constraint: dist(A_i(t), O_k) ≥ r_a, A_i the target point of agent i).

use formation_core::config::{is_convex_polygon, ObstacleSpec};
use nalgebra::Vector2;

use crate::error::{PlannerError, Result};

/// A convex polygon, vertices counter-clockwise.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvexPolygon {
    pub name: String,
    pub vertices: Vec<Vector2<f64>>,
}

impl ConvexPolygon {
    /// From vertices in either order; refuses anything but a convex polygon with non-zero area.
    pub fn new(name: impl Into<String>, vertices: &[[f64; 2]]) -> Result<Self> {
        let name = name.into();
        if !is_convex_polygon(vertices) {
            return Err(PlannerError::field(
                format!("obstacle {name:?} vertices"),
                format!("{vertices:?}"),
                " is not a convex polygon (>= 3 finite vertices in order, non-zero area)",
            ));
        }
        let mut v: Vec<Vector2<f64>> = vertices.iter().map(|p| Vector2::new(p[0], p[1])).collect();
        let area: f64 = (0..v.len())
            .map(|i| {
                let (a, b) = (v[i], v[(i + 1) % v.len()]);
                a[0] * b[1] - b[0] * a[1]
            })
            .sum();
        if area < 0.0 {
            v.reverse();
        }
        Ok(ConvexPolygon { name, vertices: v })
    }

    pub fn from_spec(k: usize, spec: &ObstacleSpec) -> Result<Self> {
        let name = if spec.name.is_empty() { format!("#{k}") } else { spec.name.clone() };
        Self::new(name, &spec.vertices)
    }

    /// Signed distance of point p: Euclidean distance outside, minus the distance to the boundary
    /// inside.
    pub fn signed_distance(&self, p: &Vector2<f64>) -> f64 {
        let n = self.vertices.len();
        let mut inside = true;
        let mut best = f64::INFINITY;
        for i in 0..n {
            let (a, b) = (self.vertices[i], self.vertices[(i + 1) % n]);
            let e = b - a;
            let w = p - a;
            // outward normal of a counter-clockwise polygon: (e_y, −e_x)
            if e[0] * w[1] - e[1] * w[0] < 0.0 {
                inside = false;
            }
            let l2 = e.norm_squared();
            let t = if l2 > 0.0 { (w.dot(&e) / l2).clamp(0.0, 1.0) } else { 0.0 };
            best = best.min((w - e * t).norm());
        }
        if inside {
            -best
        } else {
            best
        }
    }

    /// The axis-aligned bounding box (lower, upper corner).
    pub fn bounding_box(&self) -> (Vector2<f64>, Vector2<f64>) {
        let mut lo = Vector2::repeat(f64::INFINITY);
        let mut hi = Vector2::repeat(f64::NEG_INFINITY);
        for v in &self.vertices {
            lo = lo.inf(v);
            hi = hi.sup(v);
        }
        (lo, hi)
    }
}
