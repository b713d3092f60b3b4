//! Rotor-speed robustness: isolation at each rotor harmonic over an rpm band.
//!
//! A passive notch is narrow and the rotor speed varies in flight. For each rpm of the band
//! and each harmonic m·Ω (m = k·n, k = 1 … the file's harmonic count, n blades), the
//! transmissibility |T| and the isolation efficiency η = 1 − |T|/|T_rigid| (rig, or one axis of
//! a system, as in [`crate::metrics`]); per harmonic the worst η over the band, and the
//! *isolation bandwidth*: the contiguous rpm interval around the nominal speed on which η stays
//! at or above a requirement, with its ends interpolated linearly between grid speeds.

use crate::config::Model;
use crate::error::{Error, Result};
use crate::metrics::transmissibility;

/// One harmonic's curve over the band.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct HarmonicCurve {
    /// m of m·Ω.
    pub multiple: u32,
    /// |T| per rpm.
    pub transmissibility: Vec<f64>,
    /// η per rpm.
    pub isolation_efficiency: Vec<f64>,
    /// (rpm, η) where η is lowest.
    pub worst: (f64, f64),
    /// The rpm interval around the nominal speed with η ≥ the requirement, if the nominal
    /// speed meets it: (low rpm, high rpm); an end at the band's edge means "at least".
    pub bandwidth_rpm: Option<(f64, f64)>,
}

/// The robustness of one design.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RpmRobustness {
    /// The rotor speeds, rpm.
    pub rpm: Vec<f64>,
    /// The file's speed, rpm.
    pub nominal_rpm: f64,
    /// The requirement on η the bandwidth uses.
    pub requirement: f64,
    /// One per harmonic.
    pub harmonics: Vec<HarmonicCurve>,
}

/// Isolation over `points` speeds from `from_rpm` to `to_rpm` (the nominal speed inside), at
/// each of the file's rotor harmonics; `axis` selects a system's axis (see
/// [`crate::metrics::AXES`]).
pub fn rpm_robustness(
    model: &Model,
    axis: Option<usize>,
    from_rpm: f64,
    to_rpm: f64,
    points: usize,
    requirement: f64,
) -> Result<RpmRobustness> {
    let rotor = model.rotor.as_ref().ok_or_else(|| Error::InvalidArgument {
        what: "a rotor-speed study".into(),
        expected: "a `[rotor]` in the model file (or the study's rotor)".into(),
    })?;
    let nominal = rotor.rpm;
    if !(from_rpm.is_finite() && to_rpm.is_finite() && 0.0 < from_rpm && from_rpm < to_rpm) {
        return Err(Error::InvalidArgument {
            what: format!("rpm band {from_rpm} .. {to_rpm}"),
            expected: "0 < from < to, finite".into(),
        });
    }
    if !(from_rpm..=to_rpm).contains(&nominal) {
        return Err(Error::InvalidArgument {
            what: format!("rpm band {from_rpm} .. {to_rpm}"),
            expected: format!("a band that contains the nominal speed {nominal} rpm"),
        });
    }
    if !(2..=100_000).contains(&points) {
        return Err(Error::InvalidArgument {
            what: format!("{points} speeds"),
            expected: "from 2 to 100000 speeds".into(),
        });
    }
    if !requirement.is_finite() {
        return Err(Error::InvalidArgument {
            what: format!("requirement η >= {requirement}"),
            expected: "a finite number".into(),
        });
    }
    let rpm: Vec<f64> = (0..points)
        .map(|k| from_rpm + (to_rpm - from_rpm) * k as f64 / (points - 1) as f64)
        .collect();
    let mut harmonics = Vec::new();
    for k in 1..=rotor.amplitudes.len() as u32 {
        let multiple = k * rotor.blades;
        let f: Vec<f64> = rpm.iter().map(|r| multiple as f64 * r / 60.0).collect();
        let tr = transmissibility(model, axis, &f)?;
        let t: Vec<f64> = tr.iter().map(|p| p.0).collect();
        let eta: Vec<f64> = tr.iter().map(|(t, r)| 1.0 - t / r).collect();
        if eta.iter().any(|e| !e.is_finite()) {
            return Err(Error::Untrusted {
                what: "the isolation over rpm".into(),
                condition: "a non-finite isolation efficiency".into(),
            });
        }
        let w = eta
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))
            .expect("at least 2 speeds");
        // The nominal speed's interval, from the grid point nearest to it outwards.
        let c = rpm
            .iter()
            .enumerate()
            .min_by(|a, b| (a.1 - nominal).abs().total_cmp(&(b.1 - nominal).abs()))
            .expect("at least 2 speeds")
            .0;
        let ok = |i: usize| eta[i] >= requirement;
        let bandwidth_rpm = ok(c).then(|| {
            let cross = |i: usize, j: usize| {
                // between i (meets) and j (fails)
                let s = (eta[i] - requirement) / (eta[i] - eta[j]);
                rpm[i] + s * (rpm[j] - rpm[i])
            };
            let mut lo = c;
            while lo > 0 && ok(lo - 1) {
                lo -= 1;
            }
            let mut hi = c;
            while hi + 1 < points && ok(hi + 1) {
                hi += 1;
            }
            let l = if lo == 0 { rpm[0] } else { cross(lo, lo - 1) };
            let h = if hi + 1 == points {
                rpm[points - 1]
            } else {
                cross(hi, hi + 1)
            };
            (l, h)
        });
        harmonics.push(HarmonicCurve {
            multiple,
            transmissibility: t,
            isolation_efficiency: eta.clone(),
            worst: (rpm[w.0], *w.1),
            bandwidth_rpm,
        });
    }
    Ok(RpmRobustness {
        rpm,
        nominal_rpm: nominal,
        requirement,
        harmonics,
    })
}
