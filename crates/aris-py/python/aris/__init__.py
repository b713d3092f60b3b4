"""aris — antiresonance vibration isolators (D. Braun, 6th European Rotorcraft Forum, 1980).

The Python face of the Rust library ``aris``: every number is computed by the library (the
same code as the ``aris`` command line), numpy arrays in and out. SI units inside (kg, N/m,
N·s/m, m², Pa), frequencies in Hz.

>>> import aris, numpy as np
>>> m = aris.load("examples/braun1980-hydraulic.toml")
>>> m.tune()["isolators"][0]["antiresonance_hz"]["model"]      # doctest: +SKIP
27.143...
>>> H = m.frf(np.linspace(5, 60, 2000))      # complex128, (channels, freqs)
>>> m["isolator.k_d"] = 1.6e6                # set a parameter: revalidated as the file is

Errors: :class:`ArisError` (a ``ValueError``) with the command line's message (file, line,
column, the line, the key and what it needs). Studies: :meth:`Model.sweep`,
:meth:`Model.monte_carlo`, :meth:`Model.sensitivity` (or :meth:`Model.study` with a study
file's content); :mod:`aris.dask` runs a Monte Carlo or sweep in chunks on a Dask cluster.
"""

from __future__ import annotations

import os
from typing import Any, Dict, Iterable, List, Optional, Sequence, Union

from ._aris import ArisError, Model, __version__, _report

__all__ = ["ArisError", "Model", "load", "__version__"]


def _looks_like_toml(s: str) -> bool:
    return "\n" in s or "[" in s


def load(path_or_toml: Union[str, "os.PathLike[str]"], *, base_dir: Optional[str] = None) -> Model:
    """Loads a model: a path to a model file, or the TOML text of one.

    A string containing a newline or ``[`` is TOML text (named ``<string>`` in errors), any
    other string or path-like is a file path. Files the model names (``[fuselage]
    modes_from``, ``[matrices]`` files) are read relative to the model file, as the command
    line reads them; for TOML text relative to ``base_dir`` (default: the current directory).
    Every named file is read once and kept with the model (so a pickled model carries it).

    Raises :class:`ArisError` with ``FILE:LINE:COL: message`` and the offending line for a
    file at fault (an unknown key, a value outside its physical range, a missing file).
    """
    if isinstance(path_or_toml, str) and _looks_like_toml(path_or_toml):
        return Model._load("<string>", path_or_toml, base_dir)
    return Model._load(os.fspath(path_or_toml), None, None)


def _have_pandas() -> bool:
    try:
        import pandas  # noqa: F401
    except ImportError:
        return False
    return True


def _frame(result: Dict[str, Any]):
    """A study's columns (and error column) as a pandas DataFrame; the rest in ``df.attrs``."""
    import pandas as pd

    df = pd.DataFrame(dict(result["columns"]))
    df["error"] = result["error"]
    df.attrs.update({k: v for k, v in result.items() if k not in ("columns", "error")})
    return df


def _finish(result: Dict[str, Any], as_frame: bool):
    if not as_frame:
        return result
    if not _have_pandas():
        raise ImportError("as_frame=True needs pandas (pip install pandas)")
    return _frame(result)


def _values_spec(path: str, values: Any) -> Dict[str, Any]:
    """A sweep axis: a (from, to, points[, "log"]) range given as a dict, or explicit values."""
    if isinstance(values, dict):
        return {"path": path, **values}
    return {"path": path, "values": [float(v) for v in values]}


def _sweep_spec(
    parameter: str,
    values: Any,
    metrics: Sequence[str],
    parameter2: Optional[str] = None,
    values2: Any = None,
    requirements: Sequence[str] = (),
    rotor: Optional[Dict[str, Any]] = None,
) -> Dict[str, Any]:
    params = [_values_spec(parameter, values)]
    if parameter2 is not None:
        if values2 is None:
            raise ValueError("parameter2 needs values2")
        params.append(_values_spec(parameter2, values2))
    spec: Dict[str, Any] = {"kind": "sweep", "metrics": list(metrics), "parameter": params}
    if requirements:
        spec["requirements"] = list(requirements)
    if rotor is not None:
        spec["rotor"] = dict(rotor)
    return spec


def _mc_spec(
    parameters: Union[Dict[str, Dict[str, Any]], Sequence[Dict[str, Any]]],
    metrics: Sequence[str],
    requirements: Sequence[str] = (),
    samples: int = 1000,
    seed: int = 0,
    sampling: str = "plain",
    rotor: Optional[Dict[str, Any]] = None,
) -> Dict[str, Any]:
    if isinstance(parameters, dict):
        params = [{"path": p, **d} for p, d in parameters.items()]
    else:
        params = [dict(p) for p in parameters]
    spec: Dict[str, Any] = {
        "kind": "monte_carlo",
        "metrics": list(metrics),
        "parameter": params,
        "samples": int(samples),
        "seed": int(seed),
        "sampling": sampling,
    }
    if requirements:
        spec["requirements"] = list(requirements)
    if rotor is not None:
        spec["rotor"] = dict(rotor)
    return spec


def _sweep(
    self: Model,
    parameter: str,
    values: Any,
    metrics: Sequence[str],
    parameter2: Optional[str] = None,
    values2: Any = None,
    *,
    requirements: Sequence[str] = (),
    rotor: Optional[Dict[str, Any]] = None,
    as_frame: bool = False,
):
    """A full-grid sweep of one or two parameters (``aris::study::sweep``).

    ``values``: the values (any 1-D array-like) or a range dict ``{"from": a, "to": b,
    "points": n, "spacing": "log"}``; the same for ``values2`` of ``parameter2`` (a 2-D grid,
    the first parameter outer). ``metrics``: names as :meth:`Model.metrics` lists
    (``antiresonance_hz``, ``isolation_efficiency.4P``, ``frf:transmissibility@25``, …).
    ``rotor``: ``{"blades": 4, "rpm": 383}`` for harmonic metrics of a file without
    ``[rotor]``.

    Returns a dict: ``columns`` (per design the parameter values and each metric, float64
    arrays; NaN where ``error[k]`` says why design k could not be evaluated), ``parameters``,
    ``metrics``, their units, ``axis_values``. With ``as_frame=True`` a pandas DataFrame of
    the columns and ``error`` (the rest in ``df.attrs``).
    """
    spec = _sweep_spec(parameter, values, metrics, parameter2, values2, requirements, rotor)
    return _finish(self.study(spec), as_frame)


def _monte_carlo(
    self: Model,
    parameters: Union[Dict[str, Dict[str, Any]], Sequence[Dict[str, Any]]],
    metrics: Sequence[str],
    *,
    requirements: Sequence[str] = (),
    samples: int = 1000,
    seed: int = 0,
    sampling: str = "plain",
    rotor: Optional[Dict[str, Any]] = None,
    as_frame: bool = False,
):
    """A tolerance Monte Carlo (``aris::montecarlo``): parameters drawn, metrics per sample.

    ``parameters``: ``{path: distribution}`` with the study file's keys, e.g.
    ``{"isolator.k_d": {"distribution": "normal", "tolerance_rel": 0.02, "k": 3},
    "isolator.a_s": {"distribution": "uniform", "lo": 0.995e-3, "hi": 1.005e-3},
    "isolator.k_v": {"distribution": "lognormal", "sigma_ln": 0.1}}``. ``requirements``:
    ``["isolation_efficiency.4P >= 0.9"]``. ``sampling``: ``"plain"`` or
    ``"latin_hypercube"``. Sample ``i`` draws from its own seeded stream, so the result is
    identical at any thread count, and in chunks (:func:`aris.dask.monte_carlo`).

    Returns a dict: ``columns`` (per sample the parameter values and metrics; NaN where
    ``error`` says why), ``summaries`` (per metric: count, mean, std, percentiles,
    histogram), ``yield_fraction``, ``failures`` (worst first), ``requirements``; or with
    ``as_frame=True`` a pandas DataFrame (the rest in ``df.attrs``).
    """
    spec = _mc_spec(parameters, metrics, requirements, samples, seed, sampling, rotor)
    return _finish(self.study(spec), as_frame)


def _sensitivity(
    self: Model,
    metrics: Sequence[str],
    parameters: Optional[Sequence[str]] = None,
    *,
    rotor: Optional[Dict[str, Any]] = None,
    as_frame: bool = False,
):
    """Exact normalised sensitivities S = ∂ln metric / ∂ln p at the model's design
    (``aris::sensitivity``: implicit-function and envelope theorems on the dual-number
    tangent, never finite differences).

    ``parameters``: paths (default: every parameter). Returns a dict ``{"kind":
    "sensitivity", "metrics": [{"metric", "value", "ranked": [(path, S), ...]}]}`` (largest
    |S| first); with ``as_frame=True`` a DataFrame with columns metric, value, parameter, S.
    """
    spec: Dict[str, Any] = {"kind": "sensitivity", "metrics": list(metrics)}
    if parameters is not None:
        spec["parameters"] = list(parameters)
    if rotor is not None:
        spec["rotor"] = dict(rotor)
    r = self.study(spec)
    if not as_frame:
        return r
    if not _have_pandas():
        raise ImportError("as_frame=True needs pandas (pip install pandas)")
    import pandas as pd

    rows = [
        {"metric": m["metric"], "value": m["value"], "parameter": p, "S": s}
        for m in r["metrics"]
        for p, s in m["ranked"]
    ]
    return pd.DataFrame(rows, columns=["metric", "value", "parameter", "S"])


def _report_method(self: Model, directory: Union[str, "os.PathLike[str]"]) -> None:
    """Writes the HTML report (``aris report``) into ``directory``: ``index.html``, a PNG and
    a CSV per figure and ``summary.json``, the same files as ``aris report FILE --output DIR``.

    The files are staged beside ``directory`` and moved into place (an interrupted call leaves
    no half report); an earlier report there (aris's ``.aris-report`` marker, only report files)
    is replaced, any other non-empty directory raises OSError. Raises ArisError when the model cannot be reported (no antiresonance, a clamped
    fuselage).
    """
    _report(self, os.fspath(directory))


Model.sweep = _sweep  # type: ignore[attr-defined]
Model.monte_carlo = _monte_carlo  # type: ignore[attr-defined]
Model.sensitivity = _sensitivity  # type: ignore[attr-defined]
Model.report = _report_method  # type: ignore[attr-defined]
