#!/usr/bin/env bash
# Classifier accuracy on the synthetic corpus (20 classes x 12): prep with the
# filters off and every class kept (all 240 sequences), then `classifier
# train` on cross_subject:train with configs/classifier.yaml for three seeds;
# prints each seed's test top-1 (best-on-validation and last epoch), the
# mean, the training time, and the per-class accuracy of the classes that
# differ only in the fingers.
#
#   bash bench/classifier_accuracy.sh [build/cli] [arch] [work dir] [train options ...]
#
# Options after the work dir go to every `classifier train`, e.g.
#   --set "channels=[32,32,64,64]" --threads 1
set -euo pipefail
bin=${1:-build/cli}
arch=${2:-ctrgcn-lite}
work=${3:-$(mktemp -d)}
shift $(( $# < 3 ? $# : 3 ))
dsag="$bin/dsag"
mkdir -p "$work"
if [ ! -f "$work/dataset.h5" ]; then
  "$dsag" synth --out "$work/corpus" --format expose --classes 20 --per-class 12 -q --force > /dev/null
  "$dsag" prep --in "$work/corpus" --out "$work/dataset.h5" -q \
    --set filters.front_facing.mode=off filters.contact.enabled=false classes_select=all > /dev/null
fi
"$dsag" inspect "$work/dataset.h5" | sed -n 4,5p
for seed in 0 1 2; do
  start=$(date +%s)
  "$dsag" classifier train --data "$work/dataset.h5" --split xsub --arch "$arch" --seed "$seed" \
    --out "$work/clf_$seed.pt" --json -q "$@" > "$work/train_$seed.json"
  end=$(date +%s)
  "$dsag" classifier eval --data "$work/dataset.h5" --split xsub:test --model "$work/clf_$seed.pt" \
    --json > "$work/eval_$seed.json"
  /usr/bin/python3 - "$work" "$seed" "$((end - start))" <<'PY'
import json, sys
w, seed, secs = sys.argv[1], sys.argv[2], sys.argv[3]
t = json.load(open(f"{w}/train_{seed}.json"))
e = json.load(open(f"{w}/eval_{seed}.json"))
# Synth's finger-only classes by source id (prep names them with NTU's table):
# fist_right 3, count_left 9, spread_both_hands 12, pinch_right 14.
fingers = {3: "fist_right", 9: "count_left", 12: "spread_both_hands", 14: "pinch_right"}
per = {fingers[c["source_id"]]: round(c["accuracy"], 3) for c in e["per_class"] if c["source_id"] in fingers}
print(f"seed {seed}: test top-1 best-on-val {t['best_test_top1']:.3f} (epoch {t['best_epoch']}), "
      f"last {t['last_test_top1']:.3f}, n {t['test_samples']}, {secs} s; finger-only classes {per}")
PY
done
/usr/bin/python3 - "$work" <<'PY'
import json, sys
w = sys.argv[1]
b = [json.load(open(f"{w}/train_{s}.json"))["best_test_top1"] for s in range(3)]
l = [json.load(open(f"{w}/train_{s}.json"))["last_test_top1"] for s in range(3)]
print(f"mean of 3 seeds: best-on-val {sum(b) / 3:.3f}, last epoch {sum(l) / 3:.3f}")
PY
