#!/usr/bin/env python3
"""LAMMPS (benches/peer/foreign/wall.in) against YADE (benches/peer/yade/wall.py) on the same
retaining-wall case: weight, backfill height, K0 and the K curve over the wall motion.

    benches/peer/yade/compare.py [--modes active,passive] [--nrecs N] [--var KEY=VALUE ...]
                                 [--out DIR] [--json FILE] [--nice N] [--lammps-input F]

Runs the two codes one after the other (LAMMPS first), one process each on one core, and times
each end to end. The same variables go to both (`-var KEY VALUE` for LAMMPS, `KEY=VALUE` for
YADE): MODE, OUT and NRECS from the options, the rest from --var (JIT, MUW, VW, DT, NREC).
K as benches/peer/wall.py computes it from the rest and record files:
  K = 2 F_h W / (weight * H),  W = 0.6 m, weight = F_floor at rest, H = ymax + r at rest.
"""

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT / "benches/peer"))
import wall  # noqa: E402  (benches/peer/wall.py: read_csv, lammps_ks)


def run(cmd, nice):
    cmd = (["nice", "-n", str(nice)] if nice else []) + cmd
    t0 = time.perf_counter()
    p = subprocess.run(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    dt = time.perf_counter() - t0
    if p.returncode != 0:
        sys.exit(f"compare.py: {' '.join(cmd)} failed ({p.returncode}):\n{p.stdout[-3000:]}")
    return dt


def summary(out, mode):
    rest = wall.read_csv(out / f"rest_{mode}.csv")[0]
    k0, curve = wall.lammps_ks(out, mode)
    moved = [r for r in wall.read_csv(out / f"rec_{mode}.csv")[1:] if r["wall_disp_m"] > 0]
    fv_fh = sum(r["F_v_N"] for r in moved) / sum(r["F_h_N"] for r in moved) if moved else float("nan")
    return {"fv_fh": fv_fh, "fv_rest_N": rest["F_v_rest_N"], "weight_N": rest["F_floor_rest_N"], "H_m": rest["H_m"], "F_h_rest_N": rest["F_h_rest_N"],
            "k0": k0, "curve": curve, "mean_k": statistics.fmean(k for _, k in curve) if curve else float("nan")}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--modes", default="active")
    ap.add_argument("--nrecs", type=int, default=20, help="records after the wall starts (20 = 1.04 mm)")
    ap.add_argument("--var", action="append", default=[], help="KEY=VALUE for both codes (JIT, MUW, ...)")
    ap.add_argument("--out", type=Path, default=None, help="keep the runs' files here (default: a temp folder)")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--nice", type=int, default=19)
    ap.add_argument("--lammps-input", type=Path, default=ROOT / "benches/peer/foreign/wall.in",
                    help="the LAMMPS input (default benches/peer/foreign/wall.in)")
    args = ap.parse_args()
    kv = [v.partition("=") for v in args.var]
    if any(not sep for _, sep, _ in kv):
        sys.exit("compare.py: --var takes KEY=VALUE")
    with tempfile.TemporaryDirectory() as tmp:
        work = args.out or Path(tmp)
        rows = []
        for mode in args.modes.split(","):
            res = {}
            for code in ("lammps", "yade"):
                out = work / f"{code}-{mode}"
                out.mkdir(parents=True, exist_ok=True)
                if code == "lammps":
                    cmd = ["lmp", "-in", str(args.lammps_input), "-var", "MODE", mode, "-var", "OUT", str(out),
                           "-var", "NRECS", str(args.nrecs), "-log", "none"]
                    for k, _, v in kv:
                        cmd += ["-var", k, v]
                else:
                    cmd = ["yade", "-n", "-j1", "-x", "benches/peer/yade/wall.py", f"MODE={mode}", f"OUT={out}",
                           f"NRECS={args.nrecs}"] + [f"{k}={v}" for k, _, v in kv]
                secs = run(cmd, args.nice)
                res[code] = dict(summary(out, mode), seconds=secs)
            lm, ya = res["lammps"], res["yade"]
            print(f"# {mode} {' '.join(args.var)}  NRECS {args.nrecs}  LAMMPS input {args.lammps_input}")
            print("code     seconds  weight_N     H_m           F_h_rest_N    F_v_rest_N   K0        mean K   sum F_v/sum F_h")
            for code in ("lammps", "yade"):
                r = res[code]
                print(f"{code:8} {r['seconds']:7.1f}  {r['weight_N']:.6f}  {r['H_m']:.10f}  {r['F_h_rest_N']:.8f}"
                      f"  {r['fv_rest_N']:+.8f}  {r['k0']:.6f}  {r['mean_k']:.4f}   {r['fv_fh']:+.4f}")
            print(f"K0 YADE/LAMMPS - 1: {100 * (ya['k0'] / lm['k0'] - 1):+.4f} %,"
                  f" mean K: {100 * (ya['mean_k'] / lm['mean_k'] - 1):+.2f} %")
            print("u_mm    K LAMMPS  K YADE")
            for (u, kl), (u2, ky) in zip(lm["curve"], ya["curve"]):
                assert abs(u - u2) < 1e-12
                print(f"{1e3 * u:.3f}   {kl:.4f}    {ky:.4f}")
            rows.append({"mode": mode, "vars": args.var, "nrecs": args.nrecs, **{c: res[c] for c in res}})
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
