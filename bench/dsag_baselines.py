"""Trivial generated sets for bench/dsag_quality.sh, from a dataset's
cross-subject split (h5py, NumPy): for each test sequence one sequence of
T frames (training sequences padded with their last frame or cut), labelled
with the test sequence's class:

  class_mean   the mean of the class's training sequences, frame by frame
  other_class  a random training sequence of another class (a floor)
  right_class  a random training sequence of the same class (the ceiling)

  dsag_baselines.py dataset.h5 OUT_DIR [T]
"""
import sys
import h5py
import numpy as np

path, out = sys.argv[1], sys.argv[2]
T = int(sys.argv[3]) if len(sys.argv) > 3 else 128
f = h5py.File(path, "r")
s = f["sequences"]
labels = s["label"][:]
split = s["split_cross_subject"][:]
off, nf, na = s["frame_offset"][:], s["num_frames"][:], s["num_actors"][:]
joints = f["frames/joints"]


def fixed(i):
    # (n, P, J, 3) as stored: a one-actor sequence keeps its zero second slot,
    # as real and generated sets do (a copy of actor 1 there changes the
    # classifier's features).
    x = joints[off[i]:off[i] + nf[i]][:T]
    if len(x) < T:
        x = np.concatenate([x, np.repeat(x[-1:], T - len(x), 0)])
    return x


train = np.flatnonzero(split == 0)
test = np.flatnonzero(split == 1)
by_class = {c: [i for i in train if labels[i] == c] for c in np.unique(labels)}
means = {c: np.mean([fixed(i) for i in v], 0) for c, v in by_class.items() if v}
rng = np.random.RandomState(0)
sets = {"class_mean": [], "other_class": [], "right_class": []}
lengths = {"class_mean": [], "other_class": [], "right_class": []}
for i in test:
    c = labels[i]
    sets["class_mean"].append(means[c])
    lengths["class_mean"].append(min(T, int(np.median([nf[j] for j in by_class[c]]))))
    other = [j for j in train if labels[j] != c]
    j = other[rng.randint(len(other))]
    sets["other_class"].append(fixed(j))
    lengths["other_class"].append(min(T, nf[j]))
    j = by_class[c][rng.randint(len(by_class[c]))]
    sets["right_class"].append(fixed(j))
    lengths["right_class"].append(min(T, nf[j]))
for k, v in sets.items():
    np.savez(f"{out}/{k}.npz", joints=np.float32(v), labels=np.int64(labels[test]),
             lengths=np.int64(lengths[k]))
print(len(test), "test sequences;", len(train), "training sequences")
