"""Studies beyond one machine: a Monte Carlo or sweep split into chunks on a Dask cluster.

Each chunk is computed by a worker from the model itself (a pickled :class:`aris.Model`
holds the file's TOML text, the bytes of the files it names and the values set since
loading, so the worker rebuilds the same model) and the study's specification. Monte Carlo
sample ``i`` draws from its own seeded stream (``aris::montecarlo``), so chunk ``a..b``
computes exactly samples ``a..b`` of the whole study and the result is identical, bit for
bit, to ``model.monte_carlo(...)`` in one process with the same seed. A sweep is split
along its first parameter; each design is evaluated alone, so the same holds.

On one machine::

    from dask.distributed import Client, LocalCluster
    with LocalCluster(processes=True, n_workers=2) as cluster, Client(cluster) as client:
        r = aris.dask.monte_carlo(model, params, ["antiresonance_hz"], samples=10_000,
                                  client=client)

On a real cluster, start ``dask scheduler`` on one machine and ``dask worker
tcp://SCHEDULER:8786`` on each of the others (each with this package installed: ``pip install
aris-*.whl``), then connect with ``Client("tcp://SCHEDULER:8786")`` and pass it as
``client``: the same code, nothing aris-specific runs on the cluster. Model files need not
be on the workers: their content travels with the model.
"""

from __future__ import annotations

from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

from . import Model, _finish, _mc_spec, _sweep_spec

__all__ = ["monte_carlo", "sweep", "chunks"]


def chunks(n: int, count: int) -> List[Tuple[int, int]]:
    """``count`` contiguous ranges ``(start, stop)`` covering ``0..n`` (sizes differing by at
    most one; empty ranges left out)."""
    if n < 0 or count < 1:
        raise ValueError(f"chunks({n}, {count}): n must be at least 0 and count at least 1")
    count = min(count, max(n, 1))
    base, extra = divmod(n, count)
    out, start = [], 0
    for k in range(count):
        stop = start + base + (1 if k < extra else 0)
        if stop > start:
            out.append((start, stop))
        start = stop
    return out


def _client(client):
    if client is not None:
        return client
    from distributed import get_client

    return get_client()


def _mc_chunk(model: Model, spec: Dict[str, Any], start: int, stop: int):
    return model._mc_chunk(spec, start, stop)


def _sweep_chunk(model: Model, spec: Dict[str, Any]):
    return model.study(spec)


def _count(client, n: int, n_chunks: Optional[int]) -> int:
    if n_chunks is not None:
        return int(n_chunks)
    try:
        threads = sum(client.nthreads().values())
    except Exception:  # a client without workers yet
        threads = 1
    return max(1, 4 * threads)


def monte_carlo(
    model: Model,
    parameters: Union[Dict[str, Dict[str, Any]], Sequence[Dict[str, Any]]],
    metrics: Sequence[str],
    *,
    requirements: Sequence[str] = (),
    samples: int = 1000,
    seed: int = 0,
    sampling: str = "plain",
    rotor: Optional[Dict[str, Any]] = None,
    client=None,
    n_chunks: Optional[int] = None,
    as_frame: bool = False,
):
    """:meth:`aris.Model.monte_carlo` computed in ``n_chunks`` chunks (default 4 per worker
    thread) on the Dask ``client`` (default: the current one, ``distributed.get_client()``).

    The study is validated here first (a bad specification raises :class:`aris.ArisError`
    before anything is sent). Returns the same value as ``model.monte_carlo(...)`` with the
    same arguments: identical samples, statistics, yield and failures.
    """
    spec = _mc_spec(parameters, metrics, requirements, samples, seed, sampling, rotor)
    n = model._mc_samples(spec)
    client = _client(client)
    ranges = chunks(n, _count(client, n, n_chunks))
    [m] = client.scatter([model], broadcast=True)
    futures = [client.submit(_mc_chunk, m, spec, a, b, pure=False) for a, b in ranges]
    parts = client.gather(futures)
    all_samples = [s for part in parts for s in part]
    return _finish(model._mc_assemble(spec, all_samples), as_frame)


def sweep(
    model: Model,
    parameter: str,
    values: Any,
    metrics: Sequence[str],
    parameter2: Optional[str] = None,
    values2: Any = None,
    *,
    requirements: Sequence[str] = (),
    rotor: Optional[Dict[str, Any]] = None,
    client=None,
    n_chunks: Optional[int] = None,
    as_frame: bool = False,
):
    """:meth:`aris.Model.sweep` computed on the Dask ``client`` in chunks of the first
    parameter's values (the grid's outer axis); returns the same value as the one-process
    sweep."""
    spec = _sweep_spec(parameter, values, metrics, parameter2, values2, requirements, rotor)
    axes = model._sweep_axes(spec)
    outer = axes[0]
    client = _client(client)
    ranges = chunks(len(outer), _count(client, len(outer), n_chunks))
    [m] = client.scatter([model], broadcast=True)
    futures = []
    for a, b in ranges:
        part = dict(spec)
        part["parameter"] = [dict(p) for p in spec["parameter"]]
        first = {"path": parameter, "values": [float(v) for v in outer[a:b]]}
        part["parameter"][0] = first
        if len(axes) > 1:
            part["parameter"][1] = {"path": parameter2, "values": [float(v) for v in axes[1]]}
        futures.append(client.submit(_sweep_chunk, m, part, pure=False))
    parts = client.gather(futures)
    import numpy as np

    result = dict(parts[0])
    result["columns"] = {
        k: np.concatenate([p["columns"][k] for p in parts]) for k in parts[0]["columns"]
    }
    result["error"] = [e for p in parts for e in p["error"]]
    result["axis_values"] = [np.asarray(a, dtype=np.float64) for a in axes]
    return _finish(result, as_frame)
