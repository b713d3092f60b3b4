//! The native part of the Python package `aris` (`aris._aris`): a [`Model`] over the aris
//! library's validated model and parameter space, with numpy arrays in and out.
//!
//! Everything is computed by the library crate `aris` (here `aris_lib`); this crate converts
//! values and renders errors as the CLI does (file:line:column, the line, a caret). The GIL is
//! released (`Python::detach`) around every computation. The Python side
//! (`python/aris/__init__.py`) adds `load`, the study wrappers (pandas frames) and `aris.dask`.
#![deny(missing_docs)]

mod input;
mod json;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use aris_lib::config::{Kind, Model as LibModel};
use aris_lib::frf::{frequency_response_with, FrfOptions, C64};
use aris_lib::metrics::MetricOptions;
use aris_lib::montecarlo::{MonteCarloResult, Sample};
use aris_lib::params::ParameterSpace;
use aris_lib::study::SweepResult;
use aris_lib::study_file::{Plan, StudyFile};
use aris_lib::time::{Excitation, Start, TimeOptions};
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList, PyString};
use serde_json::json;

pyo3::create_exception!(
    aris,
    ArisError,
    PyValueError,
    "An aris model, study or request at fault, or a result aris cannot trust. The message is \
     the command line's: file, line and column, the line itself, the key and what it needs."
);

/// The library's error rendered against the text it came from, as the CLI renders a file's:
/// `FILE:LINE:COL: message`, the line and a caret; `FILE: message` without a position.
fn render(label: &str, source: &str, e: &aris_lib::Error) -> String {
    let at = e
        .span()
        .filter(|s| s.end > 0 && s.start <= source.len())
        .map(|span| {
            let (line, col) = aris_lib::error::line_col(source, span.start);
            (
                line,
                col,
                source.lines().nth(line - 1).unwrap_or("").to_string(),
            )
        });
    match at {
        Some((line, col, text)) => {
            let gutter = line.to_string().len();
            format!(
                "{label}:{line}:{col}: {e}\n{:gutter$} |\n{line} | {text}\n{:gutter$} | {:>col$}",
                "", "", "^"
            )
        }
        None => format!("{label}: {e}"),
    }
}

fn err(message: impl Into<String>) -> PyErr {
    ArisError::new_err(message.into())
}

/// An analysis' error (no position in a file): its message.
fn lib_err(e: aris_lib::Error) -> PyErr {
    err(e.to_string())
}

/// Reads the files a model names relative to `dir`, recording their bytes.
fn read_named(dir: &Path, name: &str) -> Result<Vec<u8>, String> {
    let p = dir.join(name);
    std::fs::read(&p).map_err(|e| format!("cannot read {}: {e}", p.display()))
}

/// A model ready for analysis: the aris library's validated model and its parameter space.
///
/// Made by `aris.load(path_or_toml)`. Indexing by a parameter path reads or sets a value
/// (`model["isolator.k_d"] = 1.6e6` rebuilds the model through the file's validation and
/// leaves it unchanged if the value is refused). Picklable: a pickle holds the file's text,
/// the bytes of the files it names and the values set since, so a worker process rebuilds
/// the same model (this is how `aris.dask` ships it).
#[pyclass(module = "aris", name = "Model")]
struct Model {
    label: String,
    source: String,
    files: Arc<BTreeMap<String, Vec<u8>>>,
    changes: Vec<(String, f64)>,
    space: Arc<ParameterSpace>,
}

impl Model {
    fn build(
        label: String,
        source: String,
        files: BTreeMap<String, Vec<u8>>,
        changes: Vec<(String, f64)>,
    ) -> PyResult<Self> {
        let files = Arc::new(files);
        let resolve = |name: &str| {
            files
                .get(name)
                .cloned()
                .ok_or_else(|| format!("`{name}` was not read with the model"))
        };
        let mut space = ParameterSpace::from_toml_with(&source, &resolve)
            .map_err(|e| err(render(&label, &source, &e)))?;
        for (path, v) in &changes {
            let i = space.index(path).map_err(lib_err)?;
            space = space.with_values(&[(i, *v)]).map_err(lib_err)?;
        }
        Ok(Self {
            label,
            source,
            files,
            changes,
            space: Arc::new(space),
        })
    }

    fn model(&self) -> &LibModel {
        self.space.base()
    }

    /// The output indices of `channels` (default: the model's default channels) and the input.
    fn resolve(
        &self,
        channels: &[String],
        input: Option<&str>,
    ) -> PyResult<(usize, Vec<usize>, Vec<String>)> {
        let m = self.model();
        let lm = &m.linear;
        if lm.inputs().is_empty() {
            return Err(err(
                "the model has no inputs: add an `[[input]]` to the file",
            ));
        }
        let input = match input {
            Some(name) => lm.input_index(name).map_err(lib_err)?,
            None => 0,
        };
        let names = if channels.is_empty() {
            m.default_channels()
        } else {
            channels.to_vec()
        };
        if names.is_empty() {
            return Err(err(
                "the model has no outputs: add an `[[output]]` to the file",
            ));
        }
        let outs = names
            .iter()
            .map(|n| lm.output_index(n))
            .collect::<aris_lib::Result<Vec<_>>>()
            .map_err(lib_err)?;
        Ok((input, outs, names))
    }

    /// A study specification: a dict (the study file's keys), a path, or TOML text; with its
    /// label and text for error messages.
    fn study_source(spec: &Bound<'_, PyAny>) -> PyResult<(String, String)> {
        if let Ok(s) = spec.cast::<PyString>() {
            let s = s.to_cow()?.into_owned();
            if s.contains('\n') || s.contains('[') || s.contains('=') {
                return Ok(("<study>".into(), s));
            }
            let text = std::fs::read_to_string(&s)
                .map_err(|e| err(format!("{s}: cannot read the study file: {e}")))?;
            return Ok((s, text));
        }
        let v = input::toml_value(spec, "")?;
        let text = toml::to_string(&v)
            .map_err(|e| err(format!("<study>: cannot write the study as TOML: {e}")))?;
        Ok(("<study>".into(), text))
    }

    /// The study's parameter space (with the study's rotor if the model has none) and plan.
    fn plan(&self, spec: &Bound<'_, PyAny>) -> PyResult<(Arc<ParameterSpace>, Plan)> {
        let (label, text) = Self::study_source(spec)?;
        let sf = StudyFile::from_toml(&text).map_err(|e| err(render(&label, &text, &e)))?;
        let space = match sf.rotor() {
            Some((blades, rpm)) => Arc::new(
                (*self.space)
                    .clone()
                    .with_rotor_if_missing(blades, rpm)
                    .map_err(|e| err(render(&label, &text, &e)))?,
            ),
            None => self.space.clone(),
        };
        let plan = sf
            .plan(&space)
            .map_err(|e| err(render(&label, &text, &e)))?;
        Ok((space, plan))
    }
}

fn matrix<'py>(py: Python<'py>, m: &aris_lib::nalgebra::DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]).into_pyarray(py)
}

fn vector<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    Array1::from_vec(v).into_pyarray(py)
}

/// A study's result columns: `NaN` where a design could not be evaluated (its `error` entry
/// says why), so the arrays stay float64; `ok` marks the evaluated designs.
fn metric_columns<'py>(
    py: Python<'py>,
    out: &Bound<'py, PyDict>,
    names: &[String],
    rows: &[&std::result::Result<Vec<f64>, String>],
) -> PyResult<()> {
    for (k, name) in names.iter().enumerate() {
        let col: Vec<f64> = rows
            .iter()
            .map(|r| r.as_ref().map_or(f64::NAN, |v| v[k]))
            .collect();
        out.set_item(name, vector(py, col))?;
    }
    Ok(())
}

fn sweep_dict<'py>(py: Python<'py>, r: &SweepResult) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("kind", "sweep")?;
    d.set_item("parameters", &r.parameters)?;
    d.set_item("parameter_units", &r.parameter_units)?;
    d.set_item("metrics", &r.metrics)?;
    d.set_item("metric_units", &r.metric_units)?;
    let axes = PyList::empty(py);
    for a in &r.axis_values {
        axes.append(vector(py, a.clone()))?;
    }
    d.set_item("axis_values", axes)?;
    let cols = PyDict::new(py);
    for (k, p) in r.parameters.iter().enumerate() {
        cols.set_item(
            p,
            vector(py, r.rows.iter().map(|x| x.parameters[k]).collect()),
        )?;
    }
    let rows: Vec<_> = r.rows.iter().map(|x| &x.metrics).collect();
    metric_columns(py, &cols, &r.metrics, &rows)?;
    d.set_item("columns", cols)?;
    d.set_item(
        "error",
        r.rows
            .iter()
            .map(|x| x.metrics.as_ref().err().cloned())
            .collect::<Vec<_>>(),
    )?;
    Ok(d)
}

fn mc_dict<'py>(py: Python<'py>, r: &MonteCarloResult, seed: u64) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("kind", "monte_carlo")?;
    d.set_item("parameters", &r.parameters)?;
    d.set_item("metrics", &r.metrics)?;
    d.set_item("metric_units", &r.metric_units)?;
    d.set_item("samples", r.samples.len())?;
    d.set_item("seed", seed)?;
    let cols = PyDict::new(py);
    for (k, p) in r.parameters.iter().enumerate() {
        cols.set_item(p, vector(py, r.samples.iter().map(|s| s.0[k]).collect()))?;
    }
    let rows: Vec<_> = r.samples.iter().map(|s| &s.1).collect();
    metric_columns(py, &cols, &r.metrics, &rows)?;
    d.set_item("columns", cols)?;
    d.set_item(
        "error",
        r.samples
            .iter()
            .map(|s| s.1.as_ref().err().cloned())
            .collect::<Vec<_>>(),
    )?;
    let sums = PyDict::new(py);
    for (name, s) in r.metrics.iter().zip(&r.summaries) {
        let v = json!({
            "count": s.count,
            "mean": s.mean,
            "std": s.std,
            "percentiles": s.percentiles.iter().map(|p| json!({"percent": p.0, "value": p.1})).collect::<Vec<_>>(),
            "histogram": s.histogram.iter().map(|h| json!({"lower": h.0, "count": h.1})).collect::<Vec<_>>(),
            "bin_width": s.bin_width,
        });
        sums.set_item(name, json::to_py(py, &v)?)?;
    }
    d.set_item("summaries", sums)?;
    d.set_item("requirements", &r.requirements)?;
    d.set_item("yield_fraction", r.yield_fraction)?;
    let fails = PyList::empty(py);
    for &(i, q, x) in &r.failures {
        let f = PyDict::new(py);
        f.set_item("sample", i)?;
        f.set_item("requirement", q.map(|k| r.requirements[k].clone()))?;
        // A sample that could not be evaluated misses by no number (None), as in the CLI.
        f.set_item("violation", x.is_finite().then_some(x))?;
        f.set_item("error", r.samples[i].1.as_ref().err().cloned())?;
        fails.append(f)?;
    }
    d.set_item("failures", fails)?;
    Ok(d)
}

/// One sample in a chunk's transport form: (parameter values, metric values or None, error).
type WireSample = (Vec<f64>, Option<Vec<f64>>, Option<String>);

fn to_wire(s: Sample) -> WireSample {
    match s.1 {
        Ok(v) => (s.0, Some(v), None),
        Err(e) => (s.0, None, Some(e)),
    }
}

fn from_wire(s: WireSample) -> PyResult<Sample> {
    match s {
        (p, Some(v), None) => Ok((p, Ok(v))),
        (p, None, Some(e)) => Ok((p, Err(e))),
        _ => Err(PyValueError::new_err(
            "a Monte Carlo chunk's sample holds either metric values or an error",
        )),
    }
}

#[pymethods]
impl Model {
    /// Rebuilds a model from its parts (what a pickle holds): the file's label (path or
    /// `<string>`), its TOML text, the named files' bytes and the values set since loading.
    #[staticmethod]
    #[pyo3(signature = (label, source, files, changes))]
    fn _from_parts(
        py: Python<'_>,
        label: String,
        source: String,
        files: BTreeMap<String, Vec<u8>>,
        changes: Vec<(String, f64)>,
    ) -> PyResult<Self> {
        py.detach(|| Self::build(label, source, files, changes))
    }

    /// Loads a model file (`text` None) or TOML text (`text` given, `label` naming it in
    /// errors); files the model names are read relative to `base_dir`.
    #[staticmethod]
    #[pyo3(signature = (label, text=None, base_dir=None))]
    fn _load(
        py: Python<'_>,
        label: String,
        text: Option<String>,
        base_dir: Option<PathBuf>,
    ) -> PyResult<Self> {
        py.detach(|| {
            let (source, dir) = match text {
                Some(t) => (t, base_dir.unwrap_or_else(|| PathBuf::from("."))),
                None => {
                    let p = PathBuf::from(&label);
                    let s = std::fs::read_to_string(&p)
                        .map_err(|e| err(format!("{label}: cannot read the model file: {e}")))?;
                    let dir = p.parent().map(Path::to_path_buf).unwrap_or_default();
                    (s, dir)
                }
            };
            // Read every named file once, as the CLI's resolver does, and keep the bytes.
            let files = std::cell::RefCell::new(BTreeMap::new());
            let recording = |name: &str| {
                let b = read_named(&dir, name)?;
                files.borrow_mut().insert(name.to_string(), b.clone());
                Ok(b)
            };
            LibModel::from_toml_with(&source, &recording)
                .map_err(|e| err(render(&label, &source, &e)))?;
            Self::build(label, source, files.into_inner(), vec![])
        })
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let py = slf.py();
        let me = slf.borrow();
        let files = PyDict::new(py);
        for (k, v) in me.files.iter() {
            files.set_item(k, PyBytes::new(py, v))?;
        }
        let ctor = py.get_type::<Model>().getattr("_from_parts")?;
        let args = (
            me.label.clone(),
            me.source.clone(),
            files,
            me.changes.clone(),
        )
            .into_pyobject(py)?
            .into_any();
        Ok((ctor, args))
    }

    /// The file's path, or `<string>` for TOML text.
    #[getter]
    fn label(&self) -> String {
        self.label.clone()
    }

    /// The model file's TOML text as loaded (values set since are in `changes`).
    #[getter]
    fn source(&self) -> String {
        self.source.clone()
    }

    /// The values set since loading, in order: list of (path, value).
    #[getter]
    fn changes(&self) -> Vec<(String, f64)> {
        self.changes.clone()
    }

    /// What the file describes: `"rig"`, `"system"` or `"generic"`.
    #[getter]
    fn kind(&self) -> &'static str {
        json::kind(self.model())
    }

    /// The file's `title`, or None.
    #[getter]
    fn title(&self) -> Option<String> {
        self.model().title.clone()
    }

    fn __repr__(&self) -> String {
        format!(
            "<aris.Model {} ({}, {} coordinates, {} outputs{})>",
            self.label,
            self.kind(),
            self.model().linear.coordinates().len(),
            self.model().linear.outputs().len(),
            if self.changes.is_empty() {
                String::new()
            } else {
                format!(", {} values set", self.changes.len())
            }
        )
    }

    /// Every output of the model by name (the channels `frf` and the studies' `frf:` metrics
    /// take), in file order.
    fn channels(&self) -> Vec<String> {
        self.model()
            .linear
            .outputs()
            .iter()
            .map(|o| o.name.clone())
            .collect()
    }

    /// The channels `frf` gives when none is asked for (the rig's transmissibility, a system's
    /// fuselage loads, a generic model's outputs), as the CLI's `aris frf`.
    fn default_channels(&self) -> Vec<String> {
        self.model().default_channels()
    }

    /// Every input of the model by name; the first is the default input.
    fn inputs(&self) -> Vec<String> {
        self.model()
            .linear
            .inputs()
            .iter()
            .map(|o| o.name.clone())
            .collect()
    }

    /// Every output's unit per unit input, by channel name (`1` for the transmissibility).
    fn units<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let lm = &self.model().linear;
        let d = PyDict::new(py);
        for o in lm.outputs() {
            d.set_item(&o.name, &o.unit)?;
        }
        Ok(d)
    }

    /// The tuning of every isolator: the model's antiresonance (lowest transmission zero of
    /// F_R → M_F z̈_F, with and without damping), the paper's Eqs. (2)/(3) or (5)/(6), every
    /// antiresonance of the path, and with `target_hz` the pendulum mass M_D for it.
    ///
    /// Returns the dict `aris tune --json` prints (less `file`): `{"isolators": [...]}`, each
    /// with `antiresonance_hz` (`model`, `model_undamped`, `exact`, `simplified`), `m_d_kg`,
    /// `ratio`, `k_tot_n_per_m`, `stages`, `pendulum_mass_kg`, …; SI units, Hz.
    #[pyo3(signature = (target_hz=None))]
    fn tune<'py>(&self, py: Python<'py>, target_hz: Option<f64>) -> PyResult<Bound<'py, PyAny>> {
        if matches!(self.model().kind, Kind::Generic) {
            return Err(err(
                "a generic model has no isolator to tune; `model.zeros()` lists the antiresonances of its paths",
            ));
        }
        let space = self.space.clone();
        let v = py.detach(move || {
            aris_lib::tuning::tune(space.base(), target_hz).map(|t| json::tunings(&t, target_hz))
        });
        json::to_py(py, &v.map_err(lib_err)?)
    }

    /// The damped modes: natural and damped frequency (Hz), damping ratio, eigenvalue
    /// (rad/s) and the displacement shape on every coordinate (largest entry 1), by increasing
    /// frequency; and the rigid-body mode shapes. The dict `aris modes --json` prints (less
    /// `file`, plus `method`: which eigenproblem was solved).
    fn modes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let space = self.space.clone();
        let v = py
            .detach(move || aris_lib::modes::modes(&space.base().linear).map(|m| json::modes(&m)));
        json::to_py(py, &v.map_err(lib_err)?)
    }

    /// The antiresonances (transmission zeros) of the path `input` → `channel` (defaults:
    /// the first input, the first default channel): a list of dicts with `frequency_hz`
    /// (|s|/2π), `damping_ratio` and the zero `s` (`re`, `im`, rad/s), ascending.
    #[pyo3(signature = (channel=None, input=None))]
    fn zeros<'py>(
        &self,
        py: Python<'py>,
        channel: Option<String>,
        input: Option<String>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let chans: Vec<String> = channel.into_iter().collect();
        let (i, outs, _) = self.resolve(&chans, input.as_deref())?;
        let space = self.space.clone();
        let z = py
            .detach(move || aris_lib::zeros::path_zeros(&space.base().linear, outs[0], i))
            .map_err(lib_err)?;
        let v: Vec<serde_json::Value> = z
            .antiresonances
            .iter()
            .map(|z| {
                json!({
                    "frequency_hz": z.frequency_hz,
                    "damping_ratio": z.damping_ratio,
                    "s": {"re": z.s.re, "im": z.s.im},
                })
            })
            .collect();
        json::to_py(py, &serde_json::Value::Array(v))
    }

    /// The frequency response H = output / input at the frequencies `freqs` (Hz), by the
    /// library's engine (`(K − ω²M + iωC) Q = B` by its automatic path choice, as `aris frf`).
    ///
    /// `freqs`: any 1-D array-like of finite frequencies ≥ 0 (a contiguous float64 array is
    /// read directly; float32, strided arrays and lists are converted; 2-D, non-finite or
    /// negative values raise ValueError). `channels`: output names (default
    /// `default_channels()`); `input`: input name (default the first).
    ///
    /// Returns a complex128 array of shape (len(channels), len(freqs)); row k is channel k
    /// in the order asked for (or of `default_channels()`).
    #[pyo3(signature = (freqs, channels=None, input=None))]
    fn frf<'py>(
        &self,
        py: Python<'py>,
        freqs: &Bound<'py, PyAny>,
        channels: Option<&Bound<'py, PyAny>>,
        input: Option<String>,
    ) -> PyResult<Bound<'py, PyArray2<numpy::Complex64>>> {
        let f = input::frequencies(py, freqs)?;
        let names = input::names(channels)?;
        let (i, outs, _) = self.resolve(&names, input.as_deref())?;
        if f.is_empty() {
            return Ok(Array2::<C64>::zeros((outs.len(), 0)).into_pyarray(py));
        }
        let space = self.space.clone();
        let n = f.len();
        let h = py.detach(move || {
            let pairs: Vec<(usize, usize)> = outs.iter().map(|&o| (o, i)).collect();
            frequency_response_with(&space.base().linear, &pairs, &f, &FrfOptions::default()).map(
                |r| Array2::from_shape_fn((r.channels.len(), n), |(c, k)| r.channels[c].values[k]),
            )
        });
        Ok(h.map_err(lib_err)?.into_pyarray(py))
    }

    /// A time history (exact: the library's matrix-exponential stepping) of the file's time
    /// channels (Figs. 12/13: force_r, acc_r, acc_f, dz_mm, acc_d, dp_bar for the rig).
    ///
    /// Excitation, as `aris time`: a sinusoid of `amplitude` N at `freq` Hz (default: the
    /// model's antiresonance, the isolation case); or with `rotor=True` the file's `[rotor]`
    /// harmonics, or `rotor_rpm` with `blades` and `harmonics` (amplitudes, N). Started on the
    /// steady state, or `from_rest=True`. `duration` s (default 5 periods of the lowest
    /// harmonic, from rest up to 5 τ of the slowest mode within [5 periods, 60 s]), `dt` s
    /// (default 1/64 of the highest harmonic's period).
    ///
    /// Returns the dict `aris time --json` prints (less `file` and `written`: `excitation`,
    /// `start`, `dt_s`, `duration_s`, `samples`, `settling`, `channels` with each channel's
    /// steady-state amplitude and phase per harmonic), plus `t` (s) and `series` (per channel
    /// the samples, in the channel's unit) as float64 arrays.
    #[pyo3(signature = (freq=None, amplitude=1000.0, duration=None, dt=None, from_rest=false, channels=None, rotor=false, rotor_rpm=None, blades=None, harmonics=None))]
    #[allow(clippy::too_many_arguments)]
    fn time<'py>(
        &self,
        py: Python<'py>,
        freq: Option<f64>,
        amplitude: f64,
        duration: Option<f64>,
        dt: Option<f64>,
        from_rest: bool,
        channels: Option<&Bound<'py, PyAny>>,
        rotor: bool,
        rotor_rpm: Option<f64>,
        blades: Option<u32>,
        harmonics: Option<Vec<f64>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let names = input::names(channels)?;
        let space = self.space.clone();
        let harmonics = harmonics.unwrap_or_default();
        let r = py.detach(move || {
            time_run(
                space.base(),
                freq,
                amplitude,
                duration,
                dt,
                from_rest,
                &names,
                rotor,
                rotor_rpm,
                blades,
                &harmonics,
            )
        })?;
        let d = json::to_py(py, &r.doc)?.cast_into::<PyDict>()?;
        d.set_item("t", vector(py, r.t))?;
        let series = PyDict::new(py);
        for (name, s) in r.series {
            series.set_item(name, vector(py, s))?;
        }
        d.set_item("series", series)?;
        Ok(d)
    }

    /// The model's matrices as float64 arrays: `M`, `C`, `K` on the original coordinates
    /// (`coordinates`) and the rigid-link constraint rows `G` (G z = 0); `state_space`: the
    /// first-order form ẋ = A x + B u, y = C x + D u on the physical state (as `aris export
    /// --state-space`), a dict of `A`, `B`, `C`, `D`, `inputs`, `outputs` (every model
    /// output; `proper[k]` False marks an output with no such form, its rows zero).
    fn matrices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let space = self.space.clone();
        let (asm, ss) = py
            .detach(move || {
                let lm = &space.base().linear;
                let asm = lm.assemble();
                aris_lib::statespace::StateSpace::new(lm).map(|ss| (asm, ss))
            })
            .map_err(lib_err)?;
        let lm = &self.model().linear;
        let d = PyDict::new(py);
        d.set_item("coordinates", lm.coordinates().to_vec())?;
        d.set_item("M", matrix(py, &asm.m))?;
        d.set_item("C", matrix(py, &asm.c))?;
        d.set_item("K", matrix(py, &asm.k))?;
        d.set_item("G", matrix(py, &asm.g))?;
        let p = ss.physical();
        let s = PyDict::new(py);
        s.set_item("A", matrix(py, &p.a))?;
        s.set_item("B", matrix(py, &p.b))?;
        s.set_item("C", matrix(py, &p.c))?;
        s.set_item("D", matrix(py, &p.d))?;
        s.set_item("inputs", self.inputs())?;
        s.set_item("outputs", self.channels())?;
        s.set_item("proper", ss.proper.clone())?;
        d.set_item("state_space", s)?;
        Ok(d)
    }

    /// Every design parameter of the file (what `model[path]` reads and sets, and what the
    /// studies vary): a list of dicts `path`, `value` (SI), `unit`, as `aris params`.
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let l = PyList::empty(py);
        for p in self.space.parameters() {
            let d = PyDict::new(py);
            d.set_item("path", &p.path)?;
            d.set_item("value", p.value)?;
            d.set_item("unit", p.unit)?;
            l.append(d)?;
        }
        Ok(l)
    }

    fn __getitem__(&self, path: &str) -> PyResult<f64> {
        let i = self
            .space
            .index(path)
            .map_err(|e| pyo3::exceptions::PyKeyError::new_err(format!("{}: {e}", self.label)))?;
        Ok(self.space.parameters()[i].value)
    }

    fn __setitem__(&mut self, py: Python<'_>, path: &str, value: f64) -> PyResult<()> {
        let i = self
            .space
            .index(path)
            .map_err(|e| pyo3::exceptions::PyKeyError::new_err(format!("{}: {e}", self.label)))?;
        let space = self.space.clone();
        let next = py
            .detach(move || space.with_values(&[(i, value)]))
            .map_err(|e| err(format!("{}: {e}", self.label)))?;
        self.space = Arc::new(next);
        self.changes.push((path.to_string(), value));
        Ok(())
    }

    fn __contains__(&self, path: &str) -> bool {
        self.space.index(path).is_ok()
    }

    /// The metric names studies take for this model (`antiresonance_hz`,
    /// `isolation_efficiency.4P`, `frf:CHANNEL@F`, …): (name, unit, what it is), as `aris params`.
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let l = PyList::empty(py);
        for (name, unit, what) in aris_lib::metrics::available(self.model()) {
            l.append((name, unit, what))?;
        }
        Ok(l)
    }

    /// Runs a study given as a study file's content: a dict with the study file's keys
    /// (`kind`, `metrics`, `parameter` = list of dicts, `samples`, `seed`, …), TOML text (a
    /// string with a newline, `[` or `=`), or a path. Kinds: sweep, monte_carlo,
    /// sensitivity, rpm (per harmonic |T| and η over the rpm band, worst point, bandwidth). Validated as `aris study` validates a file (its messages); returns a dict with
    /// `kind` and, for a sweep or Monte Carlo, `columns` (parameter and metric arrays per
    /// design, NaN where `error` names why a design could not be evaluated).
    fn study<'py>(
        &self,
        py: Python<'py>,
        spec: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (space, plan) = self.plan(spec)?;
        match plan {
            Plan::Sweep {
                axes,
                metrics,
                requirements,
            } => {
                let r = py
                    .detach(|| {
                        aris_lib::study::sweep(
                            &space,
                            &axes,
                            &metrics,
                            &MetricOptions::default(),
                            &|_| {},
                        )
                    })
                    .map_err(lib_err)?;
                let d = sweep_dict(py, &r)?;
                d.set_item(
                    "requirements",
                    requirements.iter().map(|q| q.text()).collect::<Vec<_>>(),
                )?;
                Ok(d)
            }
            Plan::MonteCarlo {
                parameters,
                metrics,
                requirements,
                samples,
                seed,
                sampling,
            } => {
                let r = py
                    .detach(|| {
                        aris_lib::montecarlo::monte_carlo(
                            &space,
                            &parameters,
                            &metrics,
                            &requirements,
                            samples,
                            seed,
                            sampling,
                            &MetricOptions::default(),
                            &|_| {},
                        )
                    })
                    .map_err(lib_err)?;
                mc_dict(py, &r, seed)
            }
            Plan::Sensitivity {
                metrics,
                parameters,
            } => {
                let r = py
                    .detach(|| {
                        metrics
                            .iter()
                            .map(|m| aris_lib::sensitivity::sensitivities(&space, m, &parameters))
                            .collect::<aris_lib::Result<Vec<_>>>()
                    })
                    .map_err(lib_err)?;
                let d = PyDict::new(py);
                d.set_item("kind", "sensitivity")?;
                let l = PyList::empty(py);
                for s in &r {
                    let e = PyDict::new(py);
                    e.set_item("metric", &s.metric)?;
                    e.set_item("value", s.value)?;
                    e.set_item("ranked", s.ranked.clone())?;
                    l.append(e)?;
                }
                d.set_item("metrics", l)?;
                Ok(d)
            }
            Plan::Rpm {
                axis,
                from,
                to,
                points,
                requirement,
            } => {
                let r = py
                    .detach(|| {
                        aris_lib::robustness::rpm_robustness(
                            space.base(),
                            axis,
                            from,
                            to,
                            points,
                            requirement,
                        )
                    })
                    .map_err(lib_err)?;
                let d = PyDict::new(py);
                d.set_item("kind", "rpm")?;
                d.set_item("rpm", vector(py, r.rpm.clone()))?;
                d.set_item("nominal_rpm", r.nominal_rpm)?;
                d.set_item("requirement", r.requirement)?;
                let l = PyList::empty(py);
                for h in &r.harmonics {
                    let e = PyDict::new(py);
                    e.set_item("multiple", h.multiple)?;
                    e.set_item("transmissibility", vector(py, h.transmissibility.clone()))?;
                    e.set_item(
                        "isolation_efficiency",
                        vector(py, h.isolation_efficiency.clone()),
                    )?;
                    e.set_item("worst", h.worst)?;
                    e.set_item("bandwidth_rpm", h.bandwidth_rpm)?;
                    l.append(e)?;
                }
                d.set_item("harmonics", l)?;
                Ok(d)
            }
        }
    }

    /// Samples `start..stop` of the Monte Carlo study `spec` (as `study(spec)` would draw and
    /// evaluate them): a list of (parameter values, metric values or None, error or None).
    /// The building block of `aris.dask`; put the chunks together with `_mc_assemble`.
    fn _mc_chunk(
        &self,
        py: Python<'_>,
        spec: &Bound<'_, PyAny>,
        start: usize,
        stop: usize,
    ) -> PyResult<Vec<WireSample>> {
        let (space, plan) = self.plan(spec)?;
        let Plan::MonteCarlo {
            parameters,
            metrics,
            requirements,
            samples,
            seed,
            sampling,
        } = plan
        else {
            return Err(err(
                "<study>: `kind` must be \"monte_carlo\" to split a study into chunks",
            ));
        };
        let r = py
            .detach(|| {
                aris_lib::montecarlo::monte_carlo_samples(
                    &space,
                    &parameters,
                    &metrics,
                    &requirements,
                    samples,
                    seed,
                    sampling,
                    start..stop,
                    &MetricOptions::default(),
                    &|_| {},
                )
            })
            .map_err(lib_err)?;
        Ok(r.into_iter().map(to_wire).collect())
    }

    /// The values of each axis of the sweep `spec` (after validation), as the sweep runs them.
    fn _sweep_axes(&self, spec: &Bound<'_, PyAny>) -> PyResult<Vec<Vec<f64>>> {
        match self.plan(spec)?.1 {
            Plan::Sweep { axes, .. } => Ok(axes.into_iter().map(|a| a.values).collect()),
            _ => Err(err(
                "<study>: `kind` must be \"sweep\" to split a sweep into chunks",
            )),
        }
    }

    /// The sample count of the Monte Carlo study `spec` (after validation).
    fn _mc_samples(&self, spec: &Bound<'_, PyAny>) -> PyResult<usize> {
        match self.plan(spec)?.1 {
            Plan::MonteCarlo { samples, .. } => Ok(samples),
            _ => Err(err(
                "<study>: `kind` must be \"monte_carlo\" to split a study into chunks",
            )),
        }
    }

    /// The result of the Monte Carlo study `spec` from all its samples (the chunks of
    /// `_mc_chunk` concatenated in order): the same dict `study(spec)` returns.
    fn _mc_assemble<'py>(
        &self,
        py: Python<'py>,
        spec: &Bound<'py, PyAny>,
        samples: Vec<WireSample>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (space, plan) = self.plan(spec)?;
        let Plan::MonteCarlo {
            parameters,
            metrics,
            requirements,
            seed,
            samples: n,
            ..
        } = plan
        else {
            return Err(err(
                "<study>: `kind` must be \"monte_carlo\" to assemble a study",
            ));
        };
        if samples.len() != n {
            return Err(err(format!(
                "<study>: {} samples were computed for a study of {n}",
                samples.len()
            )));
        }
        let samples = samples
            .into_iter()
            .map(from_wire)
            .collect::<PyResult<Vec<_>>>()?;
        let r = py
            .detach(|| {
                aris_lib::montecarlo::monte_carlo_from_samples(
                    &space,
                    &parameters,
                    &metrics,
                    &requirements,
                    samples,
                )
            })
            .map_err(lib_err)?;
        mc_dict(py, &r, seed)
    }
}

/// A time run's result: the CLI's JSON document, the sample times and each channel's samples.
struct TimeRun {
    doc: serde_json::Value,
    t: Vec<f64>,
    series: Vec<(String, Vec<f64>)>,
}

/// The excitation of `aris time` for these arguments.
fn excitation(
    model: &LibModel,
    freq: Option<f64>,
    rotor: bool,
    rotor_rpm: Option<f64>,
    blades: Option<u32>,
    harmonics: &[f64],
    amplitude: f64,
) -> PyResult<Excitation> {
    if let Some(f) = freq {
        if !(f.is_finite() && f > 0.0) {
            return Err(PyValueError::new_err(format!(
                "freq = {f}: the excitation frequency must be above 0 Hz"
            )));
        }
        return Ok(Excitation::single(0, f, amplitude));
    }
    if rotor || rotor_rpm.is_some() {
        let file_rotor = model.rotor.as_ref();
        let Some(rpm) = rotor_rpm.or(file_rotor.map(|r| r.rpm)) else {
            return Err(PyValueError::new_err(
                "rotor=True: the file has no `[rotor]` table (blades, rpm, amplitudes); add one or give rotor_rpm and blades",
            ));
        };
        let n = blades.or(file_rotor.map(|r| r.blades)).ok_or_else(|| {
            PyValueError::new_err("rotor_rpm needs blades (or a `[rotor]` table in the file)")
        })?;
        let (amps, phases) = if !harmonics.is_empty() {
            (harmonics.to_vec(), vec![])
        } else if let Some(r) = file_rotor {
            (r.amplitudes.clone(), r.phases_deg.clone())
        } else {
            (vec![amplitude], vec![])
        };
        let input = file_rotor.map_or(0, |r| r.input);
        return Excitation::rotor(input, n, rpm, &amps, &phases)
            .map_err(|e| PyValueError::new_err(e.to_string()));
    }
    // The isolation case (the library's: the lowest antiresonance of the default path).
    let f = aris_lib::time_run::isolation_case_hz(model)
        .map_err(|e| PyValueError::new_err(format!("{e}; give freq")))?;
    Ok(Excitation::single(0, f, amplitude))
}

/// Largest number of time samples (times channels) one call computes: the CLI's memory
/// bound (2 GiB of f64) divided generously.
const MAX_TIME_VALUES: f64 = 2.0e8;

#[allow(clippy::too_many_arguments)]
fn time_run(
    model: &LibModel,
    freq: Option<f64>,
    amplitude: f64,
    duration: Option<f64>,
    dt: Option<f64>,
    from_rest: bool,
    names: &[String],
    rotor: bool,
    rotor_rpm: Option<f64>,
    blades: Option<u32>,
    harmonics: &[f64],
) -> PyResult<TimeRun> {
    if !amplitude.is_finite() {
        return Err(PyValueError::new_err(format!(
            "amplitude = {amplitude}: must be finite"
        )));
    }
    let exc = excitation(model, freq, rotor, rotor_rpm, blades, harmonics, amplitude)?;
    let (duration, dt) =
        aris_lib::time_run::default_span(model, &exc, from_rest, duration, dt).map_err(lib_err)?;
    if !(duration.is_finite() && duration > 0.0 && dt.is_finite() && dt > 0.0) {
        return Err(PyValueError::new_err(format!(
            "duration = {duration} s, dt = {dt} s: both must be finite and above 0"
        )));
    }
    let all = model.time_channels();
    let chosen: Vec<aris_lib::config::TimeChannel> = if names.is_empty() {
        all.clone()
    } else {
        names
            .iter()
            .map(|n| {
                all.iter().find(|c| &c.name == n).cloned().ok_or_else(|| {
                    PyValueError::new_err(format!(
                        "unknown channel `{n}`; available: {}",
                        all.iter()
                            .map(|c| c.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ))
                })
            })
            .collect::<PyResult<_>>()?
    };
    let steps = duration / dt;
    if steps * (model.linear.outputs().len() + chosen.len() + 2) as f64 > MAX_TIME_VALUES {
        return Err(PyValueError::new_err(format!(
            "duration = {duration} s with dt = {dt:.4e} s is {steps:.3e} steps: more than this call computes at once (at most {MAX_TIME_VALUES:.0e} values); shorten the duration or lengthen dt"
        )));
    }
    let opts = TimeOptions {
        dt,
        duration,
        start: if from_rest {
            Start::FromRest
        } else {
            Start::SteadyState
        },
    };
    let (th, data) =
        aris_lib::time_run::channel_series(model, &exc, &opts, chosen).map_err(lib_err)?;
    let mut channels = serde_json::Map::new();
    let mut series = Vec::new();
    for aris_lib::time_run::ChannelSeries {
        channel: c,
        samples,
        steady,
    } in data
    {
        let first = steady[0];
        channels.insert(
            c.name.clone(),
            json!({
                "unit": c.unit,
                "amplitude": first.norm(),
                "phase_deg": first.im.atan2(first.re).to_degrees(),
                "harmonics": exc.harmonics.iter().zip(&steady).map(|(h, y)| json!({
                    "frequency_hz": h.frequency_hz,
                    "amplitude": y.norm(),
                    "phase_deg": y.im.atan2(y.re).to_degrees(),
                })).collect::<Vec<_>>(),
                "max_abs_simulated": samples.iter().fold(0.0_f64, |m, v| m.max(v.abs())),
            }),
        );
        series.push((c.name, samples));
    }
    let s = &th.settling;
    let doc = json!({
        "excitation": exc.harmonics.iter().map(|h| json!({
            "frequency_hz": h.frequency_hz, "amplitude": h.amplitude, "phase_deg": h.phase_deg,
        })).collect::<Vec<_>>(),
        "start": if from_rest { "rest" } else { "steady_state" },
        "dt_s": dt,
        "duration_s": *th.t.last().unwrap_or(&0.0),
        "samples": th.t.len(),
        "settling": {
            "slowest_time_constant_s": s.slowest_time_constant_s,
            "transient_remaining": s.transient_remaining,
            "settled": s.settled,
        },
        "channels": channels,
    });
    Ok(TimeRun {
        doc,
        t: th.t,
        series,
    })
}

/// Renders the model's report (`aris report`: `index.html`, a PNG and a CSV per figure,
/// `summary.json`) into `dir`. The report is the library's `aris::report::Report`, its files
/// aris-render's; they are written into a staging directory beside `dir` and moved into place,
/// so an interrupted call leaves no half report. An earlier report in `dir` (aris's `.aris-report` marker and
/// only report files) is replaced, as `aris report` does; any other non-empty directory is refused. With values set since
/// loading, the parameter table shows the model's values (the file's text no longer says them).
#[pyfunction]
fn _report(py: Python<'_>, model: &Bound<'_, Model>, dir: PathBuf) -> PyResult<()> {
    let m = model.borrow();
    let options = aris_lib::report::ReportOptions {
        file: m.label.clone(),
        source: m.changes.is_empty().then(|| m.source.clone()),
    };
    let space = Arc::clone(&m.space);
    drop(m);
    let files = py
        .detach(|| {
            aris_lib::report::Report::build(space.base(), &options)
                .map_err(|e| e.to_string())
                .and_then(|r| aris_render::report_files(&r).map_err(|e| e.to_string()))
        })
        .map_err(err)?;
    write_report_dir(&dir, &files)
        .map_err(|e| pyo3::exceptions::PyOSError::new_err(format!("{}: {e}", dir.display())))
}

/// Writes `files` into `dir` through a staging directory beside it (see `_report`).
fn write_report_dir(dir: &Path, files: &[(String, Vec<u8>)]) -> std::io::Result<()> {
    use std::io::{Error, ErrorKind};
    // As `aris report`: a directory is replaced only when it is an earlier report (the marker
    // file aris writes, and nothing but the files a report holds).
    const MARKER: &str = ".aris-report";
    if dir.is_dir() {
        let mut any = false;
        let mut marker = false;
        for entry in std::fs::read_dir(dir)? {
            let entry = entry?;
            any = true;
            let name = entry.file_name().to_string_lossy().into_owned();
            let is_file = entry.file_type()?.is_file();
            if name == MARKER && is_file {
                marker = true;
                continue;
            }
            let ext = Path::new(&name).extension().and_then(|e| e.to_str());
            if !(is_file && matches!(ext, Some("png" | "csv" | "json" | "html"))) {
                return Err(Error::new(
                    ErrorKind::AlreadyExists,
                    format!(
                        "it holds `{name}`, which aris did not write; choose another directory"
                    ),
                ));
            }
        }
        if any && !marker {
            return Err(Error::new(
                ErrorKind::AlreadyExists,
                format!("it is not empty and holds no earlier report (no {MARKER}); choose another directory"),
            ));
        }
    }
    let name = dir
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("report")
        .to_string();
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent)?;
    let staging = parent.join(format!(".{name}.aris-{}", std::process::id()));
    let result = (|| {
        std::fs::create_dir_all(&staging)?;
        for (f, bytes) in files {
            std::fs::write(staging.join(f), bytes)?;
        }
        std::fs::write(
            staging.join(MARKER),
            format!("written by aris {} (Python)\n", env!("CARGO_PKG_VERSION")),
        )?;
        if dir.exists() {
            std::fs::remove_dir_all(dir)?;
        }
        std::fs::rename(&staging, dir)
    })();
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&staging);
    }
    result
}

/// The native module `aris._aris`.
#[pymodule]
fn _aris(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Model>()?;
    m.add("ArisError", m.py().get_type::<ArisError>())?;
    m.add_function(wrap_pyfunction!(_report, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
