//! Complex frequency response by direct solution of the dynamic stiffness.
//!
//! For `z(t) = Re{Z e^{iωt}}` (the e^{iωt} convention), the reduced equations
//! `M q̈ + C q̇ + K q = B u` give
//!
//! ```text
//! (K − ω² M + iω C) Q(ω) = B,        H_y(ω) = (d + iω v − ω² a)·Q(ω)
//! ```
//!
//! for each output `y = d·z + v·ż + a·z̈` and each input (one column of B), solved by LU with
//! partial pivoting at each frequency. Amplitudes are `|H|`, phases `arg H` in degrees,
//! unwrapped along a sweep by [`unwrap_phase_deg`]. This direct solve is the reference that the
//! state-space form ([`crate::statespace`]) is tested against.

use nalgebra::{Complex, DMatrix};

use crate::error::{Error, Result};
use crate::system::{LinearModel, Reduced, ReducedOutput};

/// Complex numbers used throughout.
pub type C64 = Complex<f64>;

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
    /// Frequencies, Hz.
    pub frequencies_hz: Vec<f64>,
    /// One per (output, input) pair requested.
    pub channels: Vec<Channel>,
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

/// Dynamic-stiffness solve `Q = (K − ω²M + iωC)⁻¹ B` on the reduced coordinates.
///
/// The dynamic stiffness Z is equilibrated first, `Z̃ = D Z D` with `D = diag(1/√|Z_ii|)`, so
/// that the LU's pivots and its singularity test do not depend on units or on how widely the
/// masses and stiffnesses are spread (a 1e-9 kg coordinate beside a 1e9 kg one).
pub fn solve_at(r: &Reduced, omega: f64) -> Result<DMatrix<C64>> {
    let n = r.m.nrows();
    let z = DMatrix::from_fn(n, n, |i, j| {
        C64::new(
            r.k[(i, j)] - omega * omega * r.m[(i, j)],
            omega * r.c[(i, j)],
        )
    });
    let d: Vec<f64> = (0..n)
        .map(|i| {
            let a = z[(i, i)].norm();
            if a > 0.0 && a.is_finite() {
                1.0 / a.sqrt()
            } else {
                1.0
            }
        })
        .collect();
    let zs = DMatrix::from_fn(n, n, |i, j| z[(i, j)] * (d[i] * d[j]));
    let b = DMatrix::from_fn(n, r.b.ncols(), |i, j| C64::new(r.b[(i, j)] * d[i], 0.0));
    let singular = || Error::SingularSystem {
        frequency_hz: omega / (2.0 * std::f64::consts::PI),
    };
    let lu = zs.lu();
    // A pivot 1e-14 times the largest is singular to working precision (a rigid-body mode
    // at 0 Hz, an undamped resonance hit exactly): report it rather than return noise.
    let u = lu.u();
    let piv: Vec<f64> = (0..n).map(|i| u[(i, i)].norm()).collect();
    let pmax = piv.iter().cloned().fold(0.0_f64, f64::max);
    if piv.iter().any(|&p| p <= 1e-14 * pmax) {
        return Err(singular());
    }
    let mut q = lu.solve(&b).ok_or_else(singular)?;
    for i in 0..n {
        q.row_mut(i).scale_mut(d[i]);
    }
    if q.iter().any(|x| !x.re.is_finite() || !x.im.is_finite()) {
        return Err(singular());
    }
    Ok(q)
}

/// `H = (d + iω v − ω² a)·Q[:, input]`: an output's response from the solved coordinates.
fn observe(out: &ReducedOutput, q: &DMatrix<C64>, input: usize, w: f64) -> C64 {
    (0..q.nrows())
        .map(|k| {
            C64::new(
                out.displacement[k] - w * w * out.acceleration[k],
                w * out.velocity[k],
            ) * q[(k, input)]
        })
        .sum()
}

/// Frequency response of the given (output, input) pairs at the given frequencies (Hz).
pub fn frequency_response(
    model: &LinearModel,
    pairs: &[(usize, usize)],
    frequencies_hz: &[f64],
) -> Result<FrequencyResponse> {
    let r = model.reduce()?;
    let mut channels: Vec<Channel> = pairs
        .iter()
        .map(|&(o, i)| Channel {
            output: model.outputs()[o].name.clone(),
            input: model.inputs()[i].name.clone(),
            unit: model.outputs()[o].unit.clone(),
            values: Vec::with_capacity(frequencies_hz.len()),
        })
        .collect();
    for &f in frequencies_hz {
        let w = 2.0 * std::f64::consts::PI * f;
        let q = solve_at(&r, w)?;
        for (ch, &(o, i)) in channels.iter_mut().zip(pairs) {
            let h = observe(&r.outputs[o], &q, i, w);
            if !(h.re.is_finite() && h.im.is_finite()) {
                return Err(Error::Untrusted {
                    what: format!("the frequency response {} → {}", ch.input, ch.output),
                    condition: format!("it overflowed at {f} Hz ({h})"),
                });
            }
            ch.values.push(h);
        }
    }
    Ok(FrequencyResponse {
        frequencies_hz: frequencies_hz.to_vec(),
        channels,
    })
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
    let r = model.reduce()?;
    let out = &r.outputs[output];
    let mag = |f: f64| -> Result<f64> {
        let w = 2.0 * std::f64::consts::PI * f;
        let q = solve_at(&r, w)?;
        let h = observe(out, &q, input, w).norm();
        if !h.is_finite() {
            return Err(Error::Untrusted {
                what: "the peak search".into(),
                condition: format!("|H| overflowed at {f} Hz"),
            });
        }
        Ok(h)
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
