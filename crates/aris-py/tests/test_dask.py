"""aris.dask on a LocalCluster of two worker processes (the stand-in for a multi-machine
cluster): results identical to the one-process study with the same seed."""

import numpy as np
import pytest

import aris
from conftest import EXAMPLES

distributed = pytest.importorskip("distributed")
import aris.dask  # noqa: E402

PARAMS = {
    "isolator.k_d": {"distribution": "normal", "tolerance_rel": 0.02, "k": 3.0},
    "isolator.m_d": {"distribution": "normal", "tolerance_rel": 0.05, "k": 3.0},
    "isolator.a_s": {"distribution": "uniform", "lo": 0.995e-3, "hi": 1.005e-3},
}
METRICS = ["antiresonance_hz", "isolation_efficiency.4P"]
ROTOR = {"blades": 4, "rpm": 383.0}


@pytest.fixture(scope="module")
def client():
    # Two worker processes, one thread each; no dashboard (no port to bind).
    with distributed.LocalCluster(
        processes=True, n_workers=2, threads_per_worker=1, dashboard_address=None
    ) as cluster, distributed.Client(cluster) as c:
        yield c


def equal(a, b):
    assert a.keys() == b.keys()
    for k in a:
        if k == "columns":
            assert a[k].keys() == b[k].keys()
            for c in a[k]:
                assert np.array_equal(a[k][c], b[k][c], equal_nan=True), c
        elif k == "axis_values":
            assert all(np.array_equal(x, y) for x, y in zip(a[k], b[k]))
        else:
            assert a[k] == b[k], k


@pytest.mark.parametrize("sampling", ["plain", "latin_hypercube"])
def test_monte_carlo_on_two_worker_processes_is_identical_to_one_process(client, sampling):
    m = aris.load(EXAMPLES / "braun1980-hydraulic.toml")
    m["isolator.k_z"] = 1.35e4  # a value set after loading travels with the model
    # About half the samples meet a requirement at the nominal antiresonance.
    f0 = m.tune()["isolators"][0]["antiresonance_hz"]["model"]
    kw = dict(requirements=[f"antiresonance_hz <= {f0!r}"], samples=60, seed=11,
              sampling=sampling, rotor=ROTOR)
    one = m.monte_carlo(PARAMS, METRICS, **kw)
    many = aris.dask.monte_carlo(m, PARAMS, METRICS, client=client, n_chunks=7, **kw)
    equal(one, many)
    # The workers really were separate processes.
    assert len(client.scheduler_info()["workers"]) == 2
    assert 0.0 < one["yield_fraction"] < 1.0


def test_sweep_on_two_worker_processes_is_identical_to_one_process(client):
    m = aris.load(EXAMPLES / "braun1980-mechanical.toml")
    args = ("isolator.m_d", {"from": 0.5, "to": 2.0, "points": 9, "spacing": "log"},
            ["antiresonance_hz", "peak_transmissibility"], "isolator.k_d", [0.9e6, 1.1e6])
    one = m.sweep(*args)
    many = aris.dask.sweep(m, *args, client=client, n_chunks=4)
    equal(one, many)


def test_a_bad_study_fails_before_anything_is_sent(client):
    m = aris.load(EXAMPLES / "braun1980-hydraulic.toml")
    with pytest.raises(aris.ArisError, match="samples"):
        aris.dask.monte_carlo(m, PARAMS, METRICS, samples=0, rotor=ROTOR, client=client)


def test_chunks_cover_the_range_once():
    assert aris.dask.chunks(10, 3) == [(0, 4), (4, 7), (7, 10)]
    assert aris.dask.chunks(2, 5) == [(0, 1), (1, 2)]
    assert aris.dask.chunks(0, 3) == []
