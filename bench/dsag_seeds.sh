#!/usr/bin/env bash
# How the DSAG generator's training depends on the seed, on the demo's corpus:
# for each seed, `dsag train --config tiny` (two seeds at a time, one thread
# each), the epoch at which the 3D term first falls below 0.045 m (training
# leaving its static-pose plateau, about 0.052 m), the final 3D and
# trajectory terms and training loss, then a set generated like the test
# split and scored with the demo's classifier (accuracy, MMD-A, FID). One
# line per seed.
#
#   bash bench/dsag_seeds.sh [build] [demo dir] [epochs] [seeds] [train options ...]
#
# The demo dir is a `dsag demo --out DIR` (made here when missing); seeds is
# a quoted list ("0 1 2 3"); options after it go to every `dsag train`, e.g.
#   --set noise_warmup=100
set -euo pipefail
build=$(cd "${1:-build}" && pwd)
demo=${2:-$(mktemp -d)/demo}
epochs=${3:-600}
seeds=${4:-0 1 2 3}
shift $(( $# < 4 ? $# : 4 ))
dsag="$build/cli/dsag"
[ -f "$demo/report.json" ] || "$dsag" demo --out "$demo" -q > /dev/null
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
one() {  # seed
  "$dsag" train --data "$demo/dataset.h5" --split xsub --config tiny --epochs "$epochs" --seed "$1" \
      --threads 1 --out "$work/s$1" -q "${@:2}" > /dev/null
  "$dsag" generate --checkpoint "$work/s$1/last.pt" --out "$work/s$1.h5" --like "$demo/dataset.h5" \
      --split xsub:test --seed 0 --threads 1 -q > /dev/null
  "$dsag" metrics score --real "$demo/dataset.h5" --split xsub:test --generated "$work/s$1.h5" \
      --classifier "$demo/classifier.pt" --out "$work/score_s$1" --threads 1 -q > /dev/null
}
set -- $seeds -- "$@"
list=()
while [ "$1" != "--" ]; do list+=("$1"); shift; done
shift
for ((k = 0; k < ${#list[@]}; k += 2)); do
  pids=()
  one "${list[k]}" "$@" & pids+=($!)
  if [ $((k + 1)) -lt ${#list[@]} ]; then one "${list[k + 1]}" "$@" & pids+=($!); fi
  for p in "${pids[@]}"; do wait "$p"; done  # a failed run stops the script
done
/usr/bin/python3 - "$work" "$epochs" "${list[@]}" <<'PY'
import csv, json, sys
work, epochs, seeds = sys.argv[1], sys.argv[2], sys.argv[3:]
for s in seeds:
    rows = list(csv.DictReader(open(f"{work}/s{s}/train.csv")))
    escape = next((r["epoch"] for r in rows if float(r["3d"]) < 0.045), f"none in {epochs}")
    last = rows[-1]
    m = json.load(open(f"{work}/score_s{s}/metrics.json"))["summary"]
    print(f"seed {s}: leaves the plateau at epoch {escape}; final 3d {float(last['3d']):.4f} m, "
          f"trajectory {float(last['root']):.3f} m, loss {float(last['loss']):.3f}; accuracy "
          f"{m['accuracy']['mean']:.3f}, MMD-A {m['mmd_a']['mean']:.3f}, FID {m['fid']['mean']:.2f}")
PY
