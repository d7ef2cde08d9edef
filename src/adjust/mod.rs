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

/// Errors of the engine.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AdjustError {
    /// An inconsistent problem description.
    #[error("problem: {0}")]
    Problem(String),
    /// The observations do not determine these parameter blocks.
    #[error("rank defect: {detail}; blocks involved: {}", list_blocks(blocks))]
    RankDefect { blocks: Vec<String>, detail: String },
    /// Non-finite values or a failed factorisation.
    #[error("numerical failure: {0}")]
    Numerical(String),
    /// An observation block evaluated to a non-finite residual or Jacobian (its group and
    /// tag let the caller name the observation).
    #[error(
        "numerical failure: observation block (group '{group}', tag {tag}) has a non-finite {what}"
    )]
    NonFinite {
        group: String,
        tag: u64,
        what: &'static str,
    },
}

/// The first ten block names (largest share first), and how many more.
fn list_blocks(blocks: &[String]) -> String {
    if blocks.len() <= 10 {
        blocks.join(", ")
    } else {
        format!("{} and {} more", blocks[..10].join(", "), blocks.len() - 10)
    }
}

/// Lets go of a large value (hundreds of MB: the Jacobians, the selected inverse) on a
/// thread of its own, so that giving its pages back to the system (unmapping them takes
/// ≈ 0.1 s at 10,000 images) overlaps the work that follows. Should no thread be
/// available, the closure, and the value with it, is dropped where it failed to start.
pub(crate) fn drop_in_background<T: Send + 'static>(value: T) {
    let started = std::thread::Builder::new()
        .name("syncal-free".into())
        .spawn(move || drop(value));
    drop(started);
}
