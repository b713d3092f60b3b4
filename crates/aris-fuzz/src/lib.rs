//! Fuzzing support for aris: one oracle shared by the stable harness
//! (`tests/stable_fuzz.rs`, run by `cargo test --workspace`) and the cargo-fuzz targets in
//! `fuzz/` at the repository root.
//!
//! * [`oracle`]: what must hold for every accepted model file (finite outputs, ζ ≥ 0 for a
//!   passive model, eigen residuals, the structural rigid-body count, state-space FRF =
//!   direct FRF, closed-form tuning = model zeros, time step = steady state).
//! * [`mutate`]: a seeded, structure-aware mutator of model-file text.
//! * [`seeds`]: the example files, embedded.
//! * [`harness`]: a case run with a wall-clock bound; shrinking a failing input.
#![deny(missing_docs)]

pub mod harness;
pub mod mutate;
pub mod oracle;
pub mod seeds;

pub use oracle::{check_model_text, OracleFailure};
