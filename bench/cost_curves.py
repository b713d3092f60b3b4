#!/usr/bin/env python3
"""Cost curves and the machine's peak, in one run; writes bench/cost_vs_n.svg and .csv.

    python3 bench/cost_curves.py [--max-exp 7] [--budget S] [--no-build] [--no-peak]

1. The engine's time against the number of frequencies N = 1e2 … 1e{max-exp} for the n3
   model (bench/models/n3.toml, one channel; the `workloads` example's `--cost-vs-n`, each N
   the median of repetitions within --budget seconds).
2. The Monte Carlo workload of bench/studies.py (crates/aris/examples/study_bench.rs) against
   designs (1e3 … 3e4 at 500 frequencies) and against frequencies (100 … 4000 at 2000
   designs).
3. The double-precision FMA peak (bench/c/peak.c: 16 independent FMA chains per thread, so
   latency is hidden; scalar, AVX2, AVX-512; 1 and 2 threads) and the small-system path's
   fraction of it: points/s at N = 1e6 × its flops per point (228 at n = 3, ARCHITECTURE.md)
   ÷ the AVX-512 peak on as many threads as aris used.

The SVG is written by hand (no plotting package: the venv has numpy and scipy only): two
log–log panels, measured points and a dashed line of slope 1 through the largest N (linear
cost), and the same for the Monte Carlo against designs × frequencies.
"""
import argparse
import csv
import json
import math
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
TARGET = os.path.join(ROOT, "target")
FLOPS_PER_POINT_N3 = 228  # the small path's count at n = 3 (ARCHITECTURE.md, frf/small.rs)


def run(cmd):
    print("# " + " ".join(cmd), file=sys.stderr)
    return subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, text=True).stdout


def peak():
    exe = os.path.join(TARGET, "bench-c", "peak")
    os.makedirs(os.path.dirname(exe), exist_ok=True)
    subprocess.check_call(["gcc", "-O3", "-march=native", "-fopenmp",
                           os.path.join(HERE, "c", "peak.c"), "-o", exe])
    out = subprocess.run([exe], capture_output=True, text=True, check=True).stdout
    return [json.loads(l) for l in out.splitlines() if l.startswith("{")]


def svg(panels, path):
    """panels: list of (title, x label, y label, [(x, y)], reference slope-1 line?)."""
    W, H, PW = 980, 420, 440
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" '
           f'font-family="DejaVu Sans, sans-serif" font-size="12">',
           f'<rect width="{W}" height="{H}" fill="white"/>']
    for k, (title, xl, yl, pts) in enumerate(panels):
        ox, oy, pw, ph = 70 + k * (PW + 50), 40, PW - 40, H - 110
        xs = [math.log10(p[0]) for p in pts]
        ys = [math.log10(p[1]) for p in pts]
        x0, x1 = math.floor(min(xs)), math.ceil(max(xs))
        y0, y1 = math.floor(min(ys)), math.ceil(max(ys))
        if x1 == x0:
            x1 += 1
        if y1 == y0:
            y1 += 1
        X = lambda v: ox + (v - x0) / (x1 - x0) * pw  # noqa: E731
        Y = lambda v: oy + ph - (v - y0) / (y1 - y0) * ph  # noqa: E731
        out.append(f'<text x="{ox + pw / 2}" y="{oy - 14}" text-anchor="middle" '
                   f'font-weight="bold" font-size="13">{title}</text>')
        out.append(f'<rect x="{ox}" y="{oy}" width="{pw}" height="{ph}" fill="none" stroke="#888"/>')
        for e in range(x0, x1 + 1):
            out.append(f'<line x1="{X(e)}" y1="{oy}" x2="{X(e)}" y2="{oy + ph}" stroke="#eee"/>')
            out.append(f'<text x="{X(e)}" y="{oy + ph + 16}" text-anchor="middle">1e{e}</text>')
        for e in range(y0, y1 + 1):
            out.append(f'<line x1="{ox}" y1="{Y(e)}" x2="{ox + pw}" y2="{Y(e)}" stroke="#eee"/>')
            out.append(f'<text x="{ox - 6}" y="{Y(e) + 4}" text-anchor="end">1e{e}</text>')
        out.append(f'<text x="{ox + pw / 2}" y="{oy + ph + 36}" text-anchor="middle">{xl}</text>')
        out.append(f'<text transform="translate({ox - 48},{oy + ph / 2}) rotate(-90)" '
                   f'text-anchor="middle">{yl}</text>')
        # Slope 1 through the largest point: what linear cost looks like.
        xm, ym = xs[-1], ys[-1]
        out.append(f'<line x1="{X(x0)}" y1="{Y(ym - (xm - x0))}" x2="{X(xm)}" y2="{Y(ym)}" '
                   f'stroke="#999" stroke-dasharray="5,4"/>')
        d = " ".join(f"{'M' if i == 0 else 'L'}{X(a):.1f},{Y(b):.1f}" for i, (a, b) in enumerate(zip(xs, ys)))
        out.append(f'<path d="{d}" fill="none" stroke="#1f77b4" stroke-width="2"/>')
        for a, b in zip(xs, ys):
            out.append(f'<circle cx="{X(a):.1f}" cy="{Y(b):.1f}" r="3.5" fill="#1f77b4"/>')
        out.append(f'<text x="{ox + 8}" y="{oy + 16}" fill="#666">dashed: slope 1 (linear cost)</text>')
    out.append("</svg>")
    with open(path, "w") as fh:
        fh.write("\n".join(out) + "\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--max-exp", type=int, default=7)
    ap.add_argument("--budget", type=float, default=1.0)
    ap.add_argument("--no-build", action="store_true")
    ap.add_argument("--no-peak", action="store_true")
    ap.add_argument("--svg", default=os.path.join(HERE, "cost_vs_n.svg"))
    a = ap.parse_args()
    if not a.no_build:
        subprocess.run(["python3", os.path.join(HERE, "gen_models.py")], cwd=ROOT, check=True)
        subprocess.run(["cargo", "build", "--release", "-q", "-p", "aris", "--example", "workloads",
                        "--example", "study_bench"], cwd=ROOT, check=True)
    ex = os.path.join(TARGET, "release", "examples")
    tmp = tempfile.mkdtemp(prefix="aris-cost-")
    jw = os.path.join(tmp, "w.json")
    run([os.path.join(ex, "workloads"), "--only", "frf_n3", "--budget", str(a.budget),
         "--cost-vs-n", str(a.max_exp), "--json", jw])
    doc = json.load(open(jw))
    engine = [(c["N"], c["median_s"]) for c in doc["cost_vs_n"]]
    frf_n3 = next(w for w in doc["workloads"] if w["name"] == "frf_n3")
    mc = []
    for d, p in [(1000, 500), (3000, 500), (10000, 500), (30000, 500),
                 (2000, 100), (2000, 1000), (2000, 4000)]:
        r = json.loads(run([os.path.join(ex, "study_bench"), "--designs", str(d), "--points",
                            str(p), "--budget", str(a.budget)]))
        mc.append((d, p, r["median_s"], r["threads"]))
    by_designs = [(d * (p + 1), t) for d, p, t, _ in mc if p == 500]
    by_points = sorted((d * (p + 1), t) for d, p, t, _ in mc if d == 2000)
    pk = [] if a.no_peak else peak()

    with open(os.path.splitext(a.svg)[0] + ".csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["curve", "designs", "frequencies", "points", "median_s", "ns_per_point"])
        for n, t in engine:
            w.writerow(["engine_n3", 1, n, n, repr(t), repr(1e9 * t / n)])
        for d, p, t, _ in mc:
            w.writerow(["monte_carlo", d, p + 1, d * (p + 1), repr(t), repr(1e9 * t / (d * (p + 1)))])
    svg([("engine, n3 model, one channel", "frequencies N", "time / s", engine),
         ("Monte Carlo, hydraulic rig (500 frequencies)", "designs × frequencies", "time / s",
          sorted(by_designs))], a.svg)

    print("| N (n3, one channel) | aris time | points/s | ns per point |")
    print("|---|---|---|---|")
    for n, t in engine:
        print(f"| 1e{round(math.log10(n))} | {t:.3g} s | {n / t:.3g} | {1e9 * t / n:.3g} |")
    print()
    print("| designs | frequencies | aris time | ns per design·frequency |")
    print("|---|---|---|---|")
    for d, p, t, _ in mc:
        print(f"| {d} | {p} + 1 | {t:.3g} s | {1e9 * t / (d * (p + 1)):.3g} |")
    if pk:
        print()
        print("| peak | threads | GFLOP/s |")
        print("|---|---|---|")
        for r in pk:
            if "gflops" in r:
                print(f"| {r.get('bench')} | {r.get('threads')} | {r['gflops']:.4g} |")
        threads = os.cpu_count()
        avx = [r for r in pk if "avx512" in str(r.get("bench")) and r.get("threads") == threads and "gflops" in r]
        pts = frf_n3["size"] / frf_n3["timing"]["median_s"] if "timing" in frf_n3 else None
        if avx and pts:
            g = pts * FLOPS_PER_POINT_N3 / 1e9
            print(f"\nsmall path (n3, 1e6 frequencies, {threads} threads): {pts:.3g} points/s × "
                  f"{FLOPS_PER_POINT_N3} flops = {g:.3g} GFLOP/s = {100 * g / avx[0]['gflops']:.2f} % "
                  f"of the AVX-512 FMA peak ({avx[0]['gflops']:.4g} GFLOP/s on {threads} threads)")
    json.dump(dict(engine=engine, monte_carlo=mc, peak=pk, frf_n3=frf_n3, load=os.getloadavg()),
              open(os.path.join(TARGET, "bench", "cost_curves.json"), "w"), indent=1)
    print(f"\n# wrote {a.svg} and its .csv; load {os.getloadavg()}", file=sys.stderr)


if __name__ == "__main__":
    os.makedirs(os.path.join(TARGET, "bench"), exist_ok=True)
    main()
