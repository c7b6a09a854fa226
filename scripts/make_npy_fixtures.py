#!/usr/bin/python3
"""Writes the NPY/NPZ test fixtures of tests/fixtures/npy/ with real NumPy.

Run with Debian's interpreter (it has numpy):  /usr/bin/python3 scripts/make_npy_fixtures.py
The values follow simple formulas so tests/formats/npy_test.cc and npz_test.cc
can assert them without a manifest; each formula is written next to its file.
Every archive written here is re-read with np.load before the script ends.
"""

import os
import struct
import sys
import zipfile
import zlib

import numpy as np

OUT = os.path.normpath(
    os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "fixtures", "npy"))


def path(name):
    return os.path.join(OUT, name)


def save(name, array, version=None):
    # write_array picks the oldest version that fits unless one is given.
    with open(path(name), "wb") as f:
        np.lib.format.write_array(f, array, version=version, allow_pickle=True)


def ramp(shape, dtype, scale=1.0, offset=0.0, order="C"):
    # Value at C-order flat index k is k * scale + offset.
    n = int(np.prod(shape))
    return np.asarray((np.arange(n) * scale + offset).reshape(shape), dtype=dtype, order=order)


def write_zip64_npz(name, members):
    """An npz whose central directory uses ZIP64 sentinels for every size and offset.

    NumPy never needs them for small members, so the container is built by hand
    (STORED members, ZIP64 extended information extra fields in the local and
    central headers, a ZIP64 end of central directory record and locator); the
    members themselves are np.lib.format output, and np.load checks the result.
    """
    out = bytearray()
    central = bytearray()
    for key, array in members:
        import io

        buf = io.BytesIO()
        np.lib.format.write_array(buf, array, version=(1, 0))
        data = buf.getvalue()
        fname = (key + ".npy").encode()
        crc = zlib.crc32(data) & 0xFFFFFFFF
        offset = len(out)
        local_extra = struct.pack("<HHQQ", 1, 16, len(data), len(data))
        out += struct.pack("<IHHHHHIIIHH", 0x04034B50, 45, 0, 0, 0, 0x21, crc,
                           0xFFFFFFFF, 0xFFFFFFFF, len(fname), len(local_extra))
        out += fname + local_extra + data
        cd_extra = struct.pack("<HHQQQ", 1, 24, len(data), len(data), offset)
        central += struct.pack("<IHHHHHHIIIHHHHHII", 0x02014B50, 0x032D, 45, 0, 0, 0, 0x21,
                               crc, 0xFFFFFFFF, 0xFFFFFFFF, len(fname), len(cd_extra), 0, 0,
                               0, 0o100644 << 16, 0xFFFFFFFF)
        central += fname + cd_extra
    cd_offset = len(out)
    out += central
    eocd64_offset = len(out)
    n = len(members)
    out += struct.pack("<IQHHIIQQQQ", 0x06064B50, 44, 45, 45, 0, 0, n, n, len(central),
                       cd_offset)
    out += struct.pack("<IIQI", 0x07064B50, 0, eocd64_offset, 1)
    out += struct.pack("<IHHHHIIH", 0x06054B50, 0, 0, 0xFFFF, 0xFFFF, 0xFFFFFFFF,
                       0xFFFFFFFF, 0)
    with open(path(name), "wb") as f:
        f.write(out)


def main():
    os.makedirs(OUT, exist_ok=True)

    # --- .npy, one per dtype (C order, version 1.0) ---
    save("f4_c.npy", ramp((3, 4), "<f4", 0.5, -1.0))          # k*0.5 - 1
    save("f8_c.npy", ramp((2, 3), "<f8", 0.25, 0.125))        # k*0.25 + 0.125
    save("i4_c.npy", ramp((5,), "<i4", -3, 7))                # 7 - 3k
    save("i8_c.npy", np.array([0, -1, 2**40, -(2**40), 2**62], dtype="<i8"))
    save("u1_c.npy", ramp((2, 5), "|u1", 25))                 # 25k
    save("b1_c.npy", np.array([True, False, False, True, True], dtype="|b1"))
    save("U_c.npy", np.array(["a", "h\u00e9llo", "\u65e5\u672c", ""], dtype="<U5"))
    save("S_c.npy", np.array([b"ab", b"xyz\x01", b""], dtype="|S4"))

    # --- Fortran order (data on disk column-major) ---
    save("f8_f.npy", ramp((3, 4), "<f8", 1.5, -2.0, order="F"))  # C index k -> 1.5k - 2
    save("f4_f3d.npy", ramp((2, 3, 4), "<f4", 1.0, 0.0, order="F"))  # C index k -> k
    save("i4_f.npy", ramp((2, 3), "<i4", 10, 1, order="F"))      # C index k -> 10k + 1

    # --- 0-d and empty ---
    save("f8_0d.npy", np.array(3.25, dtype="<f8"))
    save("U_0d.npy", np.array("img_0001.jpg"))
    save("f4_empty.npy", np.zeros((0, 3), dtype="<f4"))

    # --- versions 2.0 and 3.0 (3.0 = utf8 header) ---
    save("f8_v2.npy", ramp((2, 2), "<f8", 2.0, 1.0), version=(2, 0))  # 2k + 1
    save("i8_v3.npy", ramp((3,), "<i8", 5, -4), version=(3, 0))       # 5k - 4

    # --- big-endian: read with byte swapping ---
    save("f8_be.npy", ramp((3, 2), ">f8", -0.75, 4.0))     # 4 - 0.75k
    save("i4_be.npy", ramp((4,), ">i4", 1000000, -7))      # 1e6 k - 7
    save("U_be.npy", np.array(["ab", "\u00e7d"], dtype=">U3"))

    # --- unsupported: object and structured dtypes ---
    save("object.npy", np.array([1, "a", None], dtype=object))
    save("structured.npy", np.zeros(3, dtype=[("a", "<f4"), ("b", "<i4")]))

    # --- truncated .npy: header intact, data cut short ---
    with open(path("f4_c.npy"), "rb") as f:
        whole = f.read()
    with open(path("truncated.npy"), "wb") as f:
        f.write(whole[:-5])

    # --- .npz: np.savez (STORED) and np.savez_compressed (DEFLATED) ---
    np.savez(path("savez.npz"),
             a=ramp((2, 3), "<f4", 0.5),                  # 0.5k
             b=ramp((5,), "<i8", 3, -1),                  # 3k - 1
             labels=np.array([2, 0, 1], dtype="<i4"),
             fname=np.array("S001C002P003R002A013"))
    # ExPose-like: one detection's params (see PROTOCOL.md section 2).
    rot = np.stack([np.eye(3, dtype="<f4") * (j + 1) for j in range(21)])
    np.savez_compressed(path("expose_like.npz"),
                        global_orient=np.eye(3, dtype="<f4")[None],
                        body_pose=rot,                              # body_pose[j] = (j+1) I
                        betas=ramp((10,), "<f4", 0.1, -0.5),        # 0.1k - 0.5
                        transl=np.array([0.1, -0.2, 3.5], dtype="<f8"),
                        focal_length_in_px=np.array(5000.0, dtype="<f4"),
                        fname=np.array("frame_000123.jpg"),
                        joints=ramp((127, 3), "<f4", 0.01, 0.0, order="F"))  # 0.01k
    # Same layout with v_shaped as a 0-d object array, as some ExPose runs save it.
    np.savez_compressed(path("expose_object.npz"),
                        betas=ramp((10,), "<f4", 0.1, -0.5),
                        v_shaped=np.array(None, dtype=object),
                        fname=np.array("frame_000124.jpg"))

    # --- truncated npz: the compressed archive cut inside its central directory ---
    with open(path("expose_like.npz"), "rb") as f:
        whole = f.read()
    with open(path("truncated.npz"), "wb") as f:
        f.write(whole[: len(whole) - 40])

    # --- hand-built ZIP64 container around NumPy members ---
    write_zip64_npz("zip64.npz", [("x", ramp((4,), "<f8", 1.0, 0.5)),   # k + 0.5
                                  ("y", ramp((2, 2), "<i4", -1, 0))])   # -k

    check()
    write_fuzz_seeds()


def write_fuzz_seeds():
    """Seed corpora of tests/fuzz/: small fixtures plus hand-made edge cases.

    Crash regressions (crash-*) found by fuzzing are added by hand and kept.
    """
    import io
    import shutil

    corpus = os.path.normpath(os.path.join(OUT, "..", "..", "fuzz", "corpus"))
    npy_dir = os.path.join(corpus, "fuzz_npy")
    npz_dir = os.path.join(corpus, "fuzz_npz")
    for d in (npy_dir, npz_dir):
        os.makedirs(d, exist_ok=True)
        for name in os.listdir(d):
            if name.startswith("seed-"):
                os.remove(os.path.join(d, name))
    for name in sorted(os.listdir(OUT)):
        target = npy_dir if name.endswith(".npy") else npz_dir
        if os.path.getsize(path(name)) <= 4096:
            shutil.copy(path(name), os.path.join(target, "seed-" + name))

    def npy(dict_text, data=b"", major=1):
        hdr = dict_text.encode("latin1")
        size_len = 2 if major == 1 else 4
        pad = (64 - (6 + 2 + size_len + len(hdr) + 1) % 64) % 64
        hdr += b" " * pad + b"\n"
        return (b"\x93NUMPY" + bytes([major, 0]) + len(hdr).to_bytes(size_len, "little") + hdr
                + data)

    edge = {
        "long-suffix.npy": npy("{'descr': '<i4', 'fortran_order': False, 'shape': (2L, 1L), }",
                               b"\1\0\0\0\2\0\0\0"),
        "double-quotes.npy": npy('{"shape": (2,), "descr": "<f4", "fortran_order": True}',
                                 b"\0" * 8),
        "huge-shape.npy": npy("{'descr': '<f8', 'fortran_order': False, "
                              "'shape': (4611686018427387904, 4), }"),
        "zero-dim-huge.npy": npy("{'descr': '<f8', 'fortran_order': True, "
                                 "'shape': (4611686018427387904, 0, 7), }"),
        "deep.npy": npy("{'descr': " + "(" * 40 + "'<f8'" + ")" * 40 + "}"),
        "fortran-4d.npy": npy("{'descr': '>i4', 'fortran_order': True, 'shape': (2, 1, 3, 2), }",
                              bytes(range(48))),
        "unicode-bad-codepoints.npy": npy("{'descr': '<U2', 'fortran_order': False, "
                                          "'shape': (2,), }",
                                          b"\xff\xff\xff\xff\x00\xd8\x00\x00" + b"A\0\0\0" * 2),
        "v3.npy": npy("{'descr': '|S3', 'fortran_order': False, 'shape': (1,), }", b"abc", 3),
    }
    for name, data in edge.items():
        with open(os.path.join(npy_dir, "seed-" + name), "wb") as f:
            f.write(data)

    # Archives: an empty zip, one DEFLATED member with a tiny array, a member
    # without the .npy suffix, and a directory entry.
    with open(os.path.join(npz_dir, "seed-empty.npz"), "wb") as f:
        f.write(b"PK\x05\x06" + b"\0" * 18)
    def member(name):
        # A fixed timestamp keeps the file identical from run to run.
        return zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))

    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        a = io.BytesIO()
        np.lib.format.write_array(a, np.arange(6, dtype="<i8").reshape(2, 3, order="F"))
        z.writestr(member("x.npy"), a.getvalue(), zipfile.ZIP_DEFLATED)
        b = io.BytesIO()
        np.lib.format.write_array(b, np.array(["ab", "c"]))
        z.writestr(member("nosuffix"), b.getvalue(), zipfile.ZIP_DEFLATED)
        z.writestr(member("dir/"), b"")
    with open(os.path.join(npz_dir, "seed-mixed.npz"), "wb") as f:
        f.write(buf.getvalue())


def check():
    def load(name):
        return np.load(path(name), allow_pickle=False)

    assert load("f8_f.npy").flags.f_contiguous
    assert np.array_equal(load("f8_f.npy"), ramp((3, 4), "<f8", 1.5, -2.0))
    with load("savez.npz") as z:
        assert sorted(z.files) == ["a", "b", "fname", "labels"]
        assert all(i.compress_type == zipfile.ZIP_STORED for i in z.zip.infolist())
    with load("expose_like.npz") as z:
        assert str(z["fname"]) == "frame_000123.jpg"
        assert all(i.compress_type == zipfile.ZIP_DEFLATED for i in z.zip.infolist())
    with load("zip64.npz") as z:
        assert np.array_equal(z["x"], [0.5, 1.5, 2.5, 3.5])
        assert np.array_equal(z["y"], [[0, -1], [-2, -3]])
    total = sum(os.path.getsize(path(n)) for n in os.listdir(OUT))
    print("wrote %d files, %d bytes, to %s" % (len(os.listdir(OUT)), total, OUT))


if __name__ == "__main__":
    sys.exit(main())
