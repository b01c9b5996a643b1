#!/usr/bin/env python3
"""LAMMPS (benches/peer/foreign/direct-shear.in) against YADE (benches/peer/yade/direct-shear.py) on
the same direct-shear rig: settled platen face, peak shear stress, mean shear stress over 1-3 mm
and 4-6 mm, and the platen rise at the end, at each normal stress.

    benches/peer/yade/compare_ds.py [--stresses 27240,54480,108960,217930] [--var KEY=VALUE ...]
                                    [--out DIR] [--json FILE] [--nice N] [--lammps-input F]

Runs the two codes one after the other at each stress (LAMMPS first), one process each on one
core, and times each end to end. LAMMPS runs in its output folder (`-var OUT .`, as rodbox's
foreign proof runs it). The same variables go to both (`-var KEY VALUE` for LAMMPS, `KEY=VALUE`
for YADE): SIG and OUT from the options, the rest from --var (SHEAR, JIT, MUW, VS, DT, NREC).
Values from each run's `rec_SIG.csv` (the records after the rest row with u > 0) and its
`REST yp=...` line (both codes print it):
  yp0      the platen face at rest (m), LAMMPS's f_rest[1]:%.12g
  peak     the largest tau_upper of the records (kPa) and its u (mm)
  1-3, 4-6 the mean tau_upper over the records with u in [1, 3] mm and [4, 6] mm (kPa)
  dy_end   the platen rise of the last record (mm)
"""

import argparse
import json
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]


def run(cmd, cwd, nice):
    cmd = (["nice", "-n", str(nice)] if nice else []) + cmd
    t0 = time.perf_counter()
    p = subprocess.run(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    dt = time.perf_counter() - t0
    if p.returncode != 0:
        sys.exit(f"compare_ds.py: {' '.join(cmd)} failed ({p.returncode}):\n{p.stdout[-3000:]}")
    return p.stdout, dt


def summary(out, sig, stdout):
    rest = re.search(r"^REST yp=(\S+)", stdout, re.M)
    if not rest:
        sys.exit(f"compare_ds.py: no REST line in the output of the run in {out}")
    lines = [l for l in (out / f"rec_{sig}.csv").read_text().splitlines()[1:] if not l.startswith("#")]
    rows = [[float(x) for x in l.split(",")] for l in lines]
    recs = [r for r in rows[1:] if r[1] > 0]  # as instrument_recording: the stray u = 0 row dropped
    u = lambda r: 1e3 * r[1]
    band = lambda a, b: statistics.fmean(r[2] for r in recs if a <= u(r) <= b) / 1e3 if any(a <= u(r) <= b for r in recs) else float("nan")
    pk = max(recs, key=lambda r: r[2])
    return {"yp0_m": float(rest.group(1)), "tau_rest_Pa": rows[0][2], "sigma_bottom_rest_Pa": rows[0][5],
            "peak_kPa": pk[2] / 1e3, "peak_u_mm": u(pk), "mean_1_3_kPa": band(1.0, 3.0),
            "mean_4_6_kPa": band(4.0, 6.0), "dy_end_mm": 1e3 * recs[-1][4], "u_end_mm": u(recs[-1]),
            "n_records": len(recs)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stresses", default="27240,54480,108960,217930")
    ap.add_argument("--var", action="append", default=[], help="KEY=VALUE for both codes (SHEAR, JIT, MUW, ...)")
    ap.add_argument("--out", type=Path, default=None, help="keep the runs' files here (default: a temp folder)")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--nice", type=int, default=19)
    ap.add_argument("--lammps-input", type=Path, default=ROOT / "benches/peer/foreign/direct-shear.in",
                    help="the LAMMPS input (default benches/peer/foreign/direct-shear.in)")
    args = ap.parse_args()
    kv = [v.partition("=") for v in args.var]
    if any(not sep for _, sep, _ in kv):
        sys.exit("compare_ds.py: --var takes KEY=VALUE")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        work = args.out or Path(tmp)
        for sig in args.stresses.split(","):
            res = {}
            for code in ("lammps", "yade"):
                out = (work / f"{code}-{sig}").resolve()
                out.mkdir(parents=True, exist_ok=True)
                if code == "lammps":
                    cmd = ["lmp", "-in", str(args.lammps_input.resolve()), "-var", "SIG", sig, "-var", "OUT", ".",
                           "-log", "none"]
                    for k, _, v in kv:
                        cmd += ["-var", k, v]
                    stdout, secs = run(cmd, out, args.nice)
                else:
                    cmd = ["yade", "-n", "-j1", "-x", "benches/peer/yade/direct-shear.py", f"SIG={sig}", f"OUT={out}"]
                    cmd += [f"{k}={v}" for k, _, v in kv]
                    stdout, secs = run(cmd, ROOT, args.nice)
                res[code] = dict(summary(out, sig, stdout), seconds=secs)
            rows.append({"sigma_Pa": float(sig), "vars": args.var, **res})
    print(f"# {' '.join(args.var) or 'null model'}  LAMMPS input {args.lammps_input}")
    print("sigma_kPa code     seconds  yp0_m          tau_rest_Pa  peak_kPa  at_mm  1-3mm_kPa  4-6mm_kPa  dy_end_mm (u_end_mm)")
    for row in rows:
        for code in ("lammps", "yade"):
            r = row[code]
            print(f"{row['sigma_Pa'] / 1e3:9.2f} {code:8} {r['seconds']:7.1f}  {r['yp0_m']:.10f}  {r['tau_rest_Pa']:11.4f}"
                  f"  {r['peak_kPa']:8.3f}  {r['peak_u_mm']:5.2f}  {r['mean_1_3_kPa']:9.3f}  {r['mean_4_6_kPa']:9.3f}"
                  f"  {r['dy_end_mm']:9.4f} ({r['u_end_mm']:.2f})")
        lm, ya = row["lammps"], row["yade"]
        print(f"          YADE - LAMMPS: yp0 {1e9 * (ya['yp0_m'] - lm['yp0_m']):+.1f} nm, peak "
              f"{100 * (ya['peak_kPa'] / lm['peak_kPa'] - 1):+.3f} %, 1-3 mm "
              f"{100 * (ya['mean_1_3_kPa'] / lm['mean_1_3_kPa'] - 1):+.2f} %, 4-6 mm "
              f"{100 * (ya['mean_4_6_kPa'] / lm['mean_4_6_kPa'] - 1):+.2f} %, dy_end "
              f"{ya['dy_end_mm'] - lm['dy_end_mm']:+.4f} mm")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
