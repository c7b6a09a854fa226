#!/usr/bin/env bash
# The DSAG generator's quality against the corpus size: `dsag demo`'s
# synthetic corpus with PER_CLASS sequences per class (the demo's is 40: 40
# training sequences after prep's filters; 200 gives about 196), its
# classifier (the demo's 40 epochs), the trivial sets of bench/dsag_baselines.py
# (class-mean motion, real training sequences of another class = floor, of
# the right class = ceiling) scored against the test split, then the
# trainings of bench/dsag_lengths.sh (tiny, restarts 3, one thread each, two
# at a time, five generation seeds each) with the given train options.
#
#   bash bench/dsag_corpus_size.sh [build] [per-class] [seeds] [work dir] [train options ...]
#
# The same compute as the demo on 5x its data (docs/BENCHMARKS.md):
#   bash bench/dsag_corpus_size.sh build 200 "0 3 6 9 12 15" /tmp/size \
#       --set epochs=120 --set restart_epochs=30 --set lr_step=20 --set lr_step_until=34
set -euo pipefail
build=$(cd "${1:-build}" && pwd)
per_class=${2:-200}
seeds=${3:-0 3}
work=${4:-$(mktemp -d)}
shift $(( $# < 4 ? $# : 4 ))
here=$(cd "$(dirname "$0")" && pwd)
dsag="$build/cli/dsag"
mkdir -p "$work"
demo="$work/demo"
# The data path and the classifier; a one-epoch generator stands in for the
# demo's (its score is not used). The demo is reused when present.
[ -f "$demo/report.json" ] || "$dsag" demo --out "$demo" --per-class "$per_class" --generator-epochs 1 \
    --generator-restarts 1 -q > /dev/null
/usr/bin/python3 "$here/dsag_baselines.py" "$demo/dataset.h5" "$work" 128
for b in class_mean other_class right_class; do
  [ -f "$work/score_$b/metrics.json" ] ||
    "$dsag" metrics score --real "$demo/dataset.h5" --split xsub:test --generated "$work/$b.npz" \
        --classifier "$demo/classifier.pt" --out "$work/score_$b" -q > /dev/null
done
/usr/bin/python3 - "$demo" "$work" <<'PY'
import json, sys
demo, work = sys.argv[1], sys.argv[2]
r = json.load(open(f"{demo}/report.json"))
print(f"corpus: {r['prep']['sequences']} sequences after prep; classifier: {r['classifier']['train_samples']} "
      f"training samples, test top-1 {r['classifier']['test_top1']:.3f}")
for b, name in [("class_mean", "class-mean motion"), ("other_class", "real, another class (floor)"),
                ("right_class", "real, right class (ceiling)")]:
    j = json.load(open(f"{work}/score_{b}/metrics.json"))
    s, c = j["summary"], j["classes"]
    print(f"{name}: FID {s['fid']['mean']:.3f}  MMD-A {s['mmd_a']['mean']:.4f}  accuracy {s['accuracy']['mean']:.3f}"
          f"  diversity {s['diversity_gen']['mean']:.2f} (real {s['diversity_real']['mean']:.2f})"
          f"  per-class FID {sum(x['fid'] for x in c) / len(c):.3f}  per-class MMD-A {sum(x['mmd_a'] for x in c) / len(c):.4f}")
PY
DSAG_BENCH_WORK="$work/runs" bash "$here/dsag_lengths.sh" "$build" "$demo" "$seeds" "$@"
