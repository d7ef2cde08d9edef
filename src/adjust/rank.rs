//! Rank defects: which parameter blocks the observations do not determine.
//!
//! A free block no observation involves, a singular point block V_p, or a reduced system
//! whose factorisation fails or whose Jacobi-scaled smallest eigenvalue (three inverse
//! iterations on S̃ = D⁻¹ S D⁻¹, D = diag(S)^½) is below 1e-12 is reported as
//! [`AdjustError::RankDefect`], naming the blocks that carry the (near) null vector: those
//! whose share of the scaled vector's norm exceeds 5 % of the largest, largest first.

use super::error::AdjustError;
use super::factor::{Factor, Factoriser};
use super::problem::Problem;
use super::structure::Layout;

/// Names of the blocks that carry a (near) null vector x of S (Jacobi-scaled).
fn blocks_of_vector(problem: &Problem, layout: &Layout, x: &[f64]) -> Vec<String> {
    let norms: Vec<f64> = layout
        .reduced
        .iter()
        .map(|b| {
            x[b.offset..b.offset + b.size]
                .iter()
                .map(|v| v * v)
                .sum::<f64>()
                .sqrt()
        })
        .collect();
    let max = norms.iter().cloned().fold(0.0, f64::max);
    let mut idx: Vec<usize> = (0..norms.len())
        .filter(|&i| norms[i] > 0.05 * max)
        .collect();
    idx.sort_by(|&a, &b| norms[b].total_cmp(&norms[a]));
    idx.iter()
        .map(|&i| problem.blocks[layout.reduced[i].param].name.clone())
        .collect()
}

/// Smallest eigenvalue (and vector) of the Jacobi-scaled S by inverse iteration on a
/// factorisation of S + shift·diag(S).
fn smallest_scaled_eigen(
    layout: &Layout,
    fac: &Factoriser,
    f: &Factor,
    s: &[f64],
) -> (f64, Vec<f64>) {
    let n = layout.n;
    let d: Vec<f64> = (0..n)
        .map(|c| s[layout.col_ptr[c + 1] - 1].max(f64::MIN_POSITIVE).sqrt())
        .collect();
    // Deterministic start with all components present.
    let mut x: Vec<f64> = (0..n)
        .map(|i| 1.0 + 0.37 * ((i * 7919) % 13) as f64)
        .collect();
    let mut lam = f64::INFINITY;
    for _ in 0..4 {
        let nx = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        x.iter_mut().for_each(|v| *v /= nx);
        // y = S̃⁻¹ x = D S⁻¹ D x.
        let rhs: Vec<f64> = x.iter().zip(&d).map(|(a, b)| a * b).collect();
        let y = fac.solve(f, &rhs, 1);
        let y: Vec<f64> = y.iter().zip(&d).map(|(a, b)| a * b).collect();
        let ny = y.iter().map(|v| v * v).sum::<f64>().sqrt();
        lam = if ny.is_finite() && ny > 0.0 {
            1.0 / ny
        } else {
            0.0
        };
        x = y;
    }
    // The scaled vector x̃ (the null vector of S is D⁻¹ x̃): dimensionless, so its block
    // norms say which blocks take part regardless of their units.
    let nx = x
        .iter()
        .map(|v| v * v)
        .sum::<f64>()
        .sqrt()
        .max(f64::MIN_POSITIVE);
    (lam, x.iter().map(|a| a / nx).collect())
}

/// Explains a failed or near-singular factorisation as a rank defect.
pub(crate) fn diagnose_defect(
    problem: &Problem,
    layout: &Layout,
    fac: &Factoriser,
    s: &[f64],
) -> AdjustError {
    let n = layout.n;
    // Unobserved directions first: zero diagonal.
    let zero: Vec<String> = layout
        .reduced
        .iter()
        .filter(|b| (0..b.size).any(|q| s[layout.col_ptr[b.offset + q + 1] - 1] <= 0.0))
        .map(|b| problem.blocks[b.param].name.clone())
        .collect();
    if !zero.is_empty() {
        return AdjustError::RankDefect {
            blocks: zero,
            detail: "a component of these blocks has no weight in the normal equations".into(),
        };
    }
    let mut reg = s.to_vec();
    for c in 0..n {
        reg[layout.col_ptr[c + 1] - 1] *= 1.0 + 1e-9;
    }
    match fac.factor(&reg) {
        Some(f) => {
            let (lam, x) = smallest_scaled_eigen(layout, fac, &f, &reg);
            AdjustError::RankDefect {
                blocks: blocks_of_vector(problem, layout, &x),
                detail: format!(
                    "the normal matrix is singular (smallest scaled eigenvalue {lam:.1e}): these blocks move together without changing any observation — fix the datum or an unobservable parameter"
                ),
            }
        }
        None => AdjustError::RankDefect {
            blocks: layout
                .reduced
                .iter()
                .map(|b| problem.blocks[b.param].name.clone())
                .collect(),
            detail: "the normal matrix is not positive definite even when regularised".into(),
        },
    }
}

/// Checks a successful factorisation for near-singularity (rank defects hidden by rounding).
pub(crate) fn check_conditioning(
    problem: &Problem,
    layout: &Layout,
    fac: &Factoriser,
    f: &Factor,
    s: &[f64],
) -> Result<(), AdjustError> {
    if layout.n == 0 {
        return Ok(());
    }
    let (lam, x) = smallest_scaled_eigen(layout, fac, f, s);
    if lam < 1e-12 {
        return Err(AdjustError::RankDefect {
            blocks: blocks_of_vector(problem, layout, &x),
            detail: format!(
                "the normal matrix is numerically singular (smallest scaled eigenvalue {lam:.1e}): these blocks are not determined by the observations — fix the datum or an unobservable parameter"
            ),
        });
    }
    Ok(())
}
