#!/usr/bin/env bash
# Start-up cost of each executable behind `dsag`: wall time (median of 10 runs)
# and peak RSS of commands on small inputs. The front end (dsag) links neither
# libtorch nor OpenCV; render runs in dsag-render, version/classifier/demo in
# dsag-torch (docs/DEVELOPING.md).
#
#   bash bench/startup.sh [build/cli]
set -euo pipefail
bin=${1:-build/cli}
dsag="$bin/dsag"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$dsag" synth --out "$work/corpus" --format expose --classes 2 --per-class 2 -q > /dev/null
/usr/bin/python3 - "$work" <<'PY'
import sys, numpy as np
rng = np.random.default_rng(0)
for name in ("real", "gen"):
    np.save(f"{sys.argv[1]}/{name}.npy", rng.standard_normal((60, 60, 52, 3)).astype(np.float32))
PY
measure() {
  local label=$1; shift
  local times=() rss=0
  for _ in $(seq 10); do
    local out
    local t0 t1
    t0=$(date +%s%N)
    /usr/bin/time -o "$work/time" -f "%M" "$@" > /dev/null 2> /dev/null
    t1=$(date +%s%N)
    times+=("$(( (t1 - t0) / 1000 ))")
    rss=$(tail -1 "$work/time")
  done
  local median
  median=$(printf '%s\n' "${times[@]}" | sort -g | sed -n 5p)
  awk -v l="$label" -v us="$median" -v kb="$rss" 'BEGIN { printf "| %-48s | %6.1f ms | %6.1f MB |\n", l, us / 1000, kb / 1024 }'
}
echo "| command | wall (median of 10) | peak RSS |"
echo "|---|---|---|"
measure "(harness alone: /bin/true)" /bin/true
measure "dsag --help" "$dsag" --help
measure "dsag inspect truth.h5 (4 sequences)" "$dsag" inspect "$work/corpus/truth.h5"
measure "dsag validate truth.h5" "$dsag" validate "$work/corpus/truth.h5"
measure "dsag metrics mmd (60 x 60 sequences, 60 frames)" "$dsag" metrics mmd --real "$work/real.npy" --generated "$work/gen.npy"
measure "dsag render --help (dsag-render: OpenCV)" "$dsag" render --help
measure "dsag version (dsag-torch: libtorch)" "$dsag" version
measure "dsag classifier describe (dsag-torch)" "$dsag" classifier describe
