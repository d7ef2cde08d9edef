//! The estimation engine: sparse least squares with photogrammetric statistics. It knows
//! nothing of photogrammetry: models, parameter blocks and observation groups come from
//! the caller.
//!
//! - [`problem`]: parameter blocks (fixed/free, eliminable, manifolds, priors) and
//!   observation blocks (model + noise + group).
//! - [`jacobian_check`]: central-difference check that every model's tests use.
//! - [`loss`]: robust losses (Huber, Cauchy), one per observation group.
//! - [`structure`]: the block-sparse layout and pattern of the reduced normal matrix.
//! - `evaluate`: whitened residuals and Jacobians of every observation block, in parallel.
//! - `schur`: the normal equations, their Schur reduction and back-substitution (the
//!   algebra is in its module docs); faer's sparse Cholesky in `factor`, after the
//!   fill-reducing ordering of `ordering` (AMD or METIS' nested dissection).
//! - `rank`: rank defects named by the parameter blocks that carry them.
//! - [`solver`]: the Gauss–Newton / Levenberg–Marquardt loop and how it ends
//!   ([`Termination`]).
//! - [`covariance`]: redundancy, σ̂0, cofactor blocks without a dense inverse.
//! - [`reliability`]: redundancy numbers, standardized residuals, MDB, data snooping.

pub mod covariance;
mod dense;
mod error;
mod evaluate;
mod factor;
pub mod jacobian_check;
pub mod loss;
mod ordering;
pub mod pairs;
pub mod problem;
mod rank;
pub mod reliability;
mod schur;
pub mod solver;
pub mod structure;
mod supernodal;

pub use covariance::{BlockSigmas, Covariance, GroupStats};
pub use error::AdjustError;
pub use jacobian_check::{check_jacobians, check_jacobians_on, JacobianReport};
pub use loss::Loss;
pub use problem::{
    split_jacobians, DerivedQuantities, Manifold, Model, Noise, ParamId, Problem, ResidualId,
    SubsetManifold,
};
pub use reliability::{
    adjust_with_snooping, reliability, EnginePhases, ObservationReliability, Rejection,
    Reliabilities, Snooped, SnoopingOptions,
};
pub use solver::{solve, IterationInfo, LinearSolver, SolverOptions, Summary, Termination};
