//! One channel of many designs of one structure, by pole–residue per design (the Monte Carlo
//! kernel of [`crate::study::band_responses`] with [`crate::frf::Method::Modal`]).
//!
//! A study's designs share the model's structure (the same elements on the same
//! coordinates); only values change. Per design the builders write straight into
//! [`DenseSink`] (M, C, K, the one input and the one output row, no names kept, no
//! reduction), then with M positive definite
//!
//! ```text
//! A = [0 I; −M⁻¹K −M⁻¹C],   A x_k = λ_k x_k,   φ_k = x_k[..n]   (faer `Mat::eigen`)
//! Z(s) = s²M + sC + K,   Res_{λ_k} Z⁻¹ = φ_k φ_kᵀ / (φ_kᵀ (2λ_k M + C) φ_k)       (Z = Zᵀ)
//! H(s) = c(s)·Z(s)⁻¹ b = a·M⁻¹b + Σ_k r_k / (s − λ_k),
//! r_k = (c(λ_k)·φ_k)(φ_kᵀ b) / (φ_kᵀ (2λ_k M + C) φ_k),   c(s) = d + s v + s² a
//! ```
//!
//! each pole polished by two Newton steps on `Z(λ)φ = 0` (the first-order eigenvalues' error
//! is ε‖A‖ ≈ ε ω_max² absolute, too much for a slow pole beside a stiff spring)
//! (the constant is the limit of `s² a·Z⁻¹b` as s → ∞; `d`, `v` add only strictly proper
//! parts). Each frequency then costs 2n complex terms, evaluated 8 frequencies at a time in
//! structure-of-arrays lanes under pulp's runtime dispatch (no `mul_add`: the same bits on
//! every instruction set, and each point's value does not depend on its neighbours or the
//! thread). The pole–residue form is trusted per design only after it agrees with a direct
//! solve of `Z(iω) z = b` (nalgebra LU) at the first, middle and last requested frequency
//! to [`CHECK_TOLERANCE`] of the largest |H| there; a design that fails (a massless
//! coordinate, a defective or rigid-body pole, lost digits) is an `Err` the caller answers
//! with the general engine, never a number.

use nalgebra::DMatrix;

use crate::error::{Error, Result};
use crate::frf::C64;
use crate::tangent::{CombinationOf, ElementSink, Part};

/// Agreement required of the pole–residue form with the direct solve at the check points,
/// relative to the largest |H| among them. The engine's modal path holds 3e-10 on long
/// sweeps; a study's promise for its non-`Auto` paths is 1e-9 of the channel's size, and the
/// kernel agrees with the general path to 3e-10 of the largest |H| on 600 random designs of
/// both rigs over 401 frequencies (tests/montecarlo_batch.rs).
pub const CHECK_TOLERANCE: f64 = 3e-10;

/// Newton steps polishing each pole on the quadratic eigenproblem.
const POLISH_STEPS: usize = 2;

/// Frequencies per block of the evaluation kernel.
const LANES: usize = 8;

/// An element sink that keeps only what one channel needs: M, C, K (dense, n × n with the
/// template's coordinates), the input's force vector and the output's three rows.
#[derive(Debug, Clone)]
pub struct DenseSink<'a> {
    coordinates: &'a [String],
    input: &'a str,
    output: &'a str,
    n: usize,
    /// M, C, K, column-major n × n.
    pub m: Vec<f64>,
    /// Damping matrix.
    pub c: Vec<f64>,
    /// Stiffness matrix.
    pub k: Vec<f64>,
    /// The input's force vector.
    pub b: Vec<f64>,
    /// The output's displacement, velocity and acceleration rows.
    pub rows: [Vec<f64>; 3],
    /// Whether the structure differs from the template's (a new coordinate, a rigid link,
    /// a matrix block): then this sink's matrices are not the design's model.
    pub foreign: bool,
    found: [bool; 2],
}

impl<'a> DenseSink<'a> {
    /// A sink on the template's coordinates for one channel.
    pub fn new(coordinates: &'a [String], input: &'a str, output: &'a str) -> Self {
        let n = coordinates.len();
        Self {
            coordinates,
            input,
            output,
            n,
            m: vec![0.0; n * n],
            c: vec![0.0; n * n],
            k: vec![0.0; n * n],
            b: vec![0.0; n],
            rows: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            foreign: false,
            found: [false; 2],
        }
    }

    /// Whether the builder wrote the asked input and output on the template's structure.
    pub fn complete(&self) -> bool {
        !self.foreign && self.found == [true, true]
    }

    fn dense(&mut self, on: &CombinationOf<f64>) -> Option<Vec<(usize, f64)>> {
        if on.iter().any(|&(i, _)| i >= self.n) {
            self.foreign = true;
            return None;
        }
        Some(on.clone())
    }
}

impl ElementSink<f64> for DenseSink<'_> {
    fn coordinate(&mut self, name: &str) -> usize {
        match self.coordinates.iter().position(|c| c == name) {
            Some(i) => i,
            None => {
                self.foreign = true;
                self.n
            }
        }
    }

    fn element(&mut self, _name: String, part: Part<f64>, on: CombinationOf<f64>) -> Result<()> {
        let (target, v) = match part {
            Part::Inertia(v) => (&mut self.m, v),
            Part::Spring(v) => (&mut self.k, v),
            Part::Damper(v) => (&mut self.c, v),
            Part::Rigid => {
                self.foreign = true;
                return Ok(());
            }
        };
        let n = self.n;
        if on.iter().any(|&(i, _)| i >= n) {
            self.foreign = true;
            return Ok(());
        }
        // v a aᵀ over the entries the combination touches (repeated coordinates sum, as in
        // `LinearModel::assemble`).
        for &(i, ai) in &on {
            for &(j, aj) in &on {
                target[i + n * j] += v * ai * aj;
            }
        }
        Ok(())
    }

    fn input(&mut self, name: &str, on: CombinationOf<f64>) -> Result<()> {
        if name == self.input {
            if let Some(on) = self.dense(&on) {
                for (i, a) in on {
                    self.b[i] += a;
                }
                self.found[0] = true;
            }
        }
        Ok(())
    }

    fn output(
        &mut self,
        name: &str,
        _unit: &str,
        displacement: CombinationOf<f64>,
        velocity: CombinationOf<f64>,
        acceleration: CombinationOf<f64>,
    ) -> Result<()> {
        if name == self.output {
            for (r, on) in [displacement, velocity, acceleration]
                .into_iter()
                .enumerate()
            {
                if let Some(on) = self.dense(&on) {
                    for (i, a) in on {
                        self.rows[r][i] += a;
                    }
                }
            }
            self.found[1] = !self.foreign;
        }
        Ok(())
    }
}

/// One design's channel as poles and residues, `H(s) = D + Σ r_k/(s − λ_k)`.
#[derive(Debug, Clone)]
pub struct PoleResidue {
    d: C64,
    lam_re: Vec<f64>,
    lam_im: Vec<f64>,
    r_re: Vec<f64>,
    r_im: Vec<f64>,
}

fn untrusted(condition: impl Into<String>) -> Error {
    Error::Untrusted {
        what: "a design's pole–residue form".into(),
        condition: condition.into(),
    }
}

impl PoleResidue {
    /// Poles and residues of the sink's channel (module docs), checked against the direct
    /// solve at the first, middle and last of `omega` (rad/s); an `Err` when M is not
    /// positive definite, the eigensolver fails or the check fails.
    pub fn new(s: &DenseSink<'_>, omega: &[f64]) -> Result<Self> {
        if !s.complete() {
            return Err(untrusted("the design's structure is not the template's"));
        }
        let n = s.n;
        let mat = |v: &[f64]| DMatrix::from_column_slice(n, n, v);
        let (m, c, k) = (mat(&s.m), mat(&s.c), mat(&s.k));
        let chol = m
            .clone()
            .cholesky()
            .ok_or_else(|| untrusted("M is not positive definite (a massless coordinate)"))?;
        let minv_k = chol.solve(&k);
        let minv_c = chol.solve(&c);
        let a = faer::Mat::<f64>::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
            (true, true) => 0.0,
            (true, false) => f64::from(u8::from(j - n == i)),
            (false, true) => -minv_k[(i - n, j)],
            (false, false) => -minv_c[(i - n, j - n)],
        });
        let evd = a
            .eigen()
            .map_err(|e| untrusted(format!("the eigensolver failed ({e:?})")))?;
        let (sv, u) = (evd.S(), evd.U());
        let b = &s.b;
        let minv_b = chol.solve(&nalgebra::DVector::from_column_slice(b));
        let dot = |x: &[f64], y: &[C64]| -> C64 { x.iter().zip(y).map(|(a, b)| b * *a).sum() };
        let mut out = Self {
            d: C64::new(
                s.rows[2]
                    .iter()
                    .zip(minv_b.iter())
                    .map(|(a, b)| a * b)
                    .sum(),
                0.0,
            ),
            lam_re: Vec::with_capacity(2 * n),
            lam_im: Vec::with_capacity(2 * n),
            r_re: Vec::with_capacity(2 * n),
            r_im: Vec::with_capacity(2 * n),
        };
        let mut phi = vec![C64::new(0.0, 0.0); n];
        let mut w = vec![C64::new(0.0, 0.0); n];
        let cm = |x: &DMatrix<f64>| x.map(|v| C64::new(v, 0.0));
        let (mc, cc, kc) = (cm(&m), cm(&c), cm(&k));
        for kk in 0..2 * n {
            let mut lam = C64::new(sv[kk].re, sv[kk].im);
            for (i, p) in phi.iter_mut().enumerate() {
                *p = C64::new(u[(i, kk)].re, u[(i, kk)].im);
            }
            // The first-order eigenvalues carry an absolute error ~ε‖A‖ ~ ε ω_max², which is
            // a large relative error on a slow, lightly damped pole beside stiff springs: two
            // Newton steps on the quadratic problem Z(λ)φ = 0 (inverse iteration on φ,
            // λ ← λ − φᵀZφ / φᵀZ'φ: the symmetric Rayleigh step) restore it to rounding.
            for _ in 0..POLISH_STEPS {
                let z = &mc * (lam * lam) + &cc * lam + &kc;
                let zp = &mc * (lam * 2.0) + &cc;
                let pv = nalgebra::DVector::from_column_slice(&phi);
                let Some(y) = z.clone().lu().solve(&(&zp * &pv)) else {
                    break; // λ is exact to the factor's resolution
                };
                let scale = y.iter().map(|v| v.norm()).fold(0.0, f64::max);
                if !(scale.is_finite() && scale > 0.0) {
                    break;
                }
                let y = y / C64::new(scale, 0.0);
                let num = (y.transpose() * &z * &y)[(0, 0)];
                let den = (y.transpose() * &zp * &y)[(0, 0)];
                let step = num / den;
                if !(step.re.is_finite() && step.im.is_finite()) {
                    break;
                }
                lam -= step;
                phi.copy_from_slice(y.as_slice());
            }
            // w = (2λM + C) φ
            for (i, wi) in w.iter_mut().enumerate() {
                *wi = (0..n)
                    .map(|j| phi[j] * (lam * (2.0 * m[(i, j)]) + c[(i, j)]))
                    .sum();
            }
            let den: C64 = phi.iter().zip(&w).map(|(p, q)| p * q).sum();
            let cl = dot(&s.rows[0], &phi)
                + dot(&s.rows[1], &phi) * lam
                + dot(&s.rows[2], &phi) * (lam * lam);
            let r = cl * dot(b, &phi) / den;
            if !(lam.re.is_finite() && lam.im.is_finite() && r.re.is_finite() && r.im.is_finite()) {
                return Err(untrusted(format!(
                    "pole {lam} has no finite residue (a defective or rigid-body pole)"
                )));
            }
            out.lam_re.push(lam.re);
            out.lam_im.push(lam.im);
            out.r_re.push(r.re);
            out.r_im.push(r.im);
        }
        // The check against the direct solve.
        if let (Some(&first), Some(&last)) = (omega.first(), omega.last()) {
            let checks = [first, omega[omega.len() / 2], last];
            let mut mine = [C64::new(0.0, 0.0); LANES];
            out.eval_block(&[first, checks[1], last], &mut mine);
            let mut scale = 0.0f64;
            let mut worst = 0.0f64;
            for (j, &wj) in checks.iter().enumerate() {
                let z = DMatrix::<C64>::from_fn(n, n, |i, l| {
                    C64::new(k[(i, l)] - wj * wj * m[(i, l)], wj * c[(i, l)])
                });
                let rhs = nalgebra::DVector::<C64>::from_fn(n, |i, _| C64::new(b[i], 0.0));
                let x = z.lu().solve(&rhs).ok_or_else(|| Error::SingularSystem {
                    frequency_hz: wj / std::f64::consts::TAU,
                })?;
                let iw = C64::new(0.0, wj);
                let h: C64 = (0..n)
                    .map(|i| x[i] * (s.rows[0][i] + iw * s.rows[1][i] + iw * iw * s.rows[2][i]))
                    .sum();
                scale = scale.max(h.norm());
                worst = worst.max((h - mine[j]).norm());
            }
            if worst.is_nan() || worst > CHECK_TOLERANCE * scale {
                return Err(untrusted(format!(
                    "it differs from the direct solve by {:e} of the channel's size",
                    worst / scale
                )));
            }
        }
        Ok(out)
    }

    /// H(iω) at up to 8 frequencies (rad/s) into `h[..omega.len()]`.
    fn eval_block(&self, omega: &[f64], h: &mut [C64]) {
        let mut w = [omega[omega.len() - 1]; LANES];
        w[..omega.len()].copy_from_slice(omega);
        let mut re = [self.d.re; LANES];
        let mut im = [self.d.im; LANES];
        pulp::Arch::new().dispatch(|| self.kernel(&w, &mut re, &mut im));
        for (j, hj) in h.iter_mut().enumerate().take(omega.len()) {
            *hj = C64::new(re[j], im[j]);
        }
    }

    #[inline(always)]
    fn kernel(&self, w: &[f64; LANES], re: &mut [f64; LANES], im: &mut [f64; LANES]) {
        for k in 0..self.lam_re.len() {
            let (lr, li, rr, ri) = (self.lam_re[k], self.lam_im[k], self.r_re[k], self.r_im[k]);
            for j in 0..LANES {
                // r / (iω − λ) = r · conj(q) / |q|²,   q = −λ_re + i(ω − λ_im)
                let qr = -lr;
                let qi = w[j] - li;
                let inv = 1.0 / (qr * qr + qi * qi);
                re[j] += (rr * qr + ri * qi) * inv;
                im[j] += (ri * qr - rr * qi) * inv;
            }
        }
    }

    /// H(iω) at every `omega` (rad/s) into `h` (cleared first); an `Err` if a value is not
    /// finite (a pole on the imaginary axis at a requested frequency).
    pub fn eval_into(&self, omega: &[f64], h: &mut Vec<C64>) -> Result<()> {
        h.clear();
        h.resize(omega.len(), C64::new(0.0, 0.0));
        for (wc, hc) in omega.chunks(LANES).zip(h.chunks_mut(LANES)) {
            self.eval_block(wc, hc);
        }
        if h.iter().any(|v| !(v.re.is_finite() && v.im.is_finite())) {
            return Err(untrusted(
                "a value is not finite (a pole at a requested frequency)",
            ));
        }
        Ok(())
    }
}
