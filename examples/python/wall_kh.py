"""Notebook-style: run a small retaining-wall test from Python and plot K_h against dH/H.

    pip install ./python matplotlib        # from the repository root
    python examples/python/wall_kh.py      # writes wall_kh.png (or prints the table without matplotlib)

Each cell below is what one would type in a notebook. The wall test is the paper's (settle a
backfill, report K0, then move the wall away from / into the soil) on a reduced backfill of
20 x 6 rods so that it runs in seconds; drop the size overrides for the paper's 100 x 20.
"""

from __future__ import annotations

import sys
import time

import rodbox

# %% the scenario: a dict with the fields of a scenario file (studies/wall-*.json)
spec = {
    "scenario": "retaining_wall",
    "mode": "both",
    "packing": {"type": "random", "porosity": 0.207, "seed": 1},
    "columns": 20,
    "layers": 6,
    "active_max_ratio": 0.01,
    "passive_max_ratio": 0.03,
    "settle_max_time_s": 0.15,
    "samples": 40,
}

# %% run it (the GIL is released; Ctrl-C returns the partial result)
t0 = time.perf_counter()
r = rodbox.run(spec, progress=True)
print(r)
print(f"K0 = {r.k0:.3f}, K_a = {r.ka}, K_p peak = {r.kp_peak} (Coulomb K_a = {r.coulomb_ka}, K_p = {r.coulomb_kp});"
      f" {time.perf_counter() - t0:.1f} s")

# %% the curves: numpy arrays by column, units in the names (as in curves.csv)
c = r.curves
print("columns:", r.columns)

# %% plot K_h against the wall displacement ratio, one line per branch
try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("matplotlib is not installed (pip install matplotlib): the curve as a table instead")
    for b, x, k in zip(c["branch"], c["displacement_ratio"], c["k_h"]):
        print(f"{b:8s} {x:9.5f} {k:7.3f}")
    sys.exit(0)

fig, ax = plt.subplots(figsize=(6, 4))
for branch in dict.fromkeys(c["branch"]):
    sel = c["branch"] == branch
    ax.plot(c["displacement_ratio"][sel], c["k_h"][sel], label=f"DEM {branch}")
ax.axhline(r.k0, color="k", lw=0.8, label=f"DEM K0 = {r.k0:.3f}")
for name, k in (("Coulomb K_a", r.coulomb_ka), ("Coulomb K_p", r.coulomb_kp)):
    if k is not None:
        ax.axhline(k, ls="--", lw=0.8, label=f"{name} = {k:.3f}")
ax.set_xlabel("wall displacement ratio dH/H (-)")
ax.set_ylabel("K_h = 2F/(γH²t) (-)")
ax.set_yscale("log")
ax.legend(fontsize=8)
fig.tight_layout()
out = sys.argv[1] if len(sys.argv) > 1 else "wall_kh.png"
fig.savefig(out, dpi=120)
print("wrote", out)
