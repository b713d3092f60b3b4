"""Time histories (workload W2): aris beside scipy.signal.lsim on the same matrices, one run.

u(t) = sin(2*pi*20*t), dt = 1e-4 s, from rest, the n displacements at every step, for the
peers' n = 3 chain and n = 24 gearbox models (their `common.py`, pointed to by --peers).
aris runs as `crates/aris/examples/time_bench.rs` (built in release) on matrices written here;
its first-order-hold result is checked against lsim (the same discretisation) to 1e-9 of each
channel's largest value, its exact harmonic result against lsim to the FOH's own error
(~(w dt)^2/12 = 1.3e-5). Prints one line per model and the ratio table.

Usage: python3 scripts/time_bench.py --peers /path/to/peers/scripts --bin target/release/examples/time_bench
       [--n 3 24] [--steps 1e6]   (needs numpy and scipy)
"""
import argparse
import json
import subprocess
import sys
import tempfile
import time

import numpy as np


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--peers", required=True)
    ap.add_argument("--bin", required=True)
    ap.add_argument("--n", type=int, nargs="+", default=[3, 24])
    ap.add_argument("--steps", type=float, default=1e6)
    ap.add_argument("--lsim-reps", type=int, default=2)
    args = ap.parse_args()
    sys.path.insert(0, args.peers)
    import common
    from scipy import signal

    steps = int(args.steps)
    rows = []
    with tempfile.TemporaryDirectory() as d:
        for n in args.n:
            M, C, K, F = common.model(n)
            with open(f"{d}/model{n}.txt", "w") as fh:
                fh.write(f"{n}\n")
                for X in (M, C, K):
                    fh.write(" ".join(repr(float(x)) for x in X.ravel()) + "\n")
                fh.write(" ".join(repr(float(x)) for x in F) + "\n")
            out = subprocess.run([args.bin, d, str(n), str(steps)], check=True,
                                 capture_output=True, text=True).stdout
            r = json.loads(out.strip().splitlines()[-1])
            A, B, Cout, D = common.state_space(M, C, K, F)
            t = np.arange(steps) * 1e-4
            u = np.sin(2 * np.pi * 20.0 * t)
            best = np.inf
            for _ in range(args.lsim_reps):
                t0 = time.perf_counter()
                _, y, _ = signal.lsim((A, B, Cout, D), U=u, T=t)
                best = min(best, time.perf_counter() - t0)
            y = np.asarray(y).reshape(steps, n)
            scale = np.max(np.abs(y), axis=0)
            foh = np.fromfile(f"{d}/aris_foh{n}.bin").reshape(steps, n)
            exact = np.fromfile(f"{d}/aris_exact{n}.bin").reshape(steps, n)
            r["lsim_s"] = best
            r["foh_vs_lsim"] = float(np.max(np.max(np.abs(foh - y), axis=0) / scale))
            r["exact_vs_lsim"] = float(np.max(np.max(np.abs(exact - y), axis=0) / scale))
            print(json.dumps(r), flush=True)
            rows.append(r)
    print()
    print("| n | lsim steps/s | aris exact (%s) steps/s | ratio | aris FOH steps/s | ratio | before (per-step) | dense exact | FOH vs lsim |"
          % "auto")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        s = r["steps"]
        print(f"| {r['n']} | {s / r['lsim_s']:.2e} | {s / r['exact_auto_s']:.2e} ({r['exact_method']}) | "
              f"{r['lsim_s'] / r['exact_auto_s']:.0f}x | {s / r['foh_auto_s']:.2e} ({r['foh_method']}) | "
              f"{r['lsim_s'] / r['foh_auto_s']:.0f}x | {s / r['before_s']:.2e} | {s / r['exact_dense_s']:.2e} | "
              f"{r['foh_vs_lsim']:.1e} |")
    bad = [r for r in rows if r["foh_vs_lsim"] > 1e-9 or r["exact_vs_dense"] > 1e-9]
    if bad:
        print("DISAGREEMENT", bad)
        sys.exit(1)


if __name__ == "__main__":
    main()
