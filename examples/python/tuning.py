"""Fig. 11 of Braun (1980) in a notebook style: the transmissibility M_F·z̈_F/F_R of the
hydraulic isolator on the test rig around its antiresonance, the tuning by the model and by
the paper's Eqs. (5)/(6), and how the pendulum mass moves the notch.

    python examples/python/tuning.py            # a PNG with matplotlib, else a table

Every number comes from the aris library (aris.load → Model.tune / modes / frf).
"""

import pathlib
import sys

import numpy as np

import aris

here = pathlib.Path(__file__).resolve().parent
model = aris.load(here.parent / "braun1980-hydraulic.toml")

# %% The tuning: the model's lowest transmission zero and the paper's closed forms.
t = model.tune()["isolators"][0]
fa = t["antiresonance_hz"]
print(f"antiresonance: model {fa['model']:.4f} Hz, undamped {fa['model_undamped']:.4f} Hz, "
      f"Eq. (5) {fa['exact']:.4f} Hz, Eq. (6) {fa['simplified']:.4f} Hz")
modes = [m["frequency_hz"] for m in model.modes()["modes"]]
print("natural frequencies / Hz:", ", ".join(f"{f:.3f}" for f in modes))

# %% The transmissibility from 5 to 60 Hz, and with a 10 % heavier and lighter pendulum.
freqs = np.linspace(5.0, 60.0, 2201)
curves = {}
m_d = model["isolator.m_d"]
for factor in (0.9, 1.0, 1.1):
    model["isolator.m_d"] = factor * m_d
    curves[f"M_D = {factor * m_d:.3f} kg"] = np.abs(model.frf(freqs, channels="transmissibility")[0])
model["isolator.m_d"] = m_d

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    plt = None

if plt is None:
    print("\nmatplotlib is not installed: |T| at a few frequencies instead of the plot")
    names = list(curves)
    print(f"{'f / Hz':>8}" + "".join(f"{n:>22}" for n in names))
    for f in [10, 15, 17, 20, 25, 26, 27, 27.14, 28, 30, 40, 50, 60]:
        k = int(np.argmin(np.abs(freqs - f)))
        print(f"{freqs[k]:8.2f}" + "".join(f"{curves[n][k]:22.4e}" for n in names))
    sys.exit(0)

fig, ax = plt.subplots(figsize=(7, 4.5))
for name, mag in curves.items():
    ax.semilogy(freqs, mag, label=name)
ax.axvline(fa["model"], color="k", ls="--", lw=0.8, label=f"f_a = {fa['model']:.2f} Hz (model)")
for f in modes:
    if freqs[0] < f < freqs[-1]:
        ax.axvline(f, color="grey", ls=":", lw=0.8)
ax.set_xlabel("frequency / Hz")
ax.set_ylabel("|M_F z̈_F / F_R|")
ax.set_title("Hydraulic antiresonance isolator on the test rig (Braun 1980, Fig. 11)")
ax.legend()
out = pathlib.Path("fig11-transmissibility.png")
fig.savefig(out, dpi=120, bbox_inches="tight")
print(f"wrote {out}")
