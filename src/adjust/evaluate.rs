//! Evaluation of every active observation block at the current parameter values: the
//! whitened residuals ẽ = L⁻¹ e and, on request, the whitened tangent-space Jacobians
//! J̃ = L⁻¹ J P (P = ∂(x ⊞ δ)/∂δ of a block on a manifold), both scaled by √ρ'(ẽᵀẽ) where
//! the block's group has a robust [`super::Loss`]. The cost is ½ Σ ρ(ẽᵀẽ).
//!
//! Blocks are evaluated in parallel chunks of whole observation blocks writing into
//! disjoint slices of one residual and one Jacobian buffer laid out by [`Layout`].
//!
//! Before that, each parameter block with a [`super::DerivedQuantities`] has its derived quantities
//! computed once ([`Derived`]), at the values of this evaluation; every model of its
//! observations receives them ([`super::Model::evaluate_derived`]).

use super::dense::resize_fresh;
use super::error::AdjustError;
use super::loss::weigh;
use super::problem::Problem;
use super::structure::{Layout, ResLayout};
use rayon::prelude::*;

/// The derived quantities of every parameter block that has a [`super::DerivedQuantities`], at the
/// blocks' current values.
#[derive(Default)]
pub(crate) struct Derived {
    /// Start of each block's quantities in `values` (one past the last entry: the end).
    start: Vec<usize>,
    values: Vec<f64>,
}

impl Derived {
    /// Computes them (nothing is held when no block has a derivation).
    pub(crate) fn new(problem: &Problem) -> Derived {
        let blocks = &problem.blocks;
        if blocks.iter().all(|b| b.derive.is_none()) {
            return Derived::default();
        }
        let mut start = Vec::with_capacity(blocks.len() + 1);
        let mut at = 0;
        for b in blocks {
            start.push(at);
            at += b.derive.as_ref().map_or(0, |d| d.size());
        }
        start.push(at);
        let mut values = vec![0.0; at];
        for (k, b) in blocks.iter().enumerate() {
            if let Some(d) = &b.derive {
                d.derive(&b.values, &mut values[start[k]..start[k + 1]]);
            }
        }
        Derived { start, values }
    }

    /// Those of block `b` (empty for a block without a derivation).
    fn of(&self, b: usize) -> &[f64] {
        match (self.start.get(b), self.start.get(b + 1)) {
            (Some(&s), Some(&e)) => &self.values[s..e],
            _ => &[],
        }
    }
}

/// Whitened residuals and Jacobians of all active observations at one point.
#[derive(Default)]
pub(crate) struct Evaluation {
    pub e: Vec<f64>,
    pub j: Vec<f64>,
    pub cost: f64,
}

/// Evaluates every active observation block (in parallel): whitened residuals and, if
/// asked, whitened tangent-space Jacobians.
pub(crate) fn evaluate(
    problem: &Problem,
    layout: &Layout,
    with_jacobians: bool,
) -> Result<Evaluation, AdjustError> {
    let mut ev = Evaluation {
        e: Vec::new(),
        j: Vec::new(),
        cost: 0.0,
    };
    evaluate_into(problem, layout, with_jacobians, &mut ev)?;
    Ok(ev)
}

/// [`evaluate`] into the buffers of an earlier evaluation (every entry is overwritten;
/// reusing them spares a 10,000-image block hundreds of MB of fresh pages per
/// iteration). Without Jacobians, `out.j` is left as it was.
pub(crate) fn evaluate_into(
    problem: &Problem,
    layout: &Layout,
    with_jacobians: bool,
    out: &mut Evaluation,
) -> Result<(), AdjustError> {
    let e = &mut out.e;
    resize_fresh(e, layout.n_residuals);
    let j = &mut out.j;
    if with_jacobians {
        resize_fresh(j, layout.j_len);
    }
    // Split the buffers into disjoint chunks of whole observation blocks.
    let nres = layout.residuals.len();
    let chunk = nres
        .div_ceil(4 * rayon::current_num_threads().max(1))
        .max(256);
    let mut parts = Vec::new();
    let mut no_j: [f64; 0] = [];
    let j_all: &mut [f64] = if with_jacobians { j } else { &mut no_j };
    let (mut e_rest, mut j_rest): (&mut [f64], &mut [f64]) = (e, j_all);
    let mut start = 0;
    while start < nres {
        let end = (start + chunk).min(nres);
        let e_end = layout
            .residuals
            .get(end)
            .map_or(layout.n_residuals, |r| r.e_offset);
        let j_end = if with_jacobians {
            layout
                .residuals
                .get(end)
                .map_or(layout.j_len, |r| r.j_offset)
        } else {
            0
        };
        let e_len = e_end - layout.residuals[start].e_offset;
        let j_len = if with_jacobians {
            j_end - layout.residuals[start].j_offset
        } else {
            0
        };
        let (ea, eb) = std::mem::take(&mut e_rest).split_at_mut(e_len);
        let (ja, jb) = std::mem::take(&mut j_rest).split_at_mut(j_len);
        parts.push((start, end, ea, ja));
        e_rest = eb;
        j_rest = jb;
        start = end;
    }
    let derived = Derived::new(problem);
    let derived = &derived;
    let costs: Result<Vec<f64>, AdjustError> = parts
        .into_par_iter()
        .map(|(s, t, ebuf, jbuf)| {
            let e0 = layout.residuals[s].e_offset;
            let j0 = if with_jacobians {
                layout.residuals[s].j_offset
            } else {
                0
            };
            let mut scratch = BlockScratch::default();
            let mut cost = 0.0;
            for rl in &layout.residuals[s..t] {
                let er = &mut ebuf[rl.e_offset - e0..rl.e_offset - e0 + rl.m];
                let jr = if with_jacobians {
                    Some(&mut jbuf[rl.j_offset - j0..])
                } else {
                    None
                };
                cost += evaluate_block(problem, layout, derived, rl, er, jr, &mut scratch)?;
            }
            Ok(cost)
        })
        .collect();
    out.cost = costs?.iter().sum();
    Ok(())
}

/// Scratch of [`evaluate_block`], kept across blocks (no allocation per block).
#[derive(Default)]
pub(crate) struct BlockScratch<'p> {
    amb: Vec<f64>,
    pj: Vec<f64>,
    params: Vec<&'p [f64]>,
    derived: Vec<&'p [f64]>,
    amb_off: Vec<usize>,
}

/// Evaluates one observation block: its whitened residuals into `er` (length m) and, if
/// `jr` is given, its whitened tangent-space Jacobians into `jr`, the block's own
/// Jacobian storage (each free block at its `jac_offset`); returns its cost ½ ρ(ẽᵀẽ).
/// `derived` holds the blocks' derived quantities at their current values (or none: the
/// models then compute them, to the same values).
pub(crate) fn evaluate_block<'p>(
    problem: &'p Problem,
    layout: &Layout,
    derived: &'p Derived,
    rl: &ResLayout,
    er: &mut [f64],
    jr: Option<&mut [f64]>,
    sc: &mut BlockScratch<'p>,
) -> Result<f64, AdjustError> {
    let r = &problem.residuals[rl.index];
    let m = rl.m;
    sc.params.clear();
    sc.params.extend(
        r.params
            .iter()
            .map(|p| problem.blocks[p.0].values.as_slice()),
    );
    sc.derived.clear();
    sc.derived.extend(r.params.iter().map(|p| derived.of(p.0)));
    if jr.is_some() {
        let total: usize = r.params.iter().map(|p| problem.blocks[p.0].size()).sum();
        sc.amb.resize(m * total, 0.0);
        r.model
            .evaluate_derived(&sc.params, &sc.derived, er, Some(&mut sc.amb));
    } else {
        r.model.evaluate_derived(&sc.params, &sc.derived, er, None);
    }
    if er.iter().any(|v| !v.is_finite()) {
        return Err(AdjustError::NonFinite {
            group: problem.groups[r.group.0].clone(),
            tag: r.tag,
            what: "residual",
        });
    }
    r.whitening.apply(er);
    let (scale, c) = weigh(problem.loss_of(r.group), er);
    if scale != 1.0 {
        er.iter_mut().for_each(|v| *v *= scale);
    }
    let Some(jbuf) = jr else {
        return Ok(0.5 * c);
    };
    // Ambient Jacobian offsets per parameter position.
    sc.amb_off.clear();
    let mut o = 0;
    for p in &r.params {
        sc.amb_off.push(o);
        o += m * problem.blocks[p.0].size();
    }
    for f in layout.free_of(rl) {
        let (pos, tangent) = (f.position(), f.tangent());
        let blk = &problem.blocks[r.params[pos].0];
        let size = blk.size();
        let src = &sc.amb[sc.amb_off[pos]..sc.amb_off[pos] + m * size];
        let dst = &mut jbuf[f.jac_offset()..f.jac_offset() + m * tangent];
        match &blk.manifold {
            None => dst.copy_from_slice(src),
            Some(man) if man.jacobians_in_tangent() => dst.copy_from_slice(src),
            Some(man) => {
                sc.pj.resize(size * tangent, 0.0);
                man.plus_jacobian(&blk.values, &mut sc.pj);
                for i in 0..m {
                    for c in 0..tangent {
                        dst[i * tangent + c] = (0..size)
                            .map(|a| src[i * size + a] * sc.pj[a * tangent + c])
                            .sum();
                    }
                }
            }
        }
        r.whitening.apply_jacobian(dst, tangent);
        if scale != 1.0 {
            dst.iter_mut().for_each(|v| *v *= scale);
        }
        if dst.iter().any(|v| !v.is_finite()) {
            return Err(AdjustError::NonFinite {
                group: problem.groups[r.group.0].clone(),
                tag: r.tag,
                what: "Jacobian",
            });
        }
    }
    Ok(0.5 * c)
}

#[cfg(test)]
mod tests {
    use super::super::problem::{DerivedQuantities, Model};
    use super::super::solver::{solve, SolverOptions};
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Arc;

    /// Derived quantities of a block [x, y]: (x², x y).
    struct Products;
    impl DerivedQuantities for Products {
        fn size(&self) -> usize {
            2
        }
        fn derive(&self, v: &[f64], out: &mut [f64]) {
            out.copy_from_slice(&[v[0] * v[0], v[0] * v[1]]);
        }
    }

    /// Observes x² and x y of its block; takes them from the derived values when given
    /// (counting how often), as a model on one block of size 2.
    struct ObserveProducts {
        observed: [f64; 2],
        given: AtomicUsize,
    }
    impl Model for ObserveProducts {
        fn residual_count(&self) -> usize {
            2
        }
        fn parameter_sizes(&self) -> &[usize] {
            &[2]
        }
        fn evaluate(&self, p: &[&[f64]], r: &mut [f64], j: Option<&mut [f64]>) {
            self.evaluate_derived(p, &[&[]], r, j);
        }
        fn evaluate_derived(
            &self,
            p: &[&[f64]],
            derived: &[&[f64]],
            r: &mut [f64],
            j: Option<&mut [f64]>,
        ) {
            let (x, y) = (p[0][0], p[0][1]);
            let products = match derived.first() {
                Some(d) if d.len() == 2 => {
                    self.given.fetch_add(1, Ordering::Relaxed);
                    [d[0], d[1]]
                }
                _ => [x * x, x * y],
            };
            r[0] = products[0] - self.observed[0];
            r[1] = products[1] - self.observed[1];
            if let Some(j) = j {
                j.copy_from_slice(&[2.0 * x, 0.0, y, x]);
            }
        }
    }

    #[test]
    fn derived_quantities_follow_the_values_through_a_solve() {
        // x² = 4, x y = 6 from (1, 1): the solve converges to (2, 3) only if every
        // evaluation hands over the products at the values it evaluates.
        let mut problem = Problem::new();
        let a = problem.add_block("a", &[1.0, 1.0]).unwrap();
        let b = problem.add_block("b", &[3.0, 1.0]).unwrap();
        problem.set_derive(a, Arc::new(Products)).unwrap();
        let with = Arc::new(ObserveProducts {
            observed: [4.0, 6.0],
            given: AtomicUsize::new(0),
        });
        let without = Arc::new(ObserveProducts {
            observed: [1.0, -2.0],
            given: AtomicUsize::new(0),
        });
        problem
            .add_residual_sigmas("p", 0, with.clone(), &[1.0, 1.0], &[a])
            .unwrap();
        problem
            .add_residual_sigmas("p", 1, without.clone(), &[1.0, 1.0], &[b])
            .unwrap();
        let summary = solve(&mut problem, &SolverOptions::default(), &mut |_| {}).unwrap();
        assert!(summary.converged(), "{:?}", summary.termination);
        for (v, want) in problem.values(a).iter().zip([2.0, 3.0]) {
            assert!((v - want).abs() < 1e-9, "{:?}", problem.values(a));
        }
        for (v, want) in problem.values(b).iter().zip([1.0, -2.0]) {
            assert!((v - want).abs() < 1e-9, "{:?}", problem.values(b));
        }
        // Only the block with a derivation had its products handed over, at every
        // evaluation.
        assert!(with.given.load(Ordering::Relaxed) > summary.iterations);
        assert_eq!(without.given.load(Ordering::Relaxed), 0);
        // The evaluation at the solution equals the model's own.
        let layout = Layout::build(&problem, false).unwrap();
        let ev = evaluate(&problem, &layout, true).unwrap();
        let (mut e, mut j) = ([0.0; 2], [0.0; 4]);
        with.evaluate(&[problem.values(a)], &mut e, Some(&mut j));
        assert_eq!(ev.e[..2], e);
    }
}
