#!/usr/bin/env bash
# Peak memory of training (docs/BENCHMARKS.md "Training memory"): the
# synthetic corpus of the classifier accuracy benchmark (synth 20 classes x
# 12, prep with the filters off and every class kept) and the same corpus x4
# (20 x 48). Runs `dsag classifier train` (ctrgcn-lite and a2m-gru, 2 epochs)
# and `dsag train --config tiny` (2 epochs; once with the motion in memory,
# the default, and once with --memory-mb 0: read from the file for every
# batch) on each, under /usr/bin/time;
# prints one line per run: sequences, joints on disk, wall seconds and peak RSS.
#
#   bash bench/train_memory.sh [build/cli] [work dir]
set -euo pipefail
bin=${1:-build/cli}
work=${2:-$(mktemp -d)}
dsag="$bin/dsag"
mkdir -p "$work"
corpus() {  # name per-class
  [ -f "$work/$1.h5" ] && return
  "$dsag" synth --out "$work/$1" --format expose --classes 20 --per-class "$2" -q --force > /dev/null
  "$dsag" prep --in "$work/$1" --out "$work/$1.h5" -q \
    --set filters.front_facing.mode=off filters.contact.enabled=false classes_select=all > /dev/null
}
measure() {  # label data command...
  local label=$1 data=$2
  shift 2
  /usr/bin/time -o "$work/time.txt" -f '%e %M' "$@" > /dev/null 2> "$work/err.txt" || {
    cat "$work/err.txt"
    exit 1
  }
  local stats
  stats=$(tail -n 1 "$work/time.txt")
  /usr/bin/python3 - "$label" "$data" $stats <<'PY'
import sys, h5py
label, data, wall, rss_kb = sys.argv[1], sys.argv[2], float(sys.argv[3]), int(sys.argv[4])
with h5py.File(data, "r") as f:
    n = len(f["sequences/name"])
    mb = f["frames/joints"].size * 4 / 2**20
print(f"| {label} | {n} | {mb:.1f} MB | {wall:.1f} s | {rss_kb / 1024:.0f} MB |")
PY
}
corpus x1 12
corpus x4 48
echo "| run | sequences | joints (float32) | wall | peak RSS |"
echo "|---|---|---|---|---|"
for c in x1 x4; do
  for arch in ctrgcn-lite a2m-gru; do
    rm -f "$work/clf_${c}_$arch".*
    measure "classifier train $arch, corpus $c" "$work/$c.h5" \
      "$dsag" classifier train --data "$work/$c.h5" --split xsub --arch "$arch" --epochs 2 \
      --out "$work/clf_${c}_$arch.pt" -q
  done
  rm -rf "$work/run_$c" "$work/stream_$c"
  measure "train --config tiny, corpus $c" "$work/$c.h5" \
    "$dsag" train --data "$work/$c.h5" --split xsub --config tiny --epochs 2 --out "$work/run_$c" -q
  measure "train --config tiny --memory-mb 0, corpus $c" "$work/$c.h5" \
    "$dsag" train --data "$work/$c.h5" --split xsub --config tiny --epochs 2 --memory-mb 0 \
    --out "$work/stream_$c" -q
  /usr/bin/python3 - "$work/run_$c/last.pt" "$work/stream_$c/last.pt" <<'PY'
import sys, torch
a, b = (torch.load(p) for p in sys.argv[1:3])
assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a), "streamed weights differ"
PY
done
