# YADE version of the retaining-wall test of benches/peer/foreign/wall.in (LAMMPS), with the same
# case, the same fixed settling script, the same records and the same output files and columns, so
# that the readers of wall.in's output (benches/peer/wall.py, rodbox-diagnose's foreign_wall.rs)
# read this script's output unchanged.
#
# Run (from the repository root; YADE 2023.02a, Debian package `yade`):
#   yade -n -j1 -x benches/peer/yade/wall.py MODE=active OUT=dir [NRECS=5] [JIT=...] [MUW=...]
# Arguments are KEY=VALUE words after the script name (the names and defaults of wall.in's -var):
#   MODE  = active | passive                    default active
#   OUT   = output directory (created if absent) default .
#   VW    = wall speed magnitude (m/s)         default 0.005
#   DT    = timestep (s)                        default 8e-6
#   NREC  = steps between records               default 1300  (= 52 um of wall travel at defaults)
#   NRECS = records after motion starts (0: active 41, passive 202)
#   JIT   = uniform random displacement of each lattice site in [-JIT, JIT] in x and y (m), default 0.
#           numpy RandomState(4711): the same law as wall.in's `displace_atoms random`, not the same
#           draws (LAMMPS's generator is not reproduced)
#   SEED  = seed of the jitter draws, default 4711 (wall.in's; another seed gives another realisation
#           at the same JIT)
#   MUW   = friction coefficient of the retaining wall (floor and left wall stay frictionless)
#   ROLL, HERTZ: not supported (exits with an error when > 0). YADE's ViscElMat rolling resistance
#           (mR, mRtype 1/2) is a velocity-proportional moment without a rolling spring or a cap, not
#           LAMMPS's `rolling sds`; YADE has no Hertz normal law with a linear tangential spring and a
#           mass-velocity dashpot (Law2_ScGeom_MindlinPhys_Mindlin makes the tangential law Mindlin's).
# Outputs: OUT/rest_MODE.csv, OUT/rec_MODE.csv (columns and number formats of wall.in's), and
# OUT/settled_MODE.dump, OUT/final_MODE.dump (LAMMPS custom dump layout; ids are this script's own:
# rows bottom up, left to right, not LAMMPS's create_atoms order).
#
# The model, as wall.in's:
#   1990 disks, d = 6 mm, on the hex lattice (rows at y = r + j d sqrt(3)/2, even rows x = r + i d,
#   100 disks, odd rows x = d + i d, 99 disks, 20 rows), plane strain: spheres with z translation and
#   x, y rotation blocked (blockedDOFs 'zXY'); mass per disk m = pi r^2 * 162.12 kg/m (wall.in's
#   density/disc 162.12 = 2702 kg/m^3 * the 0.06 m rod length, so forces are N per 0.06 m rod), the
#   disk's rotational inertia 1/2 m r^2.
#   Contact law Law2_ScGeom_ViscElPhys_Basic with kn, ks, cn, cs given directly on ViscElMat.
#   YADE combines two materials' values in series (1/k = 1/k1 + 1/k2, a 0 meaning "absent": the
#   other value is taken), so the disks' material has 2 kn, 2 ks, cn = GN m, cs = 0 (disk-disk:
#   kn 10.35 MN/m, ks 1.95 MN/m, cn = GN m/2 = GN m_eff) and the walls' material 2 kn, 2 ks, cn = 0
#   (disk-wall: kn, ks, cn = GN m = GN m_eff with the wall's infinite mass): LAMMPS's
#   `hooke kn GN ... damping mass_velocity`, F_n = kn delta + GN m_eff v_n, on pairs and walls.
#   Shear: incremental elastic force ks * (tangential relative velocity) * dt, rotated with the
#   contact, capped at mu |F_n| (F_n the total normal force, dashpot included), no tangential
#   dashpot; mu 0.3819 between disks, 0 on floor and left wall, MUW on the retaining wall.
#   Gravity 9.81 m/s^2 in -y, NewtonIntegrator damping 0, dt 8 us.
#   Walls: floor y = 0, left wall x = 0 (fixed planes), retaining wall x = 0.6 (a plane moved at
#   +VW (active) or -VW (passive) in x after settling; its velocity enters the contacts).
#   Settling (wall.in's fixed script): 10 NREC steps with a viscous drag F = -10 v (N s/m) on every
#   disk (LAMMPS `fix viscous 10.0`, here LinearDragEngine with nu = 10 / (6 pi r)), 8 NREC free
#   steps, then 2 NREC steps over which the at-rest values are averaged (a sample every 10 steps, the
#   last at the end: LAMMPS `fix ave/time 10 NREC/5 2 NREC`).
#   Records (LAMMPS `fix ave/time 10 10 100` printed every NREC steps): at each record step, the mean
#   of the samples at the record step and the 9 before it, 10 steps apart.
#   Sampled values, as wall.in's: F_h = x force on the retaining wall, F_v = y force on it, F_left =
#   -x force on the left wall, F_floor = -y force on the floor, KE = translational kinetic energy
#   (full-step velocities), ymax = the highest disk centre. H = ymax + r at rest.
# What differs from LAMMPS (see README.md): the dashpot never pulls (YADE clips a negative total
# normal force to 0, and the Coulomb cap with it; LAMMPS without `limit_damping` lets the contact
# attract at the end of a damped contact and keeps mu |F_n| of that pull as the cap), the lever arm
# of the contact forces is the distance to the contact point (r - delta/2), not r, and the shear
# force is rotated with the contact (LAMMPS pair granular projects the history and rescales it).
# The integrators are the same sequence (YADE's leapfrog and LAMMPS's velocity Verlet both give the
# forces of step n from x(n) and v(n - 1/2)).

import math
import os
import sys

import numpy as np

ARGS = {"MODE": "active", "OUT": ".", "VW": "0.005", "DT": "8e-6", "NREC": "1300", "NRECS": "0",
        "JIT": "0.0", "SEED": "4711", "MUW": "0.0", "ROLL": "0.0", "HERTZ": "0.0"}
for a in sys.argv[1:]:
    k, sep, v = a.partition("=")
    if not sep or k not in ARGS:
        sys.exit(f"wall.py: unknown argument {a!r} (KEY=VALUE with KEY one of {', '.join(ARGS)})")
    ARGS[k] = v
MODE = ARGS["MODE"]
if MODE not in ("active", "passive"):
    sys.exit(f"wall.py: MODE {MODE!r}, expected active or passive")
OUT = ARGS["OUT"]
VW, DT, JIT, MUW = (float(ARGS[k]) for k in ("VW", "DT", "JIT", "MUW"))
NREC, NRECS = int(ARGS["NREC"]), int(ARGS["NRECS"])
if NRECS == 0:
    NRECS = 41 if MODE == "active" else 202
if float(ARGS["ROLL"]) > 0.0 or float(ARGS["HERTZ"]) > 0.0:
    sys.exit("wall.py: ROLL and HERTZ have no matching YADE law (see the header)")
if NREC % 10 != 0 or NREC < 100:
    sys.exit("wall.py: NREC must be a multiple of 10 and at least 100 (LAMMPS's averaging windows)")
os.makedirs(OUT, exist_ok=True)

d, r = 0.006, 0.003
NX, NY = 100, 20
W = NX * d
kn, ks, mu = 10.35e6, 1.95e6, 0.3819
GN = 6720.0
m = math.pi * r * r * 162.12
inertia = 0.5 * m * r * r
g = 9.81

O.dt = DT
disk_mat = O.materials.append(ViscElMat(kn=2 * kn, ks=2 * ks, cn=GN * m, cs=0.0,
                                        frictionAngle=math.atan(mu), density=1.0, label="disk"))
side_mat = O.materials.append(ViscElMat(kn=2 * kn, ks=2 * ks, cn=0.0, cs=0.0, frictionAngle=0.0,
                                        density=1.0, label="side"))
rw_mat = O.materials.append(ViscElMat(kn=2 * kn, ks=2 * ks, cn=0.0, cs=0.0, frictionAngle=math.atan(MUW),
                                      density=1.0, label="retaining"))
floor = O.bodies.append(utils.wall(0.0, axis=1, sense=1, material=side_mat))
left = O.bodies.append(utils.wall(0.0, axis=0, sense=1, material=side_mat))
rwall = O.bodies.append(utils.wall(W, axis=0, sense=-1, material=rw_mat))

rng = np.random.RandomState(int(ARGS["SEED"]))
ids = []
for j in range(NY):
    y = r + j * d * math.sqrt(3.0) / 2.0
    xs = [r + i * d for i in range(NX)] if j % 2 == 0 else [d + i * d for i in range(NX - 1)]
    for x in xs:
        if JIT > 0.0:
            x, y_ = x + rng.uniform(-JIT, JIT), y + rng.uniform(-JIT, JIT)
        else:
            y_ = y
        b = utils.sphere((x, y_, 0.0), r, material=disk_mat)
        b.state.mass = m
        b.state.inertia = Vector3(inertia, inertia, inertia)
        b.state.blockedDOFs = "zXY"
        ids.append(O.bodies.append(b))
assert len(ids) == 1990, len(ids)
first, last = ids[0], ids[-1]

# friction angles per pair of materials (the retaining wall's is MUW whatever the disks' mu, not
# the materials' minimum); YADE calls this MatchMaker without the materials' values, so every pair
# that meets is listed
frict = MatchMaker(matches=((disk_mat, disk_mat, math.atan(mu)), (disk_mat, side_mat, 0.0),
                            (disk_mat, rw_mat, math.atan(MUW))), algo="val", val=0.0)


SGN = 1.0 if MODE == "active" else -1.0
S0 = 20 * NREC  # the step at rest, where the wall starts
NREST = 2 * NREC // 10  # samples in the at-rest window


def g10(x):
    return "%.10g" % (x + 0.0)


def g9(x):
    return "%.9g" % (x + 0.0)


def dump(path, step):
    with open(path, "w") as f:
        f.write(f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{len(ids)}\n")
        f.write("ITEM: BOX BOUNDS ff ff pp\n-0.01 0.7\n-0.01 3\n-0.003 0.003\nITEM: ATOMS id x y radius\n")
        for k, i in enumerate(ids):
            p = O.bodies[i].state.pos
            f.write(f"{k + 1} {'%.9g' % p[0]} {'%.9g' % p[1]} {'%.9g' % r}\n")


class Control:
    """wall.in's script, step by step. Called every step after the contact forces and before the
    NewtonIntegrator, so O.iter = n is LAMMPS's step n: forces and positions of x(n).
      n <= 10 NREC      drag on (LAMMPS run 1, steps 0..10 NREC)
      n = 10 NREC       drag off after this step
      18 NREC < n <= 20 NREC, n % 10 == 0: at-rest samples; at n = S0 = 20 NREC the rest file,
                        and the wall is given its velocity (at S0 + j it is at 0.6 + SGN VW DT j)
      n = S0 + k NREC   record k: the mean of the samples at n - 90 .. n"""

    def __init__(self):
        self.rows = []
        self.rec = None
        self.done = False

    def sample(self):
        n = O.iter
        fr = O.forces.f(rwall)
        ke, ym = 0.0, -1e30
        h = 0.5 * O.dt
        for i in ids:
            s = O.bodies[i].state
            # v(n) = v(n-1/2) + dt/2 a(n): the full-step velocity that LAMMPS's compute ke reads
            f = O.forces.f(i)
            vx = s.vel[0] + h * f[0] / m
            vy = s.vel[1] + h * (f[1] / m - g)
            ke += 0.5 * m * (vx * vx + vy * vy)
            if s.pos[1] > ym:
                ym = s.pos[1]
        self.rows.append((n, fr[0], fr[1], -O.forces.f(left)[0], -O.forces.f(floor)[1], ke, ym))

    def mean(self, n_samples, first, last):
        rows = self.rows[-n_samples:]
        assert len(rows) == n_samples and rows[0][0] == first and rows[-1][0] == last, (len(rows), rows[0][0], rows[-1][0])
        self.rows = []
        return [sum(row[k] for row in rows) / n_samples for k in range(1, 7)]

    def step(self):
        n = O.iter
        if n == 10 * NREC:
            drag.dead = True
        if n % 10 != 0 or n <= 18 * NREC:
            return
        if n <= S0:
            self.sample()
            if n == S0:
                self.at_rest()
            return
        j = n - S0
        if j % NREC > NREC - 100 or j % NREC == 0:
            self.sample()
        if j % NREC == 0:
            self.record(n)

    def at_rest(self):
        self.F0, self.F0v, self.F0l, self.F0f, self.KE0, self.YM = self.mean(NREST, S0 - 2 * NREC + 10, S0)
        H = float(g10(self.YM)) + r
        print(f"REST F_h={g10(self.F0)} F_v={g10(self.F0v)} F_left={g10(self.F0l)} F_floor={g10(self.F0f)} "
              f"KE={g10(self.KE0)} H={g10(H)}", flush=True)
        with open(os.path.join(OUT, f"rest_{MODE}.csv"), "w") as f:
            f.write("F_h_rest_N,F_v_rest_N,F_left_rest_N,F_floor_rest_N,KE_rest_J,H_m\n")
            f.write(",".join(g10(x) for x in (self.F0, self.F0v, self.F0l, self.F0f, self.KE0, H)) + "\n")
        dump(os.path.join(OUT, f"settled_{MODE}.dump"), S0)
        self.rec = open(os.path.join(OUT, f"rec_{MODE}.csv"), "w")
        self.rec.write("step,wall_disp_m,F_h_N,F_v_N,F_left_N,F_floor_N,KE_J,ymax_m\n")
        self.rec.write(f"{S0},0.0,{g10(self.F0)},{g10(self.F0v)},{g10(self.F0l)},{g10(self.F0f)},"
                       f"{g10(self.KE0)},{g10(self.YM)}\n")
        # LAMMPS's fix print writes this header and a row of zeros when it is set up (its average
        # does not exist yet); the readers skip both
        self.rec.write("# Fix print output for fix rec\n")
        self.rec.write(f"{S0},0,0,0,0,0,0,0\n")
        self.rec.flush()
        O.bodies[rwall].state.vel = Vector3(SGN * VW, 0.0, 0.0)

    def record(self, n):
        fh, fv, fl, ff, ke, ym = self.mean(10, n - 90, n)
        ud = SGN * (SGN * VW * DT * (n - S0))
        self.rec.write(f"{n},{g9(ud)},{g9(fh)},{g9(fv)},{g9(fl)},{g9(ff)},{'%.6g' % (ke + 0.0)},{g9(ym)}\n")
        self.rec.flush()
        if n == S0 + NRECS * NREC:
            self.rec.close()
            dump(os.path.join(OUT, f"final_{MODE}.dump"), n)
            self.done = True


C = Control()
O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb()]),
    InteractionLoop(
        [Ig2_Sphere_Sphere_ScGeom(), Ig2_Wall_Sphere_ScGeom()],
        [Ip2_ViscElMat_ViscElMat_ViscElPhys(frictAngle=frict)],
        [Law2_ScGeom_ViscElPhys_Basic()],
    ),
    LinearDragEngine(nu=10.0 / (6.0 * math.pi * r), ids=ids, label="drag"),
    PyRunner(command="C.step()", iterPeriod=1, initRun=True, label="control"),
    NewtonIntegrator(damping=0.0, gravity=(0.0, -g, 0.0)),
]

# steps 0 .. S0 + NRECS NREC (the last one's forces are the last record's)
O.run(S0 + NRECS * NREC + 1, True)
assert C.done
print(f"DONE step={S0 + NRECS * NREC} wall_x={O.bodies[rwall].state.pos[0] - SGN * VW * DT:.9g}")
