#!/usr/bin/env bash
# Peer timing: LAMMPS (GRANULAR, gran/hooke/history) vs rodbox on the same 2D bed.
#
#   benches/peer/lammps.sh [--pairs N] [--rodbox PATH] [--np 1|2] [--steps S]
#                          [--nx NX] [--ny NY] [--wallf 0|1]
#
# Runs N pairs (default 3), alternating A B A B ...:
#   A: lmp -in benches/peer/bed.in -var STEPS S -var NX NX -var NY NY -var WALLF 0 -log none
#      (np 2: mpirun -np 2 --allow-run-as-root --oversubscribe lmp ...)
#      particle-steps/s = N_atoms * steps / "Loop time" (LAMMPS' own timer of
#      the run loop: excludes input parsing, lattice creation and setup).
#   B: $RODBOX bench bed --nx NX --ny NY --steps S --threads NP --json
#      stdout must be one JSON object with at least "particle_steps_per_s".
# WALLF 0 (default) runs the walls exactly as the reference input (one
# xplane fix, no per-atom `contacts` storage), i.e. pure timing; --wallf 1 runs
# the split walls with force bookkeeping (~25% slower in LAMMPS).
# If the rodbox binary is missing, only LAMMPS is run.
# Prints a table of every run, the medians, the ratio of medians rodbox/LAMMPS
# and the median of the per-pair ratios.
set -u

PAIRS=3
NP=1
STEPS=20000
NX=100
NY=20
WALLF=0
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
RODBOX="$ROOT/target/release/rodbox"

usage() { sed -n '2,22p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; }

while [ $# -gt 0 ]; do
  case "$1" in
    --pairs)  PAIRS="$2"; shift 2 ;;
    --rodbox) RODBOX="$2"; shift 2 ;;
    --np)     NP="$2"; shift 2 ;;
    --steps)  STEPS="$2"; shift 2 ;;
    --nx)     NX="$2"; shift 2 ;;
    --ny)     NY="$2"; shift 2 ;;
    --wallf)  WALLF="$2"; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) echo "lammps.sh: unknown argument '$1'" >&2; usage >&2; exit 2 ;;
  esac
done

case "$NP" in 1|2) ;; *) echo "lammps.sh: --np must be 1 or 2" >&2; exit 2 ;; esac
case "$PAIRS" in ''|*[!0-9]*) echo "lammps.sh: --pairs must be a positive integer" >&2; exit 2 ;; esac
[ "$PAIRS" -ge 1 ] || { echo "lammps.sh: --pairs must be >= 1" >&2; exit 2; }

cd "$ROOT" || exit 1
INPUT="benches/peer/bed.in"
[ -f "$INPUT" ] || { echo "lammps.sh: $INPUT not found" >&2; exit 1; }
command -v lmp >/dev/null 2>&1 || { echo "lammps.sh: lmp not found in PATH" >&2; exit 1; }

LMP=(lmp)
if [ "$NP" = 2 ]; then
  command -v mpirun >/dev/null 2>&1 || { echo "lammps.sh: --np 2 needs mpirun (apt package openmpi-bin)" >&2; exit 1; }
  LMP=(mpirun -np 2 --allow-run-as-root --oversubscribe lmp)
fi
LMP_ARGS=(-in "$INPUT" -var STEPS "$STEPS" -var NX "$NX" -var NY "$NY" -var WALLF "$WALLF" -log none)

HAVE_RODBOX=1
if [ ! -x "$RODBOX" ]; then
  echo "NOTE: rodbox binary '$RODBOX' not found or not executable: running LAMMPS only." >&2
  HAVE_RODBOX=0
fi

export OMP_NUM_THREADS=1
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
RESULTS="$TMP/results.tsv"   # pair kind value wall_s extra
: > "$RESULTS"

echo "# LAMMPS: $(lmp -h 2>/dev/null | sed -n 's/^Large-scale Atomic\/Molecular Massively Parallel Simulator - //p' | head -1)"
echo "# lammps cmd: ${LMP[*]} ${LMP_ARGS[*]}"
[ "$HAVE_RODBOX" = 1 ] && echo "# rodbox cmd: $RODBOX bench bed --nx $NX --ny $NY --steps $STEPS --threads $NP --json"
echo "# host: $(getconf _NPROCESSORS_ONLN) cpus online, load avg $(cut -d" " -f1-3 /proc/loadavg), $(uname -srm)"

run_lammps() {  # $1 = pair index
  local out="$TMP/lmp_$1.out" t0 t1 line
  t0=$(date +%s.%N)
  "${LMP[@]}" "${LMP_ARGS[@]}" > "$out" 2>&1
  local rc=$?
  t1=$(date +%s.%N)
  line=$(grep -m1 '^Loop time of' "$out")
  if [ $rc -ne 0 ] || [ -z "$line" ]; then
    echo "lammps run $1 failed (rc=$rc); tail of output:" >&2; tail -5 "$out" >&2
    return 1
  fi
  # Loop time of X on P procs for S steps with N atoms
  echo "$line" | awk -v p="$1" -v t0="$t0" -v t1="$t1" '{
      X=$4; P=$6; S=$9; N=$12;
      printf "%s\tlammps\t%.6g\t%.3f\tloop_s=%s procs=%s steps=%s atoms=%s\n", p, N*S/X, t1-t0, X, P, S, N }' >> "$RESULTS"
}

run_rodbox() {  # $1 = pair index
  local out="$TMP/rb_$1.out" t0 t1
  t0=$(date +%s.%N)
  "$RODBOX" bench bed --nx "$NX" --ny "$NY" --steps "$STEPS" --threads "$NP" --json > "$out" 2> "$TMP/rb_$1.err"
  local rc=$?
  t1=$(date +%s.%N)
  if [ $rc -ne 0 ]; then
    echo "rodbox run $1 failed (rc=$rc); stderr tail:" >&2; tail -5 "$TMP/rb_$1.err" >&2
    return 1
  fi
  python3 - "$out" "$1" "$t0" "$t1" >> "$RESULTS" <<'EOF' || { echo "rodbox run $1: could not parse JSON" >&2; return 1; }
import json, sys
path, pair, t0, t1 = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
txt = open(path).read()
obj = None
try:
    obj = json.loads(txt)
except ValueError:
    for line in reversed(txt.splitlines()):      # tolerate extra lines: last JSON line wins
        line = line.strip()
        if line.startswith('{'):
            try:
                obj = json.loads(line); break
            except ValueError:
                pass
if not isinstance(obj, dict) or 'particle_steps_per_s' not in obj:
    sys.exit(1)
extra = ' '.join('%s=%s' % (k, obj[k]) for k in ('wall_s', 'elapsed_s', 'steps', 'particles', 'threads') if k in obj)
print('%s\trodbox\t%.6g\t%.3f\t%s' % (pair, float(obj['particle_steps_per_s']), t1 - t0, extra))
EOF
}

for ((i = 1; i <= PAIRS; i++)); do
  echo "# pair $i/$PAIRS: lammps" >&2
  run_lammps "$i"
  if [ "$HAVE_RODBOX" = 1 ]; then
    echo "# pair $i/$PAIRS: rodbox" >&2
    run_rodbox "$i"
  fi
done

python3 - "$RESULTS" "$HAVE_RODBOX" <<'EOF'
import sys, statistics as st
rows = [l.rstrip('\n').split('\t') for l in open(sys.argv[1]) if l.strip()]
have_rb = sys.argv[2] == '1'
print('%-5s %-7s %16s %9s  %s' % ('pair', 'code', 'part-steps/s', 'wall_s', 'details'))
for p, k, v, w, e in rows:
    print('%-5s %-7s %16.4g %9s  %s' % (p, k, float(v), w, e))
lam = {p: float(v) for p, k, v, w, e in rows if k == 'lammps'}
rb = {p: float(v) for p, k, v, w, e in rows if k == 'rodbox'}
if lam:
    print('median lammps  particle_steps_per_s: %.4g  (n=%d)' % (st.median(lam.values()), len(lam)))
if rb:
    print('median rodbox  particle_steps_per_s: %.4g  (n=%d)' % (st.median(rb.values()), len(rb)))
if lam and rb:
    print('ratio of medians rodbox/lammps: %.3f' % (st.median(rb.values()) / st.median(lam.values())))
    pr = [rb[p] / lam[p] for p in lam if p in rb]
    if pr:
        print('median of per-pair ratios rodbox/lammps: %.3f  (pairs: %s)' % (st.median(pr), ' '.join('%.3f' % r for r in pr)))
elif not have_rb:
    print('rodbox: not run (binary missing)')
EOF
