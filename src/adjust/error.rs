//! The engine's errors.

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
