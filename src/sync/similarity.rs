//! The 7-parameter similarity y = s·R·x + T that best maps points x onto points y in least
//! squares (Umeyama 1991): with the centroids x̄, ȳ and the cross-covariance
//! Σ = (1/n) Σᵢ (yᵢ − ȳ)(xᵢ − x̄)ᵀ = U D Vᵀ,
//! R = U S Vᵀ with S = diag(1, 1, det(U)·det(V)) (a rotation, never a reflection),
//! s = tr(D S) / σₓ² with σₓ² = (1/n) Σᵢ |xᵢ − x̄|², and T = ȳ − s R x̄.

use nalgebra::{Matrix3, Vector3};

/// A similarity transformation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Similarity {
    pub scale: f64,
    pub rotation: Matrix3<f64>,
    pub translation: Vector3<f64>,
}

impl Similarity {
    pub fn identity() -> Self {
        Similarity {
            scale: 1.0,
            rotation: Matrix3::identity(),
            translation: Vector3::zeros(),
        }
    }

    pub fn apply(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.scale * (self.rotation * x) + self.translation
    }

    /// The least-squares similarity from `x` onto `y` (None: fewer than 3 points, or all
    /// on one point or line).
    pub fn fit(x: &[Vector3<f64>], y: &[Vector3<f64>]) -> Option<Similarity> {
        let n = x.len();
        if n < 3 || y.len() != n {
            return None;
        }
        let nf = n as f64;
        let mx = x.iter().sum::<Vector3<f64>>() / nf;
        let my = y.iter().sum::<Vector3<f64>>() / nf;
        let mut cov = Matrix3::zeros();
        let mut var = 0.0;
        for (a, b) in x.iter().zip(y) {
            let (da, db) = (a - mx, b - my);
            cov += db * da.transpose();
            var += da.norm_squared();
        }
        cov /= nf;
        var /= nf;
        if var <= 0.0 || !var.is_finite() {
            return None;
        }
        let svd = cov.svd(true, true);
        let (u, vt) = (svd.u?, svd.v_t?);
        let d = svd.singular_values;
        // Collinear points leave the rotation about their line free.
        let mut sv: Vec<f64> = d.iter().copied().collect();
        sv.sort_by(|a, b| b.total_cmp(a));
        if sv[1] <= 1e-12 * sv[0].max(f64::MIN_POSITIVE) {
            return None;
        }
        let sign = if (u.determinant() * vt.determinant()) < 0.0 {
            -1.0
        } else {
            1.0
        };
        // The reflection, where there is one, goes on the smallest singular value.
        let smallest = (0..3).min_by(|&a, &b| d[a].total_cmp(&d[b])).unwrap_or(2);
        let mut diag = Vector3::new(1.0, 1.0, 1.0);
        diag[smallest] = sign;
        let rotation = u * Matrix3::from_diagonal(&diag) * vt;
        let scale = d.dot(&diag) / var;
        let translation = my - scale * rotation * mx;
        Some(Similarity {
            scale,
            rotation,
            translation,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_known_similarity() {
        let r = *nalgebra::Rotation3::from_euler_angles(0.3, -0.2, 2.1).matrix();
        let truth = Similarity {
            scale: 0.0137,
            rotation: r,
            translation: Vector3::new(4.0e5, -3.0, 5.2e6),
        };
        let x: Vec<Vector3<f64>> = (0..40)
            .map(|k| {
                let k = k as f64;
                Vector3::new(k * 31.0 % 97.0, (k * 17.0) % 53.0, (k * 7.0) % 11.0)
            })
            .collect();
        let y: Vec<Vector3<f64>> = x.iter().map(|p| truth.apply(p)).collect();
        let s = Similarity::fit(&x, &y).unwrap();
        assert!((s.scale / truth.scale - 1.0).abs() < 1e-8, "{}", s.scale);
        assert!((s.rotation - r).norm() < 1e-8);
        assert!((s.translation - truth.translation).norm() < 1e-6);
        // A mirror image is fitted by a rotation (det +1), never by a reflection.
        let m: Vec<Vector3<f64>> = y.iter().map(|p| Vector3::new(-p.x, p.y, p.z)).collect();
        let s = Similarity::fit(&x, &m).unwrap();
        assert!((s.rotation.determinant() - 1.0).abs() < 1e-12);
        // Points on a line leave it undetermined.
        let line: Vec<Vector3<f64>> = (0..5).map(|k| Vector3::new(k as f64, 0.0, 0.0)).collect();
        assert!(Similarity::fit(&line, &line).is_none());
    }
}
