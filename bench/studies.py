#!/usr/bin/env python3
"""Issue 9's Monte Carlo speed target: aris beside the best numpy, same samples, one run.

    python3 bench/studies.py [--designs N] [--points P] [--budget S] [--threads T]
                             [--smoke] [--json OUT.json] [--curve]

The work (both sides do exactly this; see crates/aris/examples/study_bench.rs): N designs of
the Table 2 hydraulic rig (examples/braun1980-hydraulic.toml) with normal tolerances (±2 % on
k_D, ±5 % on M_D, ±0.5 % on A_s, ±10 % on k_v, all at 3σ), drawn by aris (seeded) and read
here; per design the transmissibility T = M_F z̈_F / F_R at P evenly spaced frequencies
5 … 60 Hz plus 4Ω (25.53 Hz), and three metrics: max |T| on the grid, its frequency, |T| at
4Ω. numpy builds M, C, K of every design vectorised from the same element equations as
aris (isolator.rs, Appendix B: springs and dampers k·a aᵀ on z_R − z_F, Q_A(z_R − z_F),
z_R − z_D, (Q_A − 1)z_R − Q_A z_F + z_D; c_D = 2 ζ_tot √(k_tot M_R) with
k_tot = k_D + Q_A²(k_s + k_z k_v/(k_z + k_v))), then:

  * numpy batched solve: np.linalg.solve over designs × frequencies (chunks of designs);
  * numpy modal (eigen once per design): np.linalg.eig of the 6 × 6 first-order matrix of
    every design (batched), residues by one batched solve, then the sum over the 6 poles;
(A third, Cramer's rule written out for the one 3 × 3 entry, was tried: 2.7× slower than the
modal peer and 1.4e-8 off at the resonance peak — the determinant's cancellation — so it is
not a peer.)

Agreement: each peer's metrics and the first 64 designs' curves against aris's, relative to
the design's largest |T| on the grid: ≤ 1e-9 for the solve peer; the modal peer
to its own rounding bound 2ε‖A‖/min|Re λ| (as bench/peers.py) when that is larger. Exit 1
if any peer disagrees. Each side's time is the median over repetitions within --budget
seconds (after a warm-up call); aris's from the example binary (release), numpy's here.
OpenBLAS is pinned to one thread per process (the machine's two cores are aris's by rayon;
numpy's batched linalg on 3 × 3 matrices does not thread anyway).

`--curve`: also aris's cost against designs (1e3 … 1e4) and frequencies (100 … 2000) —
linear — into the JSON and a table. `--smoke`: 200 designs × 50 frequencies, agreement only.
"""
import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)

for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")


def python_with_numpy():
    """Re-executes in $ARIS_PYTHON or target/pyenv's python if this one lacks numpy."""
    try:
        import numpy  # noqa: F401
        return
    except ImportError:
        pass
    # A venv's python is often a symlink to the system one (same realpath, other sys.prefix),
    # so compare the paths as written and guard against re-executing twice.
    if os.environ.get("ARIS_STUDIES_REEXEC") != "1":
        for py in (os.environ.get("ARIS_PYTHON"), os.path.join(ROOT, "target", "pyenv", "bin", "python")):
            if py and os.path.exists(py) and os.path.abspath(py) != os.path.abspath(sys.executable):
                os.environ["ARIS_STUDIES_REEXEC"] = "1"
                os.execv(py, [py, os.path.abspath(__file__), *sys.argv[1:]])
    sys.exit("bench/studies.py needs numpy: run scripts/pyenv.sh or set ARIS_PYTHON")


python_with_numpy()
import numpy as np  # noqa: E402

from peers import bench, machine  # noqa: E402  (timing helper and machine description)

# The file's values (examples/braun1980-hydraulic.toml).
M_R, M_F = 135.0, 300.0
K_AIR, C_AIR, K_LEAF_R, K_LEAF_F = 4.0e3, 20.0, 1.0e3, 1.0e3
A_P, K_P, K_S, K_Z, ZETA = 7.3e-3, 0.0, 2.0e3, 800.0, 0.002
# Order of the drawn parameters (study_bench.rs TOLERANCES).
PARAMS = ["isolator.k_d", "isolator.m_d", "isolator.a_s", "isolator.k_v"]


def rank_one(a, v):
    """Σ v_k a_k a_kᵀ for a (N, 3) combination and (N,) values: (N, 3, 3)."""
    return v[:, None, None] * a[:, :, None] * a[:, None, :]


def matrices(S):
    """M, C, K (N × 3 × 3) of every design; coordinates z_R, z_F, z_D."""
    n = S.shape[0]
    k_d, m_d, a_s, k_v = S.T
    q = A_P / a_s
    one, zero = np.ones(n), np.zeros(n)
    rel = np.stack([one, -one, zero], 1)
    sec = np.stack([q, -q, zero], 1)
    add = np.stack([one, zero, -one], 1)
    xi = np.stack([q - 1.0, -q, one], 1)
    k_tot = k_d + K_P + q * q * (K_S + K_Z / (1.0 + K_Z / k_v))
    c_d = 2.0 * ZETA * np.sqrt(k_tot * M_R)
    M = np.zeros((n, 3, 3))
    M[:, 0, 0] = M_R
    M[:, 1, 1] = M_F
    M[:, 2, 2] = m_d
    K = rank_one(rel, k_d + K_P) + rank_one(sec, K_S * one) + rank_one(add, K_Z * one) \
        + rank_one(xi, k_v)
    K[:, 0, 0] += K_AIR + K_LEAF_R
    K[:, 1, 1] += K_LEAF_F
    C = rank_one(rel, c_d)
    C[:, 0, 0] += C_AIR
    return M, C, K


def metrics_of(T, f):
    """(N, P + 1) complex T → (N, 3): max |T| on the grid, its frequency, |T| at 4Ω."""
    a = np.abs(T[:, :-1])
    k = np.argmax(a, axis=1)
    return np.stack([a[np.arange(a.shape[0]), k], f[k], np.abs(T[:, -1])], 1)


def peer_solve(S, f, chunk=256):
    M, C, K = matrices(S)
    w = 2 * np.pi * f
    out = np.empty((S.shape[0], 3))
    curves = None
    b = np.zeros((1, 1, 3, 1), complex)
    b[..., 0, 0] = 1.0
    for s in range(0, S.shape[0], chunk):
        sl = slice(s, s + chunk)
        Z = K[sl, None] - (w * w)[None, :, None, None] * M[sl, None] \
            + 1j * w[None, :, None, None] * C[sl, None]
        x = np.linalg.solve(Z, np.broadcast_to(b, Z.shape[:2] + (3, 1)))[..., 1, 0]
        T = -(w * w) * M_F * x
        out[sl] = metrics_of(T, f)
        if s == 0:
            curves = np.abs(T[:64])
    return out, curves


def peer_modal(S, f, chunk=512):
    M, C, K = matrices(S)
    n = S.shape[0]
    w = 2 * np.pi * f
    Minv = np.linalg.inv(M)
    A = np.zeros((n, 6, 6))
    A[:, :3, 3:] = np.eye(3)
    A[:, 3:, :3] = -Minv @ K
    A[:, 3:, 3:] = -Minv @ C
    lam, V = np.linalg.eig(A)
    B = np.zeros((n, 6), complex)
    B[:, 3:] = Minv[:, :, 0]
    beta = np.linalg.solve(V, B[..., None])[..., 0]
    r = V[:, 1, :] * beta  # residues of z_F / F_R
    out = np.empty((n, 3))
    curves = None
    for s in range(0, n, chunk):
        sl = slice(s, s + chunk)
        x = (r[sl, None, :] / (1j * w[None, :, None] - lam[sl, None, :])).sum(-1)
        T = -(w * w) * M_F * x
        out[sl] = metrics_of(T, f)
        if s == 0:
            curves = np.abs(T[:64])
    bound = 2 * np.finfo(float).eps * np.abs(A).sum(1).max(1) / np.abs(lam.real).min(1)
    return out, curves, float(bound.max())


def run_aris(designs, points, budget, threads, out_dir, method="modal"):
    cmd = [os.path.join(ROOT, "target", "release", "examples", "study_bench"),
           "--designs", str(designs), "--points", str(points), "--budget", str(budget),
           "--method", method]
    if threads:
        cmd += ["--threads", str(threads)]
    if out_dir:
        cmd += ["--out", out_dir]
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=True)
    return json.loads(p.stdout)


def agreement(ref_m, ref_c, m, c):
    """Largest difference of |T| (metrics 0 and 2, curves) relative to each design's peak,
    and whether the peak frequency is the same grid point."""
    scale = ref_m[:, 0]
    e_m = np.max(np.abs(m[:, [0, 2]] - ref_m[:, [0, 2]]) / scale[:, None])
    e_c = np.max(np.abs(c - ref_c) / scale[: c.shape[0], None])
    same_peak = float(np.mean(m[:, 1] == ref_m[:, 1]))
    return float(max(e_m, e_c)), same_peak


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--designs", type=int, default=10_000)
    ap.add_argument("--points", type=int, default=500)
    ap.add_argument("--budget", type=float, default=3.0)
    ap.add_argument("--threads", type=int, default=0, help="aris's rayon threads (0: all cores)")
    ap.add_argument("--smoke", action="store_true")
    ap.add_argument("--curve", action="store_true")
    ap.add_argument("--json", default=os.path.join(ROOT, "target", "bench", "studies.json"))
    ap.add_argument("--no-build", action="store_true")
    ap.add_argument("--method", default="modal",
                    help="aris's path: modal (the study kernel, aris::frf::batch) or auto "
                         "(every design rebuilt from the file, the engine's plan)")
    a = ap.parse_args()
    if a.smoke:
        a.designs, a.points, a.budget = 200, 50, 0.0
    if not a.no_build:
        subprocess.run(["cargo", "build", "--release", "-q", "-p", "aris", "--example",
                        "study_bench"], cwd=ROOT, check=True)
    tmp = tempfile.mkdtemp(prefix="aris-studies-")
    ours = run_aris(a.designs, a.points, a.budget, a.threads, tmp, a.method)
    # The general path in the same run, for the kernel's own gain.
    general = None if a.smoke or a.method == "auto" else run_aris(
        a.designs, a.points, a.budget, a.threads, None, "auto")
    rd = lambda name: np.fromfile(os.path.join(tmp, name), dtype="<f8")  # noqa: E731
    S = rd("samples.f64").reshape(a.designs, len(PARAMS))
    f = rd("frequencies.f64")
    ref_m = rd("metrics.f64").reshape(a.designs, 3)
    ref_c = rd("curves.f64").reshape(-1, f.size)
    if ours["failed"]:
        sys.exit(f"aris could not evaluate {ours['failed']} designs")

    rows, bad = [], []
    peers = {
        "numpy batched solve": lambda: peer_solve(S, f),
        "numpy modal (eigen once per design)": lambda: peer_modal(S, f),
    }
    for name, fn in peers.items():
        res, t = bench(fn, a.budget)
        tol = 1e-9
        note = ""
        if len(res) == 3:
            tol = max(tol, res[2])
            note = f" (tol {tol:.1e}: the modal peer's own rounding bound)" if tol > 1e-9 else ""
        err, same = agreement(ref_m, ref_c, res[0], res[1])
        ok = err <= tol
        if not ok:
            bad.append(name)
        rows.append(dict(peer=name, time=t, agreement=err, tol=tol, same_peak_point=same,
                         ok=ok, note=note, speedup=t["median_s"] / ours["median_s"]))
    curve = []
    if a.curve:
        for d, p in [(1000, a.points), (3000, a.points), (10000, a.points), (30000, a.points),
                     (a.designs, 100), (a.designs, 1000), (a.designs, 2000)]:
            r = run_aris(d, p, min(a.budget, 2.0), a.threads, None, a.method)
            curve.append(dict(designs=d, points=p, median_s=r["median_s"],
                              per_point_ns=1e9 * r["median_s"] / (d * (p + 1))))
    result = dict(machine=machine(), designs=a.designs, points=a.points, aris=ours,
                  aris_general=general,
                  peers=rows, curve=curve, load=os.getloadavg(),
                  when=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()))
    os.makedirs(os.path.dirname(a.json), exist_ok=True)
    with open(a.json, "w") as fh:
        json.dump(result, fh, indent=1)

    fmt = lambda t: f"{t:.3g} s" if t >= 1e-3 else f"{t * 1e3:.3g} ms"  # noqa: E731
    print(f"Monte Carlo, {a.designs} hydraulic-rig designs × {a.points} frequencies (+ 4Ω), "
          f"aris on {ours['threads']} threads: {fmt(ours['median_s'])} "
          f"(median of {ours['reps']}, method {ours['method']}); load {os.getloadavg()[0]:.2f}")
    if general:
        print(f"aris general path (--method auto, every design rebuilt from the file): "
              f"{fmt(general['median_s'])}, {general['median_s'] / ours['median_s']:.3g}× the kernel's time")
    print()
    print("| peer | peer time | aris time | speed-up (peer ÷ aris) | agreement | target | met? |")
    print("|---|---|---|---|---|---|---|")
    best = min(r["time"]["median_s"] for r in rows)
    for r in rows:
        # The target applies to the full size; a smoke run checks agreement only.
        tgt = "≥ 20× best numpy" if r["time"]["median_s"] == best and not a.smoke else ""
        met = ("yes" if r["speedup"] >= 20 else "no") if tgt else ""
        print(f"| {r['peer']} | {fmt(r['time']['median_s'])} | {fmt(ours['median_s'])} | "
              f"{r['speedup']:.3g}× | {r['agreement']:.1e}{r['note']} | {tgt} | {met} |")
    if curve:
        print()
        print("| designs | frequencies | aris time | per point |")
        print("|---|---|---|---|")
        for c in curve:
            print(f"| {c['designs']} | {c['points']} + 1 | {fmt(c['median_s'])} | "
                  f"{c['per_point_ns']:.3g} ns |")
    print(f"\n# platform {platform.machine()}, results in {a.json}", file=sys.stderr)
    if bad:
        sys.exit(f"DISAGREE: {', '.join(bad)}")


if __name__ == "__main__":
    main()
