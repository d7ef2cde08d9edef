//! The problem description: parameter blocks, observation (residual) blocks, noise
//! models, manifolds and priors. Nothing here knows photogrammetry.
//!
//! - A **parameter block** has a name, a fixed small size (1–9), values, and is free or
//!   fixed, optionally eliminable (3-D points: removed by the Schur complement), optionally
//!   on a [`Manifold`] (the solver then works on its tangent space), optionally with a
//!   prior (added as an observation block of group `prior`), optionally with a [`DerivedQuantities`]:
//!   quantities derived from its values that the models of its observations share
//!   (computed once per evaluation, see [`Model::evaluate_derived`]).
//! - An **observation block** couples a [`Model`] to its parameter blocks. The model
//!   returns the *unwhitened* misclosure e(x) = f(x) − l and its Jacobians; the block's
//!   [`Noise`] whitens them: with Σ = L Lᵀ, ẽ = L⁻¹ e and J̃ = L⁻¹ J, so that
//!   ẽᵀẽ = eᵀ P e with P = Σ⁻¹. Each block belongs to a named observation group, so
//!   statistics can be given per group.

use super::error::AdjustError;
use super::loss::Loss;
use nalgebra::DMatrix;
use smallvec::SmallVec;
use std::sync::Arc;

/// Index of a parameter block.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ParamId(pub usize);

/// Index of an observation block.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ResidualId(pub usize);

/// Index of an observation group.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct GroupId(pub usize);

/// An observation model: the misclosure and its Jacobians for fixed block sizes.
pub trait Model: Send + Sync {
    /// Number of (scalar) observations of the block.
    fn residual_count(&self) -> usize;
    /// The size of each parameter block the model takes, in order; [`Problem::add_residual`]
    /// refuses blocks that do not match.
    fn parameter_sizes(&self) -> &[usize];
    /// Fills `residuals` (length m) with e = f(x) − l, and, when `jacobians` is given, the
    /// Jacobians ∂e/∂x_k of every parameter block k, concatenated in block order, each
    /// row-major m × size_k (see [`split_jacobians`]).
    fn evaluate(&self, params: &[&[f64]], residuals: &mut [f64], jacobians: Option<&mut [f64]>);
    /// [`Self::evaluate`] given also the derived quantities of each parameter block, in
    /// block order (an empty slice for a block without a [`DerivedQuantities`]). A model that uses
    /// them must give the same values as `evaluate` (bit for bit: the engine evaluates
    /// either way); the default ignores them.
    fn evaluate_derived(
        &self,
        params: &[&[f64]],
        derived: &[&[f64]],
        residuals: &mut [f64],
        jacobians: Option<&mut [f64]>,
    ) {
        let _ = derived;
        self.evaluate(params, residuals, jacobians);
    }
}

/// Quantities derived from one parameter block's values that the models of many
/// observations reuse (an attitude's rotation matrix and its derivatives, for the hundreds
/// of image observations of one exterior orientation): computed once per block and
/// evaluation, and handed to [`Model::evaluate_derived`].
pub trait DerivedQuantities: Send + Sync {
    /// Number of derived values.
    fn size(&self) -> usize;
    /// Fills `out` (length [`Self::size`]) from the block's values.
    fn derive(&self, values: &[f64], out: &mut [f64]);
}

/// Splits a concatenated Jacobian buffer into per-block row-major m × size_k slices (held
/// inline: a model evaluation allocates nothing).
pub fn split_jacobians<'a>(
    buf: &'a mut [f64],
    m: usize,
    sizes: &[usize],
) -> SmallVec<[&'a mut [f64]; 6]> {
    let mut out = SmallVec::new();
    let mut rest = buf;
    for &s in sizes {
        let (a, b) = rest.split_at_mut(m * s);
        out.push(a);
        rest = b;
    }
    out
}

/// A local parameterisation: x ⊞ δ with δ in a tangent space of `tangent_size` dimensions.
///
/// Two ways for the models to meet it. By default (Ceres' `Manifold`) a model gives its
/// Jacobian with respect to the ambient values and the engine multiplies it by
/// P = ∂(x ⊞ δ)/∂δ. A manifold whose [`Manifold::jacobians_in_tangent`] is true (GTSAM's
/// factors, which differentiate with respect to the local coordinates) has models that
/// give ∂e/∂δ directly: the engine takes it as it is, which is the only way for a chart
/// whose P is singular somewhere (Euler angles at gimbal lock, [`crate::model::attitude`]).
pub trait Manifold: Send + Sync {
    fn ambient_size(&self) -> usize;
    fn tangent_size(&self) -> usize;
    /// x ⊞ δ.
    fn plus(&self, x: &[f64], delta: &[f64], out: &mut [f64]);
    /// ∂(x ⊞ δ)/∂δ at δ = 0, row-major ambient × tangent (for covariances of the ambient
    /// values, and for the models' Jacobians unless they are in the tangent space).
    fn plus_jacobian(&self, x: &[f64], out: &mut [f64]);
    /// Whether the models of this block give their Jacobians with respect to δ.
    fn jacobians_in_tangent(&self) -> bool {
        false
    }
}

/// Holds chosen components of a block constant (e.g. a lever arm with a known height).
#[derive(Clone, Debug)]
pub struct SubsetManifold {
    size: usize,
    free: Vec<usize>,
}

impl SubsetManifold {
    /// A block of `size` components of which `constant` stay fixed.
    pub fn new(size: usize, constant: &[usize]) -> Result<Self, AdjustError> {
        if constant.iter().any(|&c| c >= size) {
            return Err(AdjustError::Problem(format!(
                "constant component index out of range for a block of size {size}"
            )));
        }
        Ok(SubsetManifold {
            size,
            free: (0..size).filter(|i| !constant.contains(i)).collect(),
        })
    }
}

impl Manifold for SubsetManifold {
    fn ambient_size(&self) -> usize {
        self.size
    }
    fn tangent_size(&self) -> usize {
        self.free.len()
    }
    fn plus(&self, x: &[f64], delta: &[f64], out: &mut [f64]) {
        out.copy_from_slice(x);
        for (k, &i) in self.free.iter().enumerate() {
            out[i] += delta[k];
        }
    }
    fn plus_jacobian(&self, _x: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        let t = self.free.len();
        for (k, &i) in self.free.iter().enumerate() {
            out[i * t + k] = 1.0;
        }
    }
}

/// The stochastic model of an observation block.
#[derive(Clone, Debug, PartialEq)]
pub enum Noise {
    /// Independent observations with these standard deviations.
    Sigmas(Vec<f64>),
    /// A full covariance matrix (symmetric positive definite).
    Covariance(DMatrix<f64>),
}

/// The whitening operator of a noise model: diagonal 1/σ (held inline up to two
/// observations, an image point's) or the inverse Cholesky factor.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Whitening {
    Diagonal(SmallVec<[f64; 2]>),
    /// Lower-triangular W = L⁻¹, row-major m × m.
    Full {
        m: usize,
        w: Vec<f64>,
    },
}

impl Whitening {
    /// Diagonal whitening 1/σ of `m` independent observations.
    pub(crate) fn from_sigmas(s: &[f64], m: usize) -> Result<Self, String> {
        if s.len() != m {
            return Err(format!("{} sigmas for {m} observations", s.len()));
        }
        if let Some(bad) = s.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
            return Err(format!("sigma {bad} is not a positive number"));
        }
        Ok(Whitening::Diagonal(s.iter().map(|v| 1.0 / v).collect()))
    }

    pub(crate) fn from_noise(noise: &Noise, m: usize) -> Result<Self, String> {
        match noise {
            Noise::Sigmas(s) => Self::from_sigmas(s, m),
            Noise::Covariance(c) => {
                if c.nrows() != m || c.ncols() != m {
                    return Err(format!(
                        "covariance is {}×{} for {m} observations",
                        c.nrows(),
                        c.ncols()
                    ));
                }
                let chol = c
                    .clone()
                    .cholesky()
                    .ok_or_else(|| "covariance matrix is not positive definite".to_string())?;
                let l = chol.l();
                let w = l
                    .try_inverse()
                    .ok_or_else(|| "covariance matrix is singular".to_string())?;
                Ok(Whitening::Full {
                    m,
                    w: (0..m)
                        .flat_map(|i| (0..m).map(move |j| (i, j)))
                        .map(|(i, j)| w[(i, j)])
                        .collect(),
                })
            }
        }
    }

    /// Whitens a residual vector in place.
    pub(crate) fn apply(&self, e: &mut [f64]) {
        match self {
            Whitening::Diagonal(d) => e.iter_mut().zip(d).for_each(|(v, s)| *v *= s),
            Whitening::Full { m, w } => {
                let mut out = [0.0f64; 16];
                let mut heap;
                let o: &mut [f64] = if *m <= 16 {
                    &mut out[..*m]
                } else {
                    heap = vec![0.0; *m];
                    &mut heap
                };
                // W lower-triangular.
                for i in 0..*m {
                    o[i] = (0..=i).map(|j| w[i * m + j] * e[j]).sum();
                }
                e.copy_from_slice(o);
            }
        }
    }

    /// Whitens a row-major m × n Jacobian in place.
    pub(crate) fn apply_jacobian(&self, jac: &mut [f64], n: usize) {
        match self {
            Whitening::Diagonal(d) => {
                for (i, s) in d.iter().enumerate() {
                    jac[i * n..(i + 1) * n].iter_mut().for_each(|v| *v *= s);
                }
            }
            Whitening::Full { m, w } => {
                let orig = jac.to_vec();
                for i in 0..*m {
                    for c in 0..n {
                        jac[i * n + c] = (0..=i).map(|j| w[i * m + j] * orig[j * n + c]).sum();
                    }
                }
            }
        }
    }

    /// The σ of component `i` when the noise is diagonal.
    pub(crate) fn sigma(&self, i: usize) -> Option<f64> {
        match self {
            Whitening::Diagonal(d) => d.get(i).map(|v| 1.0 / v),
            Whitening::Full { .. } => None,
        }
    }
}

/// A parameter block.
pub struct ParamBlock {
    pub name: String,
    pub values: Vec<f64>,
    pub fixed: bool,
    pub eliminable: bool,
    pub manifold: Option<Arc<dyn Manifold>>,
    /// Quantities its observations' models reuse (see [`DerivedQuantities`]).
    pub derive: Option<Arc<dyn DerivedQuantities>>,
}

impl ParamBlock {
    pub fn size(&self) -> usize {
        self.values.len()
    }
    /// Dimension of the tangent space the solver works in.
    pub fn tangent_size(&self) -> usize {
        self.manifold
            .as_ref()
            .map_or(self.values.len(), |m| m.tangent_size())
    }
}

/// The parameter blocks of an observation block, held inline up to three (an image
/// observation's exterior orientation, point and camera calibration).
pub type ParamList = SmallVec<[ParamId; 3]>;

/// An observation block.
pub struct ResidualBlock {
    pub model: Arc<dyn Model>,
    pub params: ParamList,
    pub group: GroupId,
    /// The caller's tag for reporting (e.g. an index into its own table).
    pub tag: u64,
    pub(crate) whitening: Whitening,
    /// False once rejected (data snooping) or switched off by the caller.
    pub active: bool,
}

/// The prior of a parameter block: x − x_prior, observed with its own noise.
struct PriorModel {
    prior: Vec<f64>,
    /// `[prior.len()]`.
    sizes: [usize; 1],
}

impl Model for PriorModel {
    fn residual_count(&self) -> usize {
        self.prior.len()
    }
    fn parameter_sizes(&self) -> &[usize] {
        &self.sizes
    }
    fn evaluate(&self, params: &[&[f64]], residuals: &mut [f64], jacobians: Option<&mut [f64]>) {
        let n = self.prior.len();
        for i in 0..n {
            residuals[i] = params[0][i] - self.prior[i];
        }
        if let Some(j) = jacobians {
            j.fill(0.0);
            for i in 0..n {
                j[i * n + i] = 1.0;
            }
        }
    }
}

/// A least-squares problem.
#[derive(Default)]
pub struct Problem {
    pub(crate) blocks: Vec<ParamBlock>,
    pub(crate) residuals: Vec<ResidualBlock>,
    pub(crate) groups: Vec<String>,
    /// The robust loss of each group (None: least squares).
    pub(crate) losses: Vec<Option<Loss>>,
}

impl Problem {
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a parameter block (free, not eliminable) with starting values.
    pub fn add_block(
        &mut self,
        name: impl Into<String>,
        values: &[f64],
    ) -> Result<ParamId, AdjustError> {
        let name = name.into();
        if values.is_empty() || values.len() > 9 {
            return Err(AdjustError::Problem(format!(
                "parameter block '{name}' has {} components (1 to 9 allowed)",
                values.len()
            )));
        }
        if values.iter().any(|v| !v.is_finite()) {
            return Err(AdjustError::Problem(format!(
                "parameter block '{name}' has a non-finite starting value"
            )));
        }
        self.blocks.push(ParamBlock {
            name,
            values: values.to_vec(),
            fixed: false,
            eliminable: false,
            manifold: None,
            derive: None,
        });
        Ok(ParamId(self.blocks.len() - 1))
    }

    fn block_mut(&mut self, id: ParamId) -> Result<&mut ParamBlock, AdjustError> {
        self.blocks
            .get_mut(id.0)
            .ok_or_else(|| AdjustError::Problem(format!("no parameter block {}", id.0)))
    }

    pub fn set_fixed(&mut self, id: ParamId, fixed: bool) -> Result<(), AdjustError> {
        self.block_mut(id)?.fixed = fixed;
        Ok(())
    }

    /// Marks a block for elimination by the Schur complement (e.g. a 3-D point).
    pub fn set_eliminable(&mut self, id: ParamId, eliminable: bool) -> Result<(), AdjustError> {
        self.block_mut(id)?.eliminable = eliminable;
        Ok(())
    }

    /// Derived quantities for the models of the block's observations (see [`DerivedQuantities`]).
    pub fn set_derive(
        &mut self,
        id: ParamId,
        derive: Arc<dyn DerivedQuantities>,
    ) -> Result<(), AdjustError> {
        self.block_mut(id)?.derive = Some(derive);
        Ok(())
    }

    pub fn set_manifold(
        &mut self,
        id: ParamId,
        manifold: Arc<dyn Manifold>,
    ) -> Result<(), AdjustError> {
        let b = self.block_mut(id)?;
        if manifold.ambient_size() != b.size() {
            return Err(AdjustError::Problem(format!(
                "manifold of size {} on block '{}' of size {}",
                manifold.ambient_size(),
                b.name,
                b.size()
            )));
        }
        b.manifold = Some(manifold);
        Ok(())
    }

    /// The group id of a group name (created on first use).
    pub fn group(&mut self, name: &str) -> GroupId {
        if let Some(i) = self.groups.iter().position(|g| g == name) {
            return GroupId(i);
        }
        self.groups.push(name.to_string());
        self.losses.push(None);
        GroupId(self.groups.len() - 1)
    }

    /// Gives every observation block of a group a robust loss (None: plain least squares).
    pub fn set_loss(&mut self, group: &str, loss: Option<Loss>) -> Result<(), AdjustError> {
        if let Some(l) = &loss {
            if !l.is_valid() {
                return Err(AdjustError::Problem(format!(
                    "loss of group '{group}': {l:?} needs a finite positive parameter"
                )));
            }
        }
        let g = self.group(group);
        self.losses[g.0] = loss;
        Ok(())
    }

    /// The robust loss of a group.
    pub fn loss_of(&self, g: GroupId) -> Option<&Loss> {
        self.losses.get(g.0).and_then(|l| l.as_ref())
    }

    /// Room for `additional` more observation blocks (no regrowth of the table while
    /// millions are added).
    pub fn reserve_residuals(&mut self, additional: usize) {
        self.residuals.reserve(additional);
    }

    /// Adds an observation block.
    pub fn add_residual(
        &mut self,
        group: &str,
        tag: u64,
        model: Arc<dyn Model>,
        noise: &Noise,
        params: &[ParamId],
    ) -> Result<ResidualId, AdjustError> {
        let whitening = Whitening::from_noise(noise, model.residual_count());
        self.add_whitened(group, tag, model, whitening, params)
    }

    /// [`Problem::add_residual`] with independent observations of standard deviations
    /// `sigmas` (no noise model to build: millions of image observations are added so).
    pub fn add_residual_sigmas(
        &mut self,
        group: &str,
        tag: u64,
        model: Arc<dyn Model>,
        sigmas: &[f64],
        params: &[ParamId],
    ) -> Result<ResidualId, AdjustError> {
        let whitening = Whitening::from_sigmas(sigmas, model.residual_count());
        self.add_whitened(group, tag, model, whitening, params)
    }

    fn add_whitened(
        &mut self,
        group: &str,
        tag: u64,
        model: Arc<dyn Model>,
        whitening: Result<Whitening, String>,
        params: &[ParamId],
    ) -> Result<ResidualId, AdjustError> {
        let whitening = whitening.map_err(|e| {
            AdjustError::Problem(format!(
                "observation block (group '{group}', tag {tag}): {e}"
            ))
        })?;
        if let Some(p) = params.iter().find(|p| p.0 >= self.blocks.len()) {
            return Err(AdjustError::Problem(format!(
                "observation block (group '{group}', tag {tag}) refers to unknown parameter block {}",
                p.0
            )));
        }
        let sizes = model.parameter_sizes();
        let matches = sizes.len() == params.len()
            && sizes
                .iter()
                .zip(params)
                .all(|(&s, p)| s == self.blocks[p.0].size());
        if !matches {
            let names: Vec<String> = params
                .iter()
                .map(|p| format!("'{}' ({})", self.blocks[p.0].name, self.blocks[p.0].size()))
                .collect();
            return Err(AdjustError::Problem(format!(
                "observation block (group '{group}', tag {tag}): the model takes blocks of sizes {sizes:?}, given {}",
                names.join(", ")
            )));
        }
        for (i, a) in params.iter().enumerate() {
            if params[..i].contains(a) {
                return Err(AdjustError::Problem(format!(
                    "observation block (group '{group}', tag {tag}) lists parameter block '{}' twice",
                    self.blocks[a.0].name
                )));
            }
        }
        let g = self.group(group);
        self.residuals.push(ResidualBlock {
            model,
            params: ParamList::from_slice(params),
            group: g,
            tag,
            whitening,
            active: true,
        });
        Ok(ResidualId(self.residuals.len() - 1))
    }

    /// Adds a prior x ~ N(prior, noise) on a block, as an observation block of group `prior`.
    pub fn add_prior(
        &mut self,
        id: ParamId,
        prior: &[f64],
        noise: &Noise,
    ) -> Result<ResidualId, AdjustError> {
        let size = self
            .blocks
            .get(id.0)
            .ok_or_else(|| AdjustError::Problem(format!("no parameter block {}", id.0)))?
            .size();
        if prior.len() != size {
            return Err(AdjustError::Problem(format!(
                "prior of size {} on a block of size {size}",
                prior.len()
            )));
        }
        self.add_residual(
            "prior",
            id.0 as u64,
            Arc::new(PriorModel {
                prior: prior.to_vec(),
                sizes: [prior.len()],
            }),
            noise,
            &[id],
        )
    }

    pub fn block(&self, id: ParamId) -> &ParamBlock {
        &self.blocks[id.0]
    }
    pub fn blocks(&self) -> &[ParamBlock] {
        &self.blocks
    }
    pub fn residual(&self, id: ResidualId) -> &ResidualBlock {
        &self.residuals[id.0]
    }
    pub fn residual_blocks(&self) -> &[ResidualBlock] {
        &self.residuals
    }
    pub fn group_name(&self, g: GroupId) -> &str {
        &self.groups[g.0]
    }
    pub fn group_names(&self) -> &[String] {
        &self.groups
    }
    pub fn values(&self, id: ParamId) -> &[f64] {
        &self.blocks[id.0].values
    }
    /// Switches an observation block on or off.
    pub fn set_active(&mut self, id: ResidualId, active: bool) {
        self.residuals[id.0].active = active;
    }
}
