#!/usr/bin/env bash
# Scaling table of `rodbox bench bed`: particle count x threads, time per particle-step and peak
# RSS per particle. Runs every configuration REPS times (default 3), interleaved, and prints
# medians as a markdown table. With --base OLD, every run of the binary under test is followed
# by the same run of OLD (A B A B ...), and the table adds OLD's speeds and the ratio new/old.
#
#   benches/peer/scaling.sh [--reps N] [--steps S] [--rodbox PATH] [--base PATH]
#
# Sizes (--nx x --ny of the peer lattice): 50x10 (~500), 100x20 (2090), 200x40 (~8000),
# 400x80 (~32000) disks.
set -u
REPS=3
STEPS=5000
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
RODBOX="$HERE/../../target/release/rodbox"
BASE=""
while [ $# -gt 0 ]; do
  case "$1" in
    --reps) REPS="$2"; shift 2 ;;
    --steps) STEPS="$2"; shift 2 ;;
    --rodbox) RODBOX="$2"; shift 2 ;;
    --base) BASE="$2"; shift 2 ;;
    *) echo "scaling.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
[ -x "$RODBOX" ] || { echo "scaling.sh: $RODBOX not found (cargo build --release)" >&2; exit 1; }
[ -z "$BASE" ] || [ -x "$BASE" ] || { echo "scaling.sh: base binary $BASE not found" >&2; exit 1; }
TMP="$(mktemp -d)"; trap 'rm -rf "$TMP"' EXIT
echo "# host: $(getconf _NPROCESSORS_ONLN) cpus, load avg $(cut -d' ' -f1-3 /proc/loadavg); $RODBOX${BASE:+ vs base $BASE}; $STEPS steps; $REPS reps"
for r in $(seq "$REPS"); do
  for size in "50 10" "100 20" "200 40" "400 80"; do
    set -- $size
    for t in 1 2; do
      "$RODBOX" bench bed --nx "$1" --ny "$2" --steps "$STEPS" --threads "$t" --json >> "$TMP/runs.jsonl" || exit 1
      if [ -n "$BASE" ]; then
        "$BASE" bench bed --nx "$1" --ny "$2" --steps "$STEPS" --threads "$t" --json >> "$TMP/base.jsonl" || exit 1
      fi
    done
  done
done
echo "# end load avg $(cut -d' ' -f1-3 /proc/loadavg)"
python3 - "$TMP/runs.jsonl" "$TMP/base.jsonl" <<'PY'
import json, os, sys, statistics as st
def load(path):
    by = {}
    if os.path.exists(path):
        for l in open(path):
            if l.strip():
                r = json.loads(l)
                by.setdefault((r['particles'], r['threads']), []).append(r)
    return by
by, base = load(sys.argv[1]), load(sys.argv[2])
med = lambda rs: st.median(r['particle_steps_per_s'] for r in rs)
head = '| particles | ns/particle-step, 1 thread | 2 threads | speed-up | M particle-steps/s (1 / 2 threads) | peak RSS / particle (1 / 2 threads) |'
rule = '|---:|---:|---:|---:|---:|---:|'
if base:
    head += ' base M/s (1 / 2 threads) | base speed-up | new/base (1 / 2 threads) |'
    rule += '---:|---:|---:|'
print(head)
print(rule)
for n in sorted({k[0] for k in by}):
    one, two = by[(n, 1)], by[(n, 2)]
    m1, m2 = med(one), med(two)
    rss1 = st.median(r['peak_rss_kib'] for r in one) * 1024 / n
    rss2 = st.median(r['peak_rss_kib'] for r in two) * 1024 / n
    line = '| %d | %.1f | %.1f | %.2f | %.1f / %.1f | %.0f B / %.0f B |' % (n, 1e9 / m1, 1e9 / m2, m2 / m1, m1 / 1e6, m2 / 1e6, rss1, rss2)
    if base:
        b1, b2 = med(base[(n, 1)]), med(base[(n, 2)])
        line += ' %.1f / %.1f | %.2f | %.2f / %.2f |' % (b1 / 1e6, b2 / 1e6, b2 / b1, m1 / b1, m2 / b2)
    print(line)
PY
