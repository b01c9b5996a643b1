#!/usr/bin/env python3
"""The real workload against LAMMPS: the retaining-wall test of benches/peer/wall.in (a copy of
../shared/peers/lammps/wall.in).

    benches/peer/wall.py [--pairs N] [--modes active,passive] [--rodbox PATH] [--lammps-input F]
                         [--out DIR] [--json FILE]

For each pair and each mode, runs LAMMPS (`lmp -in wall.in -var MODE m -var OUT dir -log none`)
and rodbox (`rodbox run benches/peer/wall-m.json --quiet`, one thread: RAYON_NUM_THREADS=1),
alternating which goes first, in one sitting. Both are one process on one core, timed end to end
(start to exit: input, lattice, settling, wall motion, output).

The case is the same: 1990 disks on a hex lattice of d = 6 mm, the linear law of the paper with
a mass-velocity normal dashpot (6720 1/s), frictionless floor, left wall and retaining wall,
dt = 8 us, 13 000 steps with a global viscous drag of 10 N s/m, 10 400 free steps, the force at
rest averaged over 2 600 steps, then the wall at 5 mm/s (active: 41, passive: 202 records of
52 um). LAMMPS's records average the last 100 steps before each; rodbox's scenario files sample
every 100 steps (13 samples per record) with the mean over those 100 steps, so the two are read
over the same window.

Physics printed beside the times, with one definition for both codes:
  K = 2 F_h W / (weight * H),  W = 0.6 m, weight = the floor force at rest, H = the backfill height
  (LAMMPS: ymax + r at rest; rodbox: its measured height), F_h the retaining-wall force.
  K0 at rest; mean K over the wall motion (LAMMPS's records against rodbox's samples
  interpolated at the same wall displacement).
Exit status 1 when K0 differs by more than 2 %.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def run_timed(cmd, env=None):
    t0 = time.perf_counter()
    p = subprocess.run(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    dt = time.perf_counter() - t0
    if p.returncode != 0:
        sys.exit(f"wall.py: {' '.join(map(str, cmd))} failed ({p.returncode}):\n{p.stdout[-3000:]}")
    return dt


def read_csv(path):
    lines = [l for l in Path(path).read_text().splitlines() if l and not l.startswith("#")]
    head = lines[0].split(",")
    return [dict(zip(head, map(float, l.split(",")))) for l in lines[1:]]


def lammps_ks(out, mode, width=0.6, radius=0.003):
    """(K0, [(displacement m, K)]) from LAMMPS's rest and record files."""
    rest = read_csv(out / f"rest_{mode}.csv")[0]
    weight, height = rest["F_floor_rest_N"], rest["H_m"]
    k = lambda f: 2.0 * f * width / (weight * height)
    recs = read_csv(out / f"rec_{mode}.csv")
    # recs[0] is the state at rest; a record at zero displacement is printed before the first
    # average exists
    return k(rest["F_h_rest_N"]), [(r["wall_disp_m"], k(r["F_h_N"])) for r in recs[1:] if r["wall_disp_m"] > 0]


def rodbox_ks(out):
    """(K0, [(displacement m, K)]) from rodbox's result.json."""
    r = json.loads((out / "result.json").read_text())
    b = r["branches"][0]
    cols = b["curve"]["columns"]
    ir, ik = cols.index("displacement_ratio"), cols.index("k_h")
    return r["k0"], [(abs(row[ir]) * r["height_m"], row[ik]) for row in b["curve"]["rows"]]


def interp(curve, x):
    """Linear interpolation of [(x, y)] (x ascending) at x, None outside."""
    for (x0, y0), (x1, y1) in zip(curve, curve[1:]):
        if x0 <= x <= x1:
            return y0 + (y1 - y0) * (x - x0) / (x1 - x0) if x1 > x0 else y0
    return None


def mean_k(lmp_curve, rb_curve):
    """Mean K of both codes over the LAMMPS records that rodbox's samples cover."""
    pairs = [(k, interp(rb_curve, u)) for u, k in lmp_curve]
    pairs = [(a, b) for a, b in pairs if b is not None]
    return statistics.fmean(a for a, _ in pairs), statistics.fmean(b for _, b in pairs), len(pairs)


def one_pair(args, mode, k, work):
    lmp_out = work / f"lmp-{mode}-{k}"
    rb_out = work / f"rb-{mode}-{k}"
    lmp_out.mkdir(parents=True, exist_ok=True)
    lmp_cmd = ["lmp", "-in", str(args.lammps_input), "-var", "MODE", mode, "-var", "OUT", str(lmp_out), "-log", "none"]
    rb_cmd = [str(args.rodbox), "run", str(ROOT / "benches/peer" / f"wall-{mode}.json"), "--out", str(rb_out), "--quiet"]
    env = dict(os.environ, RAYON_NUM_THREADS="1", OMP_NUM_THREADS="1")
    jobs = [("lammps", lmp_cmd), ("rodbox", rb_cmd)]
    if k % 2 == 1:
        jobs.reverse()
    times = {name: run_timed(cmd, env) for name, cmd in jobs}
    lk0, lcurve = lammps_ks(lmp_out, mode)
    rk0, rcurve = rodbox_ks(rb_out)
    lmean, rmean, n = mean_k(lcurve, rcurve)
    return {
        "mode": mode, "pair": k, "first": jobs[0][0],
        "lammps_s": times["lammps"], "rodbox_s": times["rodbox"], "ratio": times["lammps"] / times["rodbox"],
        "k0_lammps": lk0, "k0_rodbox": rk0, "k0_rel": rk0 / lk0 - 1.0,
        "mean_k_lammps": lmean, "mean_k_rodbox": rmean, "mean_k_rel": rmean / lmean - 1.0, "records": n,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--modes", default="active,passive")
    ap.add_argument("--rodbox", type=Path, default=ROOT / "target/release/rodbox")
    ap.add_argument("--lammps-input", type=Path, default=ROOT / "benches/peer/wall.in")
    ap.add_argument("--out", type=Path, default=None, help="keep the runs' files here (default: a temp folder)")
    ap.add_argument("--json", type=Path, default=None, help="also write every row as JSON here")
    args = ap.parse_args()
    for need in (args.rodbox, args.lammps_input):
        if not need.exists():
            sys.exit(f"wall.py: {need} not found")
    with tempfile.TemporaryDirectory() as tmp:
        work = args.out or Path(tmp)
        load = open("/proc/loadavg").read().split()[:3] if Path("/proc/loadavg").exists() else "?"
        print(f"# {os.cpu_count()} cpus, load {' '.join(load)}; lammps: {args.lammps_input}; rodbox: {args.rodbox}")
        print("mode     pair first   LAMMPS s  rodbox s  ratio   K0 LAMMPS  K0 rodbox  dK0     mean K L  mean K r  dK")
        rows = []
        for k in range(args.pairs):
            for mode in args.modes.split(","):
                r = one_pair(args, mode, k, work)
                rows.append(r)
                print(f"{mode:8} {k:4} {r['first']:7} {r['lammps_s']:8.1f} {r['rodbox_s']:9.2f} {r['ratio']:6.2f}"
                      f"   {r['k0_lammps']:.5f}    {r['k0_rodbox']:.5f}   {100 * r['k0_rel']:+.3f}%"
                      f"  {r['mean_k_lammps']:.4f}    {r['mean_k_rodbox']:.4f}   {100 * r['mean_k_rel']:+.2f}%",
                      flush=True)
    for mode in args.modes.split(","):
        m = [r for r in rows if r["mode"] == mode]
        lm = statistics.median(r["lammps_s"] for r in m)
        rm = statistics.median(r["rodbox_s"] for r in m)
        print(f"# {mode}: median LAMMPS {lm:.1f} s, median rodbox {rm:.2f} s, ratio of medians {lm / rm:.2f}, "
              f"median per-pair ratio {statistics.median(r['ratio'] for r in m):.2f}")
    tot_l = statistics.median(sum(r["lammps_s"] for r in rows if r["pair"] == k) for k in range(args.pairs))
    tot_r = statistics.median(sum(r["rodbox_s"] for r in rows if r["pair"] == k) for k in range(args.pairs))
    print(f"# all modes, median per pair: LAMMPS {tot_l:.1f} s, rodbox {tot_r:.2f} s, ratio {tot_l / tot_r:.2f}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    worst = max(abs(r["k0_rel"]) for r in rows)
    if worst > 0.02:
        print(f"# K0 differs by {100 * worst:.2f} % > 2 %", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
