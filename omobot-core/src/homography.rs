//! The plane-induced homography of the Omobot paper and a small 2-D homography type.
//!
//! For the plane {x : n̂ᵀx = h} in camera-1 coordinates and two cameras λ₁u₁ = K₁x₁ and
//! λ₂u₂ = K₂(R·x₁ + t), every point of the plane satisfies u₂ ≃ H·u₁ with
//! `H(n̂, h) = h·K₂·R·K₁⁻¹ + K₂·t·n̂ᵀ·K₁⁻¹` (equal, up to scale, to the textbook K₂(R + t·n̂ᵀ/h)K₁⁻¹).

use nalgebra::{Matrix3, Point2, Vector3};
use serde::{Deserialize, Serialize};

/// The paper's plane-induced homography from camera-1 pixels to camera-2 pixels, exactly as written:
/// `H = h·K2·R·K1⁻¹ + K2·t·n̂ᵀ·K1⁻¹`. Returns `None` if `K1` is singular.
///
/// `r` and `t` map camera-1 coordinates to camera-2 coordinates (x₂ = R·x₁ + t); `n_hat` is the
/// unit plane normal in camera-1 coordinates and `h_m` the plane's distance from camera 1.
///
/// ```
/// use approx::assert_relative_eq;
/// use nalgebra::{Matrix3, Point2, Vector3};
/// use omobot_core::{Homography, plane_induced_homography};
/// let k = Matrix3::new(500.0, 0.0, 320.0, 0.0, 500.0, 240.0, 0.0, 0.0, 1.0);
/// // Camera 2 sits 1 m above camera 1 (y is down), same orientation; plane 4 m ahead.
/// let t = Vector3::new(0.0, 1.0, 0.0);
/// let h = Homography::new(plane_induced_homography(&k, &k, &Matrix3::identity(), &t, &Vector3::z(), 4.0).unwrap()).unwrap();
/// // A fronto-parallel plane just shifts: 500 px · 1 m / 4 m = 125 px down.
/// let p = h.apply(&Point2::new(320.0, 240.0)).unwrap();
/// assert_relative_eq!(p.y, 365.0, epsilon = 1e-9);
/// ```
pub fn plane_induced_homography(
    k1: &Matrix3<f64>,
    k2: &Matrix3<f64>,
    r: &Matrix3<f64>,
    t: &Vector3<f64>,
    n_hat: &Vector3<f64>,
    h_m: f64,
) -> Option<Matrix3<f64>> {
    let k1_inv = k1.try_inverse()?;
    Some(k2 * r * k1_inv * h_m + k2 * t * n_hat.transpose() * k1_inv)
}

/// A 3×3 projective transform of the image plane with its inverse, normalised so that H₃₃ = 1
/// when possible.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Homography {
    matrix: Matrix3<f64>,
    inverse: Matrix3<f64>,
}

impl Homography {
    /// Wraps a matrix; `None` if it is singular or not finite.
    pub fn new(matrix: Matrix3<f64>) -> Option<Self> {
        if matrix.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let scale = if matrix[(2, 2)].abs() > 1e-12 { matrix[(2, 2)] } else { matrix.norm() };
        let matrix = matrix / scale;
        let inverse = matrix.try_inverse()?;
        if inverse.iter().any(|v| !v.is_finite()) {
            return None;
        }
        Some(Self { matrix, inverse })
    }

    /// The identity transform.
    pub fn identity() -> Self {
        Self { matrix: Matrix3::identity(), inverse: Matrix3::identity() }
    }

    /// The matrix H.
    pub fn matrix(&self) -> &Matrix3<f64> {
        &self.matrix
    }

    /// The inverse transform H⁻¹.
    pub fn inverse(&self) -> Self {
        Self { matrix: self.inverse, inverse: self.matrix }
    }

    /// Maps a pixel; `None` for points that go to infinity (on the vanishing line).
    pub fn apply(&self, p: &Point2<f64>) -> Option<Point2<f64>> {
        let v = self.matrix * Vector3::new(p.x, p.y, 1.0);
        if v.z.abs() < 1e-12 {
            return None;
        }
        Some(Point2::new(v.x / v.z, v.y / v.z))
    }

    /// Composition `self ∘ other` (apply `other` first).
    pub fn compose(&self, other: &Self) -> Self {
        Self { matrix: self.matrix * other.matrix, inverse: other.inverse * self.inverse }
    }

    /// Row-major entries, for logs and JSON.
    pub fn to_row_major(&self) -> [[f64; 3]; 3] {
        let m = &self.matrix;
        [[m[(0, 0)], m[(0, 1)], m[(0, 2)]], [m[(1, 0)], m[(1, 1)], m[(1, 2)]], [m[(2, 0)], m[(2, 1)], m[(2, 2)]]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Rotation3, Unit};
    use proptest::prelude::*;

    fn project(k: &Matrix3<f64>, x: &Vector3<f64>) -> Point2<f64> {
        let p = k * x;
        Point2::new(p.x / p.z, p.y / p.z)
    }

    proptest! {
        /// Points on the plane, projected through both cameras, agree with H to 1e-6 px.
        #[test]
        fn plane_points_agree_with_h(
            fx1 in 200.0..2000.0f64, fy1 in 200.0..2000.0f64, cx1 in 100.0..900.0f64, cy1 in 100.0..700.0f64,
            fx2 in 200.0..2000.0f64, fy2 in 200.0..2000.0f64, cx2 in 100.0..900.0f64, cy2 in 100.0..700.0f64,
            rx in -0.4..0.4f64, ry in -0.4..0.4f64, rz in -0.4..0.4f64,
            tx in -0.5..0.5f64, ty in -1.5..1.5f64, tz in -0.5..0.5f64,
            nx in -0.3..0.3f64, ny in -0.3..0.3f64,
            h_m in 1.0..8.0f64,
            a in -0.5..0.5f64, b in -0.5..0.5f64,
        ) {
            let k1 = Matrix3::new(fx1, 0.0, cx1, 0.0, fy1, cy1, 0.0, 0.0, 1.0);
            let k2 = Matrix3::new(fx2, 0.0, cx2, 0.0, fy2, cy2, 0.0, 0.0, 1.0);
            let r = *Rotation3::from_euler_angles(rx, ry, rz).matrix();
            let t = Vector3::new(tx, ty, tz);
            let n = Unit::new_normalize(Vector3::new(nx, ny, 1.0)).into_inner();
            // A point on the plane n·x = h: start at h·n and move within the plane.
            let e1 = n.cross(&Vector3::y()).normalize();
            let e2 = n.cross(&e1);
            let x1 = n * h_m + e1 * (a * h_m) + e2 * (b * h_m);
            let x2 = r * x1 + t;
            prop_assume!(x1.z > 0.1 && x2.z > 0.1);
            let hm = plane_induced_homography(&k1, &k2, &r, &t, &n, h_m).unwrap();
            let hom = Homography::new(hm).unwrap();
            let u1 = project(&k1, &x1);
            let u2 = project(&k2, &x2);
            let mapped = hom.apply(&u1).unwrap();
            prop_assert!((mapped - u2).norm() < 1e-6, "mapped {mapped:?} expected {u2:?}");
            let back = hom.inverse().apply(&u2).unwrap();
            prop_assert!((back - u1).norm() < 1e-6);
        }

        /// Round trip H⁻¹(H(u)) = u for any well-conditioned homography.
        #[test]
        fn inverse_round_trip(
            m in proptest::array::uniform9(-1.0..1.0f64), u in -1000.0..1000.0f64, v in -1000.0..1000.0f64,
        ) {
            let mat = Matrix3::from_row_slice(&m) * 0.3 + Matrix3::identity();
            prop_assume!(mat.determinant().abs() > 0.05);
            let h = Homography::new(mat).unwrap();
            let p = Point2::new(u, v);
            if let Some(q) = h.apply(&p) {
                prop_assume!(q.coords.norm() < 1e7);
                if let Some(back) = h.inverse().apply(&q) {
                    prop_assert!((back - p).norm() < 1e-6 * (1.0 + p.coords.norm()));
                }
            }
        }
    }

    #[test]
    fn rejects_singular_and_nan() {
        assert!(Homography::new(Matrix3::zeros()).is_none());
        assert!(Homography::new(Matrix3::from_element(f64::NAN)).is_none());
    }
}
