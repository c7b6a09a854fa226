#!/usr/bin/env bash
# Data-parallel training on loopback (c10d, Gloo) beside one process, on the
# same machine, data and config: `dsag train` (the generator) and `dsag
# classifier train`, each as one process with --threads T and as R ranks
# with --threads T/R, torchrun's variables set by hand. Prints one JSON line
# per run: samples/s of the last epoch (all ranks together) and wall time.
# On one machine the ranks share its cores: this measures what the engine
# costs (the all-reduce per step, the shards), not scaling, which needs
# more machines or GPUs.
#
#   bash bench/ddp_bench.sh [build] [ranks] [threads]
set -euo pipefail
build=${1:-build}
ranks=${2:-2}
threads=${3:-2}
dsag="$build/cli/dsag"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$dsag" synth --out "$work/corpus" --format expose --classes 6 --per-class 24 -q > /dev/null
data="$work/corpus/truth.h5"
python=/usr/bin/python3

run() {  # name world command...
  local name=$1 world=$2
  shift 2
  local out="$work/$name" start end
  if [[ "$*" == *"classifier train"* ]]; then out="$work/$name.pt"; fi  # NAME.pt + NAME.json
  start=$(date +%s.%N)
  if [ "$world" -eq 1 ]; then
    "$@" --threads "$threads" --out "$out" --json -q > "$work/$name.report.json"
  else
    local port=$((29600 + RANDOM % 1000)) per=$((threads / world))
    [ "$per" -ge 1 ] || per=1
    for ((r = 1; r < world; ++r)); do
      MASTER_ADDR=127.0.0.1 MASTER_PORT=$port WORLD_SIZE=$world RANK=$r \
        "$@" --threads "$per" --out "$out" -q > /dev/null &
    done
    MASTER_ADDR=127.0.0.1 MASTER_PORT=$port WORLD_SIZE=$world RANK=0 \
      "$@" --threads "$per" --out "$out" --json -q > "$work/$name.report.json"
    wait
  fi
  end=$(date +%s.%N)
  "$python" - "$work/$name.report.json" "$name" "$world" "$start" "$end" "$out" <<'PY'
import csv, json, sys
j = json.load(open(sys.argv[1]))
rate = j.get("samples_per_second")
if rate is None:  # the classifier: its training rows over the last epoch's seconds (csv)
    rows = list(csv.DictReader(open(sys.argv[6][:-3] + ".log.csv")))
    rate = j["train_samples"] / float(rows[-1]["seconds"])
print(json.dumps({"run": sys.argv[2], "ranks": int(sys.argv[3]), "samples_per_second": round(rate, 2),
                  "wall_s": round(float(sys.argv[5]) - float(sys.argv[4]), 2)}))
PY
}

for cfg in tiny ntu_xpose; do
  run "train-$cfg-1" 1 "$dsag" train --data "$data" --split xsub --config "$cfg" --epochs 2 --set batch_size=16
  run "train-$cfg-$ranks" "$ranks" "$dsag" train --data "$data" --split xsub --config "$cfg" --epochs 2 --set batch_size=$((16 / ranks))
done
run "classifier-1" 1 "$dsag" classifier train --data "$data" --split xsub --epochs 2 --set batch_size=16
run "classifier-$ranks" "$ranks" "$dsag" classifier train --data "$data" --split xsub --epochs 2 --set batch_size=$((16 / ranks))
