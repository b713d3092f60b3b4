#!/usr/bin/env python3
"""aris beside its peers, in one run, on the same matrices.

    python3 bench/peers.py [--smoke] [--only NAME,...] [--budget S] [--limit S]
                           [--json OUT.json] [--md OUT.md] [--no-c] [--peak]

What it does, in order:
 1. Makes its own Python environment: a venv at $ARIS_BENCH_VENV (default target/bench-venv)
    with numpy, scipy, control and threadpoolctl installed by pip, reused when present, and
    re-runs itself inside it.
 2. Writes the benchmark models (bench/gen_models.py) and builds aris (release): the CLI and
    the `workloads` example.
 3. Runs aris's workloads (`cargo run --release -p aris --example workloads -- --json ...`):
    each times only the engine call (median of repetitions; start-up and parsing excluded)
    and reports check values.
 4. Exports each model's matrices with `aris export FILE --matrices OUT.json` and runs the
    peers on them: numpy batched `np.linalg.solve`, numpy modal (eigen once), python-control
    `frequency_response`, `scipy.signal.freqresp` (3 coordinates only: its state-space to
    zeros/poles conversion loses accuracy from 24 on), `scipy.signal.lsim`, scipy `eig`,
    LAPACK dgeev called from C, scipy QZ on the Rosenbrock pencil, and (with gcc) the
    hand-written C kernels of ../shared/peers (SIMD LU across frequencies, pivoted LU, modal,
    first-order hold).
 5. Checks that every peer agrees with aris (below) and FAILS LOUDLY (exit 1) otherwise.
 6. Prints the ratio table as markdown (aris ÷ peer time, and the speed-up peer ÷ aris) and
    writes everything as JSON.

Agreement (each against aris's own check values):
  * frequency response: max over the check points of |H_peer − H_aris| / max_f |H_aris|
    (complex values, scaled by the channel's norm over the whole sweep) ≤ 1e-9; the modal
    peers (eigen once) to their own rounding bound 2ε‖A‖/min|Re λ| where that is larger
    (see modal_tolerance: at 200 coordinates they are ~2e-9 off while every direct peer
    agrees with aris to ≤ 1e-11);
  * time history: max |y_peer − y_aris| / max_t |y_aris| ≤ 1e-9, for the exact peers (lsim
    and the C stepper on the system augmented with the sinusoid's oscillator, zero input:
    exact stepping, as aris does). `lsim` with the sampled sinusoid as input (first-order
    hold, how one would call it) interpolates the input linearly between samples: its error
    is about (ωΔt)²/12 ≈ 1.3e-5 of the amplitude at 20 Hz and Δt = 1e-4 s, so it is checked
    to 1e-4 and marked as approximate;
  * modes: every aris eigenvalue within 1e-9·|λ| of a peer eigenvalue, counts equal;
  * zeros: every aris zero (and conjugate) within 1e-6·|z| of a finite peer zero (QZ's own
    backward error on this pencil: its entries span 1 … 1e8 after M⁻¹K), counts equal.

`--smoke`: tiny sizes, agreement only (a couple of minutes including the venv); the
C peers are used when gcc is present. `--peak` also measures this machine's FMA peak
(bench/c/peak.c) and states the small-system path's fraction of it.
"""
import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
TARGET = os.path.join(ROOT, "target")
VENV = os.environ.get("ARIS_BENCH_VENV", os.path.join(TARGET, "bench-venv"))
PACKAGES = ["numpy", "scipy", "control", "threadpoolctl"]


# ----------------------------------------------------------------- environment


def in_venv():
    return os.path.realpath(sys.prefix) == os.path.realpath(VENV)


def ensure_venv():
    """Creates (or reuses) the venv with the peers and re-executes this script in it."""
    if in_venv():
        return
    py = os.path.join(VENV, "bin", "python")
    if not os.path.exists(py):
        print(f"# creating the peers' venv at {VENV}", file=sys.stderr)
        subprocess.check_call([sys.executable, "-m", "venv", VENV])
    probe = "import numpy, scipy, control, threadpoolctl"
    if subprocess.call([py, "-c", probe], stderr=subprocess.DEVNULL) != 0:
        print(f"# installing {' '.join(PACKAGES)} into {VENV}", file=sys.stderr)
        subprocess.check_call([py, "-m", "pip", "install", "-q", "--disable-pip-version-check",
                               *PACKAGES])
    os.execv(py, [py, os.path.abspath(__file__), *sys.argv[1:]])


def sh(cmd, **kw):
    print("# " + " ".join(cmd), file=sys.stderr)
    return subprocess.run(cmd, check=True, cwd=ROOT, **kw)


# ----------------------------------------------------------------- timing


def bench(fn, budget):
    """Median seconds of fn() after one warm-up call (whose result is returned)."""
    t0 = time.perf_counter()
    result = fn()
    first = time.perf_counter() - t0
    if budget <= 0 or first > budget:  # agreement only, or a long call: that one call
        return result, dict(median_s=first, min_s=first, reps=1, first_s=first)
    reps = int(max(3, min(31, budget / max(first, 1e-9))))
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return result, dict(median_s=statistics.median(ts), min_s=min(ts), reps=reps, first_s=first)


# ----------------------------------------------------------------- the models' matrices


class System:
    """The reduced second-order system aris exported (no rigid links in these models, so
    the reduced coordinates are the named ones)."""

    def __init__(self, path):
        import numpy as np
        with open(path) as fh:
            doc = json.load(fh)
        r = doc["reduced"]
        self.M, self.C, self.K = (np.array(r[k], dtype=float) for k in ("m", "c", "k"))
        self.B = np.array(r["b"], dtype=float)
        self.F = self.B[:, 0].copy()
        self.D = np.array(r["output_displacement"], dtype=float).reshape(-1, self.n)
        self.V = np.array(r["output_velocity"], dtype=float).reshape(-1, self.n)
        self.A = np.array(r["output_acceleration"], dtype=float).reshape(-1, self.n)
        self.outputs = [o["name"] for o in doc["outputs"]]
        self._ss = None

    @property
    def n(self):
        return self.M.shape[0]

    def rows(self, names):
        idx = [self.outputs.index(c) for c in names]
        return self.D[idx], self.V[idx], self.A[idx]

    def state_space(self):
        """A = [[0, I], [−M⁻¹K, −M⁻¹C]], B = [0; M⁻¹F] (the peers' W1/W3 form)."""
        import numpy as np
        if self._ss is None:
            n = self.n
            A = np.zeros((2 * n, 2 * n))
            A[:n, n:] = np.eye(n)
            A[n:, :n] = -np.linalg.solve(self.M, self.K)
            A[n:, n:] = -np.linalg.solve(self.M, self.C)
            B = np.zeros((2 * n, 1))
            B[n:, 0] = np.linalg.solve(self.M, self.F)
            self._ss = (A, B)
        return self._ss


# ----------------------------------------------------------------- peers: frequency response


def frf_peers(sy, w, one, have_c):
    """Peers computing X (N × n) of (K − ω²M + iωC) X = F, or (one=True) only the first
    channel's coordinate where the method allows it."""
    import numpy as np
    import scipy.linalg as sla
    M, C, K, F = sy.M, sy.C, sy.K, sy.F
    n = sy.n
    A, B = sy.state_space()
    Fc = F.astype(complex)
    peers = {}

    chunk = max(1, int(64e6 // (16 * n * n)))

    def batched():
        X = np.empty((w.size, n), dtype=complex)
        for s in range(0, w.size, chunk):
            ww = w[s:s + chunk, None, None]
            Z = K - ww ** 2 * M + 1j * ww * C
            b = np.broadcast_to(Fc, (ww.shape[0], n))[..., None]
            X[s:s + chunk] = np.linalg.solve(Z, b)[..., 0]
        return X
    peers["numpy batched solve"] = batched

    mchunk = max(1, int(64e6 // (16 * 2 * n)))

    def modal():
        lam, V = sla.eig(A)
        beta = np.linalg.solve(V, B[:, 0])
        Phi = V[:n]
        if one:
            Phi = Phi[:1]
        X = np.empty((w.size, Phi.shape[0]), dtype=complex)
        for s in range(0, w.size, mchunk):
            Dm = beta / (1j * w[s:s + mchunk, None] - lam)
            X[s:s + mchunk] = Dm @ Phi.T
        return X
    peers["numpy modal (eigen once)"] = modal

    def control_fr():
        import control
        Cout = np.hstack([np.eye(n), np.zeros((n, n))])
        if one:
            Cout = Cout[:1]
        sysc = control.ss(A, B, Cout, np.zeros((Cout.shape[0], 1)))
        r = control.frequency_response(sysc, w)
        return np.asarray(r.complex).reshape(Cout.shape[0], w.size).T
    peers["python-control frequency_response"] = control_fr

    if n <= 3:
        def scipy_fr():
            import warnings
            from scipy import signal
            rows = 1 if one else n
            X = np.empty((w.size, rows), dtype=complex)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                for j in range(rows):
                    e = np.zeros((1, 2 * n))
                    e[0, j] = 1.0
                    _, h = signal.freqresp(signal.StateSpace(A, B, e, np.zeros((1, 1))), w)
                    X[:, j] = h
            return X
        peers["scipy.signal.freqresp"] = scipy_fr

    if have_c:
        import refkernels as rk
        peers["C SIMD LU (8 frequencies per register)"] = lambda: rk.frf_lu(M, C, K, F, w, soa=True)
        peers["C pivoted LU per frequency"] = lambda: rk.frf_lu(M, C, K, F, w)

        def c_modal():
            lam, V = sla.eig(A)
            beta = np.linalg.solve(V, B[:, 0])
            Phi = V[:1] if one else V[:n]
            return rk.Modal(lam, Phi, beta)(w)
        peers["C modal"] = c_modal
    return peers


def modal_tolerance(sy):
    """The modal peers' own rounding bound: eigenvalues of A = [[0, I], [−M⁻¹K, −M⁻¹C]] carry
    an absolute error of about ε‖A‖, and near the least damped pole the response's relative
    error is that over the pole's distance |Re λ| from the axis (2 ε‖A‖/|Re λ|, twice for
    the residue). With stiff modes (‖A‖ ≈ 2.5e8 s⁻² at n = 200) beside 0.4 s⁻¹ of damping
    this is far above 1e-9, so those peers are checked to it (and say so)."""
    import numpy as np
    import scipy.linalg as sla
    A, _ = sy.state_space()
    lam = sla.eigvals(A)
    return float(2 * np.finfo(float).eps * np.linalg.norm(A, 1) / np.min(np.abs(lam.real)))


def frf_agreement(sy, X, w, check):
    """max_channel max_points |H_peer − H_aris| / scale_channel."""
    import numpy as np
    idx = np.array(check["index"])
    D, V, Ao = sy.rows(check["channels"])
    ww = w[idx]
    ncols = X.shape[1]
    worst = 0.0
    for c, name in enumerate(check["channels"]):
        row = (D[c][None, :] + 1j * ww[:, None] * V[c][None, :]
               - (ww ** 2)[:, None] * Ao[c][None, :])[:, :ncols]
        if ncols < sy.n:  # a one-channel peer: X holds that channel's coordinate only
            h = X[idx, 0]
        else:
            h = np.sum(row * X[idx], axis=1)
        ref = np.array(check["re"][c]) + 1j * np.array(check["im"][c])
        worst = max(worst, float(np.max(np.abs(h - ref)) / check["scale"][c]))
    return worst


# ----------------------------------------------------------------- peers: time history


def time_peers(sy, steps, have_c):
    """u(t) = sin(2π·20·t), Δt = 1e-4 s, from rest; the n displacements at every step."""
    import numpy as np
    from scipy import signal
    import scipy.linalg as sla
    n = sy.n
    A, B = sy.state_space()
    dt, f0 = 1e-4, 20.0
    w0 = 2 * np.pi * f0
    t = np.arange(steps) * dt
    Cout = np.hstack([np.eye(n), np.zeros((n, n))])
    # The sinusoid's oscillator appended (s' = ω c, c' = −ω s, s(0) = 0, c(0) = 1, u = s):
    # the response is then that of an autonomous system, stepped exactly by e^{A_aug Δt}.
    na = 2 * n + 2
    Aa = np.zeros((na, na))
    Aa[:2 * n, :2 * n] = A
    Aa[:2 * n, 2 * n] = B[:, 0]
    Aa[2 * n, 2 * n + 1] = w0
    Aa[2 * n + 1, 2 * n] = -w0
    x0 = np.zeros(na)
    x0[2 * n + 1] = 1.0
    Ca = np.hstack([Cout, np.zeros((n, 2))])
    peers = {}

    def lsim_exact():
        _, y, _ = signal.lsim((Aa, np.zeros((na, 1)), Ca, np.zeros((n, 1))), U=None, T=t,
                              X0=x0)
        return y.reshape(steps, n)
    peers["scipy.signal.lsim (exact: oscillator appended)"] = (lsim_exact, 1e-9)

    def lsim_foh():
        u = np.sin(w0 * t)
        _, y, _ = signal.lsim((A, B, Cout, np.zeros((n, 1))), U=u, T=t)
        return y.reshape(steps, n)
    peers["scipy.signal.lsim (sampled input, FOH)"] = (lsim_foh, 1e-4)

    if have_c:
        import refkernels as rk

        def c_foh():
            Ad = sla.expm(Aa * dt)
            z = np.zeros(na)
            return rk.ts_foh(Ad, z, z, np.zeros(steps), x0, n)
        peers["C first-order-hold stepper (oscillator appended)"] = (c_foh, 1e-9)
    return peers


def time_agreement(sy, Y, check):
    import numpy as np
    idx = np.array(check["index"])
    worst = 0.0
    for c, name in enumerate(check["channels"]):
        D = sy.D[sy.outputs.index(name)]
        y = Y[idx] @ D
        worst = max(worst, float(np.max(np.abs(y - np.array(check["y"][c]))) / check["scale"][c]))
    return worst


# ----------------------------------------------------------------- modes and zeros


def match(ours, theirs):
    """max over ours of min |z − z'| / |z| over theirs."""
    import numpy as np
    if len(ours) == 0:
        return 0.0
    d = np.abs(ours[:, None] - theirs[None, :]).min(axis=1)
    return float(np.max(d / np.maximum(np.abs(ours), 1e-300)))


def modes_peers(sy, have_c):
    import scipy.linalg as sla
    A, _ = sy.state_space()
    peers = {"scipy eig (values + vectors)": lambda: sla.eig(A)[0]}
    if have_c:
        import refkernels as rk
        peers["LAPACK dgeev with vectors, from C"] = "dgeev"
    return peers


def modes_agreement(check, lam):
    import numpy as np
    ours = np.array(check["re"]) + 1j * np.array(check["im"])
    upper = lam[lam.imag > 0]
    err = match(ours, upper)
    count_ok = len(upper) == len(ours) and check["rigid"] == 0
    return err, count_ok


def zeros_peer(sy, output):
    """Finite generalized eigenvalues of the Rosenbrock pencil ([[A, B], [c, 0]], diag(I, 0))."""
    import numpy as np
    import scipy.linalg as sla
    A, B = sy.state_space()
    n2 = A.shape[0]
    c = np.zeros((1, n2))
    c[0, : sy.n] = sy.D[sy.outputs.index(output)]
    S = np.block([[A, B], [c, np.zeros((1, 1))]])
    T = np.zeros_like(S)
    T[:n2, :n2] = np.eye(n2)

    def run():
        z = sla.eig(S, T, right=False)
        return z[np.isfinite(z) & (np.abs(z) < 1e12)]
    return run


def zeros_agreement(check, z):
    import numpy as np
    anti = np.array(check["re"]) + 1j * np.array(check["im"])
    ours = np.concatenate([anti, anti.conj(), np.array(check["real"], dtype=complex)])
    nonzero = z[np.abs(z) > 1e-6 * max(1.0, np.abs(z).max())]
    err = match(ours, nonzero)
    count_ok = len(nonzero) == len(ours) and len(z) - len(nonzero) == check["at_origin"]
    return err, count_ok


# ----------------------------------------------------------------- machine peak


def machine():
    info = {"python": platform.python_version()}
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        keep = ("Model name", "CPU(s)", "Thread(s) per core", "Core(s) per socket",
                "L1d cache", "L2 cache", "L3 cache", "Flags")
        for line in out.splitlines():
            k, _, v = line.partition(":")
            if k.strip() in keep:
                v = v.strip()
                if k.strip() == "Flags":
                    v = " ".join(f for f in v.split() if f.startswith(("avx", "fma")))
                info[k.strip()] = v
    except FileNotFoundError:
        pass
    import numpy
    import scipy
    info["numpy"] = numpy.__version__
    info["scipy"] = scipy.__version__
    try:
        import control
        info["control"] = control.__version__
    except ImportError:
        pass
    try:
        import threadpoolctl
        info["blas"] = [f"{i.get('internal_api')} {i.get('version')} {i.get('architecture')} "
                        f"{i.get('num_threads')} threads"
                        for i in threadpoolctl.threadpool_info()]
    except ImportError:
        pass
    return info


def measure_peak():
    """Runs bench/c/peak.c: FMA GFLOP/s (scalar, AVX2, AVX-512; 1 and 2 threads)."""
    exe = os.path.join(TARGET, "bench-c", "peak")
    os.makedirs(os.path.dirname(exe), exist_ok=True)
    subprocess.check_call(["gcc", "-O3", "-march=native", "-fopenmp",
                           os.path.join(HERE, "c", "peak.c"), "-o", exe])
    out = subprocess.run([exe], capture_output=True, text=True, check=True).stdout
    rows = [json.loads(l) for l in out.splitlines() if l.startswith("{")]
    return rows


# ----------------------------------------------------------------- targets


TARGETS = {
    # workload: {peer: (minimum speed-up peer/aris, text)}
    "frf_n3": {"numpy batched solve": (40.0, "≥ 40× numpy batched"),
               "C SIMD LU (8 frequencies per register)": (1.0, "faster than C SIMD LU")},
    "frf_n24": {"numpy modal (eigen once)": (5.0, "≥ 5× numpy modal")},
    "frf_n200": {"numpy modal (eigen once)": (5.0, "≥ 5× numpy modal")},
    "time_n3": {"scipy.signal.lsim (sampled input, FOH)": (100.0, "≥ 100× lsim")},
    "time_n24": {"scipy.signal.lsim (sampled input, FOH)": (100.0, "≥ 100× lsim")},
    "modes_n200": {"LAPACK dgeev with vectors, from C": (1 / 1.2, "≤ 1.2× dgeev")},
    "modes_n1000": {"LAPACK dgeev with vectors, from C": (1 / 1.2, "≤ 1.2× dgeev")},
    "zeros_n200": {"scipy QZ, Rosenbrock pencil": (1.0, "≤ scipy QZ")},
}


def fmt_s(t):
    return f"{t:.3g} s" if t >= 1e-3 else f"{t * 1e3:.3g} ms"


# ----------------------------------------------------------------- main


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--smoke", action="store_true", help="tiny sizes, agreement only")
    ap.add_argument("--only", default=None, help="comma-separated workload names")
    ap.add_argument("--budget", type=float, default=None,
                    help="seconds of repetitions per cell (default 3; 0 = one call, the "
                         "smoke default)")
    ap.add_argument("--limit", type=float, default=60.0,
                    help="skip a peer whose estimated time exceeds this many seconds")
    ap.add_argument("--json", default=os.path.join(TARGET, "bench", "peers.json"))
    ap.add_argument("--md", default=os.path.join(TARGET, "bench", "peers.md"))
    ap.add_argument("--no-c", action="store_true", help="skip the C peers")
    ap.add_argument("--peak", action="store_true", help="measure the FMA peak (bench/c/peak.c)")
    ap.add_argument("--cost-vs-n", type=int, default=None,
                    help="aris alone at 1e2 .. 1eK frequencies, 3 coordinates (default 7; smoke 0)")
    ap.add_argument("--blas-threads", type=int, default=None,
                    help="OPENBLAS_NUM_THREADS for the peers (default: unset, all cores)")
    ap.add_argument("--profile", default=os.environ.get("ARIS_BENCH_PROFILE", "release"),
                    help="cargo profile for aris (default release; `dev` reuses a debug build "
                         "for a smoke run, timings then mean nothing)")
    ap.add_argument("--render", default=None, metavar="RUN.json",
                    help="only print the markdown table of an earlier run's JSON")
    args = ap.parse_args()
    if args.render:
        with open(args.render) as fh:
            doc = json.load(fh)
        print(table(doc["rows"], doc["aris"], doc.get("peak")))
        return
    if args.blas_threads is not None and "OPENBLAS_NUM_THREADS" not in os.environ:
        os.environ["OPENBLAS_NUM_THREADS"] = str(args.blas_threads)
        os.environ["OMP_NUM_THREADS"] = str(args.blas_threads)
    ensure_venv()
    import numpy as np

    budget = args.budget if args.budget is not None else (0.0 if args.smoke else 3.0)
    have_c = not args.no_c and shutil.which("gcc") is not None
    if have_c:
        sys.path.insert(0, HERE)
    out_dir = os.path.join(TARGET, "bench")
    os.makedirs(out_dir, exist_ok=True)

    sizes = ["3", "24", "200"] if args.smoke else ["3", "24", "200", "1000"]
    sh([sys.executable, os.path.join(HERE, "gen_models.py"), "--n", *sizes])
    profile = args.profile
    sub = "debug" if profile == "dev" else profile
    sh(["cargo", "build", "--profile", profile, "-q", "-p", "aris-cli"])
    sh(["cargo", "build", "--profile", profile, "-q", "-p", "aris", "--example", "workloads"])
    aris = os.path.join(TARGET, sub, "aris")
    aris_json = os.path.join(out_dir, "aris-workloads.json")
    cmd = [os.path.join(TARGET, sub, "examples", "workloads"), "--json", aris_json,
           "--budget", str(budget)]
    if args.smoke:
        cmd.append("--smoke")
    cost = args.cost_vs_n if args.cost_vs_n is not None else (0 if args.smoke else 7)
    if cost >= 2:
        cmd += ["--cost-vs-n", str(cost)]
    if args.only:
        cmd += ["--only", args.only]
    sh(cmd)
    with open(aris_json) as fh:
        ours = json.load(fh)

    systems = {}

    def system(n):
        if n not in systems:
            path = os.path.join(out_dir, f"n{n}.matrices.json")
            sh([aris, "export", os.path.join(HERE, "models", f"n{n}.toml"), "--matrices", path],
               stdout=subprocess.DEVNULL)
            systems[n] = System(path)
        return systems[n]

    rows = []
    failures = []

    def record(w, peer, timing, err, tol, note=""):
        ok = err is not None and err <= tol
        row = dict(workload=w["name"], n=w["n"], size=w["size"], peer=peer,
                   peer_s=timing["median_s"] if timing else None,
                   aris_s=w["timing"]["median_s"], agreement=err, tolerance=tol, agrees=ok,
                   note=note)
        if timing:
            row["aris_over_peer"] = row["aris_s"] / row["peer_s"]
            row["speedup"] = row["peer_s"] / row["aris_s"]
        t = TARGETS.get(w["name"], {}).get(peer)
        if t and timing:
            row["target"] = t[1]
            row["met"] = row["speedup"] >= t[0]
        rows.append(row)
        status = "ok" if ok else "DISAGREES"
        ptime = fmt_s(timing["median_s"]) if timing else "-"
        print(f"  {peer}: {ptime}, agreement {err:.2e} (tol {tol:g}) {status}", file=sys.stderr)
        if not ok:
            failures.append(f"{w['name']}: {peer} disagrees with aris: {err:.3e} > {tol:g}")

    for w in ours["workloads"]:
        if "error" in w:
            failures.append(f"{w['name']}: aris failed: {w['error']}")
            continue
        name, n, size = w["name"], w["n"], w["size"]
        print(f"# peers: {name} (n = {n}, size {size}), aris {fmt_s(w['timing']['median_s'])}",
              file=sys.stderr)
        sy = system(n)
        check = w["check"]
        if name.startswith("frf_"):
            hz = np.linspace(1.0, 2000.0, size)
            wgrid = 2 * np.pi * hz
            one = len(check["channels"]) == 1
            for peer, fn in frf_peers(sy, wgrid, one, have_c).items():
                # Probe on two short grids (set-up + per point) to skip peers that would take
                # longer than --limit.
                probe = []
                for k in (50, 100):
                    sub = frf_peers(sy, wgrid[:min(size, k)], one, have_c)[peer]
                    sub()  # imports, first-call set-up
                    t0 = time.perf_counter()
                    sub()
                    probe.append(time.perf_counter() - t0)
                est = probe[0] + max(probe[1] - probe[0], probe[0] / 50 * 0.1) / 50 * size
                if est > args.limit:
                    print(f"  {peer}: skipped (estimated {est:.0f} s > --limit)", file=sys.stderr)
                    rows.append(dict(workload=name, n=n, size=size, peer=peer, skipped=True,
                                     estimate_s=est, aris_s=w["timing"]["median_s"]))
                    continue
                X, t = bench(fn, budget)
                tol, note = 1e-9, ""
                if "modal" in peer:
                    tol = max(1e-9, modal_tolerance(sy))
                    if tol > 1e-9:
                        note = f"tol {tol:.1e}: the modal peer's own rounding bound"
                record(w, peer, t, frf_agreement(sy, X, wgrid, check), tol, note)
        elif name.startswith("time_"):
            for peer, (fn, tol) in time_peers(sy, w["steps"], have_c).items():
                Y, t = bench(fn, budget)
                note = "approximate: input interpolated linearly between samples" if tol > 1e-9 else ""
                record(w, peer, t, time_agreement(sy, Y, check), tol, note)
        elif name.startswith("modes_"):
            for peer, fn in modes_peers(sy, have_c).items():
                if fn == "dgeev":
                    import refkernels as rk
                    A, _ = sy.state_space()
                    ts, lam = rk.eig_bench(A, 1, True)
                    if 0 < budget and ts[0] < budget:
                        reps = int(max(3, min(31, budget / max(ts[0], 1e-9))))
                        ts, lam = rk.eig_bench(A, reps, True)
                    reps = ts.size
                    t = dict(median_s=float(np.median(ts)), min_s=float(ts.min()), reps=reps)
                else:
                    lam, t = bench(fn, budget)
                err, count_ok = modes_agreement(check, lam)
                record(w, peer, t, err if count_ok else float("inf"), 1e-9,
                       "" if count_ok else "eigenvalue counts differ")
        elif name.startswith("zeros_"):
            z, t = bench(zeros_peer(sy, check["output"]), budget)
            err, count_ok = zeros_agreement(check, z)
            record(w, "scipy QZ, Rosenbrock pencil", t, err if count_ok else float("inf"), 1e-6,
                   "" if count_ok else f"zero counts differ ({len(z)} finite from QZ)")
        elif name.startswith("setup_"):
            rows.append(dict(workload=name, n=n, size=size, peer="(none: aris alone)",
                             aris_s=w["timing"]["median_s"], agrees=True))

    env = machine()
    peak = None
    if args.peak and have_c:
        peak = measure_peak()
    env["OPENBLAS_NUM_THREADS"] = os.environ.get("OPENBLAS_NUM_THREADS")
    env["loadavg"] = open("/proc/loadavg").read().split()[:3]
    doc = dict(machine=env, peak=peak, smoke=args.smoke, budget_s=budget, aris=ours, rows=rows,
               failures=failures)
    with open(args.json, "w") as fh:
        json.dump(doc, fh, indent=1)
    md = table(rows, ours, peak)
    with open(args.md, "w") as fh:
        fh.write(md)
    print(md)
    print(f"# wrote {args.json} and {args.md}", file=sys.stderr)
    if failures:
        print("\nAGREEMENT FAILED:\n  " + "\n  ".join(failures), file=sys.stderr)
        sys.exit(1)
    print("# every peer agrees with aris", file=sys.stderr)


def table(rows, ours, peak):
    lines = ["| workload | peer | peer time | aris time | aris ÷ peer | speed-up (peer ÷ aris) "
             "| agreement | target | met? |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r.get("skipped"):
            lines.append(f"| {r['workload']} | {r['peer']} | skipped (≈ {r['estimate_s']:.0f} s) "
                         f"| {fmt_s(r['aris_s'])} | | | | | |")
            continue
        if r.get("peer_s") is None:
            lines.append(f"| {r['workload']} | {r['peer']} | | {fmt_s(r['aris_s'])} | | | | | |")
            continue
        agree = f"{r['agreement']:.1e}" + ("" if r["agrees"] else " **FAIL**")
        if r.get("note"):
            agree += f" ({r['note']})"
        met = {True: "yes", False: "no"}.get(r.get("met"), "")
        lines.append(f"| {r['workload']} | {r['peer']} | {fmt_s(r['peer_s'])} | "
                     f"{fmt_s(r['aris_s'])} | {r['aris_over_peer']:.3g} | {r['speedup']:.3g}× | "
                     f"{agree} | {r.get('target', '')} | {met} |")
    out = "\n".join(lines) + "\n"
    if ours.get("cost_vs_n"):
        out += "\n| N (3 coordinates) | aris time | points/s |\n|---|---|---|\n"
        for c in ours["cost_vs_n"]:
            out += f"| {c['N']:.0e} | {fmt_s(c['median_s'])} | {c['points_per_s']:.3g} |\n"
    if peak:
        out += "\n| peak | threads | GFLOP/s |\n|---|---|---|\n"
        for p in peak:
            if "gflops" in p:
                out += f"| {p['bench']} | {p['threads']} | {p['gflops']} |\n"
        best = max((p["gflops"] for p in peak if p.get("bench") == "fma_avx512"), default=None)
        small = next((w for w in ours["workloads"] if w["name"] == "frf_n3" and "timing" in w), None)
        if best and small:
            n = 3
            # The code's count (frf/small.rs's module docs, counted from the kernel: LDLᵀ with
            # the guard, one input, one output row; an FMA is 2 flops) and, for comparison,
            # the textbook complex LU + solve, one right-hand side, (8/3)n³ + 11n².
            flops = 228
            flops_lu = 8 / 3 * n ** 3 + 11 * n ** 2
            rate = small["size"] / small["timing"]["median_s"]
            threads = max(p['threads'] for p in peak)
            out += (f"\nSmall-system path (3 coordinates): {rate:.3g} points/s × {flops} flops "
                    f"per point (counted from frf/small.rs) = {rate * flops / 1e9:.3g} GFLOP/s, "
                    f"{100 * rate * flops / 1e9 / best:.2g} % of the measured AVX-512 FMA peak "
                    f"({best} GFLOP/s on {threads} threads); with the complex-LU count "
                    f"(8/3)n³ + 11n² = {flops_lu:.0f}: {100 * rate * flops_lu / 1e9 / best:.2g} %.\n")
    return out


if __name__ == "__main__":
    main()
