//! The frequency-response plan: set up once (reduce, choose the path, precompute), evaluate
//! many frequencies cheaply, in parallel chunks.

use std::borrow::Cow;
use std::sync::Arc;

use rayon::prelude::*;

use super::component::ComponentPlan;
use super::direct::{DirectPlan, Row};
use super::modal::ModalPlan;
use super::small::{SmallPlan, MAX_N};
use super::{as_uninit, write_slice, Channel, FrequencyResponse, Uninit, C64};
use crate::error::{Error, Result};
use crate::system::{LinearModel, Reduced};

/// Which algorithm evaluates the frequency response.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Choose: the small-system path for at most 8 reduced coordinates; otherwise the
    /// component-mode path when the model has its structure and the dense system per
    /// frequency is at most half the model (and it is accepted); otherwise the modal path for
    /// sweeps of at least 3·n points (when it is accepted), else the direct path.
    #[default]
    Auto,
    /// The equilibrated, pivoted LU per frequency (the reference algorithm).
    Direct,
    /// The fixed-size, vectorised LDLᵀ (at most 8 reduced coordinates; else direct).
    Small,
    /// The sum over poles of the first-order system (falls back to direct when refused).
    Modal,
    /// Exact elimination of the coordinates that carry only their own mass, spring and damper
    /// (fuselage modal coordinates) and a small dense solve per frequency (see
    /// `frf/component.rs`; falls back to direct when the model lacks the structure).
    ComponentModes,
}

/// The path that produced a result.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Path {
    /// [`Method::Small`]: fixed-size LDLᵀ, guarded, pivoted LU for refused points.
    #[serde(rename = "small-direct")]
    SmallDirect,
    /// [`Method::Direct`].
    #[serde(rename = "direct")]
    Direct,
    /// [`Method::Modal`]: `H = D + Σ r_k/(iω − λ_k)`; points within a pole's resolution by
    /// the direct path.
    #[serde(rename = "modal")]
    Modal,
    /// [`Method::ComponentModes`]: coordinates with only their own mass, spring and damper
    /// eliminated exactly, `|R| + r` unknowns per frequency; refused points by the direct path.
    #[serde(rename = "component-modes")]
    ComponentModes,
}

impl Path {
    /// The name used in JSON: `small-direct`, `direct`, `modal` or `component-modes`.
    pub fn as_str(self) -> &'static str {
        match self {
            Path::SmallDirect => "small-direct",
            Path::Direct => "direct",
            Path::Modal => "modal",
            Path::ComponentModes => "component-modes",
        }
    }
}

/// Which path produced a frequency response, and why (including a refused path's reason).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MethodUsed {
    /// The path.
    pub path: Path,
    /// Why it was chosen, e.g. `"3 reduced coordinates ≤ 8"` or `"modal refused: …"`.
    pub reason: String,
}

/// Options of [`super::frequency_response_with`] and [`FrfPlan::new`].
#[derive(Debug, Clone, PartialEq)]
pub struct FrfOptions {
    /// The algorithm (default [`Method::Auto`]).
    pub method: Method,
    /// Evaluate frequency chunks on rayon's pool (default true). Results are the same bit
    /// for bit either way: each point is computed by the same code whatever the chunking.
    pub parallel: bool,
    /// How many frequencies will be evaluated (for [`Method::Auto`]'s choice; `None`: many).
    pub points_hint: Option<usize>,
}

impl Default for FrfOptions {
    fn default() -> Self {
        FrfOptions {
            method: Method::Auto,
            parallel: true,
            points_hint: None,
        }
    }
}

/// The modal sum must agree with the direct solve to this fraction of the channel's largest
/// |H| at the check points: a factor 3 inside the 1e-9 the paths promise, for the points
/// between the checks.
const CHECK_TOL: f64 = 3e-10;

/// Frequencies per parallel task (a multiple of the small path's lanes).
const CHUNK: usize = 4096;

#[derive(Debug, Clone)]
enum Kind {
    Small(SmallPlan),
    Direct,
    Modal(ModalPlan),
    Component(ComponentPlan),
}

/// A frequency-response evaluation set up once for a model and its channels.
///
/// ```
/// use aris::frf::{FrfOptions, FrfPlan};
/// let model = aris::problems::sdof(2.0, 800.0, 4.0);
/// let plan = FrfPlan::new(&model, &[(0, 0)], &FrfOptions::default()).unwrap();
/// let mut out = vec![Vec::new()];
/// plan.eval_into(&[1.0, 2.0, 3.0], &mut out).unwrap();
/// assert_eq!(out[0].len(), 3);
/// assert_eq!(plan.method().path.as_str(), "small-direct");
/// ```
#[derive(Debug, Clone)]
pub struct FrfPlan {
    names: Vec<(String, String, String)>,
    n: usize,
    direct: DirectPlan,
    kind: Kind,
    used: MethodUsed,
    parallel: bool,
}

impl FrfPlan {
    /// Reduces the model, chooses the path and precomputes it for the `(output, input)` pairs.
    pub fn new(model: &LinearModel, pairs: &[(usize, usize)], opts: &FrfOptions) -> Result<Self> {
        // The unit-weight patterns are built only if a path that reads them is tried (not
        // when the component-mode path takes the model: it never reads them).
        let r = model.reduce_with(false)?;
        Self::build(model, Cow::Owned(r), pairs, opts)
    }

    /// As [`FrfPlan::new`], from an already reduced model.
    pub fn from_reduced(
        model: &LinearModel,
        r: &Reduced,
        pairs: &[(usize, usize)],
        opts: &FrfOptions,
    ) -> Result<Self> {
        Self::build(model, Cow::Borrowed(r), pairs, opts)
    }

    /// [`FrfPlan::from_reduced`]; an owned `r` is [`FrfPlan::new`]'s `reduce_with(false)`,
    /// whose patterns are completed, exactly as `reduce()` makes them, after the
    /// component-mode path (which does not read them) and before any path that does.
    fn build(
        model: &LinearModel,
        mut r: Cow<'_, Reduced>,
        pairs: &[(usize, usize)],
        opts: &FrfOptions,
    ) -> Result<Self> {
        let (no, ni) = (model.outputs().len(), model.inputs().len());
        for &(o, i) in pairs {
            if o >= no || i >= ni {
                return Err(Error::InvalidArgument {
                    what: format!("channel (output #{o}, input #{i})"),
                    expected: format!("an output below {no} and an input below {ni}"),
                });
            }
        }
        let names = pairs
            .iter()
            .map(|&(o, i)| {
                let out = &model.outputs()[o];
                (
                    out.name.clone(),
                    model.inputs()[i].name.clone(),
                    out.unit.clone(),
                )
            })
            .collect();
        let mut slots: Vec<usize> = Vec::new();
        let channels: Vec<(usize, Row)> = pairs
            .iter()
            .map(|&(o, i)| {
                let s = slots.iter().position(|&x| x == i).unwrap_or_else(|| {
                    slots.push(i);
                    slots.len() - 1
                });
                (s, Row::of(&r.outputs[o]))
            })
            .collect();
        let direct = DirectPlan::new(&r, &slots, channels);
        let n = direct.n;
        let small = |d: &DirectPlan| {
            Kind::Small(SmallPlan::new(
                n,
                &d.k,
                &d.m,
                &d.c,
                d.inputs.clone(),
                d.channels.clone(),
            ))
        };
        let mut plan = FrfPlan {
            names,
            n,
            kind: Kind::Direct,
            used: MethodUsed {
                path: Path::Direct,
                reason: String::new(),
            },
            direct,
            parallel: opts.parallel,
        };
        let mut refused_component = None;
        if opts.method == Method::ComponentModes
            || (opts.method == Method::Auto && n > MAX_N && opts.points_hint.is_none_or(|p| p >= 8))
        {
            // Whether the path pays is asked before its set-up check, so a model where it does
            // not pay costs only the grouping of its elements.
            match ComponentPlan::new(model, &plan.direct, opts.parallel) {
                Ok(c) if opts.method == Method::Auto && !c.pays() => {
                    refused_component = Some(format!(
                        "component modes do not pay: {} unknowns per frequency > {n}/2",
                        c.size()
                    ))
                }
                Ok(c) => match c.check(&plan.direct) {
                    Ok(()) => {
                        let why = if opts.method == Method::ComponentModes {
                            "requested".to_string()
                        } else {
                            format!("{} unknowns per frequency ≤ {n}/2", c.size())
                        };
                        plan.used = MethodUsed {
                            path: Path::ComponentModes,
                            reason: format!(
                                "{why}; {}, checked by its residual in the full system",
                                c.describe()
                            ),
                        };
                        plan.kind = Kind::Component(c);
                        return Ok(plan);
                    }
                    Err(e) => refused_component = Some(format!("component modes refused: {e}")),
                },
                Err(e) => refused_component = Some(format!("component modes refused: {e}")),
            }
        }
        if let Cow::Owned(r) = &mut r {
            model.fill_patterns(r);
        }
        let r: &Reduced = &r;
        let try_modal = |plan: &mut FrfPlan, why: &str| match plan.modal(model, r, pairs) {
            Ok(m) => {
                let reason = format!("{why}; {}, checked against the direct solve", m.describe());
                plan.kind = Kind::Modal(m);
                plan.used = MethodUsed {
                    path: Path::Modal,
                    reason,
                };
            }
            Err(e) => plan.used.reason = format!("modal refused: {e}"),
        };
        match opts.method {
            Method::ComponentModes => {
                plan.used.reason = refused_component.clone().unwrap_or_default();
            }
            Method::Direct => plan.used.reason = "requested".into(),
            Method::Small if n <= MAX_N => {
                plan.kind = small(&plan.direct);
                plan.used = MethodUsed {
                    path: Path::SmallDirect,
                    reason: "requested".into(),
                };
            }
            Method::Small => {
                plan.used.reason = format!("small path refused: {n} reduced coordinates > {MAX_N}")
            }
            Method::Modal => try_modal(&mut plan, "requested"),
            Method::Auto if n <= MAX_N => {
                plan.kind = small(&plan.direct);
                plan.used = MethodUsed {
                    path: Path::SmallDirect,
                    reason: format!("{n} reduced coordinates ≤ {MAX_N}"),
                };
            }
            Method::Auto => match opts.points_hint {
                Some(p) if p < 3 * n => {
                    plan.used.reason = format!(
                        "{p} frequencies < 3 × {n} reduced coordinates: an eigendecomposition \
                         would cost more than it saves"
                    )
                }
                _ => try_modal(&mut plan, &format!("{n} reduced coordinates > {MAX_N}")),
            },
        }
        if opts.method == Method::Auto {
            if let Some(why) = refused_component {
                plan.used.reason = format!("{why}; {}", plan.used.reason);
            }
        }
        Ok(plan)
    }

    /// The modal plan, checked against the direct solve at [`ModalPlan::check_omegas`]: just
    /// above the lowest pole and at the pole the a-posteriori indicator `κ(λ)·η` finds worst
    /// (the second-order form; up to 8 poles spread over the band for the others), to
    /// [`CHECK_TOL`] of the largest |H| of the check points per channel.
    fn modal(
        &self,
        model: &LinearModel,
        r: &Reduced,
        pairs: &[(usize, usize)],
    ) -> std::result::Result<ModalPlan, String> {
        ModalPlan::new(model, r, pairs, &|m: &ModalPlan| {
            self.agrees(m, &m.check_omegas())
        })
    }

    /// Whether the modal sum agrees with the direct path at `omegas` (rad/s), to [`CHECK_TOL`] of the
    /// channel's largest |H| there (or `scale` if given). Points the direct path finds
    /// singular are skipped.
    fn agrees(&self, m: &ModalPlan, omegas: &[f64]) -> std::result::Result<(), String> {
        self.agrees_scaled(m, omegas, None)
    }

    fn agrees_scaled(
        &self,
        m: &ModalPlan,
        omegas: &[f64],
        scale: Option<&[f64]>,
    ) -> std::result::Result<(), String> {
        self.agrees_with(&|w, h| m.eval_point(w, h), "modal sum", omegas, scale)
    }

    /// Whether a path's point evaluation (`eval(ω, h)`, `false` = refused, skipped) agrees
    /// with the direct solve at `omegas` to [`CHECK_TOL`] of `scale` (or the channel's
    /// largest |H| there).
    fn agrees_with(
        &self,
        eval: &(dyn Fn(f64, &mut [C64]) -> bool + Sync),
        what: &str,
        omegas: &[f64],
        scale: Option<&[f64]>,
    ) -> std::result::Result<(), String> {
        let nch = self.names.len();
        // The check points are independent: evaluated over rayon's pool (each point by the
        // same code, so the verdict does not depend on the threads).
        let pts: Vec<(f64, Vec<C64>, Vec<C64>)> = omegas
            .par_iter()
            .filter_map(|&w| {
                let mut wk = self.direct.work();
                let (mut hd, mut hm) =
                    (vec![C64::new(0.0, 0.0); nch], vec![C64::new(0.0, 0.0); nch]);
                self.direct.eval_point(&mut wk, w, &mut hd).ok()?;
                eval(w, &mut hm).then_some((w, hd, hm))
            })
            .collect();
        for ch in 0..nch {
            let s = match scale {
                Some(s) => s[ch],
                None => pts.iter().map(|p| p.1[ch].norm()).fold(0.0, f64::max),
            };
            for (w, d, mm) in &pts {
                let err = (d[ch] - mm[ch]).norm();
                let ok = err <= CHECK_TOL * s || err == 0.0;
                if !ok {
                    return Err(format!(
                        "the {what} of {} → {} differs from the direct solve by {:.1e} of \
                         the channel's size at {:.6e} Hz",
                        self.names[ch].1,
                        self.names[ch].0,
                        err / s,
                        w / std::f64::consts::TAU
                    ));
                }
            }
        }
        Ok(())
    }

    /// The path this plan evaluates by, and why.
    pub fn method(&self) -> &MethodUsed {
        &self.used
    }

    /// Number of channels (the pairs given).
    pub fn n_channels(&self) -> usize {
        self.names.len()
    }

    /// Number of reduced coordinates (constraints eliminated).
    pub fn n_coordinates(&self) -> usize {
        self.n
    }

    /// Evaluates every channel at `frequencies_hz`: `out[ch]` is resized to the number of
    /// frequencies and filled with H (written once, never zero-filled first: a vector's
    /// capacity is reused, a fresh one is allocated and its pages first touched by the
    /// threads that compute them). On an error the vectors are left empty. Returns the path used: the plan's, or the direct path
    /// when the modal sum fails its check against the direct solve at three points of this
    /// sweep (the frequency nearest the worst pole by `κ(λ)·η`, or first, middle and last for a
    /// form without that indicator; 3e-10 of the channel's largest |H| over the sweep).
    ///
    /// Errors as [`super::frequency_response`]: `SingularSystem` at the first (lowest-index)
    /// singular frequency, `Untrusted` for an overflow, `InvalidArgument` for a non-finite
    /// frequency or a wrong number of output vectors.
    pub fn eval_into(&self, frequencies_hz: &[f64], out: &mut [Vec<C64>]) -> Result<MethodUsed> {
        if out.len() != self.names.len() {
            return Err(Error::InvalidArgument {
                what: format!("{} output vectors", out.len()),
                expected: format!("one per channel ({})", self.names.len()),
            });
        }
        let nf = frequencies_hz.len();
        let scale2 = {
            let mut slots: Vec<Uninit<'_>> = out
                .iter_mut()
                .map(|v| {
                    v.clear();
                    v.reserve(nf);
                    &mut v.spare_capacity_mut()[..nf]
                })
                .collect();
            // Each chunk checks its own frequencies are finite (in parallel, while they are
            // in cache); a non-finite frequency anywhere is reported before any other error.
            self.run(&self.kind, frequencies_hz, &mut slots)
                .map_err(|e| non_finite(frequencies_hz).unwrap_or(e))?
        };
        for v in out.iter_mut() {
            // SAFETY: `run` returned Ok, so every chunk of every path wrote every element
            // `0..nf` of every channel (each path's `eval_chunk` contract: the small and modal
            // kernels store every lane of every block, refused points are stored again by the
            // direct path, the direct and component paths store every point; tested with
            // NaN-poisoned reused buffers in tests/frf_outputs.rs). On an error `run` returns early
            // and the vectors stay empty (length 0, set by `clear`).
            unsafe { v.set_len(nf) };
        }
        let Kind::Modal(m) = &self.kind else {
            return Ok(self.used.clone());
        };
        if nf == 0 {
            return Ok(self.used.clone());
        }
        // The kernel's largest |H|² (a pass over the output only where squaring could have
        // overflowed or lost precision).
        let scale: Vec<f64> = out
            .iter()
            .zip(&scale2)
            .map(|(v, &s2)| {
                if (1e-290..=1e290).contains(&s2) {
                    s2.sqrt()
                } else {
                    v.iter().map(|h| h.norm()).fold(0.0, f64::max)
                }
            })
            .collect();
        // One point where the modal sum is most likely off (the sweep's frequency nearest the
        // worst pole by κ(λ)·η), or first, middle and last when the form has no indicator.
        let mut idx = match m.worst_omega() {
            Some(wk) => {
                let mut best = 0;
                for (p, f) in frequencies_hz.iter().enumerate() {
                    let w = std::f64::consts::TAU * f;
                    if (w - wk).abs() < (std::f64::consts::TAU * frequencies_hz[best] - wk).abs() {
                        best = p;
                    }
                }
                vec![best]
            }
            None => vec![0, nf / 2, nf - 1],
        };
        idx.dedup();
        let omegas: Vec<f64> = idx
            .iter()
            .map(|&i| std::f64::consts::TAU * frequencies_hz[i])
            .collect();
        match self.agrees_scaled(m, &omegas, Some(&scale)) {
            Ok(()) => Ok(self.used.clone()),
            Err(why) => {
                let direct = {
                    let mut slots: Vec<Uninit<'_>> = out.iter_mut().map(|v| as_uninit(v)).collect();
                    self.run(&Kind::Direct, frequencies_hz, &mut slots)
                };
                if let Err(e) = direct {
                    // As for the first evaluation: an error leaves the vectors empty.
                    out.iter_mut().for_each(Vec::clear);
                    return Err(e);
                }
                Ok(MethodUsed {
                    path: Path::Direct,
                    reason: format!("modal refused for this sweep: {why}"),
                })
            }
        }
    }

    /// One frequency, every channel, on the calling thread (for searches such as
    /// [`super::peak`]).
    pub fn eval_point(&self, frequency_hz: f64, h: &mut [C64]) -> Result<()> {
        let mut out: Vec<Vec<C64>> = vec![Vec::new(); self.names.len()];
        let one = [frequency_hz];
        if !frequency_hz.is_finite() || h.len() != self.names.len() {
            return Err(Error::InvalidArgument {
                what: format!("frequency {frequency_hz} Hz, {} outputs", h.len()),
                expected: format!("a finite frequency and {} outputs", self.names.len()),
            });
        }
        for v in out.iter_mut() {
            v.push(C64::new(0.0, 0.0));
        }
        {
            let mut slices: Vec<Uninit<'_>> = out.iter_mut().map(|v| as_uninit(v)).collect();
            self.chunk(&self.kind, &one, &mut slices)?;
        }
        for (hc, v) in h.iter_mut().zip(&out) {
            *hc = v[0];
        }
        Ok(())
    }

    /// Evaluates into `out` in chunks of [`CHUNK`] frequencies, over rayon's pool when
    /// `parallel`; the error of the lowest-index failing chunk is returned, else the modal
    /// path's largest `|H|²` per channel.
    fn run(&self, kind: &Kind, freqs: &[f64], out: &mut [Uninit<'_>]) -> Result<Vec<f64>> {
        let nchunks = freqs.len().div_ceil(CHUNK);
        let mut per: Vec<Vec<Uninit<'_>>> = (0..nchunks)
            .map(|_| Vec::with_capacity(out.len()))
            .collect();
        for v in out.iter_mut() {
            for (c, s) in v.chunks_mut(CHUNK).enumerate() {
                per[c].push(s);
            }
        }
        let results: Vec<Result<Vec<f64>>> = if self.parallel && nchunks > 1 {
            per.into_par_iter()
                .zip(freqs.par_chunks(CHUNK))
                .map(|(mut o, f)| self.chunk(kind, f, &mut o))
                .collect()
        } else {
            per.into_iter()
                .zip(freqs.chunks(CHUNK))
                .map(|(mut o, f)| self.chunk(kind, f, &mut o))
                .collect()
        };
        let mut scale2 = vec![0.0_f64; out.len()];
        for r in results {
            for (s, c) in scale2.iter_mut().zip(r?) {
                *s = s.max(c);
            }
        }
        Ok(scale2)
    }

    /// One chunk: `out[ch][p]` for the frequencies `freqs[p]`, every element written when it
    /// returns Ok; returns the modal path's largest `|H|²` per channel (zeros for the other
    /// paths).
    fn chunk(&self, kind: &Kind, freqs: &[f64], out: &mut [Uninit<'_>]) -> Result<Vec<f64>> {
        if let Some(e) = non_finite(freqs) {
            return Err(e);
        }
        // Fresh output pages faulted in by one call per channel on the thread that is about to
        // write them (contents unchanged; see `time::pages`). The component path writes its
        // blocks in parallel itself (first touch by the writing thread).
        if !matches!(kind, Kind::Component(_)) {
            for o in out.iter_mut() {
                crate::time::pages::prefault(o);
            }
        }
        let nch = self.names.len();
        let mut scale2 = vec![0.0_f64; nch];
        let mut wk = self.direct.work();
        let mut hp = vec![C64::new(0.0, 0.0); nch];
        let tau = std::f64::consts::TAU;
        match kind {
            Kind::Direct => {
                for (p, &f) in freqs.iter().enumerate() {
                    self.direct.eval_point(&mut wk, tau * f, &mut hp)?;
                    self.store(out, p, f, &hp)?;
                }
            }
            Kind::Modal(m) => {
                let mut refused = Vec::new();
                m.eval_chunk(freqs, out, &mut refused, &mut scale2);
                for p in refused {
                    self.direct.eval_point(&mut wk, tau * freqs[p], &mut hp)?;
                    self.store(out, p, freqs[p], &hp)?;
                    for (s2, h) in scale2.iter_mut().zip(&hp) {
                        *s2 = s2.max(h.norm_sqr());
                    }
                }
            }
            Kind::Component(c) => {
                let omega: Vec<f64> = freqs.iter().map(|&f| tau * f).collect();
                let mut refused = Vec::new();
                let bad = c.eval_chunk(&omega, out, &mut refused);
                // Every point is checked for overflow as every path's are: the accepted ones
                // by the component path as it writes them, the refused ones here.
                if let Some((p, _)) = bad {
                    for (h, o) in hp.iter_mut().zip(out.iter()) {
                        // SAFETY: point p was accepted, so every channel's element p is written.
                        *h = unsafe { o[p].assume_init() };
                    }
                    self.check(freqs[p], &hp)?;
                }
                for p in refused {
                    self.direct.eval_point(&mut wk, omega[p], &mut hp)?;
                    self.check(freqs[p], &hp)?;
                    for (o, &h) in out.iter_mut().zip(&hp) {
                        o[p].write(h);
                    }
                }
            }
            Kind::Small(s) => {
                let omega: Vec<f64> = freqs.iter().map(|&f| tau * f).collect();
                let mut refused = Vec::new();
                s.eval_chunk(&omega, out, &mut refused);
                for p in refused {
                    self.direct.eval_point(&mut wk, omega[p], &mut hp)?;
                    self.store(out, p, freqs[p], &hp)?;
                }
            }
        }
        Ok(scale2)
    }

    /// Stores one point, refusing an overflow.
    #[inline]
    fn store(&self, out: &mut [Uninit<'_>], p: usize, f: f64, h: &[C64]) -> Result<()> {
        self.check(f, h)?;
        for (o, &v) in out.iter_mut().zip(h) {
            o[p].write(v);
        }
        Ok(())
    }

    /// Refuses an overflow of one point's values.
    #[inline]
    fn check(&self, f: f64, h: &[C64]) -> Result<()> {
        for (ch, &v) in h.iter().enumerate() {
            if !(v.re.is_finite() && v.im.is_finite()) {
                return Err(Error::Untrusted {
                    what: format!(
                        "the frequency response {} → {}",
                        self.names[ch].1, self.names[ch].0
                    ),
                    condition: format!("it overflowed at {f} Hz ({v})"),
                });
            }
        }
        Ok(())
    }

    /// Evaluates the plan over `frequencies_hz` into a [`FrequencyResponse`] (which keeps a
    /// copy of the frequencies; [`FrfPlan::eval_shared`] shares the caller's).
    pub fn eval(&self, frequencies_hz: &[f64]) -> Result<FrequencyResponse> {
        let mut freqs = Arc::<[f64]>::new_uninit_slice(frequencies_hz.len());
        let dst = Arc::get_mut(&mut freqs).expect("a fresh Arc is not shared");
        if self.parallel && frequencies_hz.len() > CHUNK {
            dst.par_chunks_mut(CHUNK)
                .zip(frequencies_hz.par_chunks(CHUNK))
                .for_each(|(d, s)| {
                    write_slice(d, s);
                });
        } else {
            write_slice(dst, frequencies_hz);
        }
        // SAFETY: every element was written just above (the chunks cover the slice).
        let freqs = unsafe { freqs.assume_init() };
        self.eval_shared(freqs)
    }

    /// Evaluates the plan over `frequencies_hz` into a [`FrequencyResponse`] that shares
    /// them (no copy).
    pub fn eval_shared(&self, frequencies_hz: Arc<[f64]>) -> Result<FrequencyResponse> {
        let mut out: Vec<Vec<C64>> = vec![Vec::new(); self.names.len()];
        let method = self.eval_into(&frequencies_hz, &mut out)?;
        let channels = self
            .names
            .iter()
            .zip(out)
            .map(|((o, i, u), values)| Channel {
                output: o.clone(),
                input: i.clone(),
                unit: u.clone(),
                values,
            })
            .collect();
        Ok(FrequencyResponse {
            frequencies_hz,
            channels,
            method,
        })
    }
}

/// `InvalidArgument` for the first non-finite frequency, if any.
fn non_finite(frequencies_hz: &[f64]) -> Option<Error> {
    // A branch-free pass that vectorises: `f·0` is ±0 for a finite f, NaN otherwise.
    let mut acc = [0.0_f64; 8];
    let blocks = frequencies_hz.chunks_exact(8);
    let tail = blocks.remainder();
    for b in blocks {
        for l in 0..8 {
            acc[l] += b[l] * 0.0;
        }
    }
    for (a, &f) in acc.iter_mut().zip(tail) {
        *a += f * 0.0;
    }
    if acc.iter().all(|&a| a == 0.0) {
        return None;
    }
    frequencies_hz
        .iter()
        .find(|f| !f.is_finite())
        .map(|f| Error::InvalidArgument {
            what: format!("frequency {f} Hz"),
            expected: "finite frequencies".into(),
        })
}
