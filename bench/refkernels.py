"""ctypes wrappers for the compiled reference kernels in bench/c/ (copied from the peer
benchmarks, ../shared/peers/scripts/refkernels.py, with the build directory under target/).

The shared libraries are built on first use into $ARIS_BENCH_BUILD (default
target/bench-c) with gcc -O3 -march=native (no -ffast-math: IEEE semantics, like a default
Rust build)."""
import ctypes
import os
import subprocess

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
BUILD = os.environ.get("ARIS_BENCH_BUILD", os.path.join(HERE, "..", "target", "bench-c"))
LIB = os.path.join(BUILD, "libref.so")
SRC = os.path.join(HERE, "c", "ref.c")
CFLAGS = ["-O3", "-march=native", "-fopenmp-simd", "-shared", "-fPIC"]


def _lib():
    if not os.path.exists(LIB) or os.path.getmtime(LIB) < os.path.getmtime(SRC):
        os.makedirs(BUILD, exist_ok=True)
        subprocess.check_call(["gcc", *CFLAGS, SRC, "-o", LIB, "-lm"])
    return ctypes.CDLL(LIB)


_L = _lib()
_d = ctypes.POINTER(ctypes.c_double)
_i = ctypes.c_int
_l = ctypes.c_long
_L.frf_lu.argtypes = [_i, _l, _d, _d, _d, _d, _d, _d]
_L.frf_lu_soa.argtypes = [_i, _l, _d, _d, _d, _d, _d, _d]
_L.frf_modal.argtypes = [_i, _i, _l] + [_d] * 8
_L.ts_foh.argtypes = [_i, _i, _l] + [_d] * 6
_L.ts_foh_col.argtypes = [_i, _i, _l] + [_d] * 6


def _p(a):
    assert a.flags.c_contiguous and a.dtype in (np.float64, np.complex128), (a.dtype, a.flags)
    return a.ctypes.data_as(_d)


def _c(a):
    return np.ascontiguousarray(a, dtype=np.float64)


def frf_lu(M, C, K, F, w, soa=False):
    """X (N x n) of (K - w^2 M + i w C) X = F: pivoted complex LU per frequency (soa=False)
    or an unpivoted LU vectorised over 8 frequencies per AVX-512 register (soa=True)."""
    n = M.shape[0]
    M, C, K, F, w = map(_c, (M, C, K, F, w))
    X = np.empty((w.size, n), dtype=np.complex128)
    (_L.frf_lu_soa if soa else _L.frf_lu)(n, w.size, _p(M), _p(C), _p(K), _p(F), _p(w), _p(X))
    return X


class Modal:
    """Prepared modal data: lam (m), Phi (n x m), beta (m); X(w) = Phi diag(beta/(iw-lam))."""

    def __init__(self, lam, Phi, beta):
        self.n, self.m = Phi.shape
        self.lr, self.li = _c(lam.real), _c(lam.imag)
        self.pr, self.pi = _c(Phi.real), _c(Phi.imag)
        self.br, self.bi = _c(beta.real), _c(beta.imag)

    def __call__(self, w):
        w = _c(w)
        X = np.empty((w.size, self.n), dtype=np.complex128)
        _L.frf_modal(self.n, self.m, w.size, _p(self.lr), _p(self.li), _p(self.pr), _p(self.pi),
                     _p(self.br), _p(self.bi), _p(w), _p(X))
        return X


def ts_foh(Ad, b0, b1, u, x0, no):
    """First-order-hold stepping x_{k+1} = Ad x_k + b0 u_k + b1 u_{k+1}; the first `no`
    states at every step (steps x no)."""
    ns = Ad.shape[0]
    steps = u.size
    Y = np.empty((steps, no))
    _L.ts_foh(ns, no, steps, _p(_c(Ad)), _p(_c(b0)), _p(_c(b1)), _p(_c(u)), _p(_c(x0)), _p(Y))
    return Y


# ---------------------------------------------------------------- LAPACK from C
LIBLAP = os.path.join(BUILD, "liblapackref.so")
SRCLAP = os.path.join(HERE, "c", "lapack_ref.c")
_LAP = None


def _lapack():
    """liblapackref.so bound to the OpenBLAS/LAPACK that numpy itself loaded."""
    global _LAP
    if _LAP is not None:
        return _LAP
    if not os.path.exists(LIBLAP) or os.path.getmtime(LIBLAP) < os.path.getmtime(SRCLAP):
        os.makedirs(BUILD, exist_ok=True)
        subprocess.check_call(["gcc", "-O3", "-march=native", "-shared", "-fPIC", SRCLAP, "-o",
                               LIBLAP, "-ldl"])
    import threadpoolctl
    np.linalg.solve(np.eye(2), np.ones(2))  # make sure numpy's BLAS is loaded
    path = [i["filepath"] for i in threadpoolctl.threadpool_info()
            if i.get("internal_api") == "openblas" and "numpy" in i["filepath"]][0]
    lib = ctypes.CDLL(LIBLAP)
    lib.lapack_init.argtypes = [ctypes.c_char_p]
    if lib.lapack_init(path.encode()) != 0:
        raise RuntimeError("could not bind LAPACK from " + path)
    lib.eig_bench.argtypes = [_l, _d, _l, ctypes.c_int, _d, _d, _d]
    lib.eig_bench.restype = _l
    _LAP = lib
    return lib


def eig_bench(A, reps, vectors=True):
    """Per-call seconds of LAPACK dgeev on A (timed inside C), and the eigenvalues."""
    lib = _lapack()
    N = A.shape[0]
    Af = np.ascontiguousarray(np.asarray(A, dtype=np.float64).T)  # column-major
    times = np.empty(reps)
    wr = np.empty(N)
    wi = np.empty(N)
    info = lib.eig_bench(N, _p(Af), reps, 1 if vectors else 0, _p(times), _p(wr), _p(wi))
    assert info == 0, info
    return times, wr + 1j * wi
