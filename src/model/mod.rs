//! Observation models: pure functions with analytic Jacobians, in the conventions of
//! `docs/CONVENTIONS.md`. Each implements [`crate::adjust::Model`]; each module's docs state
//! the exact form coded.

pub mod aerial;
pub mod attitude;
pub mod collinearity;
pub mod rotation_derivatives;
