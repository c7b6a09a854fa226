#!/usr/bin/env bash
# The DSAG generator's duration decoder on the demo corpus: trains `tiny` as
# `dsag demo` does (restarts 3, 600 epochs) with the given options, for two
# seeds at a time (one thread each), generates five sets per training
# (generation seeds 0-4, the test split's class counts, lengths from the
# duration decoder), scores each with the demo's classifier, and prints per
# training the scores' mean and spread and, per class, the generated lengths
# beside the real ones (docs/BENCHMARKS.md, "The duration decoder").
#
# Each seed s tries the candidates s, s+1, s+2 (and, while none has left the
# static-pose plateau, up to s+5: tiny's restart_more) and keeps one, so
# seeds closer than that may keep the same candidate and give the same
# training: space them by 3 (0 3 6 9) to compare first candidates, by 6 to
# keep every training's candidates apart.
#
#   bash bench/dsag_lengths.sh [build] [demo dir] [seeds] [train options ...]
#   bash bench/dsag_lengths.sh build /tmp/demo "0 3" --set duration_hidden=relu
set -euo pipefail
build=$(cd "${1:-build}" && pwd)
demo=${2:-$(mktemp -d)/demo}
seeds=${3:-0 3}
shift $(( $# < 3 ? $# : 3 ))
dsag="$build/cli/dsag"
[ -f "$demo/report.json" ] || "$dsag" demo --out "$demo" -q > /dev/null
# DSAG_BENCH_WORK=DIR keeps the runs, sets and scores there.
if [ -n "${DSAG_BENCH_WORK:-}" ]; then
  work=$DSAG_BENCH_WORK
  mkdir -p "$work"
else
  work=$(mktemp -d)
  trap 'rm -rf "$work"' EXIT
fi
one() {  # seed train-options...
  local s=$1
  shift
  "$dsag" train --data "$demo/dataset.h5" --split xsub --config tiny --set restarts=3 --seed "$s" "$@" \
      --threads 1 --out "$work/s$s" -q > /dev/null
  for g in 0 1 2 3 4; do
    "$dsag" generate --checkpoint "$work/s$s/last.pt" --out "$work/s${s}_g$g.h5" --like "$demo/dataset.h5" \
        --split xsub:test --seed "$g" --threads 1 -q > /dev/null
    "$dsag" metrics score --real "$demo/dataset.h5" --split xsub:test --generated "$work/s${s}_g$g.h5" \
        --classifier "$demo/classifier.pt" --out "$work/score_s${s}_g$g" --threads 1 -q > /dev/null
  done
}
list=($seeds)
for ((k = 0; k < ${#list[@]}; k += 2)); do
  pids=()
  one "${list[k]}" "$@" & pids+=($!)
  if [ $((k + 1)) -lt ${#list[@]} ]; then one "${list[k + 1]}" "$@" & pids+=($!); fi
  for p in "${pids[@]}"; do wait "$p"; done
done
/usr/bin/python3 - "$demo/dataset.h5" "$work" "${list[@]}" <<'PY'
import json, os, statistics as st, sys
import h5py, numpy as np
real, work, seeds = sys.argv[1], sys.argv[2], sys.argv[3:]
with h5py.File(real, "r") as f:
    names = [n.decode() if isinstance(n, bytes) else str(n) for n in f["classes/names"][:]]
    rl, rn = f["sequences/label"][:], f["sequences/num_frames"][:]
for s in seeds:
    fid, mmd, acc, div, pc_fid = [], [], [], [], []
    for g in range(5):
        j = json.load(open(f"{work}/score_s{s}_g{g}/metrics.json"))
        m = j["summary"]
        fid.append(m["fid"]["mean"]); mmd.append(m["mmd_a"]["mean"]); acc.append(m["accuracy"]["mean"])
        div.append(m["diversity_gen"]["mean"])
        pc_fid.append(st.mean(c["fid"] for c in j["classes"]))  # per-class FID, mean over classes
    chosen = json.load(open(f"{work}/s{s}/restarts/chosen.json")) if os.path.exists(f"{work}/s{s}/restarts/chosen.json") else {}
    print(f"seed {s}: FID {st.mean(fid):.3f} ± {st.stdev(fid):.3f}  MMD-A {st.mean(mmd):.4f} ± {st.stdev(mmd):.4f}"
          f"  accuracy {st.mean(acc):.3f}  diversity {st.mean(div):.2f}  per-class FID {st.mean(pc_fid):.3f}"
          f"  kept candidate {chosen.get('chosen_seed', '-')}")
    with h5py.File(f"{work}/s{s}_g0.h5", "r") as f:
        gl, gn = f["sequences/label"][:], f["sequences/num_frames"][:]
    errors = []
    for c, name in enumerate(names):
        r, q = rn[rl == c], gn[gl == c]
        errors.append(abs(q.mean() - r.mean()))
        print(f"  {name:>16}: real {r.mean():6.1f} [{r.min()}..{r.max()}]  generated {q.mean():6.1f}"
              f" [{q.min()}..{q.max()}], {len(np.unique(q))} lengths")
    print(f"  mean |generated - real| of the class means: {np.mean(errors):.1f} frames")
PY
