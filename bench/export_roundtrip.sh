#!/usr/bin/env bash
# Export round trips (docs/BENCHMARKS.md, "Export"): a prep output of the
# default synth corpus (20 classes x 12, refined) exported to every format,
# each read back by its users' own tools (NumPy, Python's pickle, a BVH
# parser doing FK as Blender does), compared with the dataset read by h5py,
# with the wall time and size of each export.
#   bash bench/export_roundtrip.sh [path/to/dsag] [scratch dir]
set -euo pipefail
dsag=$(realpath "${1:-build/cli/dsag}")
work=${2:-$(mktemp -d)}
mkdir -p "$work"
cd "$work"
[ -f corpus/manifest.csv ] || "$dsag" synth --out corpus --format expose -q > /dev/null
[ -f ds.h5 ] || "$dsag" prep --in corpus --out ds.h5 -q > /dev/null
rm -rf out.npz out.pkl hml bvh
for to in npz pyskl humanml3d bvh; do
  case $to in npz) out=out.npz ;; pyskl) out=out.pkl ;; humanml3d) out=hml ;; bvh) out=bvh ;; esac
  /usr/bin/time -f "%e %M" -o time.txt "$dsag" export --in ds.h5 --to $to --out $out -q --json > $to.json
  read -r wall rss < time.txt
  printf '%-10s wall %5.2f s  rss %4d MiB  %s\n' $to "$wall" $((rss / 1024)) "$(du -sh $out | cut -f1)"
done
/usr/bin/python3 - <<'PY'
import csv, pickle, numpy as np, h5py
f = h5py.File("ds.h5", "r")
s, fr = f["sequences"], f["frames"]
names = list(s["name"].asstr()[...])
off, num, act = s["frame_offset"][...], s["num_frames"][...], s["num_actors"][...]
parents = f["skeleton/parents"][...]
jn = list(f["skeleton/names"].asstr()[...])
def joints(i, p):
    return fr["joints"][off[i]:off[i] + num[i], p]
z = np.load("out.npz")
worst = max(np.abs(z["joints"][i, :num[i], p] - joints(i, p)).max() for i in range(len(names)) for p in range(act[i]))
print("npz       max |joint - h5py| = %.3g m over %d sequences" % (worst, len(names)))
d = pickle.load(open("out.pkl", "rb"))
worst = max(np.abs(a["keypoint"][p] - joints(i, p)).max() for i, a in enumerate(d["annotations"]) for p in range(act[i]))
print("pyskl     max |keypoint - h5py| = %.3g m (pickle.load)" % worst)
worst = 0.0
for row in csv.DictReader(open("hml/index.csv")):
    i, p = names.index(row["name"]), int(row["actor"]) - 1
    worst = max(worst, np.abs(np.load("hml/" + row["file"]) - joints(i, p)[:, :22]).max())
print("humanml3d max |joint - h5py| = %.3g m" % worst)
def bvh_fk(path):
    tok = open(path).read().split()
    k, names_, par, offs, chans, stack, end = 0, [], [], [], [], [], False
    while tok[k] != "MOTION":
        w = tok[k]
        if w in ("ROOT", "JOINT"):
            names_.append(tok[k + 1]); par.append(stack[-1] if stack else -1); offs.append(None); chans.append([]); k += 1
        elif w == "End": end = True; k += 1
        elif w == "{": stack.append(-2 if end else len(names_) - 1); end = False
        elif w == "}": stack.pop()
        elif w == "OFFSET":
            if stack[-1] >= 0: offs[stack[-1]] = np.array(tok[k + 1:k + 4], float)
            k += 3
        elif w == "CHANNELS":
            n = int(tok[k + 1]); chans[stack[-1]] = tok[k + 2:k + 2 + n]; k += 1 + n
        k += 1
    frames = int(tok[k + 2]); k += 6
    vals = np.array(tok[k:], float).reshape(frames, -1)
    def R(axis, deg):
        c, s_ = np.cos(np.radians(deg)), np.sin(np.radians(deg))
        return {"X": np.array([[1, 0, 0], [0, c, -s_], [0, s_, c]]), "Y": np.array([[c, 0, s_], [0, 1, 0], [-s_, 0, c]]),
                "Z": np.array([[c, -s_, 0], [s_, c, 0], [0, 0, 1]])}[axis]
    out = np.zeros((frames, len(names_), 3))
    for t in range(frames):
        at, g, x = 0, [None] * len(names_), [None] * len(names_)
        for j in range(len(names_)):
            loc, tr = np.eye(3), np.zeros(3)
            for c in chans[j]:
                v = vals[t, at]; at += 1
                if c.endswith("position"): tr["XYZ".index(c[0])] = v
                else: loc = loc @ R(c[0], v)
            g[j] = loc if par[j] < 0 else g[par[j]] @ loc
            x[j] = tr + offs[j] if par[j] < 0 else x[par[j]] + g[par[j]] @ offs[j]
        out[t] = np.array(x)
    return names_, out
worst, files, step = 0.0, 0, max(1, len(names) // 20)
for i in range(0, len(names), step):
    for p in range(act[i]):
        bn, x = bvh_fk("bvh/%s%s.bvh" % (names[i], "" if p == 0 else "_actor%d" % (p + 1)))
        order = [jn.index(n) for n in bn]
        worst = max(worst, np.abs(x - joints(i, p)[:, order]).max()); files += 1
print("bvh       max |FK(bvh) - h5py| = %.3g m over %d files (every %d. sequence)" % (worst, files, step))
PY
