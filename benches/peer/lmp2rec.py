"""Turn LAMMPS direct-shear.in output (rec_SIG.csv, settled_SIG.dump) into a recording folder as
ds-lammps-example was made: 1 % Gaussian noise of the causal 5-sample running mean of |x|, per
column, quantised 0.01 mm (displacements) and 0.3 kPa; first row displacements exactly 0.
usage: lmp2rec.py SRC DST SEED [STRIDE]   (STRIDE: keep every STRIDE-th record, 1 = all)"""
import csv, random, sys, os
src, dst, seed = sys.argv[1], sys.argv[2], int(sys.argv[3])
stride = int(sys.argv[4]) if len(sys.argv) > 4 else 1
os.makedirs(dst, exist_ok=True)
rng = random.Random(seed)
def noisy(x, q):
    out = []
    for i, v in enumerate(x):
        w = x[max(0, i - 4):i + 1]
        amp = sum(abs(a) for a in w) / len(w)
        y = v + rng.gauss(0.0, 0.01 * amp)
        out.append(round(y / q) * q)
    return out
for sig in ["27240", "54480", "108960", "217930"]:
    rows = list(csv.DictReader(l for l in open(f"{src}/rec_{sig}.csv") if not l.startswith("#")))
    rows = [r for k, r in enumerate(rows) if k == 0 or float(r["shear_disp_m"]) > 0.0]
    rows = rows[::stride]
    u = [float(r["shear_disp_m"]) * 1e3 for r in rows]
    tau = [float(r["tau_upper_Pa"]) * 1e-3 for r in rows]
    v = [float(r["platen_dy_m"]) * 1e3 for r in rows]
    un, tn, vn = noisy(u, 0.01), noisy(tau, 0.3), noisy(v, 0.01)
    un[0] = 0.0; vn[0] = 0.0
    with open(f"{dst}/sigma_{sig}.csv", "w") as f:
        f.write("shear_displacement_m,shear_stress_kPa,platen_vertical_displacement_m\n")
        for a, b, c in zip(un, tn, vn):
            f.write(f"{a*1e-3:.8g},{b:.6g},{c*1e-3:.8g}\n")
    lines = open(f"{src}/settled_{sig}.dump").read().splitlines()
    i = lines.index(next(l for l in lines if l.startswith("ITEM: ATOMS")))
    with open(f"{dst}/settled_positions_sigma_{sig}.csv", "w") as f:
        f.write("id,x_m,y_m,radius_m\n")
        for l in lines[i + 1:]:
            p = l.split()
            if p[1] == "1":
                f.write(f"{p[0]},{p[2]},{p[3]},{float(p[4])}\n")
