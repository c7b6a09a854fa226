#!/usr/bin/python3
"""Writes the joblib test fixtures of tests/fixtures/pickle/ with the real joblib.

Run with Debian's interpreter (numpy, joblib >= 1.2):
    /usr/bin/python3 scripts/make_pickle_fixtures.py

Each object is dumped twice (and the VIBE-like one also compressed, see main):
  *_new.pkl  joblib >= 1.2 as installed: protocol 4, frames, arrays 16-byte aligned
             (state key numpy_array_alignment_bytes plus a pad-length byte and 0xFF pad).
  *_old.pkl  what joblib 0.14 (VIBE's pinned version, Python 3.7) wrote: protocol 3 and
             wrappers without numpy_array_alignment_bytes, hence no padding. joblib 0.14 is
             not installable next to the new one, so the installed joblib is made to create
             its wrappers the old way: the same NumpyArrayWrapper minus that attribute,
             which is exactly the 0.14 class (its read path tolerates the missing key).
tests/formats/pickle_writer_test.cc rebuilds the same objects with formats::PickleValue
and requires our bytes to equal these files. Values follow simple formulas (ramp below)
so the C++ test can rebuild them without reading the fixtures. Every file is re-read
with joblib.load before the script ends.
"""

import os
import sys

import joblib
import joblib.numpy_pickle as numpy_pickle
import numpy as np

OUT = os.path.normpath(
    os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "fixtures", "pickle"))


def ramp(shape, dtype, scale=1.0, offset=0.0, order="C"):
    # Value at C-order flat index k is k * scale + offset.
    n = int(np.prod(shape))
    return np.asarray((np.arange(n) * scale + offset).reshape(shape), dtype=dtype, order=order)


def vibe_track(n, first_frame):
    # Same keys, order and dtypes as VIBE's demo.py output_dict.
    return {
        "pred_cam": ramp((n, 3), "<f4", 0.5, 1.0),
        "orig_cam": ramp((n, 4), "<f8", 0.25, -1.0, order="F"),
        "verts": np.zeros((n, 5, 3), dtype="<f4"),
        "pose": ramp((n, 72), "<f4", 0.01, 0.0),
        "betas": ramp((n, 10), "<f4", -0.1, 0.5),
        "joints3d": ramp((n, 49, 3), "<f4", 0.001, -0.2),
        "joints2d": None,
        "joints2d_img_coord": ramp((n, 49, 2), "<f4", 2.0, 100.0),
        "bboxes": ramp((n, 4), "<f4", 10.0, 50.0),
        "frame_ids": ramp((n,), "<i8", 1.0, first_frame),
    }


def vibe_like():
    # Track ids are ints; the second track has one frame, so its orig_cam is both
    # C- and F-contiguous and joblib writes order 'C'.
    return {1: vibe_track(3, 10), 4: vibe_track(1, 40)}


def mixed():
    return {
        "text": "h\u00e9llo \u00fc",
        "long_text": "x" * 300,
        "flag": True,
        "off": False,
        "none": None,
        "small": 7,
        "medium": 300,
        "large": 70000,
        "neg": -5,
        "minint": -2**31,
        "huge": 2**40,
        "hugeneg": -2**40,
        "x": 1.5,
        "list": [1, "a", None],
        "one": [2],
        "empty_list": [],
        "tuple": (1, 2, 3, 4),
        "pair": (1, "b"),
        "empty_tuple": (),
        "u1": ramp((5,), "u1"),
        "b1": np.array([True, False, True]),
        "i4": ramp((2, 3), "<i4", -1.0, 0.0, order="F"),
        "zero_size": np.zeros((0, 3), dtype="<f4"),
        "scalar": np.array(2.5),
        "U": np.array(["ab", "cde"]),
        "S": np.array([b"xy", b"z"]),
        "f8": ramp((2,), "<f8", 1.0, 0.5),
        "nested": {"a": {"b": {}}},
        "repeat": "text",
    }


def large():
    # Over 64 KiB of opcodes (frame commits), a dict over 1000 items and a list
    # over 1000 elements (batched SETITEMS / APPENDS), more than 256 memo
    # entries (LONG_BINPUT / LONG_BINGET) and a string over 64 KiB (written
    # outside any frame).
    d = {}
    for i in range(1500):
        d["key_%04d" % i] = i
    d["first"] = ramp((4,), "<f4")
    d["items"] = list(range(1001))
    d["big_string"] = "y" * 70000
    d["second"] = ramp((2, 2), "<f8", 2.0, 0.0)
    return d


def dump_old(value, path, compress=0):
    original = numpy_pickle.NumpyPickler._create_array_wrapper

    def old_wrapper(self, array):
        wrapper = original(self, array)
        del wrapper.numpy_array_alignment_bytes
        return wrapper

    numpy_pickle.NumpyPickler._create_array_wrapper = old_wrapper
    try:
        joblib.dump(value, path, protocol=3, compress=compress)
    finally:
        numpy_pickle.NumpyPickler._create_array_wrapper = original


def same(a, b):
    if isinstance(a, dict):
        return (isinstance(b, dict) and list(a.keys()) == list(b.keys()) and
                all(same(a[k], b[k]) for k in a))
    if isinstance(a, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray):
        return (isinstance(b, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape and
                np.array_equal(a, b))
    return type(a) is type(b) and a == b


def main():
    os.makedirs(OUT, exist_ok=True)
    for name, make in (("vibe_like", vibe_like), ("mixed", mixed), ("large", large)):
        value = make()
        joblib.dump(value, os.path.join(OUT, name + "_new.pkl"))
        dump_old(value, os.path.join(OUT, name + "_old.pkl"))
        for variant in ("new", "old"):
            path = os.path.join(OUT, "%s_%s.pkl" % (name, variant))
            assert same(value, joblib.load(path)), path
    # Compressed files: a zlib or gzip stream of the very same pickle bytes.
    value = vibe_like()
    joblib.dump(value, os.path.join(OUT, "vibe_like_new_zlib3.pkl"), compress=("zlib", 3))
    dump_old(value, os.path.join(OUT, "vibe_like_old_gzip6.pkl"), compress=("gzip", 6))
    for name in ("vibe_like_new_zlib3.pkl", "vibe_like_old_gzip6.pkl"):
        assert same(value, joblib.load(os.path.join(OUT, name))), name
    with open(os.path.join(OUT, "vibe_like_old.pkl"), "rb") as f:
        assert f.read(2) == b"\x80\x03"
    with open(os.path.join(OUT, "vibe_like_new.pkl"), "rb") as f:
        assert f.read(2) == b"\x80\x04"
    assert joblib.load(os.path.join(OUT, "vibe_like_new.pkl"))[1]["orig_cam"].flags.f_contiguous
    total = sum(os.path.getsize(os.path.join(OUT, n)) for n in os.listdir(OUT))
    print("wrote %d files, %d bytes, to %s" % (len(os.listdir(OUT)), total, OUT))


if __name__ == "__main__":
    sys.exit(main())
