#!/usr/bin/env bash
# `dsag metrics score` beside the reference route on one small case: the
# same features and draws (--dump) recomputed with NumPy/SciPy as the
# published code does it (tests/cli/score_reference.py: skelemoa/dsag MMD,
# pytorch-fid with scipy.linalg.sqrtm, action-to-motion diversity).
#   bash bench/score_vs_reference.sh [build] [classes] [per_class] [repeats]
set -euo pipefail
build=$(cd "${1:-build}" && pwd)
classes=${2:-20} per_class=${3:-12} repeats=${4:-20}
here=$(cd "$(dirname "$0")/.." && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
dsag=$build/cli/dsag
$dsag synth --out corpus --format expose --classes "$classes" --per-class "$per_class" -q > /dev/null
$dsag classifier train --data corpus/truth.h5 --split xsub --epochs 2 --out clf.pt -q > /dev/null
/usr/bin/python3 - <<'PY'
import h5py, numpy as np
f = h5py.File("corpus/truth.h5", "r")
seq, joints = f["sequences"], f["frames/joints"]
rng = np.random.RandomState(0)
out, labels = [], []
for copy in range(2):
    for i in np.flatnonzero(seq["split_cross_subject"][:] == 1):
        s, n = seq["frame_offset"][i], seq["num_frames"][i]
        x = joints[s:s + n, 0][:64]
        x = np.concatenate([x, np.repeat(x[-1:], 64 - len(x), 0)])
        out.append(x + rng.normal(0, 0.01, x.shape))
        labels.append(seq["label"][i])
np.savez("generated.npz", joints=np.float32(out), labels=np.int64(labels))
PY
min=$(/usr/bin/python3 -c "import numpy as np; print(np.bincount(np.load('generated.npz')['labels']).min())")
start=$(date +%s.%N)
$dsag metrics score --real corpus/truth.h5 --split xsub:test --generated generated.npz \
  --classifier clf.pt --out run --per-class "$min" --repeats "$repeats" --no-cache --dump dump 2> /dev/null
end=$(date +%s.%N)
start_py=$(date +%s.%N)
check=$(/usr/bin/python3 "$here/tests/cli/score_reference.py" dump run/metrics.json)
end_py=$(date +%s.%N)
/usr/bin/python3 - "$check" "$start" "$end" "$start_py" "$end_py" <<'PY'
import json, sys
check = json.loads(sys.argv[1])
m = json.load(open("run/metrics.json"))
t = m["timings"]
dsag_total = float(sys.argv[3]) - float(sys.argv[2])
ref = float(sys.argv[5]) - float(sys.argv[4])
proto = t["mmd_s"] + t["fid_accuracy_s"] + t["diversity_s"]
print(json.dumps({
    "real": m["inputs"]["real"]["sequences"], "generated": m["inputs"]["generated"]["sequences"],
    "per_class": m["protocol"]["per_class"], "repeats": m["protocol"]["repeats"],
    "mmd_computations": m["protocol"]["mmd_computations"],
    "agree": check["ok"], "worst_relative": check["worst_relative"],
    "dsag_wall_s": round(dsag_total, 3), "dsag_protocol_s": round(proto, 3),
    "dsag_features_s": round(t["features_s"], 3),
    "reference_protocol_s": round(ref, 3),
    "protocol_speedup": round(ref / proto, 1)}, indent=1))
PY
