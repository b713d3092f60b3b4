//! Complex frequency response: one entry, three paths.
//!
//! For `z(t) = Re{Z e^{iωt}}` (the e^{iωt} convention), the reduced equations
//! `M q̈ + C q̇ + K q = B u` give
//!
//! ```text
//! (K − ω² M + iω C) Q(ω) = B,        H_y(ω) = (d + iω v − ω² a)·Q(ω)
//! ```
//!
//! for each output `y = d·z + v·ż + a·z̈` and each input (one column of B). Amplitudes are
//! `|H|`, phases `arg H` in degrees, unwrapped along a sweep by [`unwrap_phase_deg`] (computed
//! only when asked for: [`Channel::magnitude`], [`Channel::phase_deg`]).
//!
//! [`frequency_response_with`] takes a [`Method`] and returns which [`Path`] produced the
//! result and why ([`MethodUsed`]); [`FrfPlan`] is the same set up once for many evaluations:
//!
//! * **direct** (`direct.rs`): equilibrated LU with partial pivoting per frequency; [`solve_at`]
//!   is the reference every other path (and the state-space form) is tested against;
//! * **small-direct** (`small.rs`): at most 8 reduced coordinates, a guarded, unpivoted complex
//!   symmetric LDLᵀ, 8 frequencies at a time, only the requested rows (`yᵀ Z⁻¹ b`);
//! * **modal** (`modal.rs`): `H = D + Σ r_k/(iω − λ_k)` from one eigendecomposition of the
//!   first-order system, refused for (near-)defective systems and checked against the direct
//!   solve;
//! * **component-modes** (`component.rs`): the coordinates that carry only their own mass,
//!   spring and damper (fuselage modal coordinates) eliminated exactly, a dense system of
//!   the remaining coordinates and coupling combinations per frequency.
//!
//! Frequencies are evaluated in chunks over rayon's pool; each point is computed by the same
//! code whatever the chunking, so results do not depend on the number of threads.

pub mod batch;
mod component;
mod direct;
pub(crate) mod modal;
mod modal_kernel;
mod plan;
mod small;

use std::mem::MaybeUninit;
use std::sync::Arc;

use nalgebra::Complex;

use crate::error::{Error, Result};
use crate::system::LinearModel;

pub use direct::{observe, solve_at};
pub use plan::{FrfOptions, FrfPlan, Method, MethodUsed, Path};

/// Complex numbers used throughout.
pub type C64 = Complex<f64>;

/// An output slice not yet written: the paths' chunk evaluations write every element of it
/// (each one's contract, tested in tests/frf_outputs.rs), so a fresh output is never zero-filled
/// first and its pages are first touched by the thread that computes them.
pub(crate) type Uninit<'a> = &'a mut [MaybeUninit<C64>];

/// An initialised slice seen as a slice to be written (for a reused output or a point
/// evaluation).
#[inline]
pub(crate) fn as_uninit(v: &mut [C64]) -> &mut [MaybeUninit<C64>] {
    // SAFETY: `MaybeUninit<C64>` has the layout of `C64`; every caller writes only initialised
    // values (`MaybeUninit::write`, `write_copy_of_slice`), never `MaybeUninit::uninit()`, so
    // the slice stays initialised for its owner.
    unsafe { &mut *(v as *mut [C64] as *mut [MaybeUninit<C64>]) }
}

/// Writes `src` into the start of `dst` (`dst` at least as long); the MSRV's
/// `MaybeUninit::write` per element, which the compiler turns into vector moves.
#[inline(always)]
pub(crate) fn write_slice<T: Copy>(dst: &mut [MaybeUninit<T>], src: &[T]) {
    for (d, &s) in dst[..src.len()].iter_mut().zip(src) {
        d.write(s);
    }
}

/// One output's response to one input over a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Channel {
    /// Output name.
    pub output: String,
    /// Input name.
    pub input: String,
    /// Unit of the ratio output/input.
    pub unit: String,
    /// H at each frequency.
    pub values: Vec<C64>,
}

impl Channel {
    /// |H| at each frequency.
    pub fn magnitude(&self) -> Vec<f64> {
        self.values.iter().map(|h| h.norm()).collect()
    }

    /// arg H in degrees, unwrapped along the sweep.
    pub fn phase_deg(&self) -> Vec<f64> {
        unwrap_phase_deg(&self.values)
    }
}

/// The frequency response of several channels over a list of frequencies.
#[derive(Debug, Clone, PartialEq)]
pub struct FrequencyResponse {
    /// Frequencies, Hz: shared with the caller when given as an `Arc<[f64]>`
    /// ([`frequency_response_shared`], [`FrfPlan::eval_shared`]), else a copy. Reads as a
    /// `&[f64]` (`&r.frequencies_hz[..]`, `.iter()`, `.len()`); `.to_vec()` for an owned one.
    pub frequencies_hz: Arc<[f64]>,
    /// One per (output, input) pair requested.
    pub channels: Vec<Channel>,
    /// The path that produced it and why.
    pub method: MethodUsed,
}

/// Frequencies from `from_hz` to `to_hz` inclusive: `points` of them, linearly or
/// logarithmically spaced.
pub fn sweep(from_hz: f64, to_hz: f64, points: usize, log: bool) -> Result<Vec<f64>> {
    if !(from_hz.is_finite() && to_hz.is_finite()) || from_hz < 0.0 {
        return Err(Error::InvalidArgument {
            what: format!("frequency range {from_hz} .. {to_hz} Hz"),
            expected: "finite frequencies >= 0 Hz".into(),
        });
    }
    if to_hz <= from_hz {
        return Err(Error::InvalidArgument {
            what: format!("frequency range {from_hz} .. {to_hz} Hz"),
            expected: "the end frequency must be above the start frequency".into(),
        });
    }
    if points < 2 {
        return Err(Error::InvalidArgument {
            what: format!("{points} points"),
            expected: "at least 2 points".into(),
        });
    }
    if log && from_hz <= 0.0 {
        return Err(Error::InvalidArgument {
            what: format!("logarithmic sweep from {from_hz} Hz"),
            expected: "a logarithmic sweep must start above 0 Hz".into(),
        });
    }
    let last = (points - 1) as f64;
    Ok((0..points)
        .map(|i| {
            let t = i as f64 / last;
            if i == points - 1 {
                to_hz
            } else if log {
                from_hz * (to_hz / from_hz).powf(t)
            } else {
                from_hz + (to_hz - from_hz) * t
            }
        })
        .collect())
}

/// Unwraps a sequence of complex values' arguments into a continuous phase, in degrees.
/// The first point is in (−180°, 180°]; each next one is shifted by a multiple of 360° to be
/// within 180° of its predecessor.
pub fn unwrap_phase_deg(values: &[C64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(values.len());
    let mut prev: Option<f64> = None;
    for h in values {
        let mut p = h.im.atan2(h.re).to_degrees();
        if let Some(q) = prev {
            p += 360.0 * ((q - p) / 360.0).round();
        }
        out.push(p);
        prev = Some(p);
    }
    out
}

/// Frequency response of the given (output, input) pairs at the given frequencies (Hz), by
/// [`Method::Auto`] (see [`frequency_response_with`]).
pub fn frequency_response(
    model: &LinearModel,
    pairs: &[(usize, usize)],
    frequencies_hz: &[f64],
) -> Result<FrequencyResponse> {
    frequency_response_with(model, pairs, frequencies_hz, &FrfOptions::default())
}

/// Frequency response of the given (output, input) pairs at the given frequencies (Hz) by the
/// method `opts` asks for; the result says which path produced it and why
/// ([`FrequencyResponse::method`]). Every path agrees with the direct reference
/// ([`solve_at`]) to 1e-9 of the channel's size over the sweep (tests/frf_paths.rs).
///
/// Errors: [`Error::SingularSystem`] at the first singular frequency (an undamped resonance
/// hit exactly, a rigid-body mode at 0 Hz), [`Error::Untrusted`] for an overflow, as the
/// direct path reports them whichever path runs.
pub fn frequency_response_with(
    model: &LinearModel,
    pairs: &[(usize, usize)],
    frequencies_hz: &[f64],
    opts: &FrfOptions,
) -> Result<FrequencyResponse> {
    let mut o = opts.clone();
    o.points_hint = o.points_hint.or(Some(frequencies_hz.len()));
    FrfPlan::new(model, pairs, &o)?.eval(frequencies_hz)
}

/// As [`frequency_response_with`], for frequencies the caller already holds as an
/// `Arc<[f64]>`: the result's [`FrequencyResponse::frequencies_hz`] shares them (no copy of
/// the sweep; a million frequencies are 8 MB).
pub fn frequency_response_shared(
    model: &LinearModel,
    pairs: &[(usize, usize)],
    frequencies_hz: Arc<[f64]>,
    opts: &FrfOptions,
) -> Result<FrequencyResponse> {
    let mut o = opts.clone();
    o.points_hint = o.points_hint.or(Some(frequencies_hz.len()));
    FrfPlan::new(model, pairs, &o)?.eval_shared(frequencies_hz)
}

/// The largest |H| of one path between two frequencies and where it is: a 400-point
/// logarithmic scan, then golden-section refinement of the best bracket to 1e-9 relative in
/// frequency. Returns `(frequency_hz, |H|)`.
pub fn peak(
    model: &LinearModel,
    output: usize,
    input: usize,
    lo_hz: f64,
    hi_hz: f64,
) -> Result<(f64, f64)> {
    let opts = FrfOptions {
        points_hint: Some(450),
        parallel: false,
        ..FrfOptions::default()
    };
    let plan = FrfPlan::new(model, &[(output, input)], &opts)?;
    let mut h = [C64::new(0.0, 0.0)];
    let mut mag = |f: f64| -> Result<f64> {
        plan.eval_point(f, &mut h)?;
        let v = h[0].norm();
        if !v.is_finite() {
            return Err(Error::Untrusted {
                what: "the peak search".into(),
                condition: format!("|H| overflowed at {f} Hz"),
            });
        }
        Ok(v)
    };
    let grid = sweep(lo_hz, hi_hz, 400, lo_hz > 0.0)?;
    let mut best = 0;
    let mut vals = Vec::with_capacity(grid.len());
    for (i, &f) in grid.iter().enumerate() {
        let v = mag(f)?;
        if v > vals.get(best).copied().unwrap_or(f64::MIN) {
            best = i;
        }
        vals.push(v);
    }
    let (mut a, mut b) = (
        grid[best.saturating_sub(1)],
        grid[(best + 1).min(grid.len() - 1)],
    );
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (mag(c)?, mag(d)?);
    // Golden section shrinks the bracket by 0.618 per step: 200 steps reach 1e-9 from any
    // bracket a double can hold; the bound guards against a NaN or infinite end.
    let mut steps = 0;
    while (b - a) > 1e-9 * b && steps < 200 {
        steps += 1;
        if fc > fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = mag(c)?;
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = mag(d)?;
        }
    }
    let f = 0.5 * (a + b);
    let v = mag(f)?;
    Ok(if v >= vals[best] {
        (f, v)
    } else {
        (grid[best], vals[best])
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweep_is_inclusive_and_validated() {
        let s = sweep(1.0, 100.0, 3, true).unwrap();
        assert_eq!(s[0], 1.0);
        assert!((s[1] - 10.0).abs() < 1e-12);
        assert_eq!(s[2], 100.0);
        assert!(sweep(5.0, 1.0, 10, false).is_err());
        assert!(sweep(1.0, 5.0, 0, false).is_err());
        assert!(sweep(0.0, 5.0, 10, true).is_err());
    }

    #[test]
    fn phase_unwraps_through_minus_180() {
        let vals: Vec<C64> = (0..=36)
            .map(|i| C64::from_polar(1.0, -(i as f64) * 10f64.to_radians()))
            .collect();
        let p = unwrap_phase_deg(&vals);
        assert!((p[36] + 360.0).abs() < 1e-9, "{}", p[36]);
    }
}
