#!/usr/bin/env bash
# Scaling table of `rodbox bench bed`: particle count x threads, time per particle-step and peak
# RSS per particle. Runs every configuration REPS times (default 3), interleaved, and prints
# medians as a markdown table.
#
#   benches/peer/scaling.sh [--reps N] [--steps S] [--rodbox PATH]
#
# Sizes (--nx x --ny of the peer lattice): 50x10 (~500), 100x20 (2090), 200x40 (~8000),
# 400x80 (~32000) disks.
set -u
REPS=3
STEPS=5000
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
RODBOX="$HERE/../../target/release/rodbox"
while [ $# -gt 0 ]; do
  case "$1" in
    --reps) REPS="$2"; shift 2 ;;
    --steps) STEPS="$2"; shift 2 ;;
    --rodbox) RODBOX="$2"; shift 2 ;;
    *) echo "scaling.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
[ -x "$RODBOX" ] || { echo "scaling.sh: $RODBOX not found (cargo build --release)" >&2; exit 1; }
TMP="$(mktemp -d)"; trap 'rm -rf "$TMP"' EXIT
echo "# host: $(getconf _NPROCESSORS_ONLN) cpus, load avg $(cut -d' ' -f1-3 /proc/loadavg); $RODBOX; $STEPS steps; $REPS reps"
for r in $(seq "$REPS"); do
  for size in "50 10" "100 20" "200 40" "400 80"; do
    set -- $size
    for t in 1 2; do
      "$RODBOX" bench bed --nx "$1" --ny "$2" --steps "$STEPS" --threads "$t" --json >> "$TMP/runs.jsonl" || exit 1
    done
  done
done
python3 - "$TMP/runs.jsonl" <<'PY'
import json, sys, statistics as st
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
by = {}
for r in rows:
    by.setdefault((r['particles'], r['threads']), []).append(r)
print('| particles | ns/particle-step, 1 thread | 2 threads | speed-up | M particle-steps/s (1 / 2 threads) | peak RSS / particle (1 / 2 threads) |')
print('|---:|---:|---:|---:|---:|---:|')
for n in sorted({k[0] for k in by}):
    one, two = by[(n, 1)], by[(n, 2)]
    m1 = st.median(r['particle_steps_per_s'] for r in one)
    m2 = st.median(r['particle_steps_per_s'] for r in two)
    rss1 = st.median(r['peak_rss_kib'] for r in one) * 1024 / n
    rss2 = st.median(r['peak_rss_kib'] for r in two) * 1024 / n
    print('| %d | %.1f | %.1f | %.2f | %.1f / %.1f | %.0f B / %.0f B |' % (n, 1e9 / m1, 1e9 / m2, m2 / m1, m1 / 1e6, m2 / 1e6, rss1, rss2))
PY
