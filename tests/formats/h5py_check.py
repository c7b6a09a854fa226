#!/usr/bin/python3
"""h5py interop for the dsag dataset file, schema v1 (docs/FORMAT.md).

  h5py_check.py check FILE   open a file dsag wrote and check its layout, dtypes,
                             attributes and every value
  h5py_check.py write FILE   write the same dataset with h5py alone, for dsag to read

Values follow one formula, mirrored in tests/formats/dataset_h5py_test.cc, so both
sides know every number without passing arrays around. Exit status 0 when sound.
"""
import math
import sys

import h5py
import numpy as np

SHAPES = [(5, 1), (12, 2), (1, 1), (9, 2)]  # (frames, actors) per sequence
SMPL24_NAMES = [
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2",
    "left_ankle", "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar",
    "right_collar", "head", "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
    "left_wrist", "right_wrist", "left_hand", "right_hand"]
SMPL24_PARENTS = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19,
                  20, 21]
CLASSES = ["drink water", "eat meal", "hand waving"]
CLASS_IDS = [1, 2, 23]
REJECTS = [("S005C001P001R001A050", "contact", "min hand distance 0.02 m < 0.05 m")]
PROVENANCE = {
    "dsag_version": "0.1.0",
    "git_sha": "0123456789ab",
    "command_line": "dsag synth --seed 7",
    "config": "seed: 7\nclasses: [1, 2, 23]\n",
    "created_utc": "2026-12-12T05:00:00Z",
    "source": "synth",
}
J = len(SMPL24_NAMES)
N = len(SHAPES)
P = max(a for _, a in SHAPES)
F = sum(t for t, _ in SHAPES)


def joints(s, t, p, j, c):
    return ((s * 131 + t * 31 + p * 17 + j * 7 + c * 3) % 2001 - 1000) / 64.0


def root(s, t, p, c):
    return ((s * 37 + t * 11 + p * 5 + c) % 501 - 250) / 32.0


def rotation(s, t, p, j, c):
    return ((s * 17 + t * 13 + p * 11 + j * 5 + c) % 129 - 64) / 64.0


def valid(s, t, p):
    return 0 if (s + t + p) % 4 == 3 else 1


def rest(s, p, j, c):
    return ((s * 7 + p * 3 + j * 2 + c) % 61 - 30) / 128.0


def name(s):
    return "S%03dC001P%03dR%03dA%03d" % (s + 1, s + 10, s % 2 + 1, s % 3 + 1)


def table():
    """The /sequences columns as numpy arrays, the way the writer stores them."""
    cols = {
        "label": np.array([s % 3 for s in range(N)], np.int32),
        "num_actors": np.array([a for _, a in SHAPES], np.int32),
        "num_frames": np.array([t for t, _ in SHAPES], np.int32),
        "frame_offset": np.cumsum([0] + [t for t, _ in SHAPES[:-1]]).astype(np.int64),
        "fps": np.array([30.0 if s % 2 == 0 else 25.0 for s in range(N)], np.float64),
        "setup": np.array([s + 1 for s in range(N)], np.int32),
        "camera": np.array([-1 if s == 2 else 1 + s % 3 for s in range(N)], np.int32),
        "performer": np.array([s + 10 for s in range(N)], np.int32),
        "replication": np.array([s % 2 + 1 for s in range(N)], np.int32),
        "split_cs": np.array([s % 2 for s in range(N)], np.uint8),
        "split_cv": np.array([255 if s == 1 else (s + 1) % 2 for s in range(N)], np.uint8),
        "refine_jitter": np.array([math.nan if s == 2 else 0.5 * s for s in range(N)], np.float64),
        "filter_contact_m": np.array([0.25 * s for s in range(N)], np.float64),
        # A code column (format 2): int32, its names in `codes`, -2**31 where missing.
        "refine_status": np.array([MISSING if s == 1 else s % 3 for s in range(N)], np.int32),
    }
    return cols


MISSING = -2**31
STATUS_CODES = "0=ok;1=not_converged;2=failed;3=too_short;4=empty;5=unrefined"


def frames():
    """(joints, root, rotations, valid, rest_offsets) as the file holds them."""
    jo = np.zeros((F, P, J, 3), np.float32)
    ro = np.zeros((F, P, 3), np.float32)
    rq = np.zeros((F, P, J, 6), np.float32)
    va = np.zeros((F, P), np.uint8)
    re = np.zeros((N, P, J, 3), np.float32)
    row = 0
    for s, (frames_, actors) in enumerate(SHAPES):
        for p in range(actors):
            for j in range(J):
                for c in range(3):
                    re[s, p, j, c] = rest(s, p, j, c)
        for t in range(frames_):
            for p in range(actors):
                va[row, p] = valid(s, t, p)
                for c in range(3):
                    ro[row, p, c] = root(s, t, p, c)
                for j in range(J):
                    for c in range(3):
                        jo[row, p, j, c] = joints(s, t, p, j, c)
                    for c in range(6):
                        rq[row, p, j, c] = rotation(s, t, p, j, c)
            row += 1
    return jo, ro, rq, va, re


class Failure(Exception):
    pass


def expect(condition, message):
    if not condition:
        raise Failure(message)


def check_array(f, path, dtype, shape):
    expect(path in f, "%s is missing" % path)
    d = f[path]
    expect(d.dtype == np.dtype(dtype), "%s: dtype %s, expected %s" % (path, d.dtype, dtype))
    expect(d.shape == shape, "%s: shape %s, expected %s" % (path, d.shape, shape))
    return d


def check_strings(f, path, values):
    d = f[path]
    info = h5py.check_string_dtype(d.dtype)
    expect(info is not None and info.encoding == "utf-8" and info.length is None,
           "%s: not a variable-length UTF-8 string dataset (%s)" % (path, d.dtype))
    got = list(d.asstr()[...])
    expect(got == list(values), "%s: %r, expected %r" % (path, got, list(values)))


def check(path):
    with h5py.File(path, "r") as f:
        expect(f.attrs["format"] == "dsag-dataset" and isinstance(f.attrs["format"], str),
               "attribute format: %r" % f.attrs["format"])
        version = f.attrs["format_version"]
        expect(isinstance(version, np.integer) and version == 2, "format_version: %r" % version)
        codes = f["sequences/refine_status"].attrs
        expect(codes["codes"] == STATUS_CODES and codes["missing"] == MISSING,
               "refine_status attributes: %r" % dict(codes))
        for key, value in PROVENANCE.items():
            got = f.attrs[key]
            expect(isinstance(got, str) and got == value, "attribute %s: %r" % (key, got))

        expect(f["skeleton"].attrs["topology"] == "smpl24", "topology")
        check_strings(f, "skeleton/names", SMPL24_NAMES)
        parents = check_array(f, "skeleton/parents", np.int32, (J,))
        expect(list(parents[...]) == SMPL24_PARENTS, "skeleton/parents values")
        check_strings(f, "classes/names", CLASSES)
        ids = check_array(f, "classes/source_ids", np.int32, (len(CLASSES),))
        expect(list(ids[...]) == CLASS_IDS, "classes/source_ids values")

        check_strings(f, "sequences/name", [name(s) for s in range(N)])
        for key, want in table().items():
            d = check_array(f, "sequences/" + key, want.dtype, (N,))
            expect(np.array_equal(d[...], want, equal_nan=True),
                   "sequences/%s: %r, expected %r" % (key, d[...], want))

        jo, ro, rq, va, re = frames()
        for key, want in [("frames/joints", jo), ("frames/root", ro), ("frames/rotations_6d", rq),
                          ("frames/valid", va), ("sequences/rest_offsets", re)]:
            d = check_array(f, key, want.dtype, want.shape)
            expect(d.compression == "gzip" and d.shuffle and d.fletcher32,
                   "%s: filters %s shuffle=%s fletcher32=%s" % (key, d.compression, d.shuffle,
                                                                d.fletcher32))
            expect(d.chunks is not None and d.chunks[1:] == want.shape[1:],
                   "%s: chunks %s are not whole rows" % (key, d.chunks))
            expect(d.maxshape == d.shape, "%s: maxshape %s" % (key, d.maxshape))
            got = d[...]
            expect(got.tobytes() == want.tobytes(),
                   "%s: values differ at %s" % (key, np.argwhere(got != want)[:3].tolist()))

        # One sequence the way FORMAT.md's snippet reads it.
        seq = 1
        off = int(f["sequences/frame_offset"][seq])
        n = int(f["sequences/num_frames"][seq])
        one = f["frames/joints"][off:off + n]
        expect(one.shape == (12, P, J, 3) and one[3, 1, 4, 2] == joints(seq, 3, 1, 4, 2),
               "reading one sequence by its offset")

        check_strings(f, "rejects/name", [r[0] for r in REJECTS])
        check_strings(f, "rejects/reason", [r[1] for r in REJECTS])
        check_strings(f, "rejects/detail", [r[2] for r in REJECTS])
    print("ok: %d sequences, %d frames, %d actor slots, %d joints" % (N, F, P, J))


def write(path):
    text = h5py.string_dtype("utf-8")
    jo, ro, rq, va, re = frames()

    def put(f, key, data, dtype=None, chunk=16):
        data = np.asarray(data, dtype=dtype)
        if data.dtype == object:
            f.create_dataset(key, data=data, dtype=text, maxshape=(None,), chunks=(max(1, len(data)),))
            return
        chunks = (max(1, min(chunk, data.shape[0])),) + data.shape[1:]
        f.create_dataset(key, data=data, chunks=chunks, maxshape=(None,) + data.shape[1:],
                         compression="gzip", compression_opts=4, shuffle=True, fletcher32=True)

    with h5py.File(path, "w") as f:
        f.attrs["format"] = "dsag-dataset"
        f.attrs["format_version"] = np.int64(1)
        for key, value in PROVENANCE.items():
            f.attrs[key] = value
        f.create_group("skeleton").attrs["topology"] = "smpl24"
        put(f, "skeleton/names", np.array(SMPL24_NAMES, dtype=object))
        put(f, "skeleton/parents", SMPL24_PARENTS, np.int32)
        put(f, "classes/names", np.array(CLASSES, dtype=object))
        put(f, "classes/source_ids", CLASS_IDS, np.int32)
        put(f, "sequences/name", np.array([name(s) for s in range(N)], dtype=object))
        for key, values in table().items():
            if key == "refine_status":  # format 1: every column float64, NaN where missing
                values = np.where(values == MISSING, math.nan, values).astype(np.float64)
            put(f, "sequences/" + key, values)
        put(f, "sequences/rest_offsets", re)
        put(f, "frames/joints", jo)
        put(f, "frames/root", ro)
        put(f, "frames/rotations_6d", rq)
        put(f, "frames/valid", va)
        for i, key in enumerate(["name", "reason", "detail"]):
            put(f, "rejects/" + key, np.array([r[i] for r in REJECTS], dtype=object))
    print("wrote %s" % path)


def main(argv):
    if len(argv) != 3 or argv[1] not in ("check", "write"):
        print(__doc__, file=sys.stderr)
        return 2
    try:
        (check if argv[1] == "check" else write)(argv[2])
    except Failure as failure:
        print("FAIL: %s" % failure)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
