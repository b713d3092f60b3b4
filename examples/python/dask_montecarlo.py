"""A tolerance Monte Carlo of the hydraulic isolator run on a Dask cluster, chunk by chunk,
identical to the one-process run with the same seed.

    python examples/python/dask_montecarlo.py                      # a LocalCluster here
    python examples/python/dask_montecarlo.py tcp://SCHEDULER:8786 # a real cluster

For a real cluster: `dask scheduler` on one machine, `dask worker tcp://SCHEDULER:8786` on the
others, each with the aris wheel installed (pip install aris-*.whl). The model file need not
be on the workers: a pickled aris.Model carries its text and the files it names.
"""

import pathlib
import sys
import time

import aris
import aris.dask
from dask.distributed import Client, LocalCluster

here = pathlib.Path(__file__).resolve().parent
model = aris.load(here.parent / "braun1980-hydraulic.toml")

params = {
    "isolator.k_d": {"distribution": "normal", "tolerance_rel": 0.02, "k": 3.0},
    "isolator.m_d": {"distribution": "normal", "tolerance_rel": 0.05, "k": 3.0},
    "isolator.a_s": {"distribution": "uniform", "lo": 0.995e-3, "hi": 1.005e-3},
    "isolator.k_v": {"distribution": "lognormal", "sigma_ln": 0.1},
}
metrics = ["antiresonance_hz", "isolation_efficiency.4P"]
study = dict(requirements=["isolation_efficiency.4P >= 0.9"], samples=400, seed=1,
             sampling="latin_hypercube", rotor={"blades": 4, "rpm": 383.0})


def run(client):
    t0 = time.perf_counter()
    r = aris.dask.monte_carlo(model, params, metrics, client=client, **study)
    t1 = time.perf_counter()
    print(f"{r['samples']} samples on {len(client.scheduler_info()['workers'])} workers "
          f"in {t1 - t0:.1f} s; yield {100 * r['yield_fraction']:.1f} %")
    for name, s in r["summaries"].items():
        print(f"  {name:28s} mean {s['mean']:.6g}  std {s['std']:.3g}")
    one = model.monte_carlo(params, metrics, **study)
    same = all((one["columns"][k] == r["columns"][k]).all() for k in one["columns"])
    print("identical to the one-process run:", same and one["summaries"] == r["summaries"])


def main():
    if len(sys.argv) > 1:
        with Client(sys.argv[1]) as client:
            run(client)
        return
    with LocalCluster(processes=True, n_workers=2, threads_per_worker=1,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        run(client)


if __name__ == "__main__":
    main()
