//! One channel of many designs of one structure, by pole–residue per design (the Monte Carlo
//! kernel of [`crate::study::band_responses`] with [`crate::frf::Method::Modal`]).
//!
//! A study's designs share the model's structure (the same elements on the same
//! coordinates); only values change. Per design the builders write straight into
//! [`DenseSink`] (M, C, K, the one input and the one output row in fixed-size arrays on the
//! stack, n ≤ [`MAX_N`] coordinates, no names kept, no reduction), and everything below runs
//! on fixed-size arrays (no allocation per design). With M positive definite (Cholesky)
//!
//! ```text
//! A = [0 I; −M⁻¹K −M⁻¹C],   eigenvalues λ_k of A      (nalgebra's stack Schur, bounded)
//! Z(s) = s²M + sC + K,   Z(λ_k) φ_k = 0,   Res_{λ_k} Z⁻¹ = φ_k φ_kᵀ / (φ_kᵀ (2λ_k M + C) φ_k)
//! H(s) = c(s)·Z(s)⁻¹ b = a·M⁻¹b + Σ_k r_k / (s − λ_k),                             (Z = Zᵀ)
//! r_k = (c(λ_k)·φ_k)(φ_kᵀ b) / (φ_kᵀ (2λ_k M + C) φ_k),   c(s) = d + s v + s² a
//! ```
//!
//! (the constant is the limit of `s² a·Z⁻¹b` as s → ∞; `d`, `v` add only strictly proper
//! parts). φ_k is the null vector of `Z(λ_k)` by a complex LU with complete pivoting, and
//! each pole is polished by two Newton steps on `Z(λ)φ = 0` (inverse iteration on φ,
//! `λ ← λ − φᵀZφ / φᵀZ'φ`, the symmetric Rayleigh step): the first-order eigenvalues' error
//! is ε‖A‖ ≈ ε ω_max² absolute, too much for a slow pole beside a stiff spring. The system is
//! real, so poles come in conjugate pairs with conjugate residues and only the upper pole
//! `λ = p + iβ` of each pair is kept: with `r = x + iy`, `A = −2 Re(r λ̄)`, `B = 2x`,
//! `E = 2p`, `|λ|² = p² + β²`,
//!
//! ```text
//! r/(iω − λ) + r̄/(iω − λ̄) = (A + iBω) / (D − iEω),   D = |λ|² − ω²
//!                          = [(A D − B E ω²) + iω (B D + A E)] / (D² + E² ω²)
//! ```
//!
//! the pairs' denominators `D² + E²ω²` inverted together per frequency by Montgomery's trick
//! (one division of their product, then each reciprocal by products, within 7.8e-16
//! relative of a division; `reciprocals` in the source), the number of pairs a constant of
//! the compiled kernel so the lanes stay in registers (an earlier prefix-product version over
//! a run-time count was measured slower than the divisions), and taken only when bounds of
//! every denominator and prefix product over the design's frequencies keep them inside
//! [2⁻⁶⁰⁰, 2⁶⁰⁰] (decided once per design; else one division per pair and frequency); a
//! real pole (an overdamped mode) is kept as a single term `r/(iω − λ)`. The frequencies run [`LANES`] at a time in structure-of-arrays
//! lanes inside pulp's runtime instruction-set dispatch (the whole loop over blocks is
//! `#[inline(always)]` under the dispatch's target features), with `mul_add` (always fused,
//! so the same bits on every instruction set; each point's value does not depend on its
//! neighbours, the chunk or the thread).
//!
//! A Monte Carlo's designs are tolerance perturbations of one nominal design, so
//! [`PoleResidue::near`] (the path of [`crate::study::band_responses`]) starts each design's
//! poles from the nominal design's upper poles and null vectors instead of the eigensolver:
//! per pole one step by the root of the design's Rayleigh functional `φᵀZ(μ)φ = 0` at the
//! nominal φ (no factorization), then inverse iteration `φ ← Z(λ)⁻¹Z'(λ)φ` (a
//! partial-pivot solve, the complete-pivot LU where it refuses) with the functional's root
//! nearest λ, cubic, at most [`NEWTON_STEPS`] steps (2–3 at ±5 %
//! tolerances); a pole is accepted when its component-wise backward error
//! `max_i |Z(λ)φ|_i / (|λ|²|M||φ| + |λ||C||φ| + |K||φ|)_i` is at most [`BACKWARD_TOLERANCE`]
//! and it lies in the upper half-plane, the design when its N poles are distinct (N distinct
//! upper poles and their conjugates are all 2N). A design any of this refuses (far from the
//! nominal, a real pole, two starts reaching one pole) takes the eigensolver's path above.
//!
//! Trust, per design: the poles' sum and product must be the invariants of A
//! (`Σλ_k = −tr(M⁻¹C)`, `Πλ_k = det K / det M`: a lost or duplicated pole after the polish),
//! and the pole–residue form must agree with a direct solve of `Z(iω) z = b` (fixed-size
//! complex LU with partial pivoting and a growth guard, the complete-pivot LU where that
//! refuses) at the first, middle and last requested frequency to
//! [`CHECK_TOLERANCE`] of the largest |H| there. A design that fails (a massless coordinate,
//! a defective or rigid-body pole, lost digits) is an `Err` the caller answers with the
//! general engine, never a number.

use nalgebra::SMatrix;

use crate::error::{Error, Result};
use crate::frf::C64;
use crate::tangent::{CombinationOf, ElementSink, Part};

/// Agreement required of the pole–residue form with the direct solve at the check points,
/// relative to the largest |H| among them. The engine's modal path holds 3e-10 on long
/// sweeps; a study's promise for its non-`Auto` paths is 1e-9 of the channel's size, and the
/// kernel agrees with the general path to 3e-10 of the largest |H| on 600 random designs of
/// both rigs over 401 frequencies (tests/montecarlo_batch.rs).
pub const CHECK_TOLERANCE: f64 = 3e-10;

/// The most coordinates the fixed-size kernel takes (the rigs have 3); a larger structure is
/// an `Err` (the general path).
pub const MAX_N: usize = 4;

/// Newton steps polishing each pole on the quadratic eigenproblem.
const POLISH_STEPS: usize = 2;

/// Newton steps allowed to each pole started from a nearby design's pole
/// ([`PoleResidue::near`]); a pole not converged by then sends the design to the Schur path.
pub const NEWTON_STEPS: usize = 8;

/// A Newton pole (λ, φ) from a nearby design's is accepted when its component-wise
/// backward error `max_i |Z(λ)φ|_i / (|λ|²|M||φ| + |λ||C||φ| + |K||φ|)_i` is at most this:
/// (λ, φ) is then an exact eigenpair of a design whose M, C, K entries differ from this one's
/// by at most 1e-14 relative (about 45 rounding errors; an exact pair formed in f64 has a
/// few), and the component-wise measure holds a slow pole beside stiff springs to its own
/// scale (a norm-wise one would not). (1e-13 was measured too loose: the curves' agreement
/// with the direct solve fell from 1.0e-10 to 2.9e-10 of the largest |H|.)
pub const BACKWARD_TOLERANCE: f64 = 1e-14;

/// Two converged poles closer than this (relative to the larger |λ|) are taken for one pole
/// reached twice (the starts swapped or merged): the design goes to the Schur path.
const DISTINCT_TOLERANCE: f64 = 1e-6;

/// Frequencies per block of the evaluation kernel.
pub const LANES: usize = 8;

/// Francis steps allowed to the Schur decomposition, per dimension of A (it needs 2–4 per
/// eigenvalue on these matrices).
const SCHUR_STEPS_PER_DIM: usize = 30;

/// Relative agreement of the poles' sum with −tr(M⁻¹C) (to Σ|λ_k|) and of their product with
/// det K / det M: after the polish each pole is exact to rounding (≈ 1e-15 relative), so a
/// violation is a lost or duplicated pole, not noise.
const INVARIANT_TOLERANCE: f64 = 1e-8;

/// An element sink that keeps only what one channel needs: M, C, K (dense, n × n with the
/// template's coordinates, n ≤ [`MAX_N`], fixed arrays), the input's force vector and the
/// output's three rows.
#[derive(Debug, Clone)]
pub struct DenseSink<'a> {
    coordinates: &'a [String],
    input: &'a str,
    output: &'a str,
    n: usize,
    /// M, C, K, column-major n × n (leading dimension n).
    m: [f64; MAX_N * MAX_N],
    c: [f64; MAX_N * MAX_N],
    k: [f64; MAX_N * MAX_N],
    b: [f64; MAX_N],
    rows: [[f64; MAX_N]; 3],
    /// Whether the structure differs from the template's (a new coordinate, a rigid link, a
    /// matrix block, more than [`MAX_N`] coordinates): then this sink's matrices are not the
    /// design's model.
    foreign: bool,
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
            n: n.min(MAX_N),
            m: [0.0; MAX_N * MAX_N],
            c: [0.0; MAX_N * MAX_N],
            k: [0.0; MAX_N * MAX_N],
            b: [0.0; MAX_N],
            rows: [[0.0; MAX_N]; 3],
            foreign: n > MAX_N || n == 0,
            found: [false; 2],
        }
    }

    /// Whether the builder wrote the asked input and output on the template's structure.
    pub fn complete(&self) -> bool {
        !self.foreign && self.found == [true, true]
    }

    /// Whether every index of the combination is one of the sink's coordinates (else the
    /// sink is marked foreign).
    fn inside(&mut self, on: &CombinationOf<f64>) -> bool {
        if on.iter().any(|&(i, _)| i >= self.n) {
            self.foreign = true;
            return false;
        }
        true
    }
}

impl ElementSink<f64> for DenseSink<'_> {
    fn coordinate(&mut self, name: &str) -> usize {
        match self.coordinates.iter().position(|c| c == name) {
            Some(i) if i < self.n => i,
            _ => {
                self.foreign = true;
                self.n
            }
        }
    }

    fn keeps_names(&self) -> bool {
        false
    }

    fn element(&mut self, _name: String, part: Part<f64>, on: CombinationOf<f64>) -> Result<()> {
        if !self.inside(&on) {
            return Ok(());
        }
        let n = self.n;
        let (target, v) = match part {
            Part::Inertia(v) => (&mut self.m, v),
            Part::Spring(v) => (&mut self.k, v),
            Part::Damper(v) => (&mut self.c, v),
            Part::Rigid => {
                self.foreign = true;
                return Ok(());
            }
        };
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
        if name == self.input && self.inside(&on) {
            for (i, a) in on {
                self.b[i] += a;
            }
            self.found[0] = true;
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
                if self.inside(&on) {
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

/// One design's channel as poles and residues, `H(iω) = d + Σ_pairs (A + iBω)/(D − iEω) +
/// Σ_singles r/(iω − λ)` (module docs), in fixed arrays.
#[derive(Debug, Clone)]
pub struct PoleResidue {
    d: f64,
    /// Conjugate pairs: how many, and per pair |λ|², E², A, B·E, A·E, B.
    pairs: usize,
    s: [f64; MAX_N],
    e2: [f64; MAX_N],
    a: [f64; MAX_N],
    be: [f64; MAX_N],
    ae: [f64; MAX_N],
    b: [f64; MAX_N],
    /// The upper pole λ = p + iβ of each pair and its null vector (the starts
    /// [`PoleResidue::near`] takes).
    upper: [C64; MAX_N],
    vectors: [[C64; MAX_N]; MAX_N],
    /// Real poles: how many, and their λ and r (kept complex: the polish's rounding).
    singles: usize,
    l_re: [f64; 2 * MAX_N],
    l_im: [f64; 2 * MAX_N],
    r_re: [f64; 2 * MAX_N],
    r_im: [f64; 2 * MAX_N],
}

/// Starting poles and (possibly no) vectors of [`PoleResidue::from_start`].
type Start<'a> = (&'a [C64], &'a [[C64; MAX_N]]);

fn untrusted(condition: impl Into<String>) -> Error {
    Error::Untrusted {
        what: "a design's pole–residue form".into(),
        condition: condition.into(),
    }
}

fn finite(z: C64) -> bool {
    z.re.is_finite() && z.im.is_finite()
}

/// A complex N × N LU factorization with complete pivoting, `P A Q = L U` (rows `a[i]`).
struct Lu<const N: usize> {
    a: [[C64; N]; N],
    /// Row and column swaps at each step.
    rp: [usize; N],
    cp: [usize; N],
    /// 1 / U's diagonal (0 past `rank`).
    inv: [C64; N],
    /// The first step whose pivot was zero (N if none).
    rank: usize,
}

/// 1/z with one real division.
fn recip(z: C64) -> C64 {
    z.conj() * (1.0 / z.norm_sqr())
}

impl<const N: usize> Lu<N> {
    fn new(mut a: [[C64; N]; N]) -> Self {
        let mut rp = [0; N];
        let mut cp = [0; N];
        let mut rank = N;
        let mut inv = [C64::new(0.0, 0.0); N];
        for k in 0..N {
            let (mut pi, mut pj, mut best) = (k, k, -1.0f64);
            for (i, row) in a.iter().enumerate().skip(k) {
                for (j, v) in row.iter().enumerate().skip(k) {
                    let m = v.norm_sqr();
                    if m > best {
                        (pi, pj, best) = (i, j, m);
                    }
                }
            }
            a.swap(k, pi);
            for row in a.iter_mut() {
                row.swap(k, pj);
            }
            rp[k] = pi;
            cp[k] = pj;
            // A NaN pivot is no pivot either (best stays −1 or is NaN).
            if !(best > 0.0 && best.is_finite()) {
                rank = rank.min(k);
                continue;
            }
            inv[k] = recip(a[k][k]);
            let pivot_row = a[k];
            for row in a.iter_mut().skip(k + 1) {
                let l = row[k] * inv[k];
                row[k] = l;
                for j in k + 1..N {
                    row[j] -= l * pivot_row[j];
                }
            }
        }
        Self {
            a,
            rp,
            cp,
            inv,
            rank,
        }
    }

    /// x with A x = b, or `None` if a pivot is zero or the result is not finite.
    fn solve(&self, b: [C64; N]) -> Option<[C64; N]> {
        if self.rank < N {
            return None;
        }
        let mut y = b;
        for k in 0..N {
            y.swap(k, self.rp[k]);
        }
        for i in 0..N {
            for j in 0..i {
                y[i] -= self.a[i][j] * y[j];
            }
        }
        for i in (0..N).rev() {
            for j in i + 1..N {
                y[i] -= self.a[i][j] * y[j];
            }
            y[i] *= self.inv[i];
        }
        for k in (0..N).rev() {
            y.swap(k, self.cp[k]);
        }
        y.iter().all(|&v| finite(v)).then_some(y)
    }

    /// The null vector of a (nearly) singular A: U's last unknown set to 1, back-substituted;
    /// `None` if an earlier pivot is zero (a null space of dimension ≥ 2).
    fn null_vector(&self) -> Option<[C64; N]> {
        if self.rank + 1 < N {
            return None;
        }
        let mut y = [C64::new(0.0, 0.0); N];
        y[N - 1] = C64::new(1.0, 0.0);
        for i in (0..N - 1).rev() {
            let mut t = C64::new(0.0, 0.0);
            for j in i + 1..N {
                t -= self.a[i][j] * y[j];
            }
            y[i] = t * self.inv[i];
        }
        for k in (0..N).rev() {
            y.swap(k, self.cp[k]);
        }
        y.iter().all(|&v| finite(v)).then_some(y)
    }
}

/// Growth allowed to [`solve_partial`]'s U over A (max |u_ij| / max |a_ij|): with partial
/// pivoting on the exact modulus every multiplier has |l| ≤ 1, so the growth is at most
/// 2^(N−1) ≤ 8 (Wilkinson's bound) for N ≤ [`MAX_N`]; twice the bound leaves room for
/// rounding. Past it (never met on a finite matrix; a NaN or an infinity trips it) the
/// caller takes the complete-pivot [`Lu`].
const GROWTH_LIMIT: f64 = 2.0 * (1u64 << (MAX_N - 1)) as f64;

/// x with A x = b by a complex LU with partial pivoting (the row of the largest |a_ik| at
/// step k, chosen without branches), factored and solved in one pass for the one right-hand
/// side, on the stack; `None` when a pivot is zero or not finite, the growth of U over A
/// exceeds [`GROWTH_LIMIT`] or x is not finite (the caller's cue for the complete-pivot
/// [`Lu`]). Backward stable as [`Lu`] is (|ΔA| ≤ γ_3N ρ |A| with the growth ρ ≤ 8 checked),
/// at a third of its pivot search and without column swaps.
fn solve_partial<const N: usize>(mut a: [[C64; N]; N], b: [C64; N]) -> Option<[C64; N]> {
    let mut y = b;
    let mut inv = [C64::new(0.0, 0.0); N];
    let amax = a.iter().flatten().fold(0.0f64, |m, v| m.max(v.norm_sqr()));
    let mut umax = 0.0f64;
    for k in 0..N {
        let (mut p, mut best) = (k, a[k][k].norm_sqr());
        for (i, row) in a.iter().enumerate().skip(k + 1) {
            let m = row[k].norm_sqr();
            let gt = m > best;
            p = if gt { i } else { p };
            best = if gt { m } else { best };
        }
        a.swap(k, p);
        y.swap(k, p);
        // `!(x > 0)` also refuses a NaN pivot.
        if !(best > 0.0 && best.is_finite()) {
            return None;
        }
        inv[k] = recip(a[k][k]);
        let pivot_row = a[k];
        umax = pivot_row[k..].iter().fold(umax, |m, v| m.max(v.norm_sqr()));
        for i in k + 1..N {
            let l = a[i][k] * inv[k];
            for j in k + 1..N {
                a[i][j] -= l * pivot_row[j];
            }
            y[i] -= l * y[k];
        }
    }
    // Squared moduli: the growth limit squared (a NaN entry is refused by the pivots' and
    // x's finiteness tests).
    if umax.is_nan() || umax > GROWTH_LIMIT * GROWTH_LIMIT * amax {
        return None;
    }
    for i in (0..N).rev() {
        for j in i + 1..N {
            let t = a[i][j] * y[j];
            y[i] -= t;
        }
        y[i] *= inv[i];
    }
    y.iter().all(|&v| finite(v)).then_some(y)
}

/// det A of a real N × N matrix by Gaussian elimination with partial pivoting (0 if a
/// column has no pivot).
fn det_real<const N: usize>(mut a: [[f64; N]; N]) -> f64 {
    let mut d = 1.0;
    for k in 0..N {
        let p = (k..N).fold(k, |p, i| if a[i][k].abs() > a[p][k].abs() { i } else { p });
        if a[p][k] == 0.0 {
            return 0.0;
        }
        if p != k {
            a.swap(p, k);
            d = -d;
        }
        d *= a[k][k];
        let pivot_row = a[k];
        for row in a.iter_mut().skip(k + 1) {
            let l = row[k] / pivot_row[k];
            for j in k + 1..N {
                row[j] -= l * pivot_row[j];
            }
        }
    }
    d
}

/// The eigenvalues of the 2N × 2N first-order matrix `a` (column-major, leading dimension
/// `d`), nalgebra's Schur on the stack with a bounded number of steps; `None` if it does not
/// converge.
fn first_order_eigenvalues(d: usize, a: &[f64; 4 * MAX_N * MAX_N]) -> Option<[C64; 2 * MAX_N]> {
    let mut out = [C64::new(0.0, 0.0); 2 * MAX_N];
    macro_rules! eig {
        ($d:literal) => {{
            let m = SMatrix::<f64, $d, $d>::from_fn(|i, j| a[i + $d * j]);
            let s = nalgebra::linalg::Schur::try_new(m, f64::EPSILON, SCHUR_STEPS_PER_DIM * $d)?;
            for (o, e) in out.iter_mut().zip(s.complex_eigenvalues().iter()) {
                *o = *e;
            }
        }};
    }
    match d {
        2 => eig!(2),
        4 => eig!(4),
        6 => eig!(6),
        8 => eig!(8),
        _ => return None,
    }
    Some(out)
}

/// A real N × N matrix of the sink (row-major arrays from its column-major storage).
fn square<const N: usize>(v: &[f64; MAX_N * MAX_N]) -> [[f64; N]; N] {
    std::array::from_fn(|i| std::array::from_fn(|j| v[i + N * j]))
}

/// The quadratic pencil's matrices at one λ: Z = λ²M + λC + K and Z' = 2λM + C.
fn pencil<const N: usize>(
    m: &[[f64; N]; N],
    c: &[[f64; N]; N],
    k: &[[f64; N]; N],
    lam: C64,
) -> ([[C64; N]; N], [[C64; N]; N]) {
    let l2 = lam * lam;
    let z =
        std::array::from_fn(|i| std::array::from_fn(|j| l2 * m[i][j] + lam * c[i][j] + k[i][j]));
    let zp = std::array::from_fn(|i| std::array::from_fn(|j| lam * (2.0 * m[i][j]) + c[i][j]));
    (z, zp)
}

fn mat_vec<const N: usize>(a: &[[C64; N]; N], x: &[C64; N]) -> [C64; N] {
    std::array::from_fn(|i| (0..N).map(|j| a[i][j] * x[j]).sum())
}

fn dot<const N: usize>(x: &[C64; N], y: &[C64; N]) -> C64 {
    (0..N).map(|i| x[i] * y[i]).sum()
}

fn dot_real<const N: usize>(r: &[f64; MAX_N], x: &[C64; N]) -> C64 {
    (0..N).map(|i| x[i] * r[i]).sum()
}

/// The symmetric Rayleigh step `φᵀZφ / φᵀZ'φ` of Newton's method on `Z(λ)φ = 0`.
fn rayleigh<const N: usize>(z: &[[C64; N]; N], zp: &[[C64; N]; N], phi: &[C64; N]) -> C64 {
    dot(phi, &mat_vec(z, phi)) / dot(phi, &mat_vec(zp, phi))
}

/// A first-order eigenvalue polished by [`POLISH_STEPS`] Newton steps on the quadratic
/// problem, with the null vector φ of the last step's `Z(λ)`.
///
/// The first-order eigenvalues carry an absolute error ~ε‖A‖ ~ ε ω_max², which is a large
/// relative error on a slow, lightly damped pole beside stiff springs: two Newton steps on
/// `Z(λ)φ = 0` (φ the null vector of Z(λ), λ ← λ − φᵀZφ / φᵀZ'φ: the symmetric Rayleigh
/// step) restore it to rounding. φ and the Rayleigh quotient are free of φ's scale, so φ is
/// not normalised.
fn polish<const N: usize>(
    m: &[[f64; N]; N],
    c: &[[f64; N]; N],
    k: &[[f64; N]; N],
    lam0: C64,
) -> Result<(C64, [C64; N])> {
    let mut lam = lam0;
    let mut phi = [C64::new(0.0, 0.0); N];
    for step in 0..POLISH_STEPS {
        let (z, zp) = pencil(m, c, k, lam);
        let Some(p) = Lu::new(z).null_vector() else {
            if step == 0 {
                return Err(untrusted(format!(
                    "Z({lam0}) has no single null vector (a repeated pole)"
                )));
            }
            break; // the previous φ stands
        };
        phi = p;
        let delta = rayleigh(&z, &zp, &phi);
        if !finite(delta) {
            break;
        }
        lam -= delta;
    }
    Ok((lam, phi))
}

/// Newton's method on `Z(λ)φ = 0` from a nearby design's upper pole `lam0` (and its null
/// vector `phi0`, where known): the first step takes the root of the design's Rayleigh
/// functional at `phi0` (no factorization), then at most [`NEWTON_STEPS`] steps of inverse
/// iteration (`φ ← Z(λ)⁻¹ Z'(λ) φ` by the complete-pivot LU; the null vector of Z(λ) first
/// when there is no `phi0`) each followed by the Rayleigh functional's root nearest λ
/// (cubic convergence). Accepted when the pair's component-wise backward error
/// ([`backward_error`]) is at most [`BACKWARD_TOLERANCE`] and λ is in the upper
/// half-plane; an `Err` otherwise.
fn newton<const N: usize>(
    m: &[[f64; N]; N],
    c: &[[f64; N]; N],
    k: &[[f64; N]; N],
    lam0: C64,
    phi0: Option<[C64; N]>,
) -> Result<(C64, [C64; N])> {
    let fail = || {
        untrusted(format!(
            "Newton's method from the pole {lam0} did not converge to an upper pole"
        ))
    };
    let mut lam = lam0;
    let mut phi = phi0;
    if let Some(p) = &phi {
        lam = functional_root(m, c, k, lam, p).ok_or_else(fail)?;
    }
    for _ in 0..NEWTON_STEPS {
        let (z, zp) = pencil(m, c, k, lam);
        // Inverse iteration x = Z(λ)⁻¹ Z'(λ) φ once a φ exists (partial pivoting, then the
        // complete-pivot LU where that refuses), the null vector first and where Z(λ) is
        // singular to working precision.
        let next = match phi {
            Some(p) => {
                let rhs = mat_vec(&zp, &p);
                solve_partial(z, rhs).or_else(|| {
                    let lu = Lu::new(z);
                    lu.solve(rhs).or_else(|| lu.null_vector())
                })
            }
            None => Lu::new(z).null_vector(),
        }
        .ok_or_else(|| untrusted(format!("Z({lam}) has no single null vector")))?;
        let next = normalised(next);
        phi = Some(next);
        lam = functional_root(m, c, k, lam, &next).ok_or_else(fail)?;
        if backward_error(m, c, k, lam, &next) <= BACKWARD_TOLERANCE {
            if lam.im > 0.0 {
                return Ok((lam, next));
            }
            break;
        }
    }
    Err(fail())
}

/// The root nearest `lam` of the Rayleigh functional at φ, φᵀZ(μ)φ = a μ² + b μ + c = 0
/// (a = φᵀMφ, b = φᵀCφ, c = φᵀKφ; the smaller root by c/q, without cancellation); `None`
/// if it is not finite.
fn functional_root<const N: usize>(
    m: &[[f64; N]; N],
    c: &[[f64; N]; N],
    k: &[[f64; N]; N],
    lam: C64,
    phi: &[C64; N],
) -> Option<C64> {
    let [a, b, cq] = quads(m, c, k, phi);
    let disc = sqrt(b * b - 4.0 * a * cq);
    let q = if (b.conj() * disc).re >= 0.0 {
        -(b + disc) * 0.5
    } else {
        -(b - disc) * 0.5
    };
    let (r1, r2) = (q / a, cq / q);
    let root = if (r1 - lam).norm_sqr() <= (r2 - lam).norm_sqr() {
        r1
    } else {
        r2
    };
    finite(root).then_some(root)
}

/// The component-wise backward error of (λ, φ) on the quadratic problem,
/// `max_i |Z(λ)φ|_i / (|λ|²|M||φ| + |λ||C||φ| + |K||φ|)_i` (infinite for a row that is zero
/// in the denominator but not in the residual, NaN-free: a NaN compares as infinite).
fn backward_error<const N: usize>(
    m: &[[f64; N]; N],
    c: &[[f64; N]; N],
    k: &[[f64; N]; N],
    lam: C64,
    phi: &[C64; N],
) -> f64 {
    let l2 = lam * lam;
    let (al2, al) = (lam.norm_sqr(), lam.norm_sqr().sqrt());
    let abs: [f64; N] = phi.map(|v| v.norm_sqr().sqrt());
    let mut worst = 0.0f64;
    for i in 0..N {
        let mut r = C64::new(0.0, 0.0);
        let mut d = 0.0;
        for j in 0..N {
            r += phi[j] * (l2 * m[i][j] + lam * c[i][j] + k[i][j]);
            d += abs[j] * (al2 * m[i][j].abs() + al * c[i][j].abs() + k[i][j].abs());
        }
        let e = r.norm_sqr().sqrt() / d;
        // r = 0 = d: a row the pair does not touch.
        if e.is_nan() && r.norm_sqr() == 0.0 {
            continue;
        }
        worst = if e.is_nan() {
            f64::INFINITY
        } else {
            worst.max(e)
        };
    }
    worst
}

/// The principal square root of z by real square roots (no trigonometry, no hypot:
/// |z| = √(re² + im²), which cannot overflow at the magnitudes of a design's quadratic
/// forms, and a non-finite result is refused by the caller).
fn sqrt(z: C64) -> C64 {
    let r = z.norm_sqr().sqrt();
    let t = ((r + z.re.abs()) * 0.5).sqrt();
    if t == 0.0 {
        return C64::new(0.0, 0.0);
    }
    if z.re >= 0.0 {
        C64::new(t, z.im / (2.0 * t))
    } else {
        C64::new(z.im.abs() / (2.0 * t), t.copysign(z.im))
    }
}

/// φᵀMφ, φᵀCφ, φᵀKφ (the transpose, not the conjugate: Z is complex symmetric) from the
/// products φ_i φ_j formed once: Σ_i a_ii φ_i² + Σ_{i<j} (a_ij + a_ji) φ_i φ_j.
fn quads<const N: usize>(
    m: &[[f64; N]; N],
    c: &[[f64; N]; N],
    k: &[[f64; N]; N],
    phi: &[C64; N],
) -> [C64; 3] {
    let mut out = [C64::new(0.0, 0.0); 3];
    for i in 0..N {
        let p = phi[i] * phi[i];
        for (o, a) in out.iter_mut().zip([m, c, k]) {
            *o += p * a[i][i];
        }
        for j in i + 1..N {
            let p = phi[i] * phi[j];
            for (o, a) in out.iter_mut().zip([m, c, k]) {
                *o += p * (a[i][j] + a[j][i]);
            }
        }
    }
    out
}

/// `x` scaled by a power of two so that its largest component is about 1 (inverse iteration
/// grows it by 1/|λ − λ_k| per step), exactly, without a division.
fn normalised<const N: usize>(x: [C64; N]) -> [C64; N] {
    let big = x
        .iter()
        .fold(0.0f64, |b, v| b.max(v.re.abs()).max(v.im.abs()));
    if !(big > 0.0 && big.is_finite()) {
        return x;
    }
    // 2^(1023 − e) for big = 1.x · 2^(e − 1023): big · scale in [1, 2).
    let e = (big.to_bits() >> 52) & 0x7ff;
    let scale = f64::from_bits((2046 - e).clamp(1, 2046) << 52);
    x.map(|v| v * scale)
}

impl PoleResidue {
    /// A form with feed-through `d` and no poles yet (every array zero).
    fn empty(d: f64) -> Self {
        Self {
            d,
            pairs: 0,
            s: [0.0; MAX_N],
            e2: [0.0; MAX_N],
            a: [0.0; MAX_N],
            be: [0.0; MAX_N],
            ae: [0.0; MAX_N],
            b: [0.0; MAX_N],
            upper: [C64::new(0.0, 0.0); MAX_N],
            vectors: [[C64::new(0.0, 0.0); MAX_N]; MAX_N],
            singles: 0,
            l_re: [0.0; 2 * MAX_N],
            l_im: [0.0; 2 * MAX_N],
            r_re: [0.0; 2 * MAX_N],
            r_im: [0.0; 2 * MAX_N],
        }
    }

    /// Poles and residues of the sink's channel (module docs), checked by the invariants and
    /// against the direct solve at the first, middle and last of `omega` (rad/s); an `Err`
    /// when the structure is not the template's, M is not positive definite, the eigensolver
    /// fails or a check fails.
    pub fn new(s: &DenseSink<'_>, omega: &[f64]) -> Result<Self> {
        Self::dispatch(s, omega, None)
    }

    /// [`PoleResidue::new`] started from the upper poles `start` of a nearby design (a
    /// Monte Carlo sample's nominal design, [`PoleResidue::upper_poles`]) instead of the
    /// first-order eigensolver: [`PoleResidue::from_start`], and where it refuses, the
    /// eigensolver's path. Either way the same invariants and direct check hold.
    pub fn near(
        s: &DenseSink<'_>,
        omega: &[f64],
        start: &[C64],
        vectors: &[[C64; MAX_N]],
    ) -> Result<Self> {
        Self::from_start(s, omega, start, vectors).or_else(|_| Self::new(s, omega))
    }

    /// Poles by Newton's method on `Z(λ)φ = 0` from each of `start` (the upper poles of a
    /// nearby design, one per conjugate pair, as many as coordinates) and, where given, their
    /// null vectors `vectors` (empty, or one per start: [`PoleResidue::upper_vectors`]),
    /// without the eigensolver: per pole a first step by the design's Rayleigh functional at
    /// the start's vector, then at most [`NEWTON_STEPS`] steps of inverse iteration and the
    /// functional's root (`newton` in the source); a pole is accepted only when its
    /// component-wise backward error is at most [`BACKWARD_TOLERANCE`] and it lies in the
    /// upper half-plane, and the design only when no two converged poles are one (distinct to
    /// 1e-6 relative): N distinct upper poles and their conjugates are then all 2N poles. The
    /// invariants and the direct check of [`PoleResidue::new`] follow. An `Err` (the
    /// caller's cue for [`PoleResidue::new`]) when any of this fails: a design far from
    /// `start`, a real (overdamped) pole, two starts reaching one pole.
    pub fn from_start(
        s: &DenseSink<'_>,
        omega: &[f64],
        start: &[C64],
        vectors: &[[C64; MAX_N]],
    ) -> Result<Self> {
        if start.len() != s.n
            || !(vectors.is_empty() || vectors.len() == start.len())
            || start.iter().any(|l| !(finite(*l) && l.im > 0.0))
        {
            return Err(untrusted(
                "the starting poles are not one upper pole per coordinate",
            ));
        }
        Self::dispatch(s, omega, Some((start, vectors)))
    }

    /// The upper pole λ = p + iβ (β > 0) of each conjugate pair, the starts
    /// [`PoleResidue::near`] takes for nearby designs.
    pub fn upper_poles(&self) -> &[C64] {
        &self.upper[..self.pairs]
    }

    /// The null vector φ of `Z(λ)` at each upper pole (coordinates past n are 0; φ's scale
    /// is arbitrary), the starting vectors [`PoleResidue::near`] takes.
    pub fn upper_vectors(&self) -> &[[C64; MAX_N]] {
        &self.vectors[..self.pairs]
    }

    fn dispatch(s: &DenseSink<'_>, omega: &[f64], start: Option<Start<'_>>) -> Result<Self> {
        if !s.complete() {
            return Err(untrusted("the design's structure is not the template's"));
        }
        match s.n {
            1 => Self::fixed::<1>(s, omega, start),
            2 => Self::fixed::<2>(s, omega, start),
            3 => Self::fixed::<3>(s, omega, start),
            4 => Self::fixed::<4>(s, omega, start),
            _ => Err(untrusted(
                "the structure has more coordinates than the kernel's",
            )),
        }
    }

    fn fixed<const N: usize>(
        s: &DenseSink<'_>,
        omega: &[f64],
        start: Option<Start<'_>>,
    ) -> Result<Self> {
        let (m, c, k) = (square::<N>(&s.m), square::<N>(&s.c), square::<N>(&s.k));
        let sm = SMatrix::<f64, N, N>::from_fn(|i, j| m[i][j]);
        let chol = sm
            .cholesky()
            .ok_or_else(|| untrusted("M is not positive definite (a massless coordinate)"))?;
        let minv_c = chol.solve(&SMatrix::<f64, N, N>::from_fn(|i, j| c[i][j]));
        // The poles (upper of each pair, and the real ones) with their null vectors.
        // (λ, φ, whether λ is the upper pole of a conjugate pair).
        let mut poles = [(C64::new(0.0, 0.0), [C64::new(0.0, 0.0); N], false); 2 * MAX_N];
        let mut count = 0;
        if let Some(start) = start {
            let (start, vectors) = start;
            for (j, &lam0) in start.iter().enumerate() {
                let phi0 = vectors.get(j).map(|v| std::array::from_fn(|i| v[i]));
                let (lam, phi) = newton(&m, &c, &k, lam0, phi0)?;
                if poles[..count].iter().any(|(l, _, _)| {
                    (l - lam).norm_sqr()
                        <= DISTINCT_TOLERANCE
                            * DISTINCT_TOLERANCE
                            * l.norm_sqr().max(lam.norm_sqr())
                }) {
                    return Err(untrusted(format!(
                        "two starting poles reached the pole {lam} (the starts swapped or merged)"
                    )));
                }
                poles[count] = (lam, phi, true);
                count += 1;
            }
        } else {
            let minv_k = chol.solve(&SMatrix::<f64, N, N>::from_fn(|i, j| k[i][j]));
            let d2 = 2 * N;
            let mut a = [0.0; 4 * MAX_N * MAX_N];
            for i in 0..N {
                a[i + d2 * (N + i)] = 1.0;
                for j in 0..N {
                    a[N + i + d2 * j] = -minv_k[(i, j)];
                    a[N + i + d2 * (N + j)] = -minv_c[(i, j)];
                }
            }
            let ev = first_order_eigenvalues(d2, &a)
                .ok_or_else(|| untrusted("the Schur decomposition did not converge"))?;
            for &lam0 in &ev[..d2] {
                if !finite(lam0) {
                    return Err(untrusted("the eigensolver gave a non-finite eigenvalue"));
                }
                if lam0.im < 0.0 {
                    continue; // the lower pole of a pair: its upper partner carries it
                }
                let (lam, phi) = polish(&m, &c, &k, lam0)?;
                poles[count] = (lam, phi, lam0.im > 0.0);
                count += 1;
            }
        }
        let b: [f64; N] = std::array::from_fn(|i| s.b[i]);
        let minv_b = chol.solve(&nalgebra::SVector::<f64, N>::from_fn(|i, _| b[i]));
        let d = (0..N).map(|i| s.rows[2][i] * minv_b[i]).sum::<f64>();
        let bc: [C64; N] = std::array::from_fn(|i| C64::new(b[i], 0.0));
        let mut out = Self::empty(d);
        let (mut sum, mut sum_abs, mut prod) = (0.0f64, 0.0f64, 1.0f64);
        for &(lam, phi, pair) in &poles[..count] {
            let (_, zp) = pencil(&m, &c, &k, lam);
            let den = dot(&phi, &mat_vec(&zp, &phi));
            let cl = dot_real(&s.rows[0], &phi)
                + dot_real(&s.rows[1], &phi) * lam
                + dot_real(&s.rows[2], &phi) * (lam * lam);
            let r = cl * dot(&bc, &phi) / den;
            if !(finite(lam) && finite(r)) {
                return Err(untrusted(format!(
                    "pole {lam} has no finite residue (a defective or rigid-body pole)"
                )));
            }
            if pair {
                // (A + iBω)/(D − iEω): A = −2 Re(r λ̄), B = 2 Re r, E = 2 Re λ.
                let j = out.pairs;
                if j == MAX_N {
                    return Err(untrusted("more upper poles than coordinates"));
                }
                let (aa, bb, e) = (-2.0 * (r * lam.conj()).re, 2.0 * r.re, 2.0 * lam.re);
                out.s[j] = lam.norm_sqr();
                out.e2[j] = e * e;
                out.a[j] = aa;
                out.be[j] = bb * e;
                out.ae[j] = aa * e;
                out.b[j] = bb;
                out.upper[j] = lam;
                out.vectors[j][..N].copy_from_slice(&phi);
                out.pairs += 1;
                sum += 2.0 * lam.re;
                sum_abs += 2.0 * lam.norm_sqr().sqrt();
                prod *= lam.norm_sqr();
            } else {
                let j = out.singles;
                out.l_re[j] = lam.re;
                out.l_im[j] = lam.im;
                out.r_re[j] = r.re;
                out.r_im[j] = r.im;
                out.singles += 1;
                sum += lam.re;
                sum_abs += lam.re.abs();
                prod *= lam.re;
            }
        }
        // The invariants of A: a pole lost or duplicated by the polish shows here.
        let trace: f64 = (0..N).map(|i| minv_c[(i, i)]).sum();
        let det = det_real(k) / det_real(m);
        let sum_ok = (sum + trace).abs() <= INVARIANT_TOLERANCE * sum_abs;
        let prod_ok = (prod - det).abs() <= INVARIANT_TOLERANCE * det.abs();
        if 2 * out.pairs + out.singles != 2 * N || !sum_ok || !prod_ok {
            return Err(untrusted(format!(
                "its poles' sum {sum:e} and product {prod:e} are not −tr(M⁻¹C) = {:e} and \
                 det K/det M = {det:e} (a lost or duplicated pole)",
                -trace
            )));
        }
        // The check against the direct solve.
        if let (Some(&first), Some(&last)) = (omega.first(), omega.last()) {
            let checks = [first, omega[omega.len() / 2], last];
            let mut mine = [C64::new(0.0, 0.0); 3];
            if !out.eval_dispatch(&checks, &mut mine) {
                return Err(untrusted("a value at a check point is not finite"));
            }
            let mut scale = 0.0f64;
            let mut worst = 0.0f64;
            for (j, &wj) in checks.iter().enumerate() {
                let z = std::array::from_fn(|i| {
                    std::array::from_fn(|l| C64::new(k[i][l] - wj * wj * m[i][l], wj * c[i][l]))
                });
                let x = solve_partial::<N>(z, bc)
                    .or_else(|| Lu::<N>::new(z).solve(bc))
                    .ok_or(Error::SingularSystem {
                        frequency_hz: wj / std::f64::consts::TAU,
                    })?;
                let iw = C64::new(0.0, wj);
                let h: C64 = (0..N)
                    .map(|i| x[i] * (s.rows[0][i] + iw * s.rows[1][i] + iw * iw * s.rows[2][i]))
                    .sum();
                scale = scale.max(h.norm_sqr());
                worst = worst.max((h - mine[j]).norm_sqr());
            }
            // (Squared magnitudes: no hypot per point; |H| ~ 1 cannot overflow.)
            let (scale, worst) = (scale.sqrt(), worst.sqrt());
            if worst.is_nan() || worst > CHECK_TOLERANCE * scale {
                return Err(untrusted(format!(
                    "it differs from the direct solve by {:e} of the channel's size",
                    worst / scale
                )));
            }
        }
        Ok(out)
    }

    /// Whether the pairs' divisions may be batched ([`reciprocals`]) at every one of `omega`:
    /// every pair denominator `q_k(ω) = (|λ_k|² − ω²)² + E_k²ω²` and every prefix product
    /// `q_0⋯q_k` is bounded, for all ω with ω² ≤ max ω² of `omega`, by
    /// `q_k ≥ min_{u ≥ 0} (s − u)² + E²u` (`s²` when `E² ≥ 2s`, else `E²(s − E²/4)`) and
    /// `q_k ≤ (s + u_max)² + E²u_max`, and those bounds (with a margin of 2¹⁰ for their own
    /// rounding) lie inside [`BATCH_LO`, `BATCH_HI`]. Decided once per design, so the blocks
    /// carry no test. `false` (plain divisions: the same values to rounding) for an undamped
    /// pair (its minimum is 0), an extreme scale, or a non-finite bound.
    #[inline(always)]
    fn batchable(&self, omega: &[f64]) -> bool {
        const MARGIN: f64 = 1024.0;
        // max ω², lane by lane (vectorised), then over the lanes.
        // (Whole chunks in registers, the tail apart: a partial chunk's masked store in the
        // loop stalled it.)
        let mut lanes = [0.0f64; LANES];
        let chunks = omega.chunks_exact(LANES);
        let tail = chunks.remainder();
        for c in chunks {
            for j in 0..LANES {
                let u = c[j] * c[j];
                lanes[j] = if u > lanes[j] { u } else { lanes[j] };
            }
        }
        let u_max = tail
            .iter()
            .map(|w| w * w)
            .chain(lanes)
            .fold(0.0f64, |m, u| if u > m { u } else { m });
        let (mut lo, mut hi) = (1.0f64, 1.0f64);
        for k in 0..self.pairs {
            let (s, e2) = (self.s[k], self.e2[k]);
            let q_lo = if e2 >= 2.0 * s {
                s * s
            } else {
                e2 * (s - 0.25 * e2)
            };
            let q_hi = (s + u_max) * (s + u_max) + e2 * u_max;
            lo *= q_lo;
            hi *= q_hi;
            let inside = |v: f64| (MARGIN * BATCH_LO..=BATCH_HI / MARGIN).contains(&v);
            if !(inside(q_lo) && inside(q_hi) && inside(lo) && inside(hi)) {
                return false;
            }
        }
        true
    }

    /// How many conjugate pole pairs and how many real poles the form has.
    pub fn poles(&self) -> (usize, usize) {
        (self.pairs, self.singles)
    }

    /// H(iω) at every `omega` (rad/s) into `h`, one instruction-set dispatch for all;
    /// `false` if a value is not finite.
    fn eval_dispatch(&self, omega: &[f64], h: &mut [C64]) -> bool {
        pulp::Arch::new().dispatch(Eval { pr: self, omega, h })
    }

    /// H(iω) at every `omega` (rad/s) into `h` (cleared first); an `Err` if a value is not
    /// finite (a pole on the imaginary axis at a requested frequency).
    pub fn eval_into(&self, omega: &[f64], h: &mut Vec<C64>) -> Result<()> {
        h.clear();
        h.resize(omega.len(), C64::new(0.0, 0.0));
        if !self.eval_dispatch(omega, h) {
            return Err(untrusted(
                "a value is not finite (a pole at a requested frequency)",
            ));
        }
        Ok(())
    }
}

/// The evaluation of one design over its frequencies, as pulp's dispatch op.
struct Eval<'a> {
    pr: &'a PoleResidue,
    omega: &'a [f64],
    h: &'a mut [C64],
}

impl pulp::WithSimd for Eval<'_> {
    /// Whether every value is finite.
    type Output = bool;

    // `#[inline(always)]` down to the kernel: the whole loop over blocks is compiled inside
    // pulp's target-feature function (a closure would be compiled for the baseline), once
    // per number of pairs (a constant: the pairs' lanes stay in registers).
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> bool {
        let Eval { pr, omega, h } = self;
        match (pr.pairs, pr.batchable(omega)) {
            (0, _) => blocks::<0, false>(pr, omega, h),
            (1, _) => blocks::<1, false>(pr, omega, h),
            (2, true) => blocks::<2, true>(pr, omega, h),
            (2, false) => blocks::<2, false>(pr, omega, h),
            (3, true) => blocks::<3, true>(pr, omega, h),
            (3, false) => blocks::<3, false>(pr, omega, h),
            (_, true) => blocks::<MAX_N, true>(pr, omega, h),
            (_, false) => blocks::<MAX_N, false>(pr, omega, h),
        }
    }
}

/// H(iω) at every `omega` into `h`, [`LANES`] at a time, for a form of `P` pairs; whether
/// every value is finite.
#[inline(always)]
fn blocks<const P: usize, const BATCH: bool>(
    pr: &PoleResidue,
    omega: &[f64],
    h: &mut [C64],
) -> bool {
    debug_assert_eq!(pr.pairs, P);
    let mut re = [0.0; LANES];
    let mut im = [0.0; LANES];
    // 0 for a finite value, NaN otherwise ([`zero_if_finite`]), summed per lane.
    let mut bad = [0.0; LANES];
    for (wc, hc) in omega.chunks(LANES).zip(h.chunks_mut(LANES)) {
        let mut w = [wc[wc.len() - 1]; LANES];
        w[..wc.len()].copy_from_slice(wc);
        block::<P, BATCH>(pr, &w, &mut re, &mut im);
        for j in 0..LANES {
            bad[j] += zero_if_finite(re[j]) + zero_if_finite(im[j]);
        }
        // A whole block as a fixed-size array (the interleaving vectorised, no bounds
        // checks), the tail value by value.
        if let Ok(hc) = <&mut [C64; LANES]>::try_from(&mut *hc) {
            for j in 0..LANES {
                hc[j] = C64::new(re[j], im[j]);
            }
        } else {
            for (j, hj) in hc.iter_mut().enumerate() {
                *hj = C64::new(re[j], im[j]);
            }
        }
    }
    bad.iter().all(|&b| b == 0.0)
}

/// 0 for a finite x, NaN for an infinite or NaN one (x − x).
#[inline(always)]
#[allow(clippy::eq_op)]
fn zero_if_finite(x: f64) -> f64 {
    x - x
}

/// The window [2⁻⁶⁰⁰, 2⁶⁰⁰] inside which the pairs' divisions are batched
/// ([`reciprocals`]): with every denominator and every prefix product of them in it, every
/// intermediate of the batched form (products of numbers in it, reciprocals of them) is a
/// normal number, so its only errors are roundings.
const BATCH_LO: f64 = f64::from_bits((1023 - 600) << 52);
const BATCH_HI: f64 = f64::from_bits((1023 + 600) << 52);

/// `1/q[k][j]` for `P` denominators per lane by Montgomery's trick: one division of the
/// product of the P denominators, then each reciprocal by products,
/// `1/q_k = (1/(q_0⋯q_{P−1}))·(q_{k+1}⋯q_{P−1})·(q_0⋯q_{k−1})`: 1 division and 3(P − 1)
/// products per lane instead of P divisions. With every q and every prefix product in
/// [`BATCH_LO`, `BATCH_HI`] (the caller's guard, [`PoleResidue::batchable`]) each result is
/// within 2P − 1 roundings, (2P − 1)·2⁻⁵³ ≤ 7.8e-16 relative for P ≤ 4, of 1/q (a plain
/// division is within one).
#[inline(always)]
fn reciprocals<const P: usize>(q: &[[f64; LANES]; P], inv: &mut [[f64; LANES]; P]) {
    if P == 0 {
        return;
    }
    // pre[k] = q_0 ⋯ q_k.
    let mut pre = [[0.0; LANES]; P];
    pre[0] = q[0];
    for k in 1..P {
        for j in 0..LANES {
            pre[k][j] = pre[k - 1][j] * q[k][j];
        }
    }
    // t = 1/(q_0 ⋯ q_k) going down k.
    let mut t = [0.0; LANES];
    for j in 0..LANES {
        t[j] = 1.0 / pre[P - 1][j];
    }
    for k in (1..P).rev() {
        for j in 0..LANES {
            inv[k][j] = t[j] * pre[k - 1][j];
            t[j] *= q[k][j];
        }
    }
    inv[0] = t;
}

/// H(iω) at [`LANES`] frequencies of a form of `P` pairs: the pairs' divisions batched per
/// lane ([`reciprocals`]) when `BATCH`, else one division per pair and lane.
#[inline(always)]
fn block<const P: usize, const BATCH: bool>(
    p: &PoleResidue,
    w: &[f64; LANES],
    re: &mut [f64; LANES],
    im: &mut [f64; LANES],
) {
    let mut w2 = [0.0; LANES];
    for j in 0..LANES {
        w2[j] = w[j] * w[j];
    }
    let mut d = [[0.0; LANES]; P];
    let mut q = [[0.0; LANES]; P];
    for k in 0..P {
        let (s, e2) = (p.s[k], p.e2[k]);
        for j in 0..LANES {
            d[k][j] = s - w2[j];
            q[k][j] = d[k][j].mul_add(d[k][j], e2 * w2[j]);
        }
    }
    let mut inv = [[0.0; LANES]; P];
    if BATCH {
        reciprocals::<P>(&q, &mut inv);
    } else {
        for k in 0..P {
            for j in 0..LANES {
                inv[k][j] = 1.0 / q[k][j];
            }
        }
    }
    let mut acc = [0.0; LANES];
    *re = [p.d; LANES];
    for k in 0..P {
        let (a, be, ae, b) = (p.a[k], p.be[k], p.ae[k], p.b[k]);
        for j in 0..LANES {
            let d = d[k][j];
            re[j] = a.mul_add(d, -(be * w2[j])).mul_add(inv[k][j], re[j]);
            acc[j] = b.mul_add(d, ae).mul_add(inv[k][j], acc[j]);
        }
    }
    for j in 0..LANES {
        im[j] = acc[j] * w[j];
    }
    for k in 0..p.singles {
        let (lr, li, rr, ri) = (p.l_re[k], p.l_im[k], p.r_re[k], p.r_im[k]);
        for j in 0..LANES {
            // r / (iω − λ) = r · conj(q) / |q|²,   q = −λ_re + i(ω − λ_im)
            let qr = -lr;
            let qi = w[j] - li;
            let inv = 1.0 / qr.mul_add(qr, qi * qi);
            re[j] = rr.mul_add(qr, ri * qi).mul_add(inv, re[j]);
            im[j] = ri.mul_add(qr, -(rr * qi)).mul_add(inv, im[j]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SplitMix64 in [0, 1) (the tests' generator; any fixed stream would do).
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            crate::testing::uniform(&mut self.0)
        }
        fn c(&mut self) -> C64 {
            C64::new(2.0 * self.next() - 1.0, 2.0 * self.next() - 1.0)
        }
    }

    fn max_abs(x: &[C64]) -> f64 {
        x.iter().fold(0.0f64, |m, v| m.max(v.norm()))
    }

    /// Random complex symmetric N × N (as Z(iω) = K − ω²M + iωC is) and random right-hand
    /// sides: the partial-pivot solve equals the complete-pivot LU's to 1e-12 of |x| (both
    /// backward stable; the matrices' condition numbers stay below ~1e3 here, so the two
    /// agree to ~κ·ε ≈ 1e-13), and its residual is at rounding, ‖Ax − b‖ ≤ 1e-13 ‖A‖‖x‖.
    fn partial_equals_complete<const N: usize>(rng: &mut Rng) {
        for _ in 0..200 {
            let mut a = [[C64::new(0.0, 0.0); N]; N];
            for i in 0..N {
                for j in i..N {
                    let v = rng.c();
                    a[i][j] = v;
                    a[j][i] = v;
                }
                a[i][i] += C64::new(1.5, 0.0);
            }
            let b: [C64; N] = std::array::from_fn(|_| rng.c());
            let Some(x) = Lu::<N>::new(a).solve(b) else {
                continue;
            };
            let y = solve_partial(a, b).expect("a nonsingular matrix");
            let diff: Vec<C64> = (0..N).map(|i| x[i] - y[i]).collect();
            assert!(max_abs(&diff) <= 1e-12 * max_abs(&x), "{x:?} vs {y:?}");
            let r = mat_vec(&a, &y);
            let res: Vec<C64> = (0..N).map(|i| r[i] - b[i]).collect();
            let na = max_abs(&a.iter().flatten().copied().collect::<Vec<_>>());
            assert!(max_abs(&res) <= 1e-13 * na * max_abs(&y) * N as f64);
        }
    }

    #[test]
    fn the_partial_pivot_solve_equals_the_complete_pivot_lu() {
        let mut rng = Rng(7);
        partial_equals_complete::<1>(&mut rng);
        partial_equals_complete::<2>(&mut rng);
        partial_equals_complete::<3>(&mut rng);
        partial_equals_complete::<4>(&mut rng);
    }

    /// A hand 3 × 3 case whose first pivot must be swapped (a_00 = 0): x = (1, −2i, 3) and
    /// b = A x formed exactly (small integers), so x comes back to rounding (1e-15).
    #[test]
    fn the_partial_pivot_solve_of_a_hand_3x3_case() {
        let c = |re: f64, im: f64| C64::new(re, im);
        let a = [
            [c(0.0, 0.0), c(2.0, 1.0), c(1.0, 0.0)],
            [c(2.0, 1.0), c(4.0, 0.0), c(0.0, -1.0)],
            [c(1.0, 0.0), c(0.0, -1.0), c(3.0, 2.0)],
        ];
        let x = [c(1.0, 0.0), c(0.0, -2.0), c(3.0, 0.0)];
        let b = mat_vec(&a, &x);
        // b = (5 − 4i, 2 − 10i, 8 + 6i) by hand.
        assert_eq!(b, [c(5.0, -4.0), c(2.0, -10.0), c(8.0, 6.0)]);
        let y = solve_partial(a, b).unwrap();
        for i in 0..3 {
            assert!((y[i] - x[i]).norm() <= 1e-15 * 3.0, "{y:?}");
        }
    }

    /// Singular, NaN and infinite matrices are refused (the caller's cue for the complete
    /// pivot LU, which refuses them too), never a non-finite x.
    #[test]
    fn the_partial_pivot_solve_refuses_what_it_cannot_solve() {
        let c = |re: f64| C64::new(re, 0.0);
        let b = [c(1.0), c(1.0)];
        assert!(solve_partial([[c(1.0), c(2.0)], [c(2.0), c(4.0)]], b).is_none());
        assert!(solve_partial([[c(0.0); 2]; 2], b).is_none());
        assert!(solve_partial([[c(f64::NAN), c(1.0)], [c(1.0), c(1.0)]], b).is_none());
        assert!(solve_partial([[c(f64::INFINITY), c(1.0)], [c(1.0), c(1.0)]], b).is_none());
        assert!(Lu::<2>::new([[c(1.0), c(2.0)], [c(2.0), c(4.0)]])
            .solve(b)
            .is_none());
    }

    /// The batched reciprocals equal plain divisions to 1e-15 relative (their bound is
    /// (2P − 1)·2⁻⁵³ ≤ 7.8e-16 from 1/q, a plain division's 1.1e-16 more) at P = 1 … 4 over
    /// denominators spread across 1e-40 … 1e40.
    fn batched_equals_plain<const P: usize>(rng: &mut Rng) {
        for _ in 0..500 {
            let mut q = [[0.0; LANES]; P];
            for row in q.iter_mut() {
                for v in row.iter_mut() {
                    *v = 10f64.powf(80.0 * rng.next() - 40.0);
                }
            }
            let mut inv = [[0.0; LANES]; P];
            reciprocals::<P>(&q, &mut inv);
            for k in 0..P {
                for j in 0..LANES {
                    let plain = 1.0 / q[k][j];
                    assert!(((inv[k][j] - plain) / plain).abs() <= 1e-15);
                }
            }
        }
    }

    #[test]
    fn the_batched_divisions_equal_plain_ones() {
        let mut rng = Rng(11);
        batched_equals_plain::<1>(&mut rng);
        batched_equals_plain::<2>(&mut rng);
        batched_equals_plain::<3>(&mut rng);
        batched_equals_plain::<4>(&mut rng);
    }

    /// A form of three pairs with given |λ|² and E² (A, B, d arbitrary).
    fn form(s: [f64; 3], e2: [f64; 3]) -> PoleResidue {
        let mut p = PoleResidue::empty(0.25);
        p.pairs = 3;
        for k in 0..3 {
            let (aa, bb, e) = (1.0 + k as f64, 0.5 - k as f64, e2[k].sqrt());
            p.s[k] = s[k];
            p.e2[k] = e2[k];
            p.a[k] = aa;
            p.be[k] = bb * e;
            p.ae[k] = aa * e;
            p.b[k] = bb;
        }
        p
    }

    /// The batched kernel against the plain one on a rig-like form (poles at 3, 10 and
    /// 40 Hz, ζ = 2 %, 5 %, 1 %) over 0 … 100 Hz: to 1e-14 of the largest |H| (each term's
    /// reciprocal within 1e-15 relative, three terms); and the guard: an undamped pair (its
    /// denominator's minimum is 0) or an extreme scale (|λ|² = 1e200: q ~ 1e400 would
    /// overflow the product) is not batched, and then the kernel is the plain one, bit for bit.
    #[test]
    fn the_batched_kernel_equals_the_plain_one_and_its_guard_refuses_extremes() {
        let pole = |f: f64, z: f64| {
            let w = std::f64::consts::TAU * f;
            (w * w, 4.0 * z * z * w * w)
        };
        let (p1, p2, p3) = (pole(3.0, 0.02), pole(10.0, 0.05), pole(40.0, 0.01));
        let pr = form([p1.0, p2.0, p3.0], [p1.1, p2.1, p3.1]);
        let omega: Vec<f64> = (0..=501)
            .map(|i| std::f64::consts::TAU * 100.0 * i as f64 / 501.0)
            .collect();
        assert!(pr.batchable(&omega));
        let mut fast = vec![C64::new(0.0, 0.0); omega.len()];
        let mut plain = fast.clone();
        assert!(blocks::<3, true>(&pr, &omega, &mut fast));
        assert!(blocks::<3, false>(&pr, &omega, &mut plain));
        let diff: Vec<C64> = fast.iter().zip(&plain).map(|(a, b)| a - b).collect();
        assert!(max_abs(&diff) <= 1e-14 * max_abs(&plain));
        assert!(fast != plain, "the batched path ran (its roundings differ)");
        // The dispatch takes the batched path here.
        let mut h = Vec::new();
        pr.eval_into(&omega, &mut h).unwrap();
        assert_eq!(h, fast);

        for pr in [
            form([p1.0, p2.0, p3.0], [p1.1, 0.0, p3.1]),
            form([p1.0, 1e200, p3.0], [p1.1, 1e190, p3.1]),
        ] {
            assert!(!pr.batchable(&omega));
            let mut plain = vec![C64::new(0.0, 0.0); omega.len()];
            let finite = blocks::<3, false>(&pr, &omega, &mut plain);
            let mut h = Vec::new();
            assert_eq!(pr.eval_into(&omega, &mut h).is_ok(), finite);
            if finite {
                assert_eq!(h, plain);
            }
        }
    }
}
