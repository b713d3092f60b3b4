#!/usr/bin/env python3
"""Writes the benchmark models as aris generic-element TOML files (no third-party packages).

The models mirror the peer benchmarks' (../shared/peers/scripts/common.py), written as
elements (an inertia, spring or damper acting on a linear combination of coordinates):

  n = 3     isolator chain: payload 50 kg on an isolator with two internal masses
            (m0 -k0,c0- m1 -k1,c1- m2 -k2,c2- ground), force on the payload.
  n = 24    a 500 kg gearbox (6 DOF at a reference point, c.g. offset, full inertia tensor)
            on six inclined isolators, each with two 0.3 kg axial internal coordinates
            (gearbox point -ka- s1 -kb- s2 -kc- fuselage point, plus a lateral spring
            between the attachment points), over a 3000 kg fuselage (6 DOF) on a soft
            suspension (about 1 Hz); gear-mesh force/moment on the gearbox.
  n = 24+m  the same plus m flexible fuselage modes (unit modal mass, 15 Hz .. 2.5 kHz,
            2 % damping) coupled through the isolators' fuselage attachment points:
            n = 200 (m = 176), n = 1000 (m = 976).

Elements: a rigid body's mass matrix T_cgᵀ m T_cg + [0, 0; 0, J_c] is three masses m on the
c.g.'s translation rows and three inertias on the principal axes of J_c (Jacobi eigen-
decomposition below); the lateral spring k_l Lᵀ (I − e eᵀ) L is two springs k_l on the two
directions across the axis e. The matrices therefore equal common.py's to rounding, except
that the random mode shapes come from Python's `random` (seed 1) instead of numpy's.

Inputs: `f` (the force vector F of common.py). Outputs: the displacement of every
coordinate (`d_<coordinate>`, the full X of the peers' W1 for n ≤ 200; for n = 1000 only the
twelve rigid-body coordinates), and `a_f_z` (fuselage vertical acceleration).

Usage: python3 bench/gen_models.py [--out bench/models] [--n 3 24 200 1000]
"""
import argparse
import math
import os
import random

RB = ["x", "y", "z", "rx", "ry", "rz"]


def jacobi3(a):
    """Eigenvalues and unit eigenvectors (columns) of a symmetric 3x3 matrix (cyclic Jacobi)."""
    a = [row[:] for row in a]
    v = [[1.0 if i == j else 0.0 for j in range(3)] for i in range(3)]
    for _ in range(100):
        off = sum(a[i][j] ** 2 for i in range(3) for j in range(3) if i != j)
        if off < 1e-30 * sum(a[i][i] ** 2 for i in range(3)):
            break
        for p in range(3):
            for q in range(p + 1, 3):
                if a[p][q] == 0.0:
                    continue
                theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q])
                t = math.copysign(1.0, theta) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(3):
                    akp, akq = a[k][p], a[k][q]
                    a[k][p], a[k][q] = c * akp - s * akq, s * akp + c * akq
                for k in range(3):
                    apk, aqk = a[p][k], a[q][k]
                    a[p][k], a[q][k] = c * apk - s * aqk, s * apk + c * aqk
                for k in range(3):
                    vkp, vkq = v[k][p], v[k][q]
                    v[k][p], v[k][q] = c * vkp - s * vkq, s * vkp + c * vkq
    return [a[i][i] for i in range(3)], v


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def fmt(x):
    return repr(float(x))


class Model:
    def __init__(self, title):
        self.title = title
        self.coords = []
        self.elements = []
        self.inputs = []
        self.outputs = []

    def element(self, kind, value, on, name=None):
        # aris accepts coefficients of 0 or 1e-9 .. 1e9 in magnitude; drop exact zeros and
        # rounding residue below 1e-12 (relative to the largest).
        big = max(abs(c) for c in on.values())
        on = {k: c for k, c in on.items() if abs(c) > 1e-12 * big and abs(c) >= 1e-9}
        self.elements.append((name, kind, value, on))

    def toml(self):
        out = [f'title = "{self.title}"', "", "[model]"]
        out.append("coordinates = [" + ", ".join(f'"{c}"' for c in self.coords) + "]")

        def table(on):
            return "{ " + ", ".join(f"{k} = {fmt(v)}" for k, v in on.items()) + " }"

        for name, kind, value, on in self.elements:
            out += ["", "[[element]]"]
            if name:
                out.append(f'name = "{name}"')
            out += [f'kind = "{kind}"', f"value = {fmt(value)}", f"on = {table(on)}"]
        for name, on in self.inputs:
            out += ["", "[[input]]", f'name = "{name}"', f"on = {table(on)}"]
        for name, q, on in self.outputs:
            out += ["", "[[output]]", f'name = "{name}"', f'quantity = "{q}"', f"on = {table(on)}"]
        return "\n".join(out) + "\n"


def chain3():
    m = Model("benchmark n = 3: isolator chain (payload, two isolator masses)")
    m.coords = ["z0", "z1", "z2"]
    masses = [50.0, 0.8, 0.4]
    ks = [2.0e5, 5.0e5, 8.0e5]
    cs = [200.0, 50.0, 30.0]
    for i in range(3):
        m.element("mass", masses[i], {f"z{i}": 1.0}, f"m{i}")
    for i in range(3):
        on = {f"z{i}": 1.0}
        if i + 1 < 3:
            on[f"z{i + 1}"] = -1.0
        m.element("spring", ks[i], on, f"k{i}")
        m.element("damper", cs[i], on, f"c{i}")
    m.inputs.append(("f", {"z0": 1.0}))
    for c in m.coords:
        m.outputs.append((f"d_{c}", "displacement", {c: 1.0}))
    m.outputs.append(("a_z0", "acceleration", {"z0": 1.0}))
    return m


def point_rows(body, r):
    """The three rows of u_p = u + θ × r (displacement of a point at r) on a body's 6 DOF."""
    u = [f"{body}_{a}" for a in RB[:3]]
    t = [f"{body}_{a}" for a in RB[3:]]
    # (θ × r)_x = θ_y r_z − θ_z r_y, etc.
    return [
        {u[0]: 1.0, t[1]: r[2], t[2]: -r[1]},
        {u[1]: 1.0, t[2]: r[0], t[0]: -r[2]},
        {u[2]: 1.0, t[0]: r[1], t[1]: -r[0]},
    ]


def along(rows, d):
    """Σ_j d_j rows[j]: the point's displacement along direction d."""
    out = {}
    for dj, row in zip(d, rows):
        for k, c in row.items():
            out[k] = out.get(k, 0.0) + dj * c
    return out


def rigid_body(m, body, mass, rc, J):
    for j, row in enumerate(point_rows(body, rc)):
        m.element("mass", mass, row, f"{body}_m{RB[j]}")
    lam, vec = jacobi3(J)
    for j in range(3):
        on = {f"{body}_{RB[3 + i]}": vec[i][j] for i in range(3)}
        m.element("mass", lam[j], on, f"{body}_j{j + 1}")


def gearbox(n):
    nm = n - 24
    rng = random.Random(1)
    m = Model(f"benchmark n = {n}: gearbox on six isolators over a fuselage"
              + (f" with {nm} flexible modes" if nm else ""))
    m.coords = [f"g_{a}" for a in RB] + [f"f_{a}" for a in RB]
    m.coords += [f"i{i}_{s}" for i in range(6) for s in ("a", "b")]
    m.coords += [f"q{j}" for j in range(nm)]
    rigid_body(m, "g", 500.0, [0.05, -0.02, 0.30],
               [[50.0, 2.0, -1.5], [2.0, 60.0, 3.0], [-1.5, 3.0, 40.0]])
    rigid_body(m, "f", 3000.0, [0.5, 0.0, -0.2],
               [[2000.0, 50.0, -80.0], [50.0, 9000.0, 30.0], [-80.0, 30.0, 8500.0]])
    ksusp = [1.2e5, 1.2e5, 1.2e5, 8.0e4, 3.5e5, 3.3e5]
    for a, k in zip(RB, ksusp):
        m.element("spring", k, {f"f_{a}": 1.0}, f"ksusp_{a}")
        m.element("damper", 0.02 * k, {f"f_{a}": 1.0}, f"csusp_{a}")
    for j in range(nm):
        f = 15.0 * (2500.0 / 15.0) ** (j / (nm - 1)) if nm > 1 else 15.0
        w = 2 * math.pi * f
        m.element("mass", 1.0, {f"q{j}": 1.0}, f"mq{j}")
        m.element("spring", w * w, {f"q{j}": 1.0}, f"kq{j}")
        m.element("damper", 2 * 0.02 * w, {f"q{j}": 1.0}, f"cq{j}")
    g0 = [1.0, 0.0, 1.5]
    mint = 0.3
    ka, kb, kc, kl = 2.0e6, 3.0e6, 2.0e6, 3.0e5
    ca, cb, cc, cl = 300.0, 100.0, 300.0, 100.0
    tilt = math.radians(30.0)
    for i in range(6):
        ang = i * math.pi / 3
        a = [0.5 * math.cos(ang), 0.5 * math.sin(ang), 0.0]
        e = [-math.sin(tilt) * math.cos(ang), -math.sin(tilt) * math.sin(ang), math.cos(tilt)]
        b = [g0[j] + a[j] - 0.1 * e[j] for j in range(3)]
        gr = point_rows("g", a)
        fr = point_rows("f", b)
        if nm:
            scale = 1.0 / math.sqrt(3000.0)
            shape = [[rng.gauss(0.0, scale) for _ in range(nm)] for _ in range(3)]
            for r in range(3):
                for j in range(nm):
                    fr[r][f"q{j}"] = shape[r][j]
        s1, s2 = f"i{i}_a", f"i{i}_b"
        m.element("mass", mint, {s1: 1.0}, f"m{s1}")
        m.element("mass", mint, {s2: 1.0}, f"m{s2}")
        ug = along(gr, e)
        uf = along(fr, e)

        def minus(p, q):
            out = dict(p)
            for k, c in q.items():
                out[k] = out.get(k, 0.0) - c
            return out

        pairs = [(minus(ug, {s1: 1.0}), ka, ca, "a"), (minus({s1: 1.0}, {s2: 1.0}), kb, cb, "b"),
                 (minus({s2: 1.0}, uf), kc, cc, "c")]
        for on, k, c, tag in pairs:
            m.element("spring", k, on, f"iso{i}_k{tag}")
            m.element("damper", c, on, f"iso{i}_c{tag}")
        # k_l Lᵀ (I − e eᵀ) L: springs k_l along the two unit directions across e.
        p1 = [math.cos(tilt) * math.cos(ang), math.cos(tilt) * math.sin(ang), math.sin(tilt)]
        p2 = cross(e, p1)
        assert abs(dot(p1, e)) < 1e-15 and abs(dot(p2, p2) - 1.0) < 1e-15
        for tag, p in (("l1", p1), ("l2", p2)):
            on = minus(along(gr, p), along(fr, p))
            m.element("spring", kl, on, f"iso{i}_k{tag}")
            m.element("damper", cl, on, f"iso{i}_c{tag}")
    force = [1000.0, 500.0, 200.0, 50.0, 100.0, 30.0]
    m.inputs.append(("f", {f"g_{a}": v for a, v in zip(RB, force)}))
    shown = m.coords if n <= 200 else m.coords[:12]
    for c in shown:
        m.outputs.append((f"d_{c}", "displacement", {c: 1.0}))
    m.outputs.append(("a_f_z", "acceleration", {"f_z": 1.0}))
    return m


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "models"))
    ap.add_argument("--n", type=int, nargs="+", default=[3, 24, 200, 1000])
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    for n in args.n:
        model = chain3() if n == 3 else gearbox(n)
        path = os.path.join(args.out, f"n{n}.toml")
        text = model.toml()
        old = open(path).read() if os.path.exists(path) else None
        if old != text:
            with open(path, "w") as fh:
                fh.write(text)
        print(f"{path}: {len(model.coords)} coordinates, {len(model.elements)} elements")


if __name__ == "__main__":
    main()
