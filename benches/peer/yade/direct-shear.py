# YADE version of the direct-shear rig of benches/peer/foreign/direct-shear.in (LAMMPS), with the
# same case, the same consolidation script, the same records and the same output files and
# columns, so that what reads direct-shear.in's output (rodbox-diagnose's foreign.rs:
# instrument_recording, dump_to_packing) reads this script's output unchanged.
#
# Run (from the repository root; YADE 2023.02a, Debian package `yade`):
#   yade -n -j1 -x benches/peer/yade/direct-shear.py SIG=54480 OUT=dir [SHEAR=0.006] [JIT=...] [MUW=...]
# Arguments are KEY=VALUE words after the script name (the names and defaults of direct-shear.in's -var):
#   SIG   = normal stress (Pa)                  default 54480 (names the files: rec_SIG.csv, ...)
#   OUT   = output directory (created if absent) default .
#   VS    = shear speed (m/s)                   default 0.005
#   DT    = timestep (s)                        default 8e-6
#   NREC  = steps per record                    default 250 (a multiple of 50: LAMMPS's averaging)
#   SHEAR = shear displacement (m)              default 0.006
#   JIT   = uniform random displacement of each lattice site in [-JIT, JIT] in x and y (m), default 0:
#           LAMMPS's own draws (`displace_atoms random` seeds a Park-Miller generator per atom from a
#           hash of the seed and the atom's coordinates; reproduced here bit for bit, so a JIT run is
#           the same realisation in both codes)
#   SEED  = seed of the jitter draws, default 4711 (direct-shear.in's; another seed is the draws of a
#           copy of direct-shear.in with that seed in its displace_atoms)
#   MUW   = friction coefficient of the box walls and the platen (0: frictionless)
#   ROLL, HERTZ, COH: not supported (exits with an error when > 0). YADE's ViscElMat rolling
#           resistance (mR, mRtype 1/2) is a velocity-proportional moment without a rolling spring or
#           a cap, not LAMMPS's `rolling sds`; YADE has no Hertz normal law with a linear tangential
#           spring and a mass-velocity dashpot (Law2_ScGeom_MindlinPhys_Mindlin makes the tangential
#           law Mindlin's); its cohesive laws (CohFrictMat) are bonds with a strength, not a constant
#           pull between touching disks released over F0/kn beyond contact (direct-shear.in's table).
# Outputs: OUT/rec_SIG.csv (columns, rows and number formats of direct-shear.in's), and
# OUT/settled_SIG.dump, OUT/final_SIG.dump (LAMMPS custom dump layout `id type x y radius`, ids in
# LAMMPS's create_atoms order, the platen last as type 2).
#
# The model, as direct-shear.in's:
#   57 disks, d = 6 mm, on LAMMPS's hex lattice (`lattice hex d origin 0.5 0.2886751345948129`,
#   filled in x 0.0029..W-0.0029, y 0.0029..r+5.5 d sqrt(3)/2: 6 rows at y = r + j d sqrt(3)/2, even
#   rows 10 disks at x = r + i d, odd rows 9 at x = d + i d), the positions computed as LAMMPS's
#   lattice2box computes them (the same doubles). Plane strain: spheres with z translation and x, y
#   rotation blocked (blockedDOFs 'zXY'); mass per disk m = pi r^2 * 162.12 kg/m (density/disc
#   162.12: forces are N per 0.06 m rod), the disk's rotational inertia 1/2 m r^2. No gravity.
#   Platen: a disk of R = 500 m (its lowest point is the platen face, 0.2 mm above the top row's
#   tops; curvature sag < 1 um over the box), mass 0.5 kg, inertia 1/2 m R^2, moving in y and
#   rotating about z only (LAMMPS: setforce 0 NULL 0, the torque left free), a constant force
#   -FN = -SIG W T in y (W = 0.06 m, T = 0.06 m). It touches the disks only.
#   Contact law Law2_ScGeom_ViscElPhys_Basic with kn, ks, cn, cs given directly on ViscElMat.
#   YADE combines two materials' values in series (1/k = 1/k1 + 1/k2, a 0 meaning "absent": the
#   other value is taken), so the disks' material has 2 kn, 2 ks, cn = GN m, cs = 0, the walls' 2 kn,
#   2 ks, cn = 0 and the platen's 2 kn, 2 ks, cn = GN m_p: disk-disk kn 10.35 MN/m, ks 1.95 MN/m,
#   cn = GN m/2; disk-wall cn = GN m; disk-platen cn = GN m m_p/(m + m_p), which is GN m_eff in each
#   case: LAMMPS's `hooke kn GN ... damping mass_velocity`, F_n = kn delta + GN m_eff v_n.
#   Shear: incremental elastic force ks * (tangential relative velocity) * dt, rotated with the
#   contact, capped at mu |F_n| (F_n the total normal force, dashpot included), no tangential
#   dashpot; mu 0.3819 between disks, MUW between disks and walls or platen.
#   NewtonIntegrator damping 0, dt 8 us.
#   Shear box: LAMMPS's five `wall/gran/region` blocks (side out: a disk touches the block's
#   nearest point, face, edge or corner, so the split edges are sharp) as YADE Box bodies with the
#   same faces (Ig2_Box_Sphere_ScGeom: the nearest point of the box too): lower left x <= 0,
#   y <= ysplit; lower right x >= W, y <= ysplit; floor y <= 0; upper left x <= 0, y >= ysplit;
#   upper right x >= W, y >= ysplit; ysplit = r + 2.5 d sqrt(3)/2 (midway between rows 2 and 3).
#   The boxes are 0.1-0.3 m deep instead of LAMMPS's 1-2000 m (the disks reach none of their far
#   faces, and the box centres stay small, so the faces' positions are not rounded at 1e-13 m).
#   After consolidation the three lower blocks are given the velocity +VS in x (at S0 + j they are
#   displaced by VS DT j, LAMMPS's v_dxs; their velocity enters the contacts).
#   Consolidation (direct-shear.in's fixed script): 20000 steps with a viscous drag F = -2 v (N s/m)
#   on every disk (LAMMPS `fix viscous 2.0`, here LinearDragEngine with nu = 2 / (6 pi r)), 10000
#   free steps, then 2000 steps over which the at-rest values are averaged (a sample every 10 steps,
#   the last at S0 = 32000: LAMMPS `fix ave/time 10 200 2000`).
#   Records (LAMMPS `fix ave/time 5 10 50` printed every NREC steps): at each record step, the mean
#   of the samples at the record step and the 9 before it, 5 steps apart; NREC-multiples of the
#   step counter from S0 to S0 + round(SHEAR / (VS DT) / NREC) NREC.
#   Sampled values, as direct-shear.in's: yp = platen centre y - R (the face), F_su = x force of the
#   disks on the two upper blocks, F_sl = x force of the two lower blocks on the disks, F_nb = y force
#   of the floor on the disks, KE = translational kinetic energy of the disks (full-step velocities).
#   tau = F_su / (W T), tau_lower = F_sl / (W T), platen rise = yp - yp at rest, sigma_bottom =
#   F_nb / (W T).
# What differs from LAMMPS (see README.md): the dashpot never pulls (YADE clips a negative total
# normal force to 0, and the Coulomb cap with it; LAMMPS without `limit_damping` lets the contact
# attract at the end of a damped contact and keeps mu |F_n| of that pull as the cap), the spin's part
# of the tangential relative velocity uses the distance to the contact point, r - delta/2 (LAMMPS:
# r, between disks and at the walls), and so does the torque of a wall contact (LAMMPS's fix
# wall/gran: r; between disks both codes take r - delta/2), and the shear force is rotated with the
# contact (LAMMPS pair granular projects the history and rescales it).
# The integrators are the same sequence (YADE's leapfrog and LAMMPS's velocity Verlet both give the
# forces of step n from x(n) and v(n - 1/2)) once the first step is made a half kick (below); at its
# later `run` boundaries (steps 20000, 30000, 32000) LAMMPS recomputes the forces with v(n) and so
# applies half of the step-20000 drag; the disks are at rest there (KE < 2e-11 J) and this is not
# reproduced.

import math
import os
import struct
import sys

ARGS = {"SIG": "54480", "OUT": ".", "VS": "0.005", "DT": "8e-6", "NREC": "250", "SHEAR": "0.006",
        "JIT": "0.0", "SEED": "4711", "MUW": "0.0", "ROLL": "0.0", "HERTZ": "0.0", "COH": "0.0"}
for a in sys.argv[1:]:
    k, sep, v = a.partition("=")
    if not sep or k not in ARGS:
        sys.exit(f"direct-shear.py: unknown argument {a!r} (KEY=VALUE with KEY one of {', '.join(ARGS)})")
    ARGS[k] = v
SIG, OUT = ARGS["SIG"], ARGS["OUT"]
VS, DT, SHEAR, JIT, MUW = (float(ARGS[k]) for k in ("VS", "DT", "SHEAR", "JIT", "MUW"))
NREC, SEED = int(ARGS["NREC"]), int(ARGS["SEED"])
if any(float(ARGS[k]) > 0.0 for k in ("ROLL", "HERTZ", "COH")):
    sys.exit("direct-shear.py: ROLL, HERTZ and COH have no matching YADE law (see the header)")
if NREC % 50 != 0 or NREC <= 0:
    sys.exit("direct-shear.py: NREC must be a positive multiple of 50 (LAMMPS's averaging window)")
os.makedirs(OUT, exist_ok=True)


def g15(x):
    """LAMMPS's text of an equal-style variable substituted as ${name}."""
    return "%.15g" % (x + 0.0)


def g20(x):
    """LAMMPS's text of an immediate $(expression) without a format."""
    return "%.20g" % (x + 0.0)


def lammps_round(x):
    """LAMMPS's round() (halves away from zero for x > 0), not Python's banker's rounding."""
    return math.ceil(x) if x - math.floor(x) >= 0.5 else math.floor(x)


# the input's variables, through the texts LAMMPS substitutes (`${W}` is "0.06", ...)
d, r = 0.006, 0.003
NX, NY = 10, 6
W = float(g15(NX * d))
T = 0.06
kn, ks, mu = 10.35e6, 1.95e6, 0.3819
GN = 6720.0
FN = float(g15(float(SIG) * W * T))
ysplit = float(g15(r + 2.5 * d * math.sqrt(3.0) / 2.0))
RP, MP = 500.0, 0.5
yface = float(g15(r + (NY - 1) * d * math.sqrt(3.0) / 2.0 + r + 0.0002))
ypc = float(g15(yface + RP))
xpc = float(g15(W / 2))
m = math.pi * r * r * 162.12
S0 = 32000  # the step at rest, where the shear starts
NREST = 200  # samples in the at-rest window (fix ave/time 10 200 2000)
NRUN = lammps_round(SHEAR / (VS * DT) / NREC) * NREC


def lattice_sites():
    """The fill region's sites of `lattice hex d origin 0.5 0.2886751345948129` in create_atoms'
    order (cell rows j, cells i, basis atoms), computed as Lattice::lattice2box computes them."""
    s3 = math.sqrt(3.0)
    ox, oy = 0.5, 0.2886751345948129
    xlat, ylat = d, s3 * d  # the primitive cell's bounding box
    ytop = float(g15(r + (NY - 0.5) * d * s3 / 2.0))
    w1 = float(g15(W - 0.0029))
    sites = []
    for j in range(-1, NY // 2 + 1):
        for i in range(-1, NX + 2):
            for bx, by in ((0.0, 0.0), (0.5, 0.5)):
                x0, y0 = i + bx, j + by
                x = (1.0 * x0 + 0.0 * y0 + 0.0) * d
                y = (0.0 * x0 + s3 * y0 + 0.0) * d
                x, y = x + xlat * ox, y + ylat * oy
                if 0.0029 <= x <= w1 and 0.0029 <= y <= ytop:
                    sites.append((x, y))
    return sites


def park_jitter(x, y):
    """LAMMPS `displace_atoms random JIT JIT 0.0 SEED units box` of the site (x, y, 0): RanPark::reset
    (a Jenkins one-at-a-time hash of the seed's and the coordinates' bytes, as signed chars, keeping
    27 bits, 5 draws of warm-up), then one Park-Miller draw for x and one for y."""
    h = 0
    for b in struct.pack("<i", SEED) + struct.pack("<3d", x, y, 0.0):
        h = (h + (b - 256 if b > 127 else b)) & 0xFFFFFFFF
        h = (h + (h << 10)) & 0xFFFFFFFF
        h ^= h >> 6
    h = (h + (h << 3)) & 0xFFFFFFFF
    h ^= h >> 11
    h = (h + (h << 15)) & 0xFFFFFFFF
    seed = (h & 0x7FFFFFF) or 1
    draws = []
    for _ in range(7):
        k = seed // 127773
        seed = 16807 * (seed - k * 127773) - 2836 * k
        if seed < 0:
            seed += 2147483647
        draws.append((1.0 / 2147483647) * seed)
    return x + JIT * 2.0 * (draws[5] - 0.5), y + JIT * 2.0 * (draws[6] - 0.5)


O.dt = DT
disk_mat = O.materials.append(ViscElMat(kn=2 * kn, ks=2 * ks, cn=GN * m, cs=0.0,
                                        frictionAngle=math.atan(mu), density=1.0, label="disk"))
wall_mat = O.materials.append(ViscElMat(kn=2 * kn, ks=2 * ks, cn=0.0, cs=0.0, frictionAngle=math.atan(MUW),
                                        density=1.0, label="wall"))
plat_mat = O.materials.append(ViscElMat(kn=2 * kn, ks=2 * ks, cn=GN * MP, cs=0.0, frictionAngle=math.atan(MUW),
                                        density=1.0, label="platen"))
# friction angles per pair of materials (MUW whatever the disks' mu, not the materials' minimum);
# YADE calls this MatchMaker without the materials' values, so every pair that meets is listed
frict = MatchMaker(matches=((disk_mat, disk_mat, math.atan(mu)), (disk_mat, wall_mat, math.atan(MUW)),
                            (disk_mat, plat_mat, math.atan(MUW))), algo="val", val=0.0)

# collision masks: the disks meet everything, the blocks and the platen only the disks (the platen
# reaches far past the upper blocks' tops; LAMMPS's walls act on the group soil only)
DISK_MASK, BOX_MASK, PLAT_MASK = 0b110, 0b010, 0b100


def block(xlo, xhi, ylo, yhi):
    b = utils.box(((xlo + xhi) / 2, (ylo + yhi) / 2, 0.0), ((xhi - xlo) / 2, (yhi - ylo) / 2, 0.01),
                  fixed=True, material=wall_mat, mask=BOX_MASK)
    return O.bodies.append(b)


LL = block(-0.1, 0.0, ysplit - 0.2, ysplit)
LR = block(W, W + 0.1, ysplit - 0.2, ysplit)
FL = block(-0.1, 0.2, -0.2, 0.0)
UL = block(-0.1, 0.0, ysplit, ysplit + 0.2)
UR = block(W, W + 0.1, ysplit, ysplit + 0.2)
LOWER = (LL, LR, FL)

ids = []
for x, y in lattice_sites():
    if JIT > 0.0:
        x, y = park_jitter(x, y)
    b = utils.sphere((x, y, 0.0), r, material=disk_mat, mask=DISK_MASK)
    b.state.mass = m
    b.state.inertia = Vector3(0.5 * m * r * r, 0.5 * m * r * r, 0.5 * m * r * r)
    b.state.blockedDOFs = "zXY"
    ids.append(O.bodies.append(b))
assert len(ids) == 57, len(ids)
pb = utils.sphere((xpc, ypc, 0.0), RP, material=plat_mat, mask=PLAT_MASK)
pb.state.mass = MP
pb.state.inertia = Vector3(0.5 * MP * RP * RP, 0.5 * MP * RP * RP, 0.5 * MP * RP * RP)
pb.state.blockedDOFs = "xzXY"
plat = O.bodies.append(pb)
O.forces.setPermF(plat, Vector3(0.0, -FN, 0.0))


def fmt10(x):
    return "%.10g" % (x + 0.0)


def fmt9(x):
    return "%.9g" % (x + 0.0)


def dump(path, step):
    """write_dump all custom id type x y radius modify sort id format float %.10g"""
    with open(path, "w") as f:
        f.write(f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{len(ids) + 1}\nITEM: BOX BOUNDS ff ff pp\n")
        for lo, hi in ((-0.1, 0.2), (-0.05, 1000.2), (-0.003, 0.003)):
            f.write("%-1.16e %-1.16e\n" % (lo, hi))
        f.write("ITEM: ATOMS id type x y radius\n")
        for k, i in enumerate(ids + [plat]):
            p = O.bodies[i].state.pos
            f.write(f"{k + 1} {1 if i != plat else 2} {fmt10(p[0])} {fmt10(p[1])} "
                    f"{fmt10(O.bodies[i].shape.radius)}\n")


class Control:
    """direct-shear.in's script, step by step. Called every step after the contact forces and the
    drag and before the NewtonIntegrator, so O.iter = n is LAMMPS's step n: forces and positions
    of x(n).
      n = 0             every force counts half (LAMMPS's first step kicks by dt/2 a(0); YADE's
                        leapfrog would kick the platen, pushed by FN, by a whole dt a(0))
      n <= 20000        drag on (LAMMPS run 1, steps 0..20000); off after step 20000
      30000 < n <= S0, n % 10 == 0: at-rest samples; at n = S0 the rest row and the settled dump,
                        and the lower blocks are given their velocity
      S0 < n, n % NREC == 0: record: the mean of the samples at n - 45 .. n"""

    def __init__(self):
        self.rows = []
        self.rec = None
        self.done = False

    def sample(self):
        ke = 0.0
        h = 0.5 * O.dt
        for i in ids:
            s = O.bodies[i].state
            # v(n) = v(n-1/2) + dt/2 a(n): the full-step velocity that LAMMPS's compute ke reads
            f = O.forces.f(i)
            vx, vy = s.vel[0] + h * f[0] / m, s.vel[1] + h * f[1] / m
            ke += 0.5 * m * (vx * vx + vy * vy)
        fsu = O.forces.f(UL)[0] + O.forces.f(UR)[0]
        fsl = -(O.forces.f(LL)[0] + O.forces.f(LR)[0])
        self.rows.append((O.iter, O.bodies[plat].state.pos[1] - RP, fsu, fsl, -O.forces.f(FL)[1], ke))

    def mean(self, n_samples, first, last):
        rows = self.rows[-n_samples:]
        assert len(rows) == n_samples and rows[0][0] == first and rows[-1][0] == last, (len(rows), rows[0][0], rows[-1][0])
        self.rows = []
        return [sum(row[k] for row in rows) / n_samples for k in range(1, 6)]

    def step(self):
        n = O.iter
        if n == 0:
            for i in ids + [plat]:
                O.forces.addF(i, -0.5 * O.forces.f(i))
        if n == 20000:
            drag.dead = True
        if n <= 30000:
            return
        if n <= S0:
            if n % 10 == 0:
                self.sample()
                if n == S0:
                    self.at_rest()
            return
        j = n % NREC
        if n % 5 == 0 and (j == 0 or j >= NREC - 45):
            self.sample()
        if j == 0:
            self.record(n)
        if n == S0 + NRUN:
            self.rec.close()
            dump(os.path.join(OUT, f"final_{SIG}.dump"), n)
            self.done = True

    def at_rest(self):
        yp, fs, _, fb, ke = self.mean(NREST, S0 - 1990, S0)
        # the input keeps these as the texts $(f_rest[k]:%.12g) / %.10g and prints them with ${...}
        self.YP0, self.FS0, self.FB0, self.KE0 = float("%.12g" % yp), float(fmt10(fs)), float(fmt10(fb)), float(fmt10(ke))
        print(f"REST yp={g15(self.YP0)} Fs={g15(self.FS0)} Fbottom={g15(self.FB0)} KE={g15(self.KE0)}", flush=True)
        dump(os.path.join(OUT, f"settled_{SIG}.dump"), S0)
        self.rec = open(os.path.join(OUT, f"rec_{SIG}.csv"), "w")
        self.rec.write("step,shear_disp_m,tau_upper_Pa,tau_lower_Pa,platen_dy_m,sigma_bottom_Pa,KE_J\n")
        self.rec.write(f"{S0},0.0,{g20(self.FS0 / (W * T))},0.0,0.0,{g20(self.FB0 / (W * T))},{g15(self.KE0)}\n")
        # LAMMPS's fix print writes this header, and when S0 is one of its steps a row of its
        # averages before they exist (zeros: the platen rise is then -yp at rest); the readers skip both
        self.rec.write("# Fix print output for fix rec\n")
        if S0 % NREC == 0:
            self.rec.write(f"{S0},0,0,0,{fmt9(0.0 - self.YP0)},0,0\n")
        for i in LOWER:
            O.bodies[i].state.vel = Vector3(VS, 0.0, 0.0)

    def record(self, n):
        yp, fs, fl, fb, ke = self.mean(10, n - 45, n)
        ush = VS * DT * (n - S0)
        self.rec.write(f"{n},{fmt9(ush)},{fmt9(fs / (W * T))},{fmt9(fl / (W * T))},{fmt9(yp - self.YP0)},"
                       f"{fmt9(fb / (W * T))},{'%.6g' % (ke + 0.0)}\n")
        self.rec.flush()


C = Control()
O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Box_Aabb()]),
    InteractionLoop(
        [Ig2_Sphere_Sphere_ScGeom(), Ig2_Box_Sphere_ScGeom()],
        [Ip2_ViscElMat_ViscElMat_ViscElPhys(frictAngle=frict)],
        [Law2_ScGeom_ViscElPhys_Basic()],
    ),
    LinearDragEngine(nu=2.0 / (6.0 * math.pi * r), ids=ids, label="drag"),
    PyRunner(command="C.step()", iterPeriod=1, initRun=True, label="control"),
    NewtonIntegrator(damping=0.0, gravity=(0.0, 0.0, 0.0)),
]

# steps 0 .. S0 + NRUN (the last one's forces are the last record's)
O.run(S0 + NRUN + 1, True)
assert C.done
print(f"DONE step={S0 + NRUN} shear={fmt9(VS * DT * NRUN)}")
