//! The benchmark workloads' definitions and the one engine call each makes.
//!
//! Shared by the `workloads` example (which `bench/peers.py` runs beside the peers) and the
//! criterion benches (`benches/engine.rs`, through `#[path]`). Each engine entry is one line:
//! when a faster entry lands (e.g. `frf::frequency_response_with(.., &FrfOptions { method })`),
//! changing that line switches every benchmark to it.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::Arc;

use aris::config::Model;
use aris::frf::{FrequencyResponse, FrfOptions};
use aris::modes::Modes;
use aris::system::{LinearModel, Reduced};
use aris::time::{Excitation, Start, TimeHistory, TimeOptions};
use aris::zeros::PathZeros;

/// Frequency response of (output, input) pairs at frequencies in Hz: the result shares the
/// caller's frequencies (as numpy's result leaves the caller's array alone) and allocates its
/// output fresh on every call, as numpy does.
pub fn frf(
    lm: &LinearModel,
    pairs: &[(usize, usize)],
    hz: &Arc<[f64]>,
) -> aris::Result<FrequencyResponse> {
    aris::frf::frequency_response_shared(lm, pairs, hz.clone(), &FrfOptions::default())
}

/// As [`frf`] into output vectors the caller keeps between calls (`FrfPlan::eval_into`; the
/// plan is set up inside the call, as in [`frf`]): the "output buffer reused" row.
pub fn frf_into(
    lm: &LinearModel,
    pairs: &[(usize, usize)],
    hz: &[f64],
    out: &mut [Vec<aris::frf::C64>],
) -> aris::Result<()> {
    let opts = FrfOptions {
        points_hint: Some(hz.len()),
        ..FrfOptions::default()
    };
    aris::frf::FrfPlan::new(lm, pairs, &opts)?.eval_into(hz, out)?;
    Ok(())
}

/// Damped modes with shapes.
pub fn modes(lm: &LinearModel) -> aris::Result<Modes> {
    aris::modes::modes(lm)
}

/// Transmission zeros of one path.
pub fn zeros(lm: &LinearModel, output: usize, input: usize) -> aris::Result<PathZeros> {
    aris::zeros::path_zeros(lm, output, input)
}

/// Time history under harmonic excitation of the outputs `outputs` (the peers' C = [I 0]:
/// the displacements, [`displacement_outputs`]).
pub fn time(
    lm: &LinearModel,
    exc: &Excitation,
    opts: &TimeOptions,
    outputs: &[usize],
) -> aris::Result<TimeHistory> {
    aris::time::simulate_outputs(lm, exc, opts, aris::time::TimeMethod::Auto, outputs)
}

/// Set-up: everything before the first frequency (assembly, constraint elimination, the
/// outputs on the reduced coordinates).
pub fn setup(lm: &LinearModel) -> aris::Result<Reduced> {
    lm.reduce()
}

/// The frequency-response set-up alone: `FrfPlan::new` (reduce, path choice, the chosen
/// path's precomputation and set-up check) for `pairs`, with the sweep's size as its hint.
pub fn plan(
    lm: &LinearModel,
    pairs: &[(usize, usize)],
    points: usize,
) -> aris::Result<aris::frf::FrfPlan> {
    let opts = FrfOptions {
        points_hint: Some(points),
        ..FrfOptions::default()
    };
    aris::frf::FrfPlan::new(lm, pairs, &opts)
}

/// The W1 grid of the peers: `linspace(1, 2000, N)` Hz, computed as numpy does
/// (`start + k·step`, the last point set to `stop`).
pub fn grid(n: usize) -> Arc<[f64]> {
    let (a, b) = (1.0, 2000.0);
    let step = (b - a) / (n - 1) as f64;
    let mut v: Vec<f64> = (0..n).map(|k| a + k as f64 * step).collect();
    v[n - 1] = b;
    v.into()
}

/// W2: u(t) = sin(2π·20·t) N from rest, Δt = 1e-4 s, `steps` samples (t = 0 … (steps−1)Δt).
pub fn time_case(steps: usize) -> (Excitation, TimeOptions) {
    let dt = 1e-4;
    (
        Excitation::single(0, 20.0, 1.0),
        TimeOptions {
            dt,
            duration: (steps - 1) as f64 * dt,
            start: Start::FromRest,
        },
    )
}

/// The benchmark models' directory: `$ARIS_BENCH_MODELS`, else `bench/models` of the repo.
pub fn models_dir() -> PathBuf {
    std::env::var_os("ARIS_BENCH_MODELS")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../bench/models"))
}

/// Loads `n<N>.toml` from the models directory (parsing is not part of any timing).
pub fn load(n: usize) -> Result<Model, String> {
    let path = models_dir().join(format!("n{n}.toml"));
    let src = std::fs::read_to_string(&path).map_err(|e| {
        format!(
            "{}: {e} (generate it: python3 bench/gen_models.py)",
            path.display()
        )
    })?;
    Model::from_toml(&src).map_err(|e| format!("{}: {e}", path.display()))
}

/// The displacement outputs `d_*` (the peers' full X), in coordinate order.
pub fn displacement_outputs(lm: &LinearModel) -> Vec<usize> {
    (0..lm.outputs().len())
        .filter(|&o| lm.outputs()[o].name.starts_with("d_"))
        .collect()
}

/// What a workload measures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    /// Frequency response at `size` frequencies; `all` channels (full X) or only the first.
    Frf { all: bool },
    /// Damped modes with vectors.
    Modes,
    /// Zeros of the path `f → d_f_z`.
    Zeros,
    /// Time history of `size` steps.
    Time,
    /// Set-up (reduce).
    Setup,
    /// Frequency-response set-up (`FrfPlan::new`) for all displacement channels, with a
    /// hint of `size` frequencies.
    Plan,
}

/// One workload: a name, a model size, a kind and its size (frequencies or steps).
#[derive(Debug, Clone, Copy)]
pub struct Workload {
    /// Stable name (also the peers' key).
    pub name: &'static str,
    /// Coordinates of the model file `n<N>.toml`.
    pub n: usize,
    /// What is measured.
    pub kind: Kind,
    /// Frequencies or steps.
    pub size: usize,
}

/// The workloads at full size, or at smoke size (agreement only: seconds in total).
pub fn workloads(smoke: bool) -> Vec<Workload> {
    let w = |name, n, kind, full, small| Workload {
        name,
        n,
        kind,
        size: if smoke { small } else { full },
    };
    let mut v = vec![
        w("frf_n3", 3, Kind::Frf { all: false }, 1_000_000, 2_000),
        w("frf_n24", 24, Kind::Frf { all: true }, 100_000, 1_000),
        w("frf_n200", 200, Kind::Frf { all: true }, 1_000, 20),
        w("modes_n24", 24, Kind::Modes, 1, 1),
        w("zeros_n24", 24, Kind::Zeros, 1, 1),
        w("time_n3", 3, Kind::Time, 1_000_000, 2_000),
        w("time_n24", 24, Kind::Time, 1_000_000, 2_000),
        w("setup_n200", 200, Kind::Setup, 1, 1),
    ];
    if !smoke {
        v.push(w("modes_n200", 200, Kind::Modes, 1, 1));
        v.push(w("modes_n1000", 1000, Kind::Modes, 1, 1));
        v.push(w("zeros_n200", 200, Kind::Zeros, 1, 1));
        v.push(w("setup_n1000", 1000, Kind::Setup, 1, 1));
        v.push(w("plan_n200", 200, Kind::Plan, 1_000, 1_000));
    }
    v
}
