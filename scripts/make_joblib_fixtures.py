#!/usr/bin/python3
"""Writes the pickle reader's fixtures of tests/fixtures/joblib/ with the real producers.

Run with Debian's interpreter (numpy 1.24, joblib >= 1.2):
    /usr/bin/python3 scripts/make_joblib_fixtures.py

Values follow the formulas below so tests/formats/pickle_reader_test.cc can assert
them without a manifest. What each file is:

  vibe_p4.pkl, vibe_p3.pkl, vibe_p5.pkl
      joblib.dump of vibe_like() as installed (joblib >= 1.2: every array padded to
      16 bytes, state key numpy_array_alignment_bytes) at pickle protocol 4
      (Python 3.8+'s default), 3 and 5.
  vibe_p3_joblib014.pkl, vibe_p3_joblib014_gzip3.pkl
      What VIBE's pinned joblib 0.14 wrote on Python 3.7: protocol 3, no alignment
      key, no padding. joblib 0.14 cannot be installed beside the Debian package,
      so dump_joblib014() makes the installed joblib write its wrappers the 0.14
      way: it deletes numpy_array_alignment_bytes from each NumpyArrayWrapper right
      after _create_array_wrapper builds it. The remaining attributes (subclass,
      shape, order, dtype, allow_mmap) are exactly joblib 0.14's __init__, and with
      the attribute absent write_array writes no pad byte
      (safe_get_numpy_array_alignment_bytes returns None), which is 0.14's
      write_array. joblib.load reads the result, as it reads real 0.14 files.
  vibe_p4_zlib3.pkl, vibe_p4_gzip3.pkl
      compress=('zlib', 3) and ('gzip', 3).
  vibe_p4_xz3.pkl
      compress=('xz', 3): must be rejected, naming the compressor.
  object_array.pkl
      joblib.dump of a dict holding an object-dtype array: must be rejected.
  actor_p3.pkl, actor_p4.pkl
      pickle.dump (no joblib) of an ACTOR-like dict of lists of ndarrays: the
      numpy.core.multiarray._reconstruct + BUILD path.
  ndarrays_p2.pkl, ndarrays_p5.pkl
      pickle.dump of ndarrays() at protocol 2 (bytes travel as _codecs.encode of a
      latin-1 str, empty bytes as __builtin__.bytes()) and 5 (in-band
      numpy.core.numeric._frombuffer of a BYTEARRAY8).
  scalars_p4.pkl
      pickle.dump of plain Python values and NumPy scalars
      (numpy.core.multiarray.scalar).
  object_array_plain.pkl
      pickle.dump of an object-dtype array: must be rejected.
  os_system.pkl
      A pickle whose REDUCE would call os.system (written by CPython as the GLOBAL
      'posix system'). Must be rejected by name and never executed; it is never
      loaded here either.
"""

import os
import pickle
import sys

import joblib
import joblib.numpy_pickle as numpy_pickle
import numpy as np

OUT = os.path.normpath(
    os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "fixtures", "joblib"))

# The command os_system.pkl would run if a reader executed it; the C++ test checks
# that this file does not appear.
EXPLOIT_MARKER = "/tmp/dsag_pickle_reader_executed_os_system"


def path(name):
    return os.path.join(OUT, name)


def ramp(shape, dtype, scale=1.0, offset=0.0, order="C"):
    # Value at C-order flat index k is float64(k * scale + offset), then cast.
    n = int(np.prod(shape))
    return np.asarray((np.arange(n) * scale + offset).reshape(shape), dtype=dtype, order=order)


def vibe_track(track_id, n, first_frame):
    # VIBE demo.py's per-track dict: same keys, order and dtypes; verts cut to 4
    # vertices to keep the files small. Offsets shift with the track id so the two
    # tracks differ; `bias` is added in float64 before the ramp, as written here.
    bias = 0.5 * track_id
    return {
        "pred_cam": ramp((n, 3), "<f4", 0.5, 1.0 + bias),
        "orig_cam": ramp((n, 4), "<f8", 0.25, -1.0 + bias, order="F"),
        "verts": ramp((n, 4, 3), "<f4", 0.125, 0.0 + bias),
        "pose": ramp((n, 72), "<f4", 0.01, -0.3 + bias),
        "betas": ramp((n, 10), "<f4", -0.1, 0.5 + bias),
        "joints3d": ramp((n, 49, 3), "<f4", 0.001, -0.2 + bias),
        "joints2d": None,
        "joints2d_img_coord": ramp((n, 49, 2), "<f4", 2.0, 100.0 + bias),
        "bboxes": ramp((n, 4), "<f4", 10.0, 50.0 + bias),
        "frame_ids": np.arange(first_frame, first_frame + n, dtype="<i8"),
    }


def vibe_like():
    # Track 300 needs BININT2 as a key; its 2 frames keep orig_cam F-ordered.
    return {1: vibe_track(1, 3, 0), 300: vibe_track(300, 2, 17)}


def actor_like():
    # ACTOR's HumanAct12 / UESTC pickles: lists of per-sequence arrays plus labels.
    return {
        "poses": [ramp((4, 72), "<f8", 0.01, 0.0), ramp((2, 72), "<f8", -0.02, 1.0)],
        "joints3D": [ramp((4, 24, 3), "<f4", 0.001, 0.0), ramp((2, 24, 3), "<f4", 0.002, -1.0)],
        "y": [3, 11],
    }


def ndarrays():
    return (
        ramp((3, 4), "<f8", 0.5, -2.0, order="F"),
        np.zeros((0, 2), dtype="<f4"),
        ramp((5,), ">i4", -3.0, 7.0),
        ramp((2, 3), "<i8", 1000000007.0, -5.0),
        np.array(["ab", "\u00e9"]),
        ramp((2, 2), ">f4", 0.25, 0.0, order="F"),
    )


def scalars():
    return {
        "f32": np.float32(1.5),
        "f64": np.float64(-0.1),
        "i64": np.int64(-3),
        "float": 0.1,
        "int": -70000,
        "big": 2**40,
        "bytes": b"\x00\xffab",
        "long_bytes": bytes(range(256)) * 2,
        "true": True,
        "false": False,
        "none": None,
        "text": "\u00fc" * 3,
        "nested": [(1, 2.0, None), ()],
    }


def dump_joblib014(value, filename, **kwargs):
    original = numpy_pickle.NumpyPickler._create_array_wrapper

    def joblib014_wrapper(self, array):
        wrapper = original(self, array)
        del wrapper.numpy_array_alignment_bytes
        return wrapper

    numpy_pickle.NumpyPickler._create_array_wrapper = joblib014_wrapper
    try:
        joblib.dump(value, filename, protocol=3, **kwargs)
    finally:
        numpy_pickle.NumpyPickler._create_array_wrapper = original


class Exploit:
    def __reduce__(self):
        return (os.system, ("touch " + EXPLOIT_MARKER,))


def same(a, b):
    if isinstance(a, dict):
        return (isinstance(b, dict) and list(a.keys()) == list(b.keys()) and
                all(same(a[k], b[k]) for k in a))
    if isinstance(a, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray):
        # Byte order is compared as values: NumPy itself loads protocol 2 pickles of
        # big-endian arrays as native ones.
        return (isinstance(b, np.ndarray) and a.shape == b.shape and
                a.dtype.newbyteorder("=") == b.dtype.newbyteorder("=") and
                a.flags.f_contiguous == b.flags.f_contiguous and np.array_equal(a, b))
    return type(a) is type(b) and a == b


def main():
    os.makedirs(OUT, exist_ok=True)
    for name in os.listdir(OUT):
        os.remove(path(name))

    vibe = vibe_like()
    joblib.dump(vibe, path("vibe_p4.pkl"))
    joblib.dump(vibe, path("vibe_p3.pkl"), protocol=3)
    joblib.dump(vibe, path("vibe_p5.pkl"), protocol=5)
    dump_joblib014(vibe, path("vibe_p3_joblib014.pkl"))
    dump_joblib014(vibe, path("vibe_p3_joblib014_gzip3.pkl"), compress=("gzip", 3))
    joblib.dump(vibe, path("vibe_p4_zlib3.pkl"), compress=("zlib", 3))
    joblib.dump(vibe, path("vibe_p4_gzip3.pkl"), compress=("gzip", 3))
    joblib.dump(vibe, path("vibe_p4_xz3.pkl"), compress=("xz", 3))
    for name in ("vibe_p4", "vibe_p3", "vibe_p5", "vibe_p3_joblib014",
                 "vibe_p3_joblib014_gzip3", "vibe_p4_zlib3", "vibe_p4_gzip3", "vibe_p4_xz3"):
        assert same(vibe, joblib.load(path(name + ".pkl"))), name
    with open(path("vibe_p3_joblib014.pkl"), "rb") as f:
        assert b"numpy_array_alignment_bytes" not in f.read()
    with open(path("vibe_p3.pkl"), "rb") as f:
        assert b"numpy_array_alignment_bytes" in f.read()

    objects = {"ok": np.arange(3), "names": np.array(["a", 1, None], dtype=object)}
    joblib.dump(objects, path("object_array.pkl"))

    def dump(name, value, protocol):
        with open(path(name), "wb") as f:
            pickle.dump(value, f, protocol=protocol)
        with open(path(name), "rb") as f:
            assert same(value, pickle.load(f)), name

    dump("actor_p3.pkl", actor_like(), 3)
    dump("actor_p4.pkl", actor_like(), 4)
    dump("ndarrays_p2.pkl", ndarrays(), 2)
    dump("ndarrays_p5.pkl", ndarrays(), 5)
    dump("scalars_p4.pkl", scalars(), 4)
    with open(path("object_array_plain.pkl"), "wb") as f:
        pickle.dump(np.array([1, "x"], dtype=object), f, protocol=3)
    with open(path("os_system.pkl"), "wb") as f:
        pickle.dump({"payload": Exploit()}, f, protocol=3)
    with open(path("os_system.pkl"), "rb") as f:
        assert b"posix\nsystem\n" in f.read()

    total = sum(os.path.getsize(path(n)) for n in os.listdir(OUT))
    print("wrote %d files, %d bytes, to %s" % (len(os.listdir(OUT)), total, OUT))
    assert total < 100 * 1024


if __name__ == "__main__":
    sys.exit(main())
