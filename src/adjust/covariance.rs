//! Precision after convergence, apart from the solver loop: redundancy, σ̂0 (overall and
//! per observation group) and cofactor blocks Q_xx, without a dense inverse of the system.
//!
//! - r = n − u (active scalar observations minus free tangent unknowns);
//!   σ̂0² = vᵀPv / r with vᵀPv = ẽᵀẽ at the solution.
//! - Reduced blocks (cameras, calibration): Q_cc = S⁻¹, entries obtained by solving
//!   S X = E for batches of unit columns with the sparse Cholesky factor and keeping only
//!   the requested block pairs (all pairs of S's pattern for reliability).
//! - Eliminated blocks (points), with Y_c = W_cp V_p⁻¹:
//!   Q_cp = −Σ_{c'} Q_cc' Y_c'  and  Q_pp = V_p⁻¹ + Σ_{c,c'} Y_cᵀ Q_cc' Y_c'
//!   (the blocks of the inverse of [[U, W], [Wᵀ, V]]).
//! - Σ_xx = σ̂0² Q_xx; σ of a component = σ̂0 √q_ii. Correlations ρ_ij = q_ij / √(q_ii q_jj).
//!
//! - A linear combination gᵀx of any components (e.g. the mean of the check points): with
//!   g = (g_c, g_p), gᵀQg = Σ_p g_pᵀ V_p⁻¹ g_p + uᵀ S⁻¹ u, u = g_c − Σ_p Y_p g_p — one solve
//!   with the factor, whatever the number of blocks involved.
//!
//! Cofactors are in the tangent space of each block (its own components for plain blocks).
//!
//! The linearisation: N, its factor and the Jacobians are those at the solution, or — when
//! the solve ended on a Gauss–Newton step below the step tolerance — those that step was
//! computed from (Q_xx = N⁻¹ of the last iteration, as in the classic adjustment; the values
//! moved by less than the tolerance since). vᵀPv and the residuals are always at the
//! solution. A point's W evaluated afresh once the stored Jacobians are freed (cofactors
//! asked for after the reliability pass) is at the solution: it differs from the
//! linearisation's by that last step's effect on the Jacobians. Against N assembled and
//! factorised afresh at the solution, the σ's of a 10,000-image block differ by at most
//! 2·10⁻⁹ relative, its redundancy numbers by 6·10⁻⁸.

use super::dense::{matmul, matmul_at};
use super::error::AdjustError;
use super::evaluate::Evaluation;
use super::factor::{Factor, Factoriser, SelectedInverse};
use super::pairs::{PairMap, PairSet};
use super::problem::{ParamId, Problem};
use super::rank::check_conditioning;
use super::schur::{Assembled, CouplingBlocks, ElimOffsets, JacobianSource, System};
use super::solver::{use_schur, SolverOptions, SystemAtSolution};
use super::structure::{split_at_boundaries, Layout, Role};
use rayon::prelude::*;

/// Per observation group: number of observations, vᵀPv, redundancy and σ̂0.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct GroupStats {
    pub name: String,
    pub observations: usize,
    pub vtpv: f64,
    /// Σ of the redundancy numbers of the group (filled by the reliability pass).
    pub redundancy: f64,
    pub sigma0: f64,
}

/// The converged system, factorised once more without damping.
pub struct Covariance {
    pub(crate) layout: Layout,
    pub(crate) offs: ElimOffsets,
    /// V_p⁻¹ of every eliminated block at the solution (undamped); the rest of the
    /// assembly (S, its partial sums) is freed once S is factorised.
    pub(crate) vinv: Vec<f64>,
    fac: Factoriser,
    factor: Option<Factor>,
    selinv: Option<SelectedInverse>,
    /// S⁻¹ on S's own pattern, stored as S is (upper CSC, `Layout::col_start`
    /// addressing): every block pair an observation or a point couples, read without a
    /// look-up (after `compute_pattern`).
    z_s: Option<Vec<f64>>,
    pub(crate) ev: Evaluation,
    /// Reduced inverse entries computed so far: (a, b) → size_a × size_b row-major.
    cache: PairMap<(usize, usize), Vec<f64>>,
    /// Q_pp of every eliminated block (laid out as V⁻¹), once the reliability pass has
    /// computed them.
    qpp: Option<Vec<f64>>,
    /// Wall time of the selected inversion (s), once computed.
    pub selected_inverse_s: f64,
    pub observations: usize,
    pub unknowns: usize,
    pub redundancy: usize,
    pub vtpv: f64,
    pub sigma0: f64,
}

impl Covariance {
    /// Re-evaluates and factorises the problem at its current values (the solution).
    pub fn new(problem: &Problem, opts: &SolverOptions) -> Result<Self, AdjustError> {
        let sys = System::new(problem, use_schur(problem, opts))?;
        let ev = sys.evaluate(problem, true)?;
        Self::from_system(problem, sys, ev, Assembled::default(), true)
    }

    /// [`Self::new`] with the system the solver built for this problem (same active
    /// observations) and its evaluation at the current values, sparing a second layout,
    /// symbolic analysis and evaluation; assembled into the buffers of the solver's last
    /// assembly — or, when the solve ended on a Gauss–Newton step below the step
    /// tolerance, that step's undamped assembly and factor as they are, with the Jacobians
    /// they were built from (Q_xx = N⁻¹ of the last iteration). The solver
    /// checked this system's conditioning at its first iteration (same observations, same
    /// blocks), so it is not checked again; a system that lost positive definiteness on
    /// the way still fails to factorise.
    pub(crate) fn with_system(
        problem: &Problem,
        solved: SystemAtSolution,
    ) -> Result<Self, AdjustError> {
        let SystemAtSolution {
            system,
            ev,
            buffers,
            undamped_factor,
        } = solved;
        match undamped_factor {
            Some(f) => Ok(Self::assembled(system, ev, buffers, Some(f))),
            None => Self::from_system(problem, system, ev, buffers, false),
        }
    }

    /// [`Self::with_system`] when there is no factor to take: assembles at λ = 0 into
    /// `buffers` and factorises, with the conditioning check if `check`.
    fn from_system(
        problem: &Problem,
        sys: System,
        ev: Evaluation,
        buffers: Assembled,
        check: bool,
    ) -> Result<Self, AdjustError> {
        let mut assembled = buffers;
        sys.assemble_into(problem, &ev, 0.0, &mut assembled)?;
        let factor = if sys.layout.n > 0 {
            let f = sys.factor(problem, &assembled.s)?;
            if check {
                check_conditioning(problem, &sys.layout, &sys.fac, &f, &assembled.s)?;
            }
            Some(f)
        } else {
            None
        };
        Ok(Self::assembled(sys, ev, assembled, factor))
    }

    /// From an undamped assembly and its factor (see the module note on the linearisation).
    fn assembled(
        sys: System,
        ev: Evaluation,
        assembled: Assembled,
        factor: Option<Factor>,
    ) -> Self {
        let System {
            layout, offs, fac, ..
        } = sys;
        let observations = layout.n_residuals;
        let unknowns = layout.n + layout.n_eliminated;
        let redundancy = observations.saturating_sub(unknowns);
        let vtpv = 2.0 * ev.cost;
        let sigma0 = if redundancy > 0 {
            (vtpv / redundancy as f64).sqrt()
        } else {
            f64::NAN
        };
        let Assembled { vinv, .. } = assembled;
        Covariance {
            layout,
            offs,
            vinv,
            fac,
            factor,
            selinv: None,
            z_s: None,
            ev,
            cache: PairMap::default(),
            qpp: None,
            selected_inverse_s: 0.0,
            observations,
            unknowns,
            redundancy,
            vtpv,
            sigma0,
        }
    }

    /// The selected inverse of S, computed once (timed).
    fn ensure_selected_inverse(&mut self) {
        let Some(factor) = &self.factor else { return };
        if self.selinv.is_none() {
            let clock = std::time::Instant::now();
            self.selinv = self.fac.selected_inverse(factor);
            self.selected_inverse_s = clock.elapsed().as_secs_f64();
        }
    }

    /// Block (a, b) of S⁻¹ (row-major size_a × size_b) from S⁻¹ on S's pattern, if it has
    /// been computed and the pair is on the pattern (a diagonal block is stored as its
    /// upper triangle).
    fn pattern_block(&self, a: usize, b: usize) -> Option<Vec<f64>> {
        let z = self.z_s.as_ref()?;
        let layout = &self.layout;
        let (lo, hi) = (a.min(b), a.max(b));
        let &off = layout.pair_offset.get(&(lo as u32, hi as u32))?;
        let (sa, sb) = (layout.reduced[a].size, layout.reduced[b].size);
        let mut blk = vec![0.0; sa * sb];
        for p in 0..sa {
            for q in 0..sb {
                // Entry (row r of block lo, column c of block hi), upper triangle.
                let (mut r, mut c) = if a <= b { (p, q) } else { (q, p) };
                if lo == hi && r > c {
                    std::mem::swap(&mut r, &mut c);
                }
                blk[p * sb + q] = z[layout.col_start(hi, c, off) + r];
            }
        }
        Some(blk)
    }

    /// Computes the reduced-inverse blocks for the given pairs: from S⁻¹ on S's pattern
    /// once the reliability pass has computed it, else from the selected inverse where the
    /// pair lies on the factor's pattern (always so for S's own pattern), by solves with
    /// batches of unit columns otherwise.
    fn compute_reduced(&mut self, pairs: &PairSet<(usize, usize)>) {
        if self.z_s.is_none() {
            self.ensure_selected_inverse();
        }
        let Some(factor) = &self.factor else { return };
        let n = self.layout.n;
        let mut by_col: PairMap<usize, Vec<usize>> = PairMap::default();
        for &(a, b) in pairs {
            if self.cache.contains_key(&(a, b)) {
                continue;
            }
            let (ia, ib) = (self.layout.reduced[a], self.layout.reduced[b]);
            let known = self.pattern_block(a, b).or_else(|| {
                let z = self.selinv.as_ref()?;
                let mut blk = vec![0.0; ia.size * ib.size];
                for p in 0..ia.size {
                    for q in 0..ib.size {
                        blk[p * ib.size + q] = z.get(ia.offset + p, ib.offset + q)?;
                    }
                }
                Some(blk)
            });
            match known {
                Some(blk) => {
                    self.cache.insert((a, b), blk);
                }
                None => by_col.entry(b).or_default().push(a),
            }
        }
        let mut cols: Vec<usize> = by_col.keys().copied().collect();
        cols.sort_unstable();
        let batch_cols = 256usize;
        let mut i = 0;
        while i < cols.len() {
            let mut batch = Vec::new();
            let mut width = 0;
            while i < cols.len()
                && (batch.is_empty() || width + self.layout.reduced[cols[i]].size <= batch_cols)
            {
                width += self.layout.reduced[cols[i]].size;
                batch.push(cols[i]);
                i += 1;
            }
            let mut rhs = vec![0.0; n * width];
            let mut col0 = Vec::with_capacity(batch.len());
            let mut k = 0;
            for &b in &batch {
                col0.push(k);
                let info = self.layout.reduced[b];
                for q in 0..info.size {
                    rhs[k * n + info.offset + q] = 1.0;
                    k += 1;
                }
            }
            let x = self.fac.solve(factor, &rhs, width);
            for (bi, &b) in batch.iter().enumerate() {
                let ib = self.layout.reduced[b];
                for &a in &by_col[&b] {
                    let ia = self.layout.reduced[a];
                    let mut blk = vec![0.0; ia.size * ib.size];
                    for q in 0..ib.size {
                        let col = &x[(col0[bi] + q) * n..(col0[bi] + q + 1) * n];
                        for p in 0..ia.size {
                            blk[p * ib.size + q] = col[ia.offset + p];
                        }
                    }
                    self.cache.insert((a, b), blk);
                }
            }
        }
    }

    /// Q between two reduced blocks (after `compute_reduced`).
    fn q_reduced(&self, a: usize, b: usize) -> Option<Vec<f64>> {
        if let Some(v) = self.cache.get(&(a, b)) {
            return Some(v.clone());
        }
        let v = self.cache.get(&(b, a))?;
        let (sa, sb) = (self.layout.reduced[a].size, self.layout.reduced[b].size);
        let mut t = vec![0.0; sa * sb];
        for p in 0..sb {
            for q in 0..sa {
                t[q * sb + p] = v[p * sa + q];
            }
        }
        Some(t)
    }

    /// W_cp of eliminated block p for each of its cameras, from the Jacobians at the
    /// solution: the evaluation's, or, once the reliability pass has freed them, those of
    /// p's own observations evaluated again at the problem's values (the solution; see the
    /// module's note on the linearisation). The solver evaluated the same observations
    /// there without error, so this should not fail; if it did, W is NaN and so is every
    /// cofactor drawn from it (never a silent zero).
    fn point_w(&self, problem: &Problem, p: usize) -> CouplingBlocks {
        let mut pw = CouplingBlocks::default();
        self.point_w_into(problem, p, &mut pw);
        pw
    }

    /// Frees the Jacobians of the evaluation at the solution (as large as the observations
    /// times their unknowns: 390 MB at 10,000 images) once the reliability pass no longer
    /// needs them; the W of a point is then evaluated afresh from its own observations.
    pub(crate) fn free_jacobians(&mut self) {
        super::dense::drop_in_background(std::mem::take(&mut self.ev.j));
    }

    /// Y_c = W_cp V_p⁻¹ for every camera of eliminated block p.
    fn ys(&self, problem: &Problem, p: usize) -> Vec<Vec<f64>> {
        let t = self.layout.eliminated[p].size;
        let vinv = &self.vinv[self.offs.vinv[p]..self.offs.vinv[p] + t * t];
        let pw = self.point_w(problem, p);
        self.layout
            .elim_cams(p)
            .iter()
            .enumerate()
            .map(|(i, &c)| {
                let sc = self.layout.reduced[c].size;
                matmul(&pw.w[pw.off[i]..pw.off[i] + sc * t], vinv, sc, t, t)
            })
            .collect()
    }

    /// The reduced pairs needed for blocks involving eliminated block p.
    fn pairs_for_elim(&self, p: usize, other: &[usize], out: &mut PairSet<(usize, usize)>) {
        for &c in self.layout.elim_cams(p) {
            for &d in other {
                out.insert((c.min(d), c.max(d)));
            }
        }
    }

    /// Q between blocks identified by their roles.
    fn q_roles(&mut self, problem: &Problem, ra: Role, rb: Role) -> Option<Vec<f64>> {
        match (ra, rb) {
            (Role::Reduced(a), Role::Reduced(b)) => {
                let mut need = PairSet::default();
                need.insert((a.min(b), a.max(b)));
                self.compute_reduced(&need);
                self.q_reduced(a, b)
            }
            (Role::Reduced(c), Role::Eliminated(p)) => {
                let mut need = PairSet::default();
                self.pairs_for_elim(p, &[c], &mut need);
                self.compute_reduced(&need);
                Some(self.q_cp(problem, c, p))
            }
            (Role::Eliminated(p), Role::Reduced(c)) => {
                let q = self.q_roles(problem, Role::Reduced(c), Role::Eliminated(p))?;
                let (sc, t) = (self.layout.reduced[c].size, self.layout.eliminated[p].size);
                Some(transpose(&q, sc, t))
            }
            (Role::Eliminated(p), Role::Eliminated(p2)) if p == p2 && self.qpp.is_some() => {
                let t = self.layout.eliminated[p].size;
                let o = self.offs.vinv[p];
                self.qpp.as_ref().map(|q| q[o..o + t * t].to_vec())
            }
            (Role::Eliminated(p), Role::Eliminated(p2)) => {
                let mut need = PairSet::default();
                let cams2 = self.layout.elim_cams(p2).to_vec();
                self.pairs_for_elim(p, &cams2, &mut need);
                self.compute_reduced(&need);
                Some(self.q_pp(problem, p, p2))
            }
            _ => None,
        }
    }

    /// Q_cp = −Σ_{c'} Q_cc' Y_c' (size_c × t).
    fn q_cp(&self, problem: &Problem, c: usize, p: usize) -> Vec<f64> {
        let t = self.layout.eliminated[p].size;
        let sc = self.layout.reduced[c].size;
        let mut out = vec![0.0; sc * t];
        let ys = self.ys(problem, p);
        for (i, &c2) in self.layout.elim_cams(p).iter().enumerate() {
            let s2 = self.layout.reduced[c2].size;
            let q = self.q_reduced(c, c2).unwrap_or_else(|| vec![0.0; sc * s2]);
            let y = &ys[i];
            let prod = matmul(&q, y, sc, s2, t);
            out.iter_mut().zip(prod).for_each(|(o, v)| *o -= v);
        }
        out
    }

    /// Q_pp' = δ_pp' V_p⁻¹ + Σ_{c∈C(p), c'∈C(p')} Y_cᵀ Q_cc' Y_c'.
    fn q_pp(&self, problem: &Problem, p: usize, p2: usize) -> Vec<f64> {
        let (t, t2) = (
            self.layout.eliminated[p].size,
            self.layout.eliminated[p2].size,
        );
        let mut out = if p == p2 {
            self.vinv[self.offs.vinv[p]..self.offs.vinv[p] + t * t].to_vec()
        } else {
            vec![0.0; t * t2]
        };
        let (y1, y2) = (self.ys(problem, p), self.ys(problem, p2));
        for (i, &c) in self.layout.elim_cams(p).iter().enumerate() {
            let sc = self.layout.reduced[c].size;
            for (j, &c2) in self.layout.elim_cams(p2).iter().enumerate() {
                let s2 = self.layout.reduced[c2].size;
                let q = self.q_reduced(c, c2).unwrap_or_else(|| vec![0.0; sc * s2]);
                let qy = matmul(&q, &y2[j], sc, s2, t2);
                let prod = matmul_at(&y1[i], &qy, sc, t, t2);
                out.iter_mut().zip(prod).for_each(|(o, v)| *o += v);
            }
        }
        out
    }

    /// The cofactor block Q between two parameter blocks (tangent space), or None if
    /// either is fixed or not a block of `problem`. Row-major size_a × size_b.
    pub fn cofactor(&mut self, problem: &Problem, a: ParamId, b: ParamId) -> Option<Vec<f64>> {
        let n = problem.blocks().len().min(self.layout.roles.len());
        if a.0 >= n || b.0 >= n {
            return None;
        }
        let (ra, rb) = (self.layout.roles[a.0], self.layout.roles[b.0]);
        self.q_roles(problem, ra, rb)
    }

    /// The a-posteriori covariance block Σ = σ̂0² Q.
    pub fn covariance(&mut self, problem: &Problem, a: ParamId, b: ParamId) -> Option<Vec<f64>> {
        let s2 = self.sigma0 * self.sigma0;
        self.cofactor(problem, a, b)
            .map(|q| q.iter().map(|v| v * s2).collect())
    }

    /// A-posteriori σ of each (tangent) component of a block.
    pub fn sigmas(&mut self, problem: &Problem, a: ParamId) -> Option<Vec<f64>> {
        let q = self.cofactor(problem, a, a)?;
        let n = (q.len() as f64).sqrt() as usize;
        Some(
            (0..n)
                .map(|i| self.sigma0 * q[i * n + i].max(0.0).sqrt())
                .collect(),
        )
    }

    /// [`Self::sigmas`] of the blocks `ids` at once: the reduced blocks one by one, the
    /// eliminated ones (points) read from their kept Q_pp in the layout's order, one
    /// pass through it whatever order the points have in the problem (an SfM export
    /// numbers them as it triangulated them: one cache miss or two per point otherwise).
    /// The same values as [`Self::sigmas`], bit for bit; blocks not asked for have none.
    pub fn sigmas_of(&mut self, problem: &Problem, ids: &[ParamId]) -> BlockSigmas {
        let nb = problem.blocks().len().min(self.layout.roles.len());
        let mut wanted = vec![false; nb];
        for id in ids {
            if let Some(w) = wanted.get_mut(id.0) {
                *w = true;
            }
        }
        let mut out = BlockSigmas {
            start: Vec::with_capacity(nb + 1),
            values: Vec::new(),
        };
        let mut late = Vec::new();
        for (a, &want) in wanted.iter().enumerate() {
            out.start.push(out.values.len());
            if !want {
                continue;
            }
            match self.layout.roles[a] {
                Role::Eliminated(p) if self.qpp.is_some() => {
                    let t = self.layout.eliminated[p].size;
                    out.values.resize(out.values.len() + t, f64::NAN);
                    late.push(p);
                }
                Role::Fixed => {}
                _ => {
                    if let Some(sg) = self.sigmas(problem, ParamId(a)) {
                        out.values.extend(sg);
                    }
                }
            }
        }
        out.start.push(out.values.len());
        if let Some(qpp) = &self.qpp {
            late.sort_unstable();
            for p in late {
                let info = self.layout.eliminated[p];
                let (t, o, at) = (info.size, self.offs.vinv[p], out.start[info.param]);
                for i in 0..t {
                    out.values[at + i] = self.sigma0 * qpp[o + i * t + i].max(0.0).sqrt();
                }
            }
        }
        out
    }

    /// The cofactor gᵀQg of a linear combination of block components: `terms` are
    /// (block, coefficients over its tangent components). None if a block is fixed or the
    /// system is not factorised.
    pub fn linear_cofactor(&self, problem: &Problem, terms: &[(ParamId, Vec<f64>)]) -> Option<f64> {
        self.linear_cofactors(problem, &[terms]).pop().flatten()
    }

    /// [`Self::linear_cofactor`] of several combinations, with one forward substitution
    /// for all of them (a right-hand side each, side by side: L is read once for up to
    /// four).
    ///
    /// With g_c the combination's coefficients on the reduced blocks and g_p on the
    /// eliminated ones, gᵀQg = Σ_p g_pᵀ V_p⁻¹ g_p + uᵀ S⁻¹ u, u = g_c − Σ_p Y_p g_p, and
    /// uᵀ S⁻¹ u = ‖L⁻¹ P u‖² for PSPᵀ = LLᵀ ([`Factoriser::inverse_quadratic_forms`]).
    pub fn linear_cofactors(
        &self,
        problem: &Problem,
        combinations: &[&[(ParamId, Vec<f64>)]],
    ) -> Vec<Option<f64>> {
        let n = self.layout.n;
        let parts: Vec<Option<(Vec<f64>, f64)>> = combinations
            .iter()
            .map(|terms| self.cofactor_rhs(problem, terms))
            .collect();
        let mut q: Vec<Option<f64>> = parts.iter().map(|p| p.as_ref().map(|p| p.1)).collect();
        let need: Vec<(usize, &[f64])> = parts
            .iter()
            .enumerate()
            .filter_map(|(j, p)| p.as_ref().map(|p| (j, p.0.as_slice())))
            .filter(|(_, u)| n > 0 && u.iter().any(|v| *v != 0.0))
            .collect();
        if !need.is_empty() {
            // uᵀ S⁻¹ u of every combination at once.
            let forms = self.factor.as_ref().map(|f| {
                let rhs: Vec<f64> = need.iter().flat_map(|(_, u)| u.iter().copied()).collect();
                self.fac.inverse_quadratic_forms(f, &rhs, need.len())
            });
            for (c, (j, _)) in need.iter().enumerate() {
                let form = forms.as_ref().and_then(|v| v.get(c).copied());
                q[*j] = match (q[*j], form) {
                    (Some(v), Some(form)) => Some(v + form),
                    _ => None,
                };
            }
        }
        q.into_iter().map(|v| v.filter(|v| v.is_finite())).collect()
    }

    /// u (over the reduced unknowns) and Σ_p g_pᵀ V_p⁻¹ g_p of one linear combination
    /// (see [`Self::linear_cofactors`]); None if a block is fixed or a coefficient vector
    /// does not fit its block.
    fn cofactor_rhs(
        &self,
        problem: &Problem,
        terms: &[(ParamId, Vec<f64>)],
    ) -> Option<(Vec<f64>, f64)> {
        let mut u = vec![0.0; self.layout.n];
        let mut q = 0.0;
        for (id, g) in terms {
            match self.layout.roles.get(id.0).copied()? {
                Role::Reduced(c) => {
                    let info = self.layout.reduced[c];
                    for (k, v) in g.iter().enumerate().take(info.size) {
                        u[info.offset + k] += v;
                    }
                }
                Role::Eliminated(p) => {
                    let t = self.layout.eliminated[p].size;
                    if g.len() != t {
                        return None;
                    }
                    let vinv = &self.vinv[self.offs.vinv[p]..self.offs.vinv[p] + t * t];
                    for a in 0..t {
                        for b in 0..t {
                            q += g[a] * vinv[a * t + b] * g[b];
                        }
                    }
                    // u −= Y_c g_p for every camera c of p.
                    for (&c, y) in self.layout.elim_cams(p).iter().zip(self.ys(problem, p)) {
                        let sc = self.layout.reduced[c].size;
                        let off = self.layout.reduced[c].offset;
                        for r in 0..sc {
                            u[off + r] -= (0..t).map(|k| y[r * t + k] * g[k]).sum::<f64>();
                        }
                    }
                }
                Role::Fixed => return None,
            }
        }
        Some((u, q))
    }

    /// The correlation matrix of a set of blocks (their tangent components, in order).
    pub fn correlations(&mut self, problem: &Problem, ids: &[ParamId]) -> Option<Vec<Vec<f64>>> {
        let sizes: Vec<usize> = ids
            .iter()
            .map(|&i| problem.block(i).tangent_size())
            .collect();
        let total: usize = sizes.iter().sum();
        let mut q = vec![vec![0.0; total]; total];
        let mut oa = 0;
        for (ia, &a) in ids.iter().enumerate() {
            let mut ob = 0;
            for (ib, &b) in ids.iter().enumerate() {
                let blk = self.cofactor(problem, a, b)?;
                for r in 0..sizes[ia] {
                    for c in 0..sizes[ib] {
                        q[oa + r][ob + c] = blk[r * sizes[ib] + c];
                    }
                }
                ob += sizes[ib];
            }
            oa += sizes[ia];
        }
        let d: Vec<f64> = (0..total)
            .map(|i| q[i][i].max(f64::MIN_POSITIVE).sqrt())
            .collect();
        Some(
            (0..total)
                .map(|i| (0..total).map(|j| q[i][j] / (d[i] * d[j])).collect())
                .collect(),
        )
    }

    /// Makes S⁻¹ on S's pattern available (for reliability): read column by column, in
    /// parallel, from the selected inverse; from solves with unit columns should an entry
    /// lie off the factor's pattern (it cannot, S's pattern being part of it).
    pub(crate) fn compute_pattern(&mut self) {
        if self.z_s.is_some() || self.factor.is_none() {
            return;
        }
        self.ensure_selected_inverse();
        let z = match self.pattern_from_selected_inverse() {
            Some(z) => z,
            None => self.pattern_from_solves(),
        };
        self.z_s = Some(z);
        // The pairs among the blocks coupled to most others (calibration, a GPS shift per
        // block), asked for by their correlations, lie in the factor's last supernode but
        // need not be on S's pattern: read from the selected inverse while it is there,
        // instead of a solve per block later.
        let dense = self.layout.dense_reduced();
        let pairs: PairSet<(usize, usize)> = dense
            .iter()
            .enumerate()
            .flat_map(|(i, &a)| dense[i..].iter().map(move |&b| (a, b)))
            .collect();
        self.compute_reduced(&pairs);
        // Everything later reads S⁻¹ on S's pattern, or solves off it: the selected
        // inverse (as large as the factor) is freed before the reliability records are
        // built.
        if let Some(z) = self.selinv.take() {
            super::dense::drop_in_background(z);
        }
    }

    /// S⁻¹ on S's pattern from the selected inverse, if it covers every entry.
    fn pattern_from_selected_inverse(&self) -> Option<Vec<f64>> {
        let (layout, zi) = (&self.layout, self.selinv.as_ref()?);
        let mut z = vec![0.0; layout.row_idx.len()];
        let cols = split_at_boundaries(&mut z, &layout.col_ptr);
        let covered = cols.into_par_iter().enumerate().all(|(j, out)| {
            let rows = &layout.row_idx[layout.col_ptr[j]..layout.col_ptr[j + 1]];
            zi.get_rows(rows, j, out)
        });
        covered.then_some(z)
    }

    /// S⁻¹ on S's pattern block pair by block pair, through `compute_reduced`.
    fn pattern_from_solves(&mut self) -> Vec<f64> {
        let pairs: PairSet<(usize, usize)> = self
            .layout
            .pair_offset
            .keys()
            .map(|&(a, b)| (a as usize, b as usize))
            .collect();
        self.compute_reduced(&pairs);
        let layout = &self.layout;
        let mut z = vec![0.0; layout.row_idx.len()];
        for (&(a, b), &off) in &layout.pair_offset {
            let (a, b) = (a as usize, b as usize);
            let Some(blk) = self.cache.get(&(a, b)) else {
                continue;
            };
            let (sa, sb) = (layout.reduced[a].size, layout.reduced[b].size);
            for q in 0..sb {
                let col = layout.col_start(b, q, off);
                let rows = if a == b { q + 1 } else { sa };
                for p in 0..rows {
                    z[col + p] = blk[p * sb + q];
                }
            }
        }
        z
    }

    /// S⁻¹ on S's pattern, stored as S is (after `compute_pattern`; empty without a
    /// reduced system).
    pub(crate) fn z_pattern(&self) -> &[f64] {
        self.z_s.as_deref().unwrap_or(&[])
    }

    /// [`Self::point_w`] into `pw`, its buffers reused.
    #[inline(always)]
    fn point_w_into(&self, problem: &Problem, p: usize, pw: &mut CouplingBlocks) {
        let source = if self.ev.j.len() == self.layout.j_len {
            JacobianSource::Stored(&self.ev)
        } else {
            JacobianSource::Evaluate(problem)
        };
        if pw.compute(&self.layout, source, p).is_err() {
            pw.w.fill(f64::NAN);
        }
    }

    /// Q_cp for every camera of eliminated block p and Q_pp, computed once into the
    /// buffers of `scratch` (reused from point to point: no allocation once they have
    /// grown). Points (t = 3) seen by 6-component blocks only take a kernel compiled for
    /// those sizes, which also keeps each camera's full Q_cc.
    #[inline(always)]
    pub(crate) fn elim_context<'s>(
        &'s self,
        problem: &Problem,
        p: usize,
        scratch: &'s mut ContextScratch,
    ) -> ElimContext<'s> {
        let poses = self.layout.eliminated[p].size == 3
            && self.elim_context_poses(problem, p, scratch).is_some();
        if !poses {
            if self.layout.eliminated[p].size == 3 {
                self.elim_context_t::<3>(problem, p, scratch);
            } else {
                self.elim_context_t::<0>(problem, p, scratch);
            }
        }
        ElimContext {
            cams: self.layout.elim_cams(p),
            qcp: &scratch.qcp,
            off: &scratch.pw.off,
            qpp: &scratch.qpp,
            qcc: if poses { &scratch.qcc } else { &[] },
        }
    }

    /// [`Self::elim_context`]'s general loop for a block of size T (or, with T = 0, its
    /// size at run time).
    #[inline(always)]
    fn elim_context_t<const T: usize>(
        &self,
        problem: &Problem,
        p: usize,
        scratch: &mut ContextScratch,
    ) {
        let size = self.layout.eliminated[p].size;
        let t = if T > 0 { T } else { size };
        let cams = self.layout.elim_cams(p);
        let vinv = &self.vinv[self.offs.vinv[p]..self.offs.vinv[p] + t * t];
        // Y_c = W_cp V_p⁻¹, row-major size_c × t, one after the other (as W is laid out).
        self.point_w_into(problem, p, &mut scratch.pw);
        let ContextScratch {
            pw: CouplingBlocks { w, off },
            ys,
            qcp,
            qpp,
            ..
        } = scratch;
        let total = w.len();
        ys.clear();
        ys.resize(total, 0.0);
        for (i, &c) in cams.iter().enumerate() {
            let (o, sc) = (off[i], self.layout.reduced[c].size);
            for r in 0..sc {
                let wr = &w[o + r * t..o + (r + 1) * t];
                for l in 0..t {
                    let mut acc = 0.0;
                    for k in 0..t {
                        acc += wr[k] * vinv[k * t + l];
                    }
                    ys[o + r * t + l] = acc;
                }
            }
        }
        // Q_cp = −Σ_c2 Q_{c c2} Y_c2, same layout as Y, with Q_{c c2} read from S⁻¹ on S's
        // pattern pair by pair (c ≤ c2, as the elimination visits them): column q of block
        // c2 holds Q_{c c2}(·, q), which updates Q_cp of c from row q of Y_c2, and row q of
        // Q_c2p from Y_c (a diagonal block stores its upper triangle only).
        let z = self.z_pattern();
        let layout = &self.layout;
        qcp.clear();
        qcp.resize(total, 0.0);
        let mut pi = layout.elim_pairs[p].0;
        for (i, &ca) in cams.iter().enumerate() {
            let sa = layout.reduced[ca].size;
            for (j, &cb) in cams.iter().enumerate().skip(i) {
                let sb = layout.reduced[cb].size;
                let poff = layout.pair_pos[pi];
                pi += 1;
                for q in 0..sb {
                    let col = layout.col_start(cb, q, poff);
                    let rows = if i == j { q + 1 } else { sa };
                    let oq = off[j] + q * t;
                    for (r, &zv) in z[col..col + rows].iter().enumerate() {
                        let or = off[i] + r * t;
                        for l in 0..t {
                            qcp[or + l] -= zv * ys[oq + l];
                        }
                        if i != j || r != q {
                            for l in 0..t {
                                qcp[oq + l] -= zv * ys[or + l];
                            }
                        }
                    }
                }
            }
        }
        // Q_pp = V⁻¹ − Σ_c Y_cᵀ Q_cp.
        qpp.clear();
        qpp.extend_from_slice(vinv);
        for (i, &c) in cams.iter().enumerate() {
            let sc = self.layout.reduced[c].size;
            let (y, q) = (&ys[off[i]..off[i + 1]], &qcp[off[i]..off[i + 1]]);
            for r in 0..sc {
                for a in 0..t {
                    for b in 0..t {
                        qpp[a * t + b] -= y[r * t + a] * q[r * t + b];
                    }
                }
            }
        }
    }

    /// [`Self::elim_context`] for a point (t = 3) whose cameras are all 6-component
    /// blocks (exterior orientations), with Y_cᵀ and Q_cpᵀ held as fixed 3 × 6 blocks so
    /// that every update runs along six contiguous entries; the products of each entry
    /// are subtracted in the order of the general loop. Each camera's Q_cc, completed
    /// from its upper triangle on the way, is kept (`ContextScratch::qcc`). None (nothing
    /// computed) for any other shape.
    #[inline(always)]
    fn elim_context_poses(
        &self,
        problem: &Problem,
        p: usize,
        scratch: &mut ContextScratch,
    ) -> Option<()> {
        let layout = &self.layout;
        let cams = layout.elim_cams(p);
        if layout.eliminated[p].size != 3 || cams.iter().any(|&c| layout.reduced[c].size != 6) {
            return None;
        }
        let v0 = self.offs.vinv[p];
        let vinv: &[f64; 9] = self.vinv.get(v0..v0 + 9)?.try_into().ok()?;
        self.point_w_into(problem, p, &mut scratch.pw);
        let ContextScratch {
            pw: CouplingBlocks { w, .. },
            yt,
            qt,
            qcc,
            qcp,
            qpp,
            ..
        } = scratch;
        if w.len() != 18 * cams.len() {
            return None;
        }
        // Y_cᵀ(l, r) = Σ_k W_c(r, k) V⁻¹(k, l).
        yt.clear();
        yt.extend(w.chunks_exact(18).map(|wc| {
            let mut y = [[0.0; 6]; 3];
            for (l, yl) in y.iter_mut().enumerate() {
                for (r, v) in yl.iter_mut().enumerate() {
                    let wr = &wc[r * 3..r * 3 + 3];
                    *v = wr[0] * vinv[l] + wr[1] * vinv[3 + l] + wr[2] * vinv[6 + l];
                }
            }
            y
        }));
        // Q_cp = −Σ_c2 Q_{c c2} Y_c2 pair by pair (c ≤ c2, in the elimination's order):
        // Q_ap −= Z_ab Y_b and Q_bp −= Z_abᵀ Y_a; a diagonal block, stored as its upper
        // triangle, is completed first.
        let z = self.z_pattern();
        qt.clear();
        qt.resize(cams.len(), [[0.0; 6]; 3]);
        qcc.clear();
        qcc.resize(cams.len(), [[0.0; 6]; 6]);
        let mut pi = layout.elim_pairs[p].0;
        for i in 0..cams.len() {
            // Q_ip is updated by every pair of row i, one after the other: held in a
            // local block (registers) for the row, the same operations in the same order.
            let mut qi = qt[i];
            for j in i..cams.len() {
                let poff = layout.pair_pos[pi];
                pi += 1;
                if i == j {
                    // Column q of Q_cc holds its upper rows 0..=q; Z(r, q) for r > q is
                    // Z(q, r), row q of the later column r.
                    let zc = &mut qcc[i];
                    for (q, zq) in zc.iter_mut().enumerate() {
                        let c = layout.col_start(cams[j], q, poff);
                        copy_upper(zq, z.get(c..c + q + 1)?);
                    }
                    for q in 0..6 {
                        let (head, tail) = zc.split_at_mut(q + 1);
                        for (k, later) in tail.iter().enumerate() {
                            head[q][q + 1 + k] = later[q];
                        }
                    }
                    subtract_y_times_m_transposed(&mut qi, zc, &yt[i]);
                } else {
                    // zc[q] = column q of Z_ab, zt its transpose.
                    let mut zc = [[0.0f64; 6]; 6];
                    for (q, zq) in zc.iter_mut().enumerate() {
                        let c = layout.col_start(cams[j], q, poff);
                        *zq = *<&[f64; 6]>::try_from(z.get(c..c + 6)?).ok()?;
                    }
                    let mut zt = [[0.0f64; 6]; 6];
                    for (q, zq) in zc.iter().enumerate() {
                        for (r, &v) in zq.iter().enumerate() {
                            zt[r][q] = v;
                        }
                    }
                    subtract_y_times_m_transposed(&mut qi, &zc, &yt[j]);
                    subtract_y_times_m_transposed(&mut qt[j], &zt, &yt[i]);
                }
            }
            qt[i] = qi;
        }
        // Q_pp = V⁻¹ − Σ_c Y_cᵀ Q_cp (summed in a local array: no reloads through the
        // buffer).
        let mut qp = *vinv;
        for (y, q) in yt.iter().zip(qt.iter()) {
            for r in 0..6 {
                for a in 0..3 {
                    for b in 0..3 {
                        qp[a * 3 + b] -= y[a][r] * q[b][r];
                    }
                }
            }
        }
        qpp.clear();
        qpp.extend_from_slice(&qp);
        // Q_cp row-major (6 × 3 per camera), as the general loop lays it out.
        qcp.clear();
        qcp.resize(18 * qt.len(), 0.0);
        for (out, q) in qcp.chunks_exact_mut(18).zip(qt.iter()) {
            for (r, o) in out.chunks_exact_mut(3).enumerate() {
                *o.first_mut()? = q[0][r];
                *o.get_mut(1)? = q[1][r];
                *o.get_mut(2)? = q[2][r];
            }
        }
        Some(())
    }

    /// Keeps the Q_pp of every eliminated block (laid out as V⁻¹), computed by the
    /// reliability pass, for the σ's of the points.
    pub(crate) fn keep_point_cofactors(&mut self, qpp: Vec<f64>) {
        if qpp.len() == self.offs.vinv_len {
            self.qpp = Some(qpp);
        }
    }
}

/// One 3 × 6 block (three rows of six): Y_cᵀ or Q_cpᵀ of a point and a 6-component block.
type Rows3x6 = [[f64; 6]; 3];

/// The first `src.len()` (1 to 6) entries of `dst` from `src`, as fixed-size moves (a
/// variable-length copy of a few entries costs a call).
#[inline(always)]
fn copy_upper(dst: &mut [f64; 6], src: &[f64]) {
    fn fixed<const N: usize>(dst: &mut [f64; 6], src: &[f64]) {
        if let (Some(d), Some(s)) = (dst.get_mut(..N), src.get(..N)) {
            for (d, s) in d.iter_mut().zip(s) {
                *d = *s;
            }
        }
    }
    match src.len() {
        1 => fixed::<1>(dst, src),
        2 => fixed::<2>(dst, src),
        3 => fixed::<3>(dst, src),
        4 => fixed::<4>(dst, src),
        5 => fixed::<5>(dst, src),
        _ => fixed::<6>(dst, src),
    }
}

/// acc −= (M Yᵀ)ᵀ row by row, i.e. acc(l, r) −= Σ_c M(r, c) y(l, c) with `m[c]` the column c
/// of M: every update runs along six contiguous entries, each entry's products
/// subtracted in ascending c.
#[inline(always)]
fn subtract_y_times_m_transposed(acc: &mut Rows3x6, m: &[[f64; 6]; 6], y: &Rows3x6) {
    // On copies: values the compiler keeps in registers (through the references it
    // stored every update back to memory, one entry at a time).
    let (mut a, m, y) = (*acc, *m, *y);
    for (al, yl) in a.iter_mut().zip(&y) {
        for (mc, &s) in m.iter().zip(yl) {
            for (a, &v) in al.iter_mut().zip(mc) {
                *a -= v * s;
            }
        }
    }
    *acc = a;
}

/// The a-posteriori σ's of blocks' tangent components ([`Covariance::sigmas_of`]).
#[derive(Clone, Debug, Default)]
pub struct BlockSigmas {
    /// Where each block's σ's start in `values`, then their length.
    start: Vec<usize>,
    values: Vec<f64>,
}

impl BlockSigmas {
    /// The σ's of block `id`; None if it is fixed or had none.
    pub fn get(&self, id: ParamId) -> Option<&[f64]> {
        let (a, b) = (*self.start.get(id.0)?, *self.start.get(id.0 + 1)?);
        (b > a).then(|| &self.values[a..b])
    }
}

/// Cofactors around one eliminated block: Q_cp per coupled camera (size_c × t, at
/// `off[i]..off[i + 1]` of `qcp` for camera `cams[i]`) and Q_pp; where the points' kernel
/// computed them, also each camera's full Q_cc (`qcc[i]`, column by column; else empty).
pub(crate) struct ElimContext<'a> {
    pub cams: &'a [usize],
    pub qcp: &'a [f64],
    pub off: &'a [usize],
    pub qpp: &'a [f64],
    pub qcc: &'a [[[f64; 6]; 6]],
}

impl ElimContext<'_> {
    /// Q_cp of camera `cams[i]`.
    pub fn reduced_point_cofactor(&self, i: usize) -> &[f64] {
        &self.qcp[self.off[i]..self.off[i + 1]]
    }
}

/// The buffers of a point's cofactor context, reused from one point to the next.
#[derive(Default)]
pub(crate) struct ContextScratch {
    pw: CouplingBlocks,
    ys: Vec<f64>,
    yt: Vec<Rows3x6>,
    qt: Vec<Rows3x6>,
    qcc: Vec<[[f64; 6]; 6]>,
    qcp: Vec<f64>,
    qpp: Vec<f64>,
}

fn transpose(q: &[f64], rows: usize, cols: usize) -> Vec<f64> {
    let mut t = vec![0.0; rows * cols];
    for r in 0..rows {
        for c in 0..cols {
            t[c * rows + r] = q[r * cols + c];
        }
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::adjust::problem::{Model, Noise};
    use std::sync::Arc;

    /// e = a·x + b·p − l: a block x (reduced, 2 or 6 components) and a 3-vector block p
    /// (eliminable).
    struct Linear {
        a: Vec<f64>,
        b: [f64; 3],
        l: f64,
        sizes: [usize; 2],
    }
    impl Model for Linear {
        fn residual_count(&self) -> usize {
            1
        }
        fn parameter_sizes(&self) -> &[usize] {
            &self.sizes
        }
        fn evaluate(&self, p: &[&[f64]], r: &mut [f64], j: Option<&mut [f64]>) {
            r[0] = self.a.iter().zip(p[0]).map(|(a, x)| a * x).sum::<f64>() - self.l
                + (0..3).map(|k| self.b[k] * p[1][k]).sum::<f64>();
            if let Some(j) = j {
                let sx = self.a.len();
                j[..sx].copy_from_slice(&self.a);
                j[sx..].copy_from_slice(&self.b);
            }
        }
    }

    /// Six 2-component blocks x and eight eliminated 3-component points, each point seen
    /// from three consecutive x's (cyclically), four linear observations each.
    fn linear_block() -> (Problem, Vec<ParamId>) {
        linear_block_of(2, 4)
    }

    /// [`linear_block`] with x's of `sx` components and `per` observations of each point
    /// from each of its x's.
    fn linear_block_of(sx: usize, per: usize) -> (Problem, Vec<ParamId>) {
        let mut prob = Problem::new();
        let xs: Vec<_> = (0..6)
            .map(|i| {
                let mut v = vec![0.0; sx];
                v[0] = 0.1 * i as f64;
                prob.add_block(format!("x{i}"), &v).unwrap()
            })
            .collect();
        let f = |k: usize| ((k as f64 * 0.7548).sin() * 1000.0).fract();
        let mut k = 0;
        for pi in 0..8 {
            let p = prob.add_block(format!("p{pi}"), &[0.0; 3]).unwrap();
            prob.set_eliminable(p, true).unwrap();
            // Each point seen from three consecutive x's, `per` observations each.
            for c in 0..3 {
                for _ in 0..per {
                    let mut a: Vec<f64> = (0..sx).map(|i| f(k + 6 + i)).collect();
                    a[0] = 1.0 + f(k);
                    a[1] = f(k + 1);
                    let model = Linear {
                        a,
                        b: [f(k + 2), 1.0 + f(k + 3), f(k + 4)],
                        l: f(k + 5),
                        sizes: [sx, 3],
                    };
                    let x = xs[(pi + c) % xs.len()];
                    prob.add_residual(
                        "obs",
                        k as u64,
                        Arc::new(model),
                        &Noise::Sigmas(vec![0.5]),
                        &[x, p],
                    )
                    .unwrap();
                    k += 6 + sx;
                }
            }
        }
        (prob, xs)
    }

    /// e = Σ_i c_i x_i − l over one-component blocks.
    struct Sum {
        c: Vec<f64>,
        l: f64,
        sizes: Vec<usize>,
    }
    impl Model for Sum {
        fn residual_count(&self) -> usize {
            1
        }
        fn parameter_sizes(&self) -> &[usize] {
            &self.sizes
        }
        fn evaluate(&self, p: &[&[f64]], r: &mut [f64], j: Option<&mut [f64]>) {
            r[0] = self.c.iter().zip(p).map(|(c, x)| c * x[0]).sum::<f64>() - self.l;
            if let Some(j) = j {
                j.copy_from_slice(&self.c);
            }
        }
    }

    #[test]
    fn pairs_of_blocks_coupled_to_most_others_are_kept_from_the_selected_inverse() {
        // 150 blocks x, each observed with g1 and, apart, with g2 (g1 and g2 never in one
        // observation: off S's pattern), g1 also alone. g1 and g2 are dense blocks.
        let mut prob = Problem::new();
        let g1 = prob.add_block("g1", &[0.0]).unwrap();
        let g2 = prob.add_block("g2", &[0.0]).unwrap();
        let f = |k: usize| ((k as f64 * 0.7548).sin() * 1000.0).fract();
        let mut rows: Vec<[f64; 3]> = Vec::new();
        let add = |prob: &mut Problem, coef: Vec<f64>, blocks: &[ParamId], k: usize| {
            let sizes = vec![1; blocks.len()];
            let model = Sum {
                c: coef,
                l: f(k),
                sizes,
            };
            prob.add_residual(
                "obs",
                k as u64,
                Arc::new(model),
                &Noise::Sigmas(vec![1.0]),
                blocks,
            )
            .unwrap();
        };
        for i in 0..150 {
            let x = prob.add_block(format!("x{i}"), &[0.0]).unwrap();
            let (a, b) = (1.0 + f(3 * i), 0.5 + f(3 * i + 1));
            add(&mut prob, vec![1.0, a], &[x, g1], 3 * i);
            add(&mut prob, vec![1.0, b], &[x, g2], 3 * i + 1);
            rows.push([a, b, 0.0]);
        }
        add(&mut prob, vec![1.0], &[g1], 1000);
        let mut adj = Covariance::new(&prob, &SolverOptions::default()).unwrap();
        let (r1, r2) = match (adj.layout.roles[g1.0], adj.layout.roles[g2.0]) {
            (Role::Reduced(a), Role::Reduced(b)) => (a.min(b), a.max(b)),
            other => panic!("{other:?}"),
        };
        assert!(!adj.layout.pair_offset.contains_key(&(r1 as u32, r2 as u32)));
        assert_eq!(adj.layout.dense_reduced(), vec![r1, r2]);
        adj.compute_pattern();
        assert!(
            adj.cache.contains_key(&(r1, r2)),
            "read from the selected inverse"
        );
        // Against the dense inverse of the normal matrix (g1, g2, x_0, …).
        let n = 152;
        let mut nm = nalgebra::DMatrix::<f64>::zeros(n, n);
        for (i, [a, b, _]) in rows.iter().enumerate() {
            for (g, c) in [(0, *a), (1, *b)] {
                let idx = [2 + i, g];
                let coef = [1.0, c];
                for u in 0..2 {
                    for v in 0..2 {
                        nm[(idx[u], idx[v])] += coef[u] * coef[v];
                    }
                }
            }
        }
        nm[(0, 0)] += 1.0;
        let q = nm.try_inverse().unwrap();
        let got = adj.cofactor(&prob, g1, g2).unwrap()[0];
        assert!(
            (got - q[(0, 1)]).abs() < 1e-12 * q[(0, 0)],
            "{got} vs {}",
            q[(0, 1)]
        );
        assert!(q[(0, 1)].abs() > 1e-6);
    }

    #[test]
    fn s_inverse_on_s_pattern_is_the_same_from_the_selected_inverse_and_from_solves() {
        let (prob, _) = linear_block();
        let mut adj = Covariance::new(&prob, &SolverOptions::default()).unwrap();
        adj.ensure_selected_inverse();
        let from_selinv = adj.pattern_from_selected_inverse().unwrap();
        let from_solves = adj.pattern_from_solves();
        assert_eq!(from_selinv.len(), from_solves.len());
        assert!(from_selinv.iter().any(|v| v.abs() > 1e-3));
        for (a, b) in from_selinv.iter().zip(&from_solves) {
            assert!((a - b).abs() <= 1e-10 * (1.0 + b.abs()), "{a} vs {b}");
        }
    }

    #[test]
    fn cofactors_read_from_s_inverse_on_its_pattern_equal_the_selected_inverse_and_solves() {
        let (prob, xs) = linear_block();
        // Cofactors before S⁻¹ on S's pattern exists: selected inverse (and solves).
        let mut before = Covariance::new(&prob, &SolverOptions::default()).unwrap();
        let mut after = Covariance::new(&prob, &SolverOptions::default()).unwrap();
        after.compute_pattern();
        assert!(after.selinv.is_none(), "the selected inverse is freed");
        // x0–x1, x0–x2 lie on S's pattern (a point sees three consecutive x's), x0–x3
        // does not; the diagonal blocks are stored as upper triangles.
        for (a, b) in [(0, 0), (0, 1), (2, 0), (0, 3), (4, 1), (5, 5)] {
            let q0 = before.cofactor(&prob, xs[a], xs[b]).unwrap();
            let q1 = after.cofactor(&prob, xs[a], xs[b]).unwrap();
            assert_eq!(q0.len(), 4);
            for (u, v) in q0.iter().zip(&q1) {
                assert!(
                    (u - v).abs() <= 1e-12 * (1.0 + u.abs()),
                    "({a},{b}): {u} vs {v}"
                );
            }
        }
        assert!(after.pattern_block(0, 3).is_none());
        assert!(after.pattern_block(3, 0).is_none());
        let q01 = after.pattern_block(0, 1).unwrap();
        let q10 = after.pattern_block(1, 0).unwrap();
        assert_eq!((q01[1], q01[2]), (q10[2], q10[1]), "transposed blocks");
    }

    #[test]
    fn cofactors_of_points_are_the_same_once_the_jacobians_are_freed() {
        let (prob, xs) = linear_block();
        let mut adj = Covariance::new(&prob, &SolverOptions::default()).unwrap();
        adj.compute_pattern();
        // Points are the blocks after the six x's.
        let (p0, p5) = (ParamId(xs.len()), ParamId(xs.len() + 5));
        let pairs = [(xs[0], p0), (p0, p0), (p0, p5), (xs[3], p5)];
        let before: Vec<Vec<f64>> = pairs
            .iter()
            .map(|&(a, b)| adj.cofactor(&prob, a, b).unwrap())
            .collect();
        let lin_before = adj.linear_cofactor(&prob, &[(p0, vec![1.0, -2.0, 0.5])]);
        adj.free_jacobians();
        assert!(adj.ev.j.is_empty());
        adj.cache.clear();
        for (&(a, b), q0) in pairs.iter().zip(&before) {
            let q1 = adj.cofactor(&prob, a, b).unwrap();
            assert!(q0.iter().any(|v| v.abs() > 1e-6));
            assert_eq!(q0, &q1, "the Jacobians evaluated again are the same");
        }
        assert_eq!(
            lin_before,
            adj.linear_cofactor(&prob, &[(p0, vec![1.0, -2.0, 0.5])])
        );
    }

    #[test]
    fn linear_cofactors_in_one_solve_equal_the_sum_over_cofactor_blocks() {
        let (prob, xs) = linear_block();
        let mut adj = Covariance::new(&prob, &SolverOptions::default()).unwrap();
        let (p0, p5) = (ParamId(xs.len()), ParamId(xs.len() + 5));
        let combos: Vec<Vec<(ParamId, Vec<f64>)>> = vec![
            vec![(xs[0], vec![1.0, 0.0]), (p0, vec![1.0, -2.0, 0.5])],
            vec![(p5, vec![0.0, 1.0, 0.0])],
            vec![
                (xs[2], vec![0.3, -1.0]),
                (p0, vec![0.0, 0.0, 1.0]),
                (p5, vec![2.0, 0.0, -1.0]),
            ],
            vec![(p0, vec![0.5, 0.5, 0.5]), (p5, vec![0.5, 0.5, 0.5])],
            vec![(xs[4], vec![0.0, 1.0])],
        ];
        // gᵀQg = Σ_ab g_aᵀ Q_ab g_b from the cofactor blocks.
        let want: Vec<f64> = combos
            .iter()
            .map(|terms| {
                let mut q = 0.0;
                for (a, ga) in terms {
                    for (b, gb) in terms {
                        let blk = adj.cofactor(&prob, *a, *b).unwrap();
                        for (i, u) in ga.iter().enumerate() {
                            for (j, v) in gb.iter().enumerate() {
                                q += u * blk[i * gb.len() + j] * v;
                            }
                        }
                    }
                }
                q
            })
            .collect();
        // Three at once (the tree-parallel substitutions), five at once (faer's), one by one.
        for k in [3, 5] {
            let slices: Vec<&[(ParamId, Vec<f64>)]> =
                combos[..k].iter().map(Vec::as_slice).collect();
            let got = adj.linear_cofactors(&prob, &slices);
            for (g, w) in got.iter().zip(&want) {
                let g = g.unwrap();
                assert!((g - w).abs() <= 1e-12 * w.abs(), "{k} at once: {g} vs {w}");
                assert!(w.abs() > 1e-6);
            }
        }
        for (terms, w) in combos.iter().zip(&want) {
            let g = adj.linear_cofactor(&prob, terms).unwrap();
            assert!((g - w).abs() <= 1e-12 * w.abs(), "{g} vs {w}");
        }
        // A coefficient vector that does not fit its block: None for that one only.
        let bad = [(p0, vec![1.0, 0.0])];
        let got = adj.linear_cofactors(&prob, &[&bad, &combos[1]]);
        assert!(got[0].is_none());
        assert!((got[1].unwrap() - want[1]).abs() <= 1e-12 * want[1].abs());
    }

    #[test]
    fn sigmas_of_many_blocks_at_once_are_each_blocks_sigmas_bit_for_bit() {
        let (mut prob, xs) = linear_block_of(6, 8);
        prob.set_fixed(xs[5], true).unwrap();
        let mut adj = Covariance::new(&prob, &SolverOptions::default()).unwrap();
        let nb = prob.blocks().len();
        let renumbered = adj
            .layout
            .eliminated
            .windows(2)
            .any(|w| w[0].param > w[1].param);
        assert!(renumbered, "the layout orders the points by their first x");
        // Before the reliability pass (no Q_pp kept: the points one by one) and after.
        for kept in [false, true] {
            if kept {
                crate::adjust::reliability::reliability(&prob, &mut adj, 4.13).unwrap();
                assert!(adj.qpp.is_some());
            }
            let every: Vec<ParamId> = (0..nb).map(ParamId).collect();
            let all = adj.sigmas_of(&prob, &every);
            for a in 0..nb {
                let want = adj.sigmas(&prob, ParamId(a));
                let got = all.get(ParamId(a)).map(<[f64]>::to_vec);
                assert_eq!(got, want, "block {a}, Q_pp kept: {kept}");
            }
            assert!(all.get(xs[5]).is_none(), "a fixed block has no σ");
            assert_eq!(all.get(ParamId(nb - 1)).map(<[f64]>::len), Some(3));
            assert!(all.get(ParamId(nb)).is_none());
            // Only the blocks asked for.
            let some = adj.sigmas_of(&prob, &[xs[1], ParamId(nb - 1)]);
            assert_eq!(some.get(xs[1]), all.get(xs[1]));
            assert_eq!(some.get(ParamId(nb - 1)), all.get(ParamId(nb - 1)));
            assert!(some.get(xs[0]).is_none() && some.get(ParamId(nb - 2)).is_none());
        }
    }

    #[test]
    fn the_cofactor_context_of_a_point_equals_its_cofactors_block_by_block() {
        // 6-component x's and 3-component points: the fixed-size kernel of the context;
        // 2-component x's: the general loop. Both against the cofactors computed pair by
        // pair (Q_cp from the Y's and S⁻¹ blocks, Q_pp likewise).
        for (sx, per) in [(6, 8), (2, 4)] {
            let (prob, xs) = linear_block_of(sx, per);
            let mut adj = Covariance::new(&prob, &SolverOptions::default()).unwrap();
            adj.compute_pattern();
            let mut compared = 0;
            for p in 0..adj.layout.eliminated.len() {
                let pid = ParamId(adj.layout.eliminated[p].param);
                let mut scratch = ContextScratch::default();
                let ctx = adj.elim_context(&prob, p, &mut scratch);
                let (cams, qcp, off, qpp) = (
                    ctx.cams.to_vec(),
                    ctx.qcp.to_vec(),
                    ctx.off.to_vec(),
                    ctx.qpp.to_vec(),
                );
                assert_eq!(cams.len(), 3);
                for (i, &c) in cams.iter().enumerate() {
                    let cid = ParamId(adj.layout.reduced[c].param);
                    assert!(xs.contains(&cid));
                    let want = adj.cofactor(&prob, cid, pid).unwrap();
                    let got = &qcp[off[i]..off[i + 1]];
                    assert_eq!(want.len(), sx * 3);
                    for (u, v) in got.iter().zip(&want) {
                        assert!((u - v).abs() <= 1e-12 * (1.0 + v.abs()), "{u} vs {v}");
                    }
                    compared += 1;
                }
                let want = adj.cofactor(&prob, pid, pid).unwrap();
                assert!(want.iter().any(|v| v.abs() > 1e-6));
                for (u, v) in qpp.iter().zip(&want) {
                    assert!((u - v).abs() <= 1e-12 * (1.0 + v.abs()), "{u} vs {v}");
                }
            }
            assert_eq!(compared, 24);
        }
    }
}
