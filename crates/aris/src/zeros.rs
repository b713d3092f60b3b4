//! Transmission zeros (antiresonances) of one input→output path.
//!
//! The zeros of `H(s) = c (sI − A)⁻¹ b + d` are the `s` for which `(sI − A) x = b u`,
//! `c x + d u = 0` has a solution `(x, u) ≠ 0`. They are computed from the state-space form
//! by exact deflation with orthogonal transformations (the single-input single-output case
//! of Emami-Naeini & Van Dooren, *Automatica* 18, 1982):
//!
//! * if `d ≠ 0`: zeros = eig(A − b c / d);
//! * else reflect `b` onto the last state (Householder, `H b = β eₙ`) and split
//!   `x = [x₁; x₂]`. If `c₂ ≠ 0` (relative degree 1), `x₂ = −c₁x₁/c₂` on the zero dynamics
//!   and zeros = eig(A₁₁ − A₁₂ c₁ / c₂). If `c₂ = 0`, `x₂` acts as a free input on `x₁`:
//!   the zeros are those of the smaller system `(A₁₁, A₁₂, c₁)`; repeat.
//!
//! This never forms powers of A and never relies on "large" eigenvalues standing for
//! infinite ones, so a relative degree of 4 (force on the gearbox, displacement of the
//! fuselage) is as accurate as 1. Zeros at s = 0 (from the rigid-body modes or from a
//! velocity or acceleration output) are not antiresonances and are reported separately.

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::frf::C64;
use crate::statespace::StateSpace;
use crate::system::{LinearModel, Reduced};

/// One transmission zero.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Zero {
    /// The zero `s` in rad/s (upper half-plane representative of a conjugate pair).
    pub s: C64,
    /// `|s| / 2π`, Hz: the antiresonance frequency of an undamped zero.
    pub frequency_hz: f64,
    /// `−Re s / |s|`: how sharp the notch is (0 = a perfect notch).
    pub damping_ratio: f64,
}

/// The zeros of one path.
#[derive(Debug, Clone, PartialEq)]
pub struct PathZeros {
    /// Output name.
    pub output: String,
    /// Input name.
    pub input: String,
    /// Oscillatory zeros (Im s > 0), by increasing frequency: the antiresonances.
    pub antiresonances: Vec<Zero>,
    /// Real zeros away from the origin (no notch, but they shape the response).
    pub real: Vec<f64>,
    /// Number of zeros at s = 0.
    pub at_origin: usize,
}

impl PathZeros {
    /// The lowest antiresonance, if any.
    pub fn lowest(&self) -> Option<&Zero> {
        self.antiresonances.first()
    }
}

/// Invariant zeros of the SISO system (a, b, c, d), in rad/s.
pub fn siso_zeros(
    a: &DMatrix<f64>,
    b: &DVector<f64>,
    c: &DVector<f64>,
    d: f64,
) -> Option<Vec<C64>> {
    let mut a = a.clone();
    let mut b = b.clone();
    let mut c = c.clone();
    let anorm = a.norm().max(f64::MIN_POSITIVE);
    let scale_d = c.norm() * b.norm() / anorm;
    if d.abs() > 1e-12 * scale_d && d != 0.0 {
        let m = &a - &b * c.transpose() / d;
        return Some(eigenvalues(&m));
    }
    loop {
        let n = a.nrows();
        if n == 0 {
            return Some(vec![]);
        }
        let beta_abs = b.norm();
        if beta_abs == 0.0 || c.norm() == 0.0 {
            return None;
        }
        // Householder H = I − 2 v vᵀ / vᵀv with H b = β eₙ.
        let bn = b[n - 1];
        let beta = if bn >= 0.0 { -beta_abs } else { beta_abs };
        let mut v = b.clone();
        v[n - 1] -= beta;
        let vv = v.dot(&v);
        if vv > 0.0 {
            // A ← H A H, c ← H c
            let av = &a * &v; // A v
            let vta = v.transpose() * &a; // vᵀ A
            let vtav = v.dot(&av);
            let f = 2.0 / vv;
            // H A H = A − f v (vᵀA) − f (A v) vᵀ + f² (vᵀ A v) v vᵀ
            a -= &v * &vta * f;
            a -= &av * v.transpose() * f;
            a += &v * v.transpose() * (f * f * vtav);
            let cv = c.dot(&v);
            c -= &v * (f * cv);
        }
        let c2 = c[n - 1];
        let c1 = c.rows(0, n - 1).into_owned();
        if c2.abs() > 1e-10 * c.norm() {
            let a11 = a.view((0, 0), (n - 1, n - 1)).into_owned();
            let a12 = a.view((0, n - 1), (n - 1, 1)).into_owned();
            let m = a11 - a12 * c1.transpose() / c2;
            return Some(eigenvalues(&m));
        }
        if n == 1 {
            // y = c₁x₁ with no x₁ left: the output does not depend on the state.
            return None;
        }
        let a12 = a.view((0, n - 1), (n - 1, 1)).column(0).into_owned();
        if a12.norm() <= 1e-14 * anorm || c1.norm() == 0.0 {
            return None;
        }
        a = a.view((0, 0), (n - 1, n - 1)).into_owned();
        b = a12;
        c = c1;
    }
}

/// Eigenvalues of a real square matrix (faer's Hessenberg QR), as complex numbers.
pub(crate) fn eigenvalues(m: &DMatrix<f64>) -> Vec<C64> {
    let n = m.nrows();
    if n == 0 {
        return vec![];
    }
    let d = crate::statespace::balance(m);
    let f = faer::Mat::<f64>::from_fn(n, n, |i, j| m[(i, j)] * d[j] / d[i]);
    match f.eigenvalues() {
        Ok(v) => v.into_iter().map(|z| C64::new(z.re, z.im)).collect(),
        Err(_) => m.clone().complex_eigenvalues().iter().cloned().collect(),
    }
}

/// Transmission zeros of the path from input `input` to output `output` of a model.
///
/// An output that observes only velocities (only accelerations) is `s` (`s²`) times the
/// displacement output with the same coefficients: its zeros are those of the displacement
/// path plus one (two) at the origin. They are computed that way, so that exact zeros at the
/// origin never have to be told apart numerically from low antiresonances of a stiff model.
pub fn path_zeros(model: &LinearModel, output: usize, input: usize) -> Result<PathZeros> {
    let out = &model.outputs()[output];
    let (d, v, a) = (
        out.displacement.iter().any(|t| t.1 != 0.0),
        out.velocity.iter().any(|t| t.1 != 0.0),
        out.acceleration.iter().any(|t| t.1 != 0.0),
    );
    let strip = match (d, v, a) {
        (false, true, false) => Some((out.velocity.clone(), 1)),
        (false, false, true) => Some((out.acceleration.clone(), 2)),
        _ => None,
    };
    let Some((on, k)) = strip else {
        let r = model.reduce()?;
        let ss = StateSpace::from_reduced(model, &r)?;
        return path_zeros_ss(model, &r, &ss, output, input);
    };
    let mut m = model.clone();
    m.replace_output(
        output,
        crate::system::Output::of(
            out.name.clone(),
            out.unit.clone(),
            crate::system::Quantity::Displacement,
            on,
        ),
    );
    let r = m.reduce()?;
    let ss = StateSpace::from_reduced(&m, &r)?;
    let mut z = path_zeros_ss(&m, &r, &ss, output, input)?;
    z.at_origin += k;
    Ok(z)
}

/// Polishes a zero by Newton's method on the physical transfer function
/// `H(s) = y(s)·Z(s)⁻¹ b`, `Z(s) = M s² + C s + K`, `y(s) = d + s v + s² a`:
///
/// ```text
/// x = Z⁻¹ b,  w = Z⁻ᵀ y(s),  H' = y'(s)·x − wᵀ (2 s M + C) x,   s ← s − H / H'.
/// ```
///
/// The eigenvalues of the deflated state matrix are backward stable but, when the path's
/// zeros span many decades (a bearing antiresonance at 10⁷ rad/s beside a tuning at 30), the
/// lowest can lose digits; the second-order solve does not. The step is kept only if it stays
/// within 1e-3 of the start and reduces |H|.
fn refine(r: &Reduced, output: usize, input: usize, s0: C64, early_exit: bool) -> Refined {
    let out = &r.outputs[output];
    let n = r.m.nrows();
    // (H, H', |y|·|x|: the size of the terms H is summed from).
    // Column-major slices of M, C, K (nalgebra's storage): Z(s) is built column by column
    // from them, s² formed once (this build was ~18 % of a 200-coordinate run beside the LU).
    let (ms, cs, ks) = (r.m.as_slice(), r.c.as_slice(), r.k.as_slice());
    let eval = |s: C64| -> Option<(C64, C64, f64)> {
        let s2 = s * s;
        let mut z = faer::Mat::<C64>::zeros(n, n);
        for j in 0..n {
            let col = z.col_as_slice_mut(j);
            let (mj, cj, kj) = (
                &ms[j * n..(j + 1) * n],
                &cs[j * n..(j + 1) * n],
                &ks[j * n..(j + 1) * n],
            );
            for i in 0..n {
                col[i] = C64::new(
                    s2.re * mj[i] + s.re * cj[i] + kj[i],
                    s2.im * mj[i] + s.im * cj[i],
                );
            }
        }
        let y: Vec<C64> = (0..n)
            .map(|k| {
                C64::new(out.displacement[k], 0.0)
                    + s * out.velocity[k]
                    + s * s * out.acceleration[k]
            })
            .collect();
        let dy: Vec<C64> = (0..n)
            .map(|k| C64::new(out.velocity[k], 0.0) + s * 2.0 * out.acceleration[k])
            .collect();
        // Z is complex symmetric (Zᵀ = Z), so Z⁻ᵀ y = Z⁻¹ y: one LU, two right-hand sides.
        let rhs = faer::Mat::<C64>::from_fn(n, 2, |k, j| {
            if j == 0 {
                C64::new(r.b[(k, input)], 0.0)
            } else {
                y[k]
            }
        });
        let xw = crate::statespace::csolve(&z, rhs)?;
        let (mut h, mut dh) = (C64::new(0.0, 0.0), C64::new(0.0, 0.0));
        for k in 0..n {
            h += y[k] * xw[(k, 0)];
            dh += dy[k] * xw[(k, 0)];
        }
        // − wᵀ (2 s M + C) x = −Σ_j x_j (2s·(wᵀM)_j + (wᵀC)_j)
        let w = xw.col_as_slice(1);
        let two_s = s * 2.0;
        for j in 0..n {
            let xj = xw[(j, 0)];
            if xj == C64::new(0.0, 0.0) {
                continue;
            }
            let (mj, cj) = (&ms[j * n..(j + 1) * n], &cs[j * n..(j + 1) * n]);
            let (mut wm, mut wc) = (C64::new(0.0, 0.0), C64::new(0.0, 0.0));
            for i in 0..n {
                wm += w[i] * mj[i];
                wc += w[i] * cj[i];
            }
            dh -= (two_s * wm + wc) * xj;
        }
        let ynorm = y.iter().map(|v| v.norm_sqr()).sum::<f64>().sqrt();
        let xnorm = (0..n).map(|k| xw[(k, 0)].norm_sqr()).sum::<f64>().sqrt();
        Some((h, dh, ynorm * xnorm))
    };
    let Some((h0, dh0, _)) = eval(s0) else {
        return Refined::Kept(s0);
    };
    // A first Newton step below 1e-13 of |s| (a simple zero the eigensolver already has to
    // ~1e-13) would not move it: one LU instead of a Newton run. A multiple zero, where
    // the step is half the distance or more, is iterated.
    if early_exit && (h0 / dh0).norm() <= 1e-13 * s0.norm() {
        return Refined::Kept(s0);
    }
    let (mut s, mut h, mut dh) = (s0, h0, dh0);
    for _ in 0..40 {
        if dh.norm() == 0.0 || !dh.re.is_finite() {
            break;
        }
        let step = h / dh;
        if step.norm() <= 1e-15 * s.norm() {
            break;
        }
        let next = s - step;
        let Some((hn, dhn, _)) = eval(next) else {
            break;
        };
        (s, h, dh) = (next, hn, dhn);
    }
    // A zero at the origin draws Newton towards 0 (linearly for a multiple zero): one that
    // has shrunk a thousandfold is at the origin; a genuine zero stays where it was.
    if s.norm() <= 1e-3 * s0.norm() {
        return Refined::Origin;
    }
    if (s - s0).norm() <= 1e-3 * s0.norm() && h.norm() <= h0.norm() {
        Refined::Polished(s)
    } else {
        Refined::Kept(s0)
    }
}

/// What the Newton polish made of a candidate zero.
enum Refined {
    /// Moved to a nearby, more accurate position.
    Polished(C64),
    /// Left as computed (the polish did not improve it).
    Kept(C64),
    /// It is a zero at the origin.
    Origin,
}

/// As [`path_zeros`], from an already reduced model and its state-space form.
pub fn path_zeros_ss(
    model: &LinearModel,
    r: &Reduced,
    ss: &StateSpace,
    output: usize,
    input: usize,
) -> Result<PathZeros> {
    zeros_impl(model, r, ss, output, input, false)
}

/// The reference for tests: as [`path_zeros`], but Newton's method on the second-order
/// transfer function runs for every candidate zero, also when its residual is already at
/// the rounding level (the routine before that early exit).
#[doc(hidden)]
pub fn path_zeros_polish_all(
    model: &LinearModel,
    output: usize,
    input: usize,
) -> Result<PathZeros> {
    let out = &model.outputs()[output];
    let only = |v: &crate::system::Combination| v.iter().any(|t| t.1 != 0.0);
    let (d, v, a) = (
        only(&out.displacement),
        only(&out.velocity),
        only(&out.acceleration),
    );
    let strip = match (d, v, a) {
        (false, true, false) => Some((out.velocity.clone(), 1)),
        (false, false, true) => Some((out.acceleration.clone(), 2)),
        _ => None,
    };
    let mut m = model.clone();
    let k = match strip {
        Some((on, k)) => {
            m.replace_output(
                output,
                crate::system::Output::of(
                    out.name.clone(),
                    out.unit.clone(),
                    crate::system::Quantity::Displacement,
                    on,
                ),
            );
            k
        }
        None => 0,
    };
    let r = m.reduce()?;
    let ss = StateSpace::from_reduced(&m, &r)?;
    let mut z = zeros_impl(&m, &r, &ss, output, input, true)?;
    z.at_origin += k;
    Ok(z)
}

fn zeros_impl(
    model: &LinearModel,
    r: &Reduced,
    ss: &StateSpace,
    output: usize,
    input: usize,
    polish_all: bool,
) -> Result<PathZeros> {
    let oname = model.outputs()[output].name.clone();
    let iname = model.inputs()[input].name.clone();
    if !ss.proper[output] {
        return Err(Error::ImproperOutput {
            output: oname,
            input: iname,
        });
    }
    let b = ss.b.column(input).into_owned();
    let c = ss.c.row(output).transpose();
    let d = ss.d[(output, input)];
    // The zeros and the poles (the system's own frequency scale, below) are independent
    // eigenproblems of about the same size: one on each core.
    let (zs, eig) = rayon::join(|| siso_zeros(&ss.a, &b, &c, d), || eigenvalues(&ss.a));
    let zs = zs.ok_or_else(|| Error::NoTransmission {
        input: iname.clone(),
        output: oname.clone(),
    })?;
    // Scale for "at the origin" and "real": the system's own frequency scale.
    let wmax = eig
        .iter()
        .map(|z| z.norm())
        .fold(0.0_f64, f64::max)
        .max(1e-300);
    // The lowest vibration frequency: the poles without the rigid-body ones (2 per zero-
    // stiffness direction, removed by count). A "zero" 1e-3 times below it is numerical
    // debris of zeros at the origin next to the rigid-body poles, where the dynamic stiffness
    // is singular and Newton's polish cannot reach; it is counted at the origin.
    let n_rigid = r.rigid_body_directions().ncols();
    let mut sizes: Vec<f64> = eig.iter().map(|z| z.norm()).collect();
    sizes.sort_by(f64::total_cmp);
    let w_low = sizes.get(2 * n_rigid).copied().unwrap_or(wmax);
    let debris_tol = 1e-3 * w_low;
    // Exact zeros at the origin come out of the eigensolver at about ε‖A‖ (simple) to
    // √ε‖A‖ (double); those below 1e-12·max|λ| are taken as such, the rest are polished and
    // classified by where Newton's method takes them.
    let origin_tol = 1e-12 * wmax;
    let mut out = PathZeros {
        output: oname,
        input: iname,
        antiresonances: vec![],
        real: vec![],
        at_origin: 0,
    };
    // The conjugate of an upper-half-plane zero is skipped.
    let zs: Vec<C64> = zs
        .into_iter()
        .filter(|z| !(z.im < 0.0 && z.im.abs() > 1e-9 * z.norm()))
        .collect();
    // Every zero is checked on the second-order form: one LU when its residual is already at
    // rounding level, Newton's method otherwise. Each zero's polish is independent of the
    // others (an O(n³) LU each: most of the work at n = 200), so they run over rayon's pool;
    // the results are collected in the eigensolver's order, whatever the thread count.
    let refined: Vec<Refined> = zs
        .par_iter()
        .map(|&z| {
            if z.norm() <= origin_tol || (n_rigid > 0 && z.norm() <= debris_tol) {
                Refined::Origin
            } else {
                refine(r, output, input, z, !polish_all)
            }
        })
        .collect();
    for (z, refined) in zs.into_iter().zip(refined) {
        let pair = z.im.abs() > 1e-9 * z.norm();
        let z = match refined {
            Refined::Origin => {
                out.at_origin += if pair { 2 } else { 1 };
                continue;
            }
            Refined::Polished(z) | Refined::Kept(z) => z,
        };
        let r = z.norm();
        if r == 0.0 {
            out.at_origin += 1;
        } else if z.im.abs() <= 1e-9 * r {
            out.real.push(z.re);
        } else if z.im > 0.0 {
            out.antiresonances.push(Zero {
                s: z,
                frequency_hz: r / (2.0 * std::f64::consts::PI),
                damping_ratio: -z.re / r,
            });
        }
    }
    out.antiresonances
        .sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
    out.real.sort_by(|a, b| b.total_cmp(a));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::system::{Element, ElementKind, Input, Output, Quantity};

    /// Two masses m1, m2, spring k1 from ground to 1, k2 between 1 and 2, force on 1.
    /// Driving-point receptance z1/F has its zero where the second mass alone resonates on
    /// k2: ω² = k2/m2 (Den Hartog, *Mechanical Vibrations*, §3.2, the undamped absorber).
    #[test]
    fn driving_point_zero_is_the_absorber_frequency() {
        let (m1, m2, k1, k2) = (3.0, 0.7, 2.0e4, 900.0);
        let mut m = LinearModel::new();
        let a = m.coordinate("z1");
        let b = m.coordinate("z2");
        m.add(Element::new("m1", ElementKind::Inertia(m1), vec![(a, 1.0)]))
            .unwrap();
        m.add(Element::new("m2", ElementKind::Inertia(m2), vec![(b, 1.0)]))
            .unwrap();
        m.add(Element::new("k1", ElementKind::Spring(k1), vec![(a, 1.0)]))
            .unwrap();
        m.add(Element::new(
            "k2",
            ElementKind::Spring(k2),
            vec![(a, 1.0), (b, -1.0)],
        ))
        .unwrap();
        m.add_input(Input {
            name: "f".into(),
            on: vec![(a, 1.0)],
        })
        .unwrap();
        for q in [
            Quantity::Displacement,
            Quantity::Velocity,
            Quantity::Acceleration,
        ] {
            m.add_output(Output::of(format!("{q:?}"), "", q, vec![(a, 1.0)]))
                .unwrap();
        }
        for o in 0..3 {
            let z = path_zeros(&m, o, 0).unwrap();
            assert_eq!(z.antiresonances.len(), 1);
            let w = 2.0 * std::f64::consts::PI * z.antiresonances[0].frequency_hz;
            assert!((w * w / (k2 / m2) - 1.0).abs() < 1e-12, "{w}");
            assert_eq!(
                z.at_origin, o,
                "velocity adds one zero at 0, acceleration two"
            );
        }
        // Transfer z2/F has no finite zeros: numerator k2 alone.
        m.add_output(Output::of(
            "z2",
            "m/N",
            Quantity::Displacement,
            vec![(b, 1.0)],
        ))
        .unwrap();
        let z = path_zeros(&m, 3, 0).unwrap();
        assert!(z.antiresonances.is_empty() && z.real.is_empty());
    }
}
