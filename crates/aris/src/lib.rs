//! # aris — antiresonance isolation systems
//!
//! A library for designing and analysing passive antiresonance vibration isolators of the
//! kind described by D. Braun, *Development of antiresonance force isolators for helicopter
//! vibration reduction* (MBB, 6th European Rotorcraft Forum, 1980).
//!
//! ## How the pieces fit
//!
//! Data flows through layers, each knowing only the one before it:
//!
//! 1. [`config`]: the model file (raw TOML structs) → a validated [`config::Model`].
//! 2. [`isolator`], [`rig`]: the paper's isolators and test rig, each assembled from
//!    [`system::Element`]s — an inertia, spring, damper or rigid link acting on a linear
//!    combination of named coordinates.
//! 3. [`system`]: assembly into M, C, K; exact elimination of rigid links (z = N q).
//! 4. Analyses: [`frf`] (`(K − ω²M + iωC) Q = B` by a direct, a small-system or a modal
//!    path, one entry, the path reported), [`statespace`]
//!    (first-order form with massless coordinates condensed), [`modes`] (damped modes),
//!    [`zeros`] (transmission zeros = antiresonances), [`tuning`].
//!
//! The library does no I/O; the `aris` binary reads files and presents results.
//!
//! ## Conventions
//!
//! SI units and plain `f64` everywhere (kg, m, N, N/m, N·s/m, rad, Pa, Hz only where a name
//! says `_hz`). Harmonic quantities use `z(t) = Re{Z e^{iωt}}`; phases are `arg H` in degrees.
//!
//! ## Example
//!
//! ```
//! use aris::config::Model;
//! let model = Model::from_toml(r#"
//!     [rig]
//!     m_r = 135.0
//!     m_f = 300.0
//!     [isolator]
//!     type = "hydraulic"
//!     m_d = 1.27
//!     a_p = 7.3e-3
//!     a_s = 1.0e-3
//!     k_d = 1.0e6
//!     k_z = 1.3e4
//!     k_v = "inf"
//! "#).unwrap();
//! let t = &aris::tuning::tune(&model, None).unwrap()[0];
//! let (model_hz, eq6_hz) = (t.model_hz().unwrap(), t.closed_form.simplified_hz);
//! assert!((model_hz / eq6_hz - 1.0).abs() < 1e-9);
//! ```
#![deny(missing_docs)]
// Index loops mirror the matrix formulas they implement; iterator chains would hide them.
#![allow(clippy::needless_range_loop)]

pub mod config;
pub mod design;
pub mod design_file;
pub mod error;
pub mod fit;
pub mod frf;
pub mod fuselage_modes;
pub mod isolation;
pub mod isolator;
pub mod json;
pub mod matrices;
pub mod metrics;
pub mod modes;
pub mod montecarlo;
pub mod nodal;
pub mod params;
pub mod problems;
mod psd;
pub mod report;
pub mod rig;
pub mod robustness;
pub mod sensitivity;
pub mod stage;
pub mod statespace;
pub mod study;
pub mod study_file;
pub mod system;
pub mod tangent;
#[cfg(test)]
mod testing;
pub mod time;
pub mod time_run;
pub mod tuning;
pub mod uff;
pub mod zeros;

pub use error::{Error, Result};
/// The linear-algebra crate whose types appear in this API (matrices, vectors, complex numbers).
pub use nalgebra;
