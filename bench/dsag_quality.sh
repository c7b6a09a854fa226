#!/usr/bin/env bash
# Quality of the DSAG generator on the demo's synthetic corpus (6 classes x
# 40 sequences, every camera view, prep's filters): `dsag demo` (its
# classifier, and the generator after the demo's budget), a longer run of
# the same config, and three trivial sets (bench/dsag_baselines.py) — the
# class-mean motion, real training sequences of another class (floor) and of
# the right class (ceiling) — all scored by `dsag metrics score` against the
# test split with the demo's classifier. Prints one table.
#
#   bash bench/dsag_quality.sh [build] [long-epochs] [work-dir]
set -euo pipefail
build=$(cd "${1:-build}" && pwd)
long=${2:-300}
work=${3:-$(mktemp -d)}
here=$(cd "$(dirname "$0")" && pwd)
dsag="$build/cli/dsag"
mkdir -p "$work"
cd "$work"
[ -f demo/report.json ] || "$dsag" demo --out demo -q > demo.log
score() {  # name generated-set
  "$dsag" metrics score --real demo/dataset.h5 --split xsub:test --generated "$2" \
      --classifier demo/classifier.pt --out "score_$1" --repeats 5 --cache cache -q > /dev/null
}
cp -r demo/score score_demo
if [ ! -f long/last.pt ]; then
  "$dsag" train --data demo/dataset.h5 --split xsub --config tiny --epochs "$long" --out long -q > long.log
fi
"$dsag" generate --checkpoint long/last.pt --out long.h5 --like demo/dataset.h5 --split xsub:test -q
score long long.h5
/usr/bin/python3 "$here/dsag_baselines.py" demo/dataset.h5 . 128
for b in class_mean other_class right_class; do score "$b" "$b.npz"; done
/usr/bin/python3 - "$long" <<'PY'
import json, sys
rows = [("demo", "DSAG tiny, the demo's budget"), ("long", f"DSAG tiny, {sys.argv[1]} epochs"),
        ("class_mean", "class-mean motion"), ("other_class", "real, another class (floor)"),
        ("right_class", "real, right class (ceiling)")]
# Per-class FID (the mean over classes of each class's FID, metrics.json
# "classes"): the pooled metrics cannot see a sample of the wrong class.
print("| generated set | MMD-A | MMD-S | FID | per-class FID | accuracy | diversity | multimodality |")
print("|---|---|---|---|---|---|---|---|")
for key, name in rows:
    j = json.load(open(f"score_{key}/metrics.json"))
    s = j["summary"]
    f = lambda m: f"{s[m]['mean']:.3f}"
    pc = sum(c["fid"] for c in j["classes"]) / len(j["classes"])
    print(f"| {name} | {f('mmd_a')} | {f('mmd_s')} | {f('fid')} | {pc:.3f} | {f('accuracy')} | {f('diversity_gen')} | {f('multimodality_gen')} |")
PY
