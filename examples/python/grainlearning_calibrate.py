"""GrainLearning drives rodbox: Bayesian calibration of μ (and kn) of a direct shear test.

    pip install ./python grainlearning          # from the repository root
    python examples/python/grainlearning_calibrate.py            # μ only (about a minute)
    python examples/python/grainlearning_calibrate.py --fit-kn   # μ and kn

What it does, end to end:

1. **A recording with known parameters.** rodbox runs a small direct shear (5 x 4 rods, two
   normal stresses, 1 mm of shear) at the "true" μ (and kn) and writes it as recordings in the
   format ``rodbox diagnose`` reads (``sigma_<Pa>.csv``: shear displacement, shear stress,
   platen rise), with 1 % noise as in the repository's shared recordings.
2. **rodbox's own calibration.** ``rodbox.diagnose`` with the base calibration only (no missing
   physics candidates, no rate check): golden section on μ (Nelder-Mead on μ and the stiffness
   with ``--fit-kn``) and its interval; it reports the simulations it ran and its wall-clock.
3. **GrainLearning's calibration.** ``grainlearning.BayesianCalibration`` with its iterative
   Bayesian filter and a ``DynamicSystem`` whose callback runs ``rodbox.run`` for every
   parameter sample and hands the simulated shear stress curves (interpolated on the
   recording's displacements) back as ``sim_data``. The observation is the same recordings.
   Its budget (samples x iterations) is set to the simulations rodbox's calibration used.
4. A table of both: parameters found, intervals (GrainLearning: the posterior's weighted 2.5 and
   97.5 % quantiles; rodbox: its interval), simulations run and wall-clock.

``calibrate()`` is what the test (python/tests/test_grainlearning.py) calls with a small budget.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import random
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Dict, List, Optional

import numpy as np

import rodbox

#: The rig: a 5 x 4 hexagonal specimen with a 1 mm gap between the box halves, short
#: consolidation, 1 mm of shear (each simulation of one normal stress takes a fraction of a second).
RIG: Dict[str, Any] = {
    "scenario": "direct_shear",
    "normal_stresses_kpa": [27.24, 108.96],
    "packing": {"type": "hexagonal", "diameter_m": 0.006, "rods_per_layer": 5, "layers": 4},
    "gap_m": 0.001,
    "shear_displacement_m": 0.001,
    "record_interval_m": 5e-5,
    "consolidation": {"drag_duration_s": 0.03, "settle_duration_s": 0.015, "reference_duration_s": 0.005},
    "model": {"material": {"density": 2702.0, "thickness": 0.06}, "gravity": [0.0, 0.0], "local_damping": 0.7},
}

#: Table 1 stiffnesses (N/m); kn and ks are scaled together, as rodbox's calibration does.
KN, KS = 10.35e6, 1.95e6
#: Search range of μ, the same for both methods (rodbox's default `mu_range`).
MU_RANGE = (0.1, 1.0)
#: Search range of the stiffness scale (kn/kn_Table1) for GrainLearning with --fit-kn.
KN_SCALE_RANGE = (0.33, 3.0)


def spec_with(rig: Dict[str, Any], mu: float, kn_scale: float = 1.0) -> Dict[str, Any]:
    """The rig with friction μ and kn, ks scaled by ``kn_scale`` (the full spec, defaults filled in)."""
    s = rodbox.check(rig)
    contact = s["model"]["material"]["contact"]
    contact["tangential"]["mu"] = float(mu)
    contact["normal"]["kn"] = KN * float(kn_scale)
    contact["tangential"]["ks"] = KS * float(kn_scale)
    return s


def make_recording(rig: Dict[str, Any], mu: float, kn_scale: float, folder: Path, noise: float = 0.01, seed: int = 31):
    """Runs the rig at the true parameters and writes ``sigma_<Pa>.csv`` recordings into ``folder``
    (1 % Gaussian noise of the running signal magnitude, as in shared/recordings)."""
    folder.mkdir(parents=True, exist_ok=True)
    r = rodbox.run(spec_with(rig, mu, kn_scale))
    rng = random.Random(seed)
    paths = []
    for t in r.tests:
        cols = t["curve"]["columns"]
        a = np.asarray(t["curve"]["rows"], dtype=float)
        u, tau, v = (a[:, cols.index(c)] for c in ("shear_displacement_mm", "shear_stress_kpa", "vertical_displacement_mm"))
        lines = ["shear_displacement_mm,shear_stress_kPa,vertical_displacement_mm"]
        for i in range(len(u)):
            # causal 5-sample running mean of |x| sets the noise scale (first row exact)
            lo = max(0, i - 4)
            s_tau = noise * float(np.mean(np.abs(tau[lo : i + 1])))
            s_v = noise * float(np.mean(np.abs(v[lo : i + 1])))
            tau_i = tau[i] + (rng.gauss(0.0, s_tau) if i else 0.0)
            v_i = v[i] + (rng.gauss(0.0, s_v) if i else 0.0)
            lines.append(f"{u[i]:.5f},{tau_i:.4f},{v_i:.5f}")
        p = folder / f"sigma_{round(t['normal_stress_kpa'] * 1000)}.csv"
        p.write_text("\n".join(lines) + "\n", encoding="utf-8")
        paths.append(p)
    return paths


def read_recording(path: Path):
    """(u_mm, tau_kpa) of a recording written by :func:`make_recording`."""
    a = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return a[:, 0], a[:, 1]


def weighted_quantile(x: np.ndarray, w: np.ndarray, q: float) -> float:
    """Quantile ``q`` of samples ``x`` with weights ``w`` (linear between the cumulative midpoints)."""
    order = np.argsort(x)
    x, w = x[order], w[order] / w.sum()
    cdf = np.cumsum(w) - 0.5 * w
    return float(np.interp(q, cdf, x))


def rodbox_calibration(rig, recordings: List[Path], fit_kn: bool) -> Dict[str, Any]:
    """rodbox's base calibration of the recordings: μ (and the stiffness), with intervals."""
    t0 = time.perf_counter()
    d = rodbox.diagnose(
        rig,
        recordings,
        fit_stiffness=fit_kn,
        config={"candidates": [], "rate_check": False, "refine2d_top": 0, "interval_seeds": 0},
    )
    wall = time.perf_counter() - t0
    params = {p["name"]: p for p in d["base_fitted"]} or {"mu": d["base_mu"]}
    return {"params": params, "simulations": d["simulations"], "wall_s": wall, "diagnosis": d}


def grainlearning_calibration(
    rig,
    recordings: List[Path],
    fit_kn: bool,
    num_samples: int,
    num_iter: int,
    seed: int = 0,
) -> Dict[str, Any]:
    """GrainLearning's iterative Bayesian filter over μ (and the stiffness scale), each sample a
    rodbox.run of the rig at every normal stress of the recordings."""
    from grainlearning import BayesianCalibration

    stresses = []
    obs_rows = []
    u_obs = None
    for p in sorted(recordings, key=lambda p: rodbox_stress(p)):
        u, tau = read_recording(p)
        u_obs = u if u_obs is None else u_obs
        stresses.append(rodbox_stress(p))
        obs_rows.append(np.interp(u_obs, u, tau))
    keep = u_obs > 0  # the state before shearing carries no information on μ
    u_obs = u_obs[keep]
    obs = np.vstack([r[keep] for r in obs_rows])
    rig = copy.deepcopy(rig)
    rig["normal_stresses_kpa"] = stresses
    rig["shear_displacement_m"] = float(u_obs[-1]) * 1e-3
    counter = {"simulations": 0, "samples": []}

    def run_sim(calib):
        data = []
        for params in calib.system.param_data:
            mu = params[0]
            scale = params[1] if fit_kn else 1.0
            r = rodbox.run(spec_with(rig, mu, scale))
            counter["simulations"] += len(r.tests)
            rows = []
            for t in r.tests:
                cols = t["curve"]["columns"]
                a = np.asarray(t["curve"]["rows"], dtype=float)
                rows.append(np.interp(u_obs, a[:, cols.index("shear_displacement_mm")], a[:, cols.index("shear_stress_kpa")]))
            data.append(np.vstack(rows))
            counter["samples"].append(list(map(float, params)))
        calib.system.set_sim_data(data)

    names = ["mu"] + (["kn_scale"] if fit_kn else [])
    lo = [MU_RANGE[0]] + ([KN_SCALE_RANGE[0]] if fit_kn else [])
    hi = [MU_RANGE[1]] + ([KN_SCALE_RANGE[1]] if fit_kn else [])
    t0 = time.perf_counter()
    calibration = BayesianCalibration.from_dict(
        {
            "num_iter": num_iter,
            "callback": run_sim,
            "system": {
                "param_names": names,
                "param_min": lo,
                "param_max": hi,
                "num_samples": num_samples,
                "obs_names": [f"tau_{s}kPa" for s in stresses],
                "obs_data": obs,
                "ctrl_data": u_obs,
                "sim_name": "rodbox_direct_shear",
                "sigma_tol": 0.01,
            },
            "inference": {
                "Bayes_filter": {"ess_target": 0.3, "scale_cov_with_max": True},
                "sampling": {"max_num_components": 2, "n_init": 1, "random_state": seed, "slice_sampling": True},
            },
            "save_fig": -1,
        }
    )
    quiet = open(os.devnull, "w")
    stdout = sys.stdout
    try:
        sys.stdout = quiet  # GrainLearning prints every iteration's errors
        calibration.run()
    finally:
        sys.stdout = stdout
        quiet.close()
    wall = time.perf_counter() - t0
    post = np.asarray(calibration.inference.posterior, dtype=float)
    samples = np.asarray(calibration.system.param_data, dtype=float)
    params = {}
    for k, name in enumerate(names):
        x = samples[:, k]
        mean = float(post @ x)
        params[name] = {
            "name": name,
            "value": mean,
            "sd": float(math.sqrt(max(0.0, post @ (x - mean) ** 2))),
            "interval": [weighted_quantile(x, post, 0.025), weighted_quantile(x, post, 0.975)],
            "prior_mean": 0.5 * (lo[k] + hi[k]),
            "most_probable": float(samples[int(np.argmax(post)), k]),
        }
    return {
        "params": params,
        "simulations": counter["simulations"],
        "evaluations": len(counter["samples"]),
        "iterations": calibration.curr_iter + 1,
        "wall_s": wall,
    }


def rodbox_stress(p: Path) -> float:
    """Normal stress (kPa) of a ``sigma_<Pa>.csv`` recording."""
    return float(Path(p).stem.split("_", 1)[1]) / 1000.0


def calibrate(
    mu_true: float = 0.35,
    kn_scale_true: float = 1.0,
    fit_kn: bool = False,
    num_samples: Optional[int] = None,
    num_iter: int = 3,
    workdir: Optional[Path] = None,
    rig: Optional[Dict[str, Any]] = None,
) -> Dict[str, Any]:
    """The whole comparison; returns both calibrations and the true parameters.

    ``num_samples`` (per GrainLearning iteration) defaults to the evaluations rodbox's
    calibration used divided by ``num_iter``, so both methods get the same budget of simulations.
    """
    rig = copy.deepcopy(rig or RIG)
    own_tmp = workdir is None
    workdir = Path(tempfile.mkdtemp(prefix="rodbox-gl-")) if own_tmp else Path(workdir)
    recordings = make_recording(rig, mu_true, kn_scale_true, workdir / "recording")
    rb = rodbox_calibration(rig, recordings, fit_kn)
    n_stress = len(recordings)
    if num_samples is None:
        num_samples = max(4, math.ceil(rb["simulations"] / n_stress / num_iter))
    gl = grainlearning_calibration(rig, recordings, fit_kn, num_samples, num_iter)
    truth = {"mu": mu_true}
    if fit_kn:
        truth["kn_scale"] = kn_scale_true
    return {"truth": truth, "rodbox": rb, "grainlearning": gl, "recordings": [str(p) for p in recordings]}


def table(res: Dict[str, Any]) -> str:
    """The comparison as a Markdown table."""
    lines = [
        "| method | parameter | true | found | 95 % interval | simulations | wall-clock (s) |",
        "|---|---|---|---|---|---|---|",
    ]
    gl, rb = res["grainlearning"], res["rodbox"]
    for name, true in res["truth"].items():
        g = gl["params"][name]
        lines.append(
            f"| GrainLearning (IBF, {gl['evaluations']} samples in {gl['iterations']} iterations) | {name} | {true:.4g} | "
            f"{g['value']:.4f} (posterior mean; prior mean {g['prior_mean']:.3f}) | [{g['interval'][0]:.4f}, {g['interval'][1]:.4f}] | "
            f"{gl['simulations']} | {gl['wall_s']:.1f} |"
        )
        key = {"mu": "mu", "kn_scale": "kn"}[name]
        p = rb["params"].get(key)
        if p is not None:
            scale = 1.0 if name == "mu" else 1.0 / KN
            lines.append(
                f"| rodbox diagnose (base calibration) | {name} | {true:.4g} | {p['value'] * scale:.4f} | "
                f"[{p['interval'][0] * scale:.4f}, {p['interval'][1] * scale:.4f}] | {rb['simulations']} | {rb['wall_s']:.1f} |"
            )
    return "\n".join(lines)


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mu", type=float, default=0.35, help="true μ of the recording (default 0.35)")
    ap.add_argument("--fit-kn", action="store_true", help="also calibrate kn (ks scaled with it)")
    ap.add_argument("--kn-scale", type=float, default=1.0, help="true kn / 10.35 MN/m with --fit-kn (default 1)")
    ap.add_argument("--samples", type=int, default=None, help="GrainLearning samples per iteration (default: rodbox's budget)")
    ap.add_argument("--iterations", type=int, default=3, help="GrainLearning iterations (default 3)")
    ap.add_argument("--json", type=Path, default=None, help="also write the full comparison as JSON")
    a = ap.parse_args(argv)
    res = calibrate(a.mu, a.kn_scale, a.fit_kn, a.samples, a.iterations)
    print(table(res))
    if a.json:
        slim = {k: v for k, v in res.items()}
        slim["rodbox"] = {k: v for k, v in res["rodbox"].items() if k != "diagnosis"}
        a.json.write_text(json.dumps(slim, indent=2), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
