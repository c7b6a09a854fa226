#!/usr/bin/python3
"""Loads a `dsag synth` corpus with the real NumPy, joblib and h5py and checks it.

    /usr/bin/python3 tests/synth/synth_interop.py CORPUS_DIR FORMAT EXACT

FORMAT is expose or vibe. EXACT = 1 when the corpus was written without any
corruption (tests/synth/python_interop_test.cc passes such a config): then
every estimate must equal the truth in truth.h5 seen through the camera of
manifest.csv, to float precision. With EXACT = 0 only the layout, the counts and
the planted gaps are checked. Prints "ok ..." and exits 0, or raises.
"""

import csv
import os
import re
import sys

import h5py
import joblib
import numpy as np

SMPLX_FROM_SMPLH52 = list(range(22)) + list(range(25, 55))

EXPOSE_KEYS = [
    "fname", "global_orient", "body_pose", "left_hand_pose", "right_hand_pose", "jaw_pose",
    "betas", "expression", "full_pose", "joints", "vertices", "proj_joints", "v_shaped",
    "shift_x", "shift_y", "transl", "focal_length_in_mm", "focal_length_in_px", "center",
    "sensor_width",
]
EXPOSE_LAYOUT = {
    "global_orient": ("<f4", (1, 3, 3)), "body_pose": ("<f4", (21, 3, 3)),
    "left_hand_pose": ("<f4", (15, 3, 3)), "right_hand_pose": ("<f4", (15, 3, 3)),
    "jaw_pose": ("<f4", (1, 3, 3)), "betas": ("<f4", (10,)), "expression": ("<f4", (10,)),
    "full_pose": ("<f4", (55, 3, 3)), "joints": ("<f4", (127, 3)),
    "vertices": ("<f4", (10475, 3)), "proj_joints": ("<f4", (127, 2)),
    "shift_x": ("<f8", ()), "shift_y": ("<f8", ()), "transl": ("<f8", (3,)),
    "focal_length_in_mm": ("<f8", ()), "focal_length_in_px": ("<f8", ()),
    "center": ("<f4", (2,)), "sensor_width": ("<i8", ()),
}
VIBE_KEYS = ["pred_cam", "orig_cam", "verts", "pose", "betas", "joints3d", "joints2d",
             "joints2d_img_coord", "bboxes", "frame_ids"]


def sixd_to_matrix(d):
    """Our 6D layout [R00, R01, R10, R11, R20, R21] -> rotation matrices."""
    # Unused actor slots are all zero; their NaNs are never compared.
    np.seterr(invalid="ignore", divide="ignore")
    a1 = d[..., 0::2]
    a2 = d[..., 1::2]
    b1 = a1 / np.linalg.norm(a1, axis=-1, keepdims=True)
    b2 = a2 - np.sum(b1 * a2, axis=-1, keepdims=True) * b1
    b2 /= np.linalg.norm(b2, axis=-1, keepdims=True)
    return np.stack([b1, b2, np.cross(b1, b2)], axis=-1)


def rodrigues(aa):
    theta = np.linalg.norm(aa, axis=-1, keepdims=True)
    k = np.where(theta > 1e-12, aa / np.maximum(theta, 1e-12), 0.0)
    K = np.zeros(aa.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2] = -k[..., 2], k[..., 1]
    K[..., 1, 0], K[..., 1, 2] = k[..., 2], -k[..., 0]
    K[..., 2, 0], K[..., 2, 1] = -k[..., 1], k[..., 0]
    s = np.sin(theta)[..., None]
    c = np.cos(theta)[..., None]
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def load_truth(path):
    with h5py.File(path, "r") as f:
        assert f.attrs["format"] == "dsag-dataset", f.attrs["format"]
        assert f.attrs["source"] == "synth"
        seq = f["sequences"]
        names = [n.decode() if isinstance(n, bytes) else n for n in seq["name"][...]]
        offsets = seq["frame_offset"][...]
        counts = seq["num_frames"][...]
        actors = seq["num_actors"][...]
        rot = f["frames"]["rotations_6d"][...]
        root = f["frames"]["root"][...]
        joints = f["frames"]["joints"][...]
        valid = f["frames"]["valid"][...]
    truth = {}
    for i, name in enumerate(names):
        s = slice(offsets[i], offsets[i] + counts[i])
        truth[name] = dict(actors=int(actors[i]), frames=int(counts[i]),
                           R=sixd_to_matrix(rot[s].astype(np.float64)), root=root[s].astype(np.float64),
                           joints=joints[s].astype(np.float64), valid=valid[s])
    return truth


def read_manifest(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r["C"] = np.array([float(v) for v in r["camera_position"].split()])
        r["Rcw"] = np.array([float(v) for v in r["camera_from_world"].split()]).reshape(3, 3)
        r["gaps"] = []
        for item in filter(None, r["defects"].split(";")):
            kind, person, first, last = item.split(":")[:4]
            if kind == "gap":
                r["gaps"].append((int(person), int(first), int(last)))
    return rows


def check_expose(corpus, row, truth, exact):
    video = row["name"]
    folders = sorted(os.listdir(os.path.join(corpus, video)))
    assert len(folders) == int(row["detections"]), (video, len(folders), row["detections"])
    pattern = re.compile(re.escape(video) + r"_frame_(\d{6})\.jpg_(\d{3,})$")
    seen = {}
    for folder in folders:
        m = pattern.match(folder)
        assert m, folder
        frame, idx = int(m.group(1)), int(m.group(2))
        path = os.path.join(corpus, video, folder, folder + "_params.npz")
        with np.load(path, allow_pickle=False) as z:
            assert z.files == EXPOSE_KEYS, (path, z.files)
            assert all(i.compress_type == 8 for i in z.zip.infolist()), path
            fname = z["fname"]
            assert fname.dtype.kind == "U" and fname.shape == () and str(fname) == folder, fname
            for key, (dtype, shape) in EXPOSE_LAYOUT.items():
                a = z[key]
                assert a.dtype == np.dtype(dtype) and a.shape == shape, (key, a.dtype, a.shape)
            try:
                z["v_shaped"]
                raise AssertionError("v_shaped should need allow_pickle")
            except ValueError:
                pass
            d = {k: z[k] for k in EXPOSE_LAYOUT}
        assert frame < truth["frames"], (folder, truth["frames"])
        assert np.all(d["vertices"] == 0)
        assert np.allclose(d["full_pose"][1:22], d["body_pose"], atol=0)
        assert np.allclose(d["full_pose"][25:40], d["left_hand_pose"], atol=0)
        seen.setdefault(frame, []).append((idx, d))
    if exact:
        check_expose_exact(row, truth, seen)
    return sum(len(v) for v in seen.values())


def check_expose_exact(row, truth, seen):
    """No corruption: every detection equals an actor of the truth, in actor order."""
    F = 1050.0  # camera.focal_px of the test config (the default).
    W, H = 1920.0, 1080.0
    for frame, dets in seen.items():
        assert len(dets) == truth["actors"], (row["name"], frame, len(dets))
        for person, (_, d) in enumerate(sorted(dets, key=lambda x: x[0])):
            R = truth["R"][frame, person]
            local = d["full_pose"][SMPLX_FROM_SMPLH52]
            assert np.allclose(local[1:], R[1:], atol=2e-5), (row["name"], frame, person)
            assert np.allclose(local[0], row["Rcw"] @ R[0], atol=2e-5)
            assert np.allclose(d["jaw_pose"][0], np.eye(3))
            # ExPose's camera back to the real one (synth/expose_writer.h).
            t, c, f = d["transl"], d["center"], float(d["focal_length_in_px"])
            pelvis = np.array([t[0] + (c[0] - W / 2) * t[2] / f,
                               t[1] + (c[1] - H / 2) * t[2] / f, t[2] * F / f])
            expected = row["Rcw"] @ (truth["root"][frame, person] - row["C"])
            assert np.allclose(pelvis, expected, atol=1e-4), (pelvis, expected)
            # Kinematic joints: the truth's, in camera axes about the pelvis.
            joints = truth["joints"][frame, person]
            camera = (row["Rcw"] @ (joints - joints[0]).T).T
            assert np.allclose(d["joints"][SMPLX_FROM_SMPLH52], camera, atol=1e-4)


def check_vibe(corpus, row, truth, exact):
    path = os.path.join(corpus, row["name"], "vibe_output.pkl")
    with open(path, "rb") as f:
        head = f.read(2)
    out = joblib.load(path)
    assert isinstance(out, dict) and all(isinstance(k, int) for k in out), out.keys()
    assert sorted(out) == list(out) and list(out)[:1] in ([], [1]), list(out)
    total = 0
    for tid, track in out.items():
        assert list(track.keys()) == VIBE_KEYS, list(track.keys())
        n = track["frame_ids"].shape[0]
        total += n
        layout = {"pred_cam": ("<f4", (n, 3)), "orig_cam": ("<f8", (n, 4)),
                  "verts": ("<f4", (n, 6890, 3)), "pose": ("<f4", (n, 72)),
                  "betas": ("<f4", (n, 10)), "joints3d": ("<f4", (n, 49, 3)),
                  "joints2d_img_coord": ("<f4", (n, 49, 2)), "bboxes": ("<f8", (n, 4)),
                  "frame_ids": ("<i8", (n,))}
        for key, (dtype, shape) in layout.items():
            a = track[key]
            assert a.dtype == np.dtype(dtype) and a.shape == shape, (key, a.dtype, a.shape)
        assert track["joints2d"] is None
        assert n < 2 or (track["orig_cam"].flags.f_contiguous and not track["orig_cam"].flags.c_contiguous)
        frames = track["frame_ids"]
        # Frames increase; a gap shorter than vibe.new_track_after_gap stays in the track.
        assert np.all(np.diff(frames) >= 1) and frames[-1] < truth["frames"]
        if exact:
            assert np.all(np.diff(frames) == 1)
        assert n >= 25
        if exact:
            person = tid - 1
            R = truth["R"][frames, person]
            pose = rodrigues(track["pose"].astype(np.float64).reshape(n, 24, 3))
            assert np.allclose(pose[:, 1:22], R[:, 1:22], atol=1e-4)
            assert np.allclose(pose[:, 0], np.einsum("ij,njk->nik", row["Rcw"], R[:, 0]), atol=1e-4)
            assert np.allclose(pose[:, 22:], np.eye(3))
            root = (row["Rcw"] @ (truth["root"][frames, person] - row["C"]).T).T
            sx = track["orig_cam"][:, 0]
            assert np.allclose(2 * 1050.0 / (sx * 1920.0), root[:, 2], atol=1e-6)
            assert np.allclose(track["orig_cam"][:, 2:], root[:, :2], atol=1e-6)
            # SPIN's right shoulder (row 2) is SMPL joint 17.
            j = truth["joints"][frames, person]
            rs = np.einsum("ij,nj->ni", row["Rcw"], j[:, 17] - j[:, 0])
            assert np.allclose(track["joints3d"][:, 2], rs, atol=1e-4)
    return total, head


def main():
    corpus, fmt, exact = sys.argv[1], sys.argv[2], sys.argv[3] == "1"
    truth = load_truth(os.path.join(corpus, "truth.h5"))
    rows = read_manifest(os.path.join(corpus, "manifest.csv"))
    assert [r["name"] for r in rows] == list(truth), "manifest and truth disagree"
    detections = 0
    heads = set()
    for row in rows:
        t = truth[row["name"]]
        assert int(row["frames"]) == t["frames"] and int(row["actors"]) == t["actors"]
        assert np.all(t["valid"][:, :t["actors"]] == 1)
        if fmt == "expose":
            n = check_expose(corpus, row, t, exact)
            assert n == int(row["detections"])
        else:
            n, head = check_vibe(corpus, row, t, exact)
            heads.add(head)
            # VIBE drops tracks under 25 frames, so it may hold fewer.
            assert n <= int(row["detections"])
        if exact:
            assert int(row["detections"]) == t["frames"] * t["actors"], row["name"]
        else:
            missing = sum(last - first + 1 for _, first, last in row["gaps"])
            assert int(row["detections"]) >= t["frames"] * t["actors"] - missing
        detections += n
    print("ok %s: %d sequences, %d detections, file heads %s" %
          (fmt, len(rows), detections, sorted(h.hex() for h in heads)))


if __name__ == "__main__":
    sys.exit(main())
