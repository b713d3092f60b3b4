//! Time response of a linear model, computed exactly by the matrix exponential.
//!
//! Two discretisations of `ẋ = A x + B u, y = C x + D u` (see [`crate::statespace`]):
//!
//! * **Harmonic excitation, exact.** A sum of sinusoids `u(t) = Σ A_k sin(ω_k t + φ_k)` is
//!   itself the output of a linear oscillator `ẇ_k = ω_k [c_k, −s_k]`, `w_k = [s_k, c_k]`.
//!   Appending it to the state gives an autonomous system `ż = F z` whose exact step is
//!   `z_{n+1} = e^{F Δt} z_n`: no interpolation error at any Δt, only rounding (tested against
//!   the closed-form undamped SDOF from rest). This is what [`simulate`] uses.
//! * **Sampled input, first-order hold.** For an arbitrary sampled input, `u` linear between
//!   samples: `x_{n+1} = Φ x_n + Γ₁ u_n + Γ₂ (u_{n+1} − u_n)`, from one exponential
//!   `exp([[AΔt, BΔt, 0], [0, 0, I], [0, 0, 0]]) = [[Φ, Γ₁, Γ₂], [0, I, I], [0, 0, I]]`. Exact for
//!   piecewise-linear inputs; for a sinusoid its error is second order in Δt (the linear
//!   interpolant's amplitude is `1 − (ωΔt)²/12 + …`), shown in the tests by halving Δt.
//!
//! The steady state of a harmonic excitation is `y(t) = Σ Im{H(ω_k) A_k e^{iφ_k} e^{iω_k t}}`
//! with H from the direct frequency response ([`crate::frf`]). A run may start from rest (the
//! transient and build-up are visible) or directly on the steady state. A run from rest reports
//! how far its transient has decayed: the slowest mode decays as `e^{−σt}`, σ = min(−Re λ).

mod dense;
pub mod modal;
pub(crate) mod pages;
mod product;

use nalgebra::DMatrix;

use crate::error::{Error, Result};
use crate::frf::{frequency_response, C64};
use crate::statespace::StateSpace;
use crate::system::LinearModel;

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

/// The largest excitation amplitude accepted (N or N·m): 1e12, beyond any helicopter's loads,
/// keeps every response of a model within the documented parameter ranges finite.
pub const MAX_AMPLITUDE: f64 = 1e12;

/// One sinusoidal component `A sin(2π f t + φ)` of an excitation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Harmonic {
    /// f, Hz.
    pub frequency_hz: f64,
    /// A, in the input's unit (N for a force).
    pub amplitude: f64,
    /// φ, degrees.
    pub phase_deg: f64,
}

/// A sum of sinusoids applied at one input.
#[derive(Debug, Clone, PartialEq)]
pub struct Excitation {
    /// Index of the model input it drives.
    pub input: usize,
    /// The components.
    pub harmonics: Vec<Harmonic>,
}

impl Excitation {
    /// One sinusoid `amplitude · sin(2π f t)`.
    pub fn single(input: usize, frequency_hz: f64, amplitude: f64) -> Self {
        Self {
            input,
            harmonics: vec![Harmonic {
                frequency_hz,
                amplitude,
                phase_deg: 0.0,
            }],
        }
    }

    /// Rotor harmonics: blade count n, rotor speed in rpm, one amplitude (and phase) per
    /// harmonic k·n·Ω, k = 1, 2, …: `f_k = k n rpm / 60`.
    pub fn rotor(
        input: usize,
        blades: u32,
        rpm: f64,
        amplitudes: &[f64],
        phases_deg: &[f64],
    ) -> Result<Self> {
        if blades == 0 {
            return Err(Error::InvalidArgument {
                what: "blade count 0".into(),
                expected: "at least one blade".into(),
            });
        }
        if !(rpm.is_finite() && rpm > 0.0) {
            return Err(Error::InvalidArgument {
                what: format!("rotor speed {rpm} rpm"),
                expected: "a finite rotor speed above 0 rpm".into(),
            });
        }
        if amplitudes.is_empty() {
            return Err(Error::InvalidArgument {
                what: "rotor harmonics".into(),
                expected: "at least one harmonic amplitude".into(),
            });
        }
        let f1 = blades as f64 * rpm / 60.0;
        Ok(Self {
            input,
            harmonics: amplitudes
                .iter()
                .enumerate()
                .map(|(k, &a)| Harmonic {
                    frequency_hz: (k + 1) as f64 * f1,
                    amplitude: a,
                    phase_deg: phases_deg.get(k).copied().unwrap_or(0.0),
                })
                .collect(),
        })
    }

    fn check(&self) -> Result<()> {
        for h in &self.harmonics {
            if !(h.frequency_hz.is_finite() && h.frequency_hz > 0.0) {
                return Err(Error::InvalidArgument {
                    what: format!("excitation frequency {} Hz", h.frequency_hz),
                    expected: "a finite frequency above 0 Hz".into(),
                });
            }
            if !(h.amplitude.is_finite() && h.phase_deg.is_finite()) {
                return Err(Error::InvalidArgument {
                    what: format!(
                        "excitation amplitude {} / phase {}°",
                        h.amplitude, h.phase_deg
                    ),
                    expected: "finite numbers".into(),
                });
            }
            if h.amplitude.abs() > MAX_AMPLITUDE {
                return Err(Error::InvalidArgument {
                    what: format!("excitation amplitude {:e}", h.amplitude),
                    expected: format!("at most {MAX_AMPLITUDE:e} in magnitude"),
                });
            }
        }
        Ok(())
    }
}

/// Where a simulation starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Start {
    /// x(0) = 0: transient and build-up visible.
    FromRest,
    /// x(0) on the steady-state orbit: no transient.
    SteadyState,
}

/// How to simulate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeOptions {
    /// Time step, s.
    pub dt: f64,
    /// Duration, s (the last sample is at or just before it).
    pub duration: f64,
    /// Initial state.
    pub start: Start,
}

/// How far a run from rest has settled.
#[derive(Debug, Clone, PartialEq)]
pub struct Settling {
    /// 1/σ of the slowest decaying mode, s; `None` if a mode does not decay (undamped or a
    /// rigid-body mode), in which case the response never settles.
    pub slowest_time_constant_s: Option<f64>,
    /// `e^{−duration/τ}`: the fraction of the initial transient still present at the end.
    pub transient_remaining: f64,
    /// Whether the transient has decayed below 0.1 % of its initial size.
    pub settled: bool,
}

/// The result of a simulation: samples of every model output (per the model's order).
#[derive(Debug, Clone, PartialEq)]
pub struct TimeHistory {
    /// Sample times, s.
    pub t: Vec<f64>,
    /// The excitation u(t).
    pub input: Vec<f64>,
    /// One series per model output (finite); empty for an improper output (one that needs
    /// a derivative of the input, see [`Error::ImproperOutput`]) and for one not requested
    /// ([`simulate_outputs`]): read them with [`TimeHistory::output`], which says which.
    pub outputs: Vec<Vec<f64>>,
    /// Per output, the error to give for it instead of samples (improper outputs, outputs
    /// not requested).
    pub unavailable: Vec<Option<Error>>,
    /// The transient's state at the end (for a run from rest; settled for a steady start).
    pub settling: Settling,
    /// Which path computed the samples, and why.
    pub stepping: Stepping,
}

impl TimeHistory {
    /// The samples of output `o`, or the reason it has none (an improper output: the
    /// acceleration of a massless point a force acts on directly needs u̇; or an output the
    /// run was not asked for).
    pub fn output(&self, o: usize) -> Result<&[f64]> {
        match &self.unavailable[o] {
            Some(e) => Err(e.clone()),
            None => Ok(&self.outputs[o]),
        }
    }
}

/// Complex steady-state amplitude of every output for every harmonic: `Y[o][k] = H_o(ω_k)
/// A_k e^{iφ_k}`, so `y_o(t) = Σ_k Im{Y[o][k] e^{iω_k t}}`.
pub fn steady_state(model: &LinearModel, exc: &Excitation) -> Result<Vec<Vec<C64>>> {
    exc.check()?;
    let pairs: Vec<(usize, usize)> = (0..model.outputs().len()).map(|o| (o, exc.input)).collect();
    let freqs: Vec<f64> = exc.harmonics.iter().map(|h| h.frequency_hz).collect();
    let frf = frequency_response(model, &pairs, &freqs)?;
    Ok(frf
        .channels
        .iter()
        .map(|ch| {
            ch.values
                .iter()
                .zip(&exc.harmonics)
                .map(|(hv, h)| hv * C64::from_polar(h.amplitude, h.phase_deg.to_radians()))
                .collect()
        })
        .collect())
}

/// Evaluates a steady state `Σ Im{Y_k e^{iω_k t}}` at time t.
pub fn evaluate_steady(y: &[C64], exc: &Excitation, t: f64) -> f64 {
    y.iter()
        .zip(&exc.harmonics)
        .map(|(yk, h)| (yk * C64::from_polar(1.0, TWO_PI * h.frequency_hz * t)).im)
        .sum()
}

/// Slowest decay of the free response: `(σ_min, any non-decaying mode)`.
fn slowest_decay(ss: &StateSpace) -> Option<f64> {
    let eig = crate::zeros::eigenvalues(&ss.a);
    let wmax = eig.iter().map(|z| z.norm()).fold(0.0_f64, f64::max);
    let mut sigma = f64::INFINITY;
    for z in eig {
        let s = -z.re;
        if s <= 1e-9 * wmax.max(1.0) {
            return None;
        }
        sigma = sigma.min(s);
    }
    Some(sigma)
}

/// Time constant 1/σ (s) of the model's slowest decaying mode; `None` if some mode does not
/// decay (undamped, or a rigid-body mode).
pub fn slowest_time_constant(model: &LinearModel) -> Result<Option<f64>> {
    let ss = StateSpace::new(model)?;
    Ok(slowest_decay(&ss).map(|s| 1.0 / s))
}

fn check_options(opts: &TimeOptions) -> Result<usize> {
    if !(opts.dt.is_finite() && opts.dt > 0.0) {
        return Err(Error::InvalidArgument {
            what: format!("time step {} s", opts.dt),
            expected: "a finite time step above 0 s".into(),
        });
    }
    if !(opts.duration.is_finite() && opts.duration >= opts.dt) {
        return Err(Error::InvalidArgument {
            what: format!("duration {} s", opts.duration),
            expected: format!(
                "a finite duration of at least one time step ({} s)",
                opts.dt
            ),
        });
    }
    let steps = (opts.duration / opts.dt + 1e-9).floor() as usize;
    if steps > 50_000_000 {
        return Err(Error::InvalidArgument {
            what: format!("{steps} time steps"),
            expected: "at most 5e7 steps: lengthen the time step or shorten the duration".into(),
        });
    }
    Ok(steps)
}

/// How the exact response is computed (both are exact discretisations, equal to rounding).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TimeMethod {
    /// Modal when it can be trusted (see [`modal`]) and the run is long enough to repay the
    /// eigendecomposition (`samples·n_a² ≥ 30·n_x³`), dense otherwise.
    #[default]
    Auto,
    /// Dense stepping with the exact step matrix: `z_{k+1} = e^{FΔt} z_k`.
    Dense,
    /// Modal form: closed-form sums of exponentials (harmonic) or a diagonal complex update
    /// per mode pair (sampled input); an error if the modal basis cannot be trusted.
    Modal,
}

/// How a time history was computed.
#[derive(Debug, Clone, PartialEq)]
pub struct Stepping {
    /// [`TimeMethod::Dense`] or [`TimeMethod::Modal`]: the path that produced the samples.
    pub method: TimeMethod,
    /// κ₁ of the eigenvector matrix, when the modal basis was formed.
    pub eigenvector_condition: Option<f64>,
    /// Why the dense path was used under [`TimeMethod::Auto`] (a short run, or the modal basis
    /// failed a check: defective, ill-conditioned, an excitation at a root).
    pub note: Option<String>,
}

fn modal_worth_it(samples: usize, na: usize, nx: usize) -> bool {
    nx > 0 && (samples as f64) * (na * na) as f64 >= 30.0 * (nx as f64).powi(3)
}

/// Simulates a model under harmonic excitation, exactly (exosystem + matrix exponential, or
/// its modal form), with [`TimeMethod::Auto`].
pub fn simulate(model: &LinearModel, exc: &Excitation, opts: &TimeOptions) -> Result<TimeHistory> {
    simulate_with(model, exc, opts, TimeMethod::Auto)
}

/// As [`simulate`], with the method chosen; [`TimeHistory::stepping`] says which was used.
///
/// Both paths solve `ż = F z`, `F = [[A, b c_u], [0, S]]` (the excitation's oscillator `S`
/// appended to the state) exactly: dense by stepping `z_{k+1} = e^{FΔt} z_k`, modal by
/// evaluating the same solution as a sum of exponentials at every sample ([`modal`]). The
/// step-size guard ([`bounded_exp`] on `FΔt`) applies to both.
pub fn simulate_with(
    model: &LinearModel,
    exc: &Excitation,
    opts: &TimeOptions,
    method: TimeMethod,
) -> Result<TimeHistory> {
    let all: Vec<usize> = (0..model.outputs().len()).collect();
    simulate_outputs(model, exc, opts, method, &all)
}

/// As [`simulate_with`], computing only the model outputs `outputs` (indices into
/// `model.outputs()`, in any order; repeats are computed once).
///
/// Each sample costs one term per state and output, and its memory is written once: a run
/// asked for the two outputs it displays out of 25 does about a twelfth of the work. A
/// requested output's samples are those [`simulate_with`] gives it: bit for bit on the modal
/// path (each output row is evaluated on its own), to rounding on the dense one (one matrix
/// product per block of samples serves all rows). The others are empty, and
/// [`TimeHistory::output`] returns [`Error::NotRequested`] for them. An index past the model's
/// outputs is an [`Error::InvalidArgument`].
pub fn simulate_outputs(
    model: &LinearModel,
    exc: &Excitation,
    opts: &TimeOptions,
    method: TimeMethod,
    outputs: &[usize],
) -> Result<TimeHistory> {
    let n_out = model.outputs().len();
    let mut wanted = vec![false; n_out];
    for &o in outputs {
        if o >= n_out {
            return Err(Error::InvalidArgument {
                what: format!("output index {o} of a time history"),
                expected: format!("an index below {n_out}, the model's number of outputs"),
            });
        }
        wanted[o] = true;
    }
    exc.check()?;
    let steps = check_options(opts)?;
    let samples = steps + 1;
    let ss = StateSpace::new(model)?;
    let n = ss.n_states();
    let nh = exc.harmonics.len();
    let na = n + 2 * nh;
    // F = [[A, B c_u], [0, S]], c_u = [A_1, 0, A_2, 0, ...].
    let mut f = DMatrix::zeros(na, na);
    f.view_mut((0, 0), (n, n)).copy_from(&ss.a);
    let bi = ss.b.column(exc.input).into_owned();
    for (k, h) in exc.harmonics.iter().enumerate() {
        let w = TWO_PI * h.frequency_hz;
        let (s, c) = (n + 2 * k, n + 2 * k + 1);
        for i in 0..n {
            f[(i, s)] = bi[i] * h.amplitude;
        }
        f[(s, c)] = w;
        f[(c, s)] = -w;
    }
    let phi = bounded_exp(&(&f * opts.dt), "the harmonic time step")?;
    let ny = ss.c.nrows();
    let proper: Vec<usize> = (0..ny).filter(|&o| ss.proper[o] && wanted[o]).collect();
    let c_p = DMatrix::from_fn(proper.len(), n, |r, j| ss.c[(proper[r], j)]);
    let d_p: Vec<f64> = proper.iter().map(|&o| ss.d[(o, exc.input)]).collect();
    let duration = steps as f64 * opts.dt;

    let mut note = None;
    let mut kappa = None;
    let mut series = None;
    let mut times = None;
    if method == TimeMethod::Modal || (method == TimeMethod::Auto && modal_worth_it(samples, na, n))
    {
        let from_rest = opts.start == Start::FromRest;
        // The set-up (steady state, eigenbasis, exponentials, tables) runs on this thread while
        // another allocates the rows (the outputs, the input, the times) and faults their pages
        // in until the set-up is done: the faults of fresh output memory are about half of a
        // long run's work, and the set-up alone would leave the second core idle.
        let stop = std::sync::atomic::AtomicBool::new(false);
        let rows = modal::Rows::fresh(proper.len() + 2, samples);
        let (attempt, rows_ahead) = rayon::join(
            || {
                let attempt = steady_states(&ss, &bi, exc)
                    .map_err(|f| match f {
                        // From rest an exactly singular (iωI − A) is the secular case, which
                        // the dense exosystem steps exactly.
                        Fallback::Error(e) if from_rest => Fallback::Reason(e.to_string()),
                        f => f,
                    })
                    .and_then(|harm| {
                        let phi_a = phi.view((0, 0), (n, n)).into_owned();
                        modal::basis(&ss.a, &phi_a, opts.dt)
                            .map_err(Fallback::Reason)
                            .and_then(|basis| {
                                kappa = Some(basis.kappa);
                                modal::harmonic(
                                    &basis,
                                    &c_p,
                                    &d_p,
                                    &harm,
                                    opts.start == Start::FromRest,
                                    duration.max(opts.dt),
                                )
                                .map_err(Fallback::Reason)
                            })
                    })
                    .map(|e| modal::prepare(e, opts.dt, samples));
                stop.store(true, std::sync::atomic::Ordering::Release);
                attempt
            },
            || rows.fault_in_until(&stop),
        );
        match attempt {
            Ok(prep) => {
                let (mut rows, bad, t) = modal::evaluate_prepared(&prep, rows_ahead);
                times = t;
                if from_rest {
                    // At t = 0 the state is exactly 0 (the sums cancel there only to
                    // rounding): y(0) = d u(0), u(0) = Σ A_k sin φ_k, as the dense path has it.
                    let u0: f64 = exc
                        .harmonics
                        .iter()
                        .map(|h| h.amplitude * h.phase_deg.to_radians().sin())
                        .sum();
                    let np = proper.len();
                    for (r, row) in rows.iter_mut().enumerate() {
                        row[0] = if r < np { d_p[r] * u0 } else { u0 };
                    }
                }
                series = Some((rows, bad));
            }
            Err(Fallback::Error(e)) => return Err(e),
            Err(Fallback::Reason(reason)) if method == TimeMethod::Modal => {
                return Err(Error::Untrusted {
                    what: "the modal time response".into(),
                    condition: reason,
                })
            }
            Err(Fallback::Reason(reason)) => note = Some(reason),
        }
    } else if method == TimeMethod::Auto {
        note = Some(format!(
            "{samples} samples do not repay an eigendecomposition of {n} states"
        ));
    }
    let used = if series.is_some() {
        TimeMethod::Modal
    } else {
        TimeMethod::Dense
    };
    let (mut series, mut bad) = match series {
        Some(s) => s,
        None => {
            let mut z = vec![0.0; na];
            for (k, h) in exc.harmonics.iter().enumerate() {
                let p = h.phase_deg.to_radians();
                z[n + 2 * k] = p.sin();
                z[n + 2 * k + 1] = p.cos();
            }
            if opts.start == Start::SteadyState {
                // x(0) = Σ Im{(iω_k I − A)⁻¹ B A_k e^{iφ_k}}.
                let harm = steady_states(&ss, &bi, exc).map_err(|f| match f {
                    Fallback::Error(e) => e,
                    Fallback::Reason(_) => unreachable!("steady_states returns errors only"),
                })?;
                for (_, _, x) in &harm {
                    for i in 0..n {
                        z[i] += x[i].im;
                    }
                }
            }
            // Rows: the proper outputs `C x + d u`, then the input `u = Σ A_k s_k`.
            let mut g = DMatrix::zeros(proper.len() + 1, na);
            g.view_mut((0, 0), (proper.len(), n)).copy_from(&c_p);
            for (k, h) in exc.harmonics.iter().enumerate() {
                for r in 0..proper.len() {
                    g[(r, n + 2 * k)] = d_p[r] * h.amplitude;
                }
                g[(proper.len(), n + 2 * k)] = h.amplitude;
            }
            dense::run(
                &dense::column_major(&phi),
                &[],
                &[],
                &[],
                &z,
                samples,
                &g,
                false,
            )
        }
    };
    let input = series.pop().unwrap_or_default();
    let input_bad = bad.pop().flatten();
    let mut outputs = vec![Vec::new(); ny];
    for ((r, s), b) in proper.iter().zip(series).zip(bad) {
        let what = format!("the time history of `{}`", model.outputs()[*r].name);
        check_finite(&s, b, &what, opts.dt)?;
        outputs[*r] = s;
    }
    check_finite(&input, input_bad, "the excitation's samples", opts.dt)?;
    let t = times.unwrap_or_else(|| sample_times(samples, opts.dt));
    let unavailable = (0..ny)
        .map(|o| {
            if !wanted[o] {
                Some(Error::NotRequested {
                    output: model.outputs()[o].name.clone(),
                })
            } else {
                (!ss.proper[o]).then(|| Error::ImproperOutput {
                    output: model.outputs()[o].name.clone(),
                    input: model.inputs()[exc.input].name.clone(),
                })
            }
        })
        .collect();
    let settling = match opts.start {
        Start::SteadyState => Settling {
            slowest_time_constant_s: slowest_decay(&ss).map(|s| 1.0 / s),
            transient_remaining: 0.0,
            settled: true,
        },
        Start::FromRest => {
            let tau = slowest_decay(&ss).map(|s| 1.0 / s);
            let rem = tau.map_or(1.0, |tau| (-duration / tau).exp());
            Settling {
                slowest_time_constant_s: tau,
                transient_remaining: rem,
                settled: rem < 1e-3,
            }
        }
    };
    Ok(TimeHistory {
        t,
        input,
        outputs,
        unavailable,
        settling,
        stepping: Stepping {
            method: used,
            eigenvector_condition: kappa,
            note: if used == TimeMethod::Dense {
                note
            } else {
                None
            },
        },
    })
}

/// `t_k = k·Δt`, k = 0 … samples − 1, written in parallel chunks (the fresh pages faulted in
/// by both threads): each value is the same product whatever the thread count.
fn sample_times(samples: usize, dt: f64) -> Vec<f64> {
    use rayon::prelude::*;
    const CHUNK: usize = 1 << 16;
    let mut t = vec![0.0; samples];
    t.par_chunks_mut(CHUNK).enumerate().for_each(|(c, part)| {
        for (i, v) in part.iter_mut().enumerate() {
            *v = (c * CHUNK + i) as f64 * dt;
        }
    });
    t
}

/// Why the modal path was not taken: a reason to step densely instead, or an error that
/// stops the run whatever the method.
enum Fallback {
    Reason(String),
    Error(Error),
}

/// Per harmonic `(ω rad/s, a = A e^{iφ}, X)` with `(iω I − A) X = b a`: the steady-state
/// amplitude of the state, by a direct LU solve.
fn steady_states(
    ss: &StateSpace,
    bi: &nalgebra::DVector<f64>,
    exc: &Excitation,
) -> std::result::Result<Vec<(f64, C64, Vec<C64>)>, Fallback> {
    let n = ss.n_states();
    exc.harmonics
        .iter()
        .map(|h| {
            let w = TWO_PI * h.frequency_hz;
            let a = C64::from_polar(h.amplitude, h.phase_deg.to_radians());
            let m = DMatrix::from_fn(n, n, |i, j| {
                C64::new(-ss.a[(i, j)], if i == j { w } else { 0.0 })
            });
            let rhs = bi.map(|b| b * a);
            let x = m
                .lu()
                .solve(&rhs)
                .ok_or(Fallback::Error(Error::SingularSystem {
                    frequency_hz: h.frequency_hz,
                }))?;
            Ok((w, a, x.iter().copied().collect()))
        })
        .collect()
}

/// `first`: the first non-finite sample of `series`, found by the stepping while in cache.
fn check_finite(series: &[f64], first: Option<usize>, what: &str, dt: f64) -> Result<()> {
    match first {
        None => Ok(()),
        Some(k) => Err(Error::Untrusted {
            what: what.to_string(),
            condition: format!(
                "sample {k} (t = {:.6e} s) overflowed to {}",
                k as f64 * dt,
                series[k]
            ),
        }),
    }
}

/// Largest `‖F‖₁` (of the step matrix `F = A·Δt`) whose exponential is formed. Scaling and
/// squaring takes log₂‖F‖ squarings, and its rounding grows with them: measured 4e-6 relative
/// at ‖F‖ = 2e11 (a first-order pole of 1e14 rad/s), ~1e-9 at 1e9. Beyond the bound the step
/// cannot be trusted (and nalgebra's `exp` never returns past ~1e38).
pub const MAX_STEP_NORM: f64 = 1e9;

/// `e^F`, guarded: `F` must be finite with `‖F‖₁ ≤` [`MAX_STEP_NORM`], and the result finite.
/// Otherwise [`Error::Untrusted`] names the condition (a far too long step for the model's
/// fastest mode, or an overflow).
pub fn bounded_exp(f: &DMatrix<f64>, what: &str) -> Result<DMatrix<f64>> {
    let norm1 = (0..f.ncols())
        .map(|j| f.column(j).iter().map(|x| x.abs()).sum::<f64>())
        .fold(0.0_f64, f64::max);
    if !norm1.is_finite() || norm1 > MAX_STEP_NORM {
        return Err(Error::Untrusted {
            what: what.to_string(),
            condition: format!(
                "the step matrix A·Δt has norm {norm1:.3e} (limit {MAX_STEP_NORM:.0e}, beyond which \
                 its exponential loses accuracy): the time step is far longer than the model's \
                 fastest mode (a very stiff or nearly massless part); shorten --dt, or soften or \
                 remove that part"
            ),
        });
    }
    let e = f.exp();
    if e.iter().any(|x| !x.is_finite()) {
        return Err(Error::Untrusted {
            what: what.to_string(),
            condition: "the matrix exponential overflowed".into(),
        });
    }
    Ok(e)
}

/// First-order-hold step matrices `(Φ, Γ₁, Γ₂)` for a time step `dt`.
///
/// Errors as [`bounded_exp`] does.
pub fn foh_matrices(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    dt: f64,
) -> Result<(DMatrix<f64>, DMatrix<f64>, DMatrix<f64>)> {
    let (n, m) = (a.nrows(), b.ncols());
    let mut f = DMatrix::zeros(n + 2 * m, n + 2 * m);
    f.view_mut((0, 0), (n, n)).copy_from(&(a * dt));
    f.view_mut((0, n), (n, m)).copy_from(&(b * dt));
    for j in 0..m {
        f[(n + j, n + m + j)] = 1.0;
    }
    let e = bounded_exp(&f, "the first-order-hold step")?;
    Ok((
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, m)).into_owned(),
        e.view((0, n + m), (n, m)).into_owned(),
    ))
}

/// Every output of a sampled-input run, and how it was computed.
#[derive(Debug, Clone, PartialEq)]
pub struct SampledHistory {
    /// One series per model output, one value per input sample.
    pub outputs: Vec<Vec<f64>>,
    /// The path used.
    pub stepping: Stepping,
}

/// Simulates a sampled input (samples `u[k]` at `t = k dt`, linear between samples) from rest
/// with the first-order hold; returns every output at every sample ([`TimeMethod::Auto`]).
pub fn simulate_sampled(
    model: &LinearModel,
    input: usize,
    u: &[f64],
    dt: f64,
) -> Result<Vec<Vec<f64>>> {
    Ok(simulate_sampled_with(model, input, u, dt, TimeMethod::Auto)?.outputs)
}

/// As [`simulate_sampled`], with the method chosen: dense `x_{k+1} = Φ x_k + γ₀ u_k +
/// γ₁ u_{k+1}` (`γ₀ = Γ₁ − Γ₂`, `γ₁ = Γ₂` from [`foh_matrices`]; what `Auto` uses) or its
/// diagonal modal form (simple roots only; an error otherwise).
pub fn simulate_sampled_with(
    model: &LinearModel,
    input: usize,
    u: &[f64],
    dt: f64,
    method: TimeMethod,
) -> Result<SampledHistory> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(Error::InvalidArgument {
            what: format!("time step {dt} s"),
            expected: "a finite time step above 0 s".into(),
        });
    }
    if let Some(k) = u.iter().position(|v| !v.is_finite()) {
        return Err(Error::InvalidArgument {
            what: format!("input sample {k} = {}", u[k]),
            expected: "finite input samples".into(),
        });
    }
    let ss = StateSpace::new(model)?;
    let b = ss.b.column(input).into_owned();
    let bm = DMatrix::from_column_slice(b.len(), 1, b.as_slice());
    let (phi, g1, g2) = foh_matrices(&ss.a, &bm, dt)?;
    let n = ss.n_states();
    let gamma0: Vec<f64> = (0..n).map(|i| g1[(i, 0)] - g2[(i, 0)]).collect();
    let gamma1: Vec<f64> = (0..n).map(|i| g2[(i, 0)]).collect();
    let d: Vec<f64> = (0..ss.c.nrows()).map(|o| ss.d[(o, input)]).collect();
    let mut note = None;
    let mut kappa = None;
    let mut outputs = None;
    // Auto steps a sampled input densely: the modal recursion, equal to it to 1e-9 in the
    // tests, measured slower at 3 coordinates (0.73 s against 0.28 s for 1e6 samples, under
    // load; not yet explained), and the 24-coordinate benchmark model has repeated roots.
    if method == TimeMethod::Modal {
        let basis = modal::basis(&ss.a, &phi, dt).and_then(|b| {
            if b.clusters.is_empty() {
                Ok(b)
            } else {
                Err("repeated roots (the modal first-order hold takes simple roots only)".into())
            }
        });
        match basis {
            Ok(basis) => {
                kappa = Some(basis.kappa);
                outputs = Some(modal::run_foh(&basis, dt, &gamma0, &gamma1, &ss.c, &d, u));
            }
            Err(reason) if method == TimeMethod::Modal => {
                return Err(Error::Untrusted {
                    what: "the modal time response".into(),
                    condition: reason,
                })
            }
            Err(reason) => note = Some(reason),
        }
    } else if method == TimeMethod::Auto {
        note = Some("a sampled input is stepped densely under Auto".into());
    }
    let used = if outputs.is_some() {
        TimeMethod::Modal
    } else {
        TimeMethod::Dense
    };
    let (outputs, bad) = match outputs {
        Some(o) => o,
        None => {
            let mut g = DMatrix::zeros(ss.c.nrows(), n + 1);
            g.view_mut((0, 0), (ss.c.nrows(), n)).copy_from(&ss.c);
            for (o, &dv) in d.iter().enumerate() {
                g[(o, n)] = dv;
            }
            dense::run(
                &dense::column_major(&phi),
                &gamma0,
                &gamma1,
                u,
                &vec![0.0; n],
                u.len(),
                &g,
                true,
            )
        }
    };
    for (o, (s, b)) in outputs.iter().zip(bad).enumerate() {
        let what = format!("the time history of `{}`", model.outputs()[o].name);
        check_finite(s, b, &what, dt)?;
    }
    Ok(SampledHistory {
        outputs,
        stepping: Stepping {
            method: used,
            eigenvector_condition: kappa,
            note: if used == TimeMethod::Dense {
                note
            } else {
                None
            },
        },
    })
}
