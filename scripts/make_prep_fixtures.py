#!/usr/bin/python3
"""Writes the estimator adapters' fixtures with the real producers (NumPy, joblib, scipy).

Run with Debian's interpreter (numpy 1.24, joblib 1.2, scipy), from the repo root:
    /usr/bin/python3 scripts/make_prep_fixtures.py

Deterministic: no random numbers; every value follows a formula below, which
tests/prep/{expose_reader,vibe_reader,body_model}_test.cc repeat to check what
the C++ readers return. What each file is:

  tests/fixtures/expose/S001C002P003R001A010/<image>_<idx:03d>/<image>_<idx:03d>_params.npz
      What ExPose's demo (--save-params) writes, one np.savez_compressed archive
      per detection, with every key, dtype and shape of PROTOCOL.md §2 (127-row
      joints, 10475 zero vertices, a 0-d object v_shaped holding None).
      <image> = S001C002P003R001A010_frame_<frame:06d>.jpg; frames 0, 1, 2 with
      people [0], [0, 1], [0], so idx 000..003. Person p in frame t:
        full_pose[j] = Rodrigues(expose_aa(p, t, j)), j = 0..54, and
        global_orient / body_pose / hand poses / jaw_pose are its slices;
        joints[j] = expose_joint(p, j), j = 0..126;
        transl = (0.05 + 0.4 p, 0.2 - 0.01 t, 14 + 0.5 t) float64;
        center = (900 + 200 p + 10 t, 500 + 5 t) float32;
        focal_length_in_px = 5000; betas[i] = 0.1 i - 0.3 p.
  tests/fixtures/vibe/vibe_output.pkl, vibe_output_zlib3.pkl
      joblib.dump (and joblib.dump(compress=3), i.e. zlib level 3) of VIBE's
      output dict with two tracks: id 1 (frames 0..3, orig_cam Fortran-ordered
      as VIBE's np.vstack(...).T gives it) and id 3 (frames 1, 2, 4, orig_cam
      C-ordered); verts has shape (N, 0, 3) to stay small. Track k, row i:
        pose[i, 3j:3j+3] = vibe_aa(k, i, j), j = 0..23;
        joints3d[i, r] = vibe_joint(k, i, r), r = 0..48;
        orig_cam[i] = (0.4 + 0.02 i + 0.05 k, same * 1920 / 1080, 0.1 i - 0.2, 0.3 - 0.05 k);
        bboxes[i] = (800 + 10 i + 50 k, 540 - 5 i, 300 + k, 300 + k);
        betas[i, b] = 0.01 b + 0.1 k - 0.02 i.
  tests/fixtures/body_model/tiny_smplx.npz
      A fake 55-joint SMPL-X-style model with V = 60 vertices and S = 10 shape
      directions (np.savez, float64, kintree_table int64 with the root's parent
      stored as 4294967295 like SMPL-X files):
        v_template[i] = (0.01 i, 0.02 (i % 13) - 0.1, -0.005 i);
        shapedirs[i, c, s] = 0.001 (i + 1) (c + 1) (-1)^s / (s + 1);
        J_regressor[j] = 0.5 at vertices j and 55 + j % 5, else 0 (each rest
        joint is the mean of those two shaped vertices); plus f and weights.
  tests/fixtures/body_model/sparse_jreg.npz
      The same model with J_regressor a scipy.sparse.csc_matrix (np.savez makes
      it a 0-d object array, as in pickle-converted SMPL files): must be
      rejected with advice to convert it to a dense array.
  tests/fuzz/corpus/fuzz_expose_params/<sha1>
      Seeds for tests/fuzz/fuzz_expose_params.cc: small archives with only the
      keys the reader uses (np.savez and np.savez_compressed, with full_pose or
      with its parts, with a batch axis) and one complete fixture file.
"""

import hashlib
import io
import os
import shutil

import joblib
import numpy as np
import scipy.sparse

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "fixtures")

SMPLX_PARENTS = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 15, 15,
                 15, 20, 25, 26, 20, 28, 29, 20, 31, 32, 20, 34, 35, 20, 37, 38, 21, 40, 41, 21,
                 43, 44, 21, 46, 47, 21, 49, 50, 21, 52, 53]


def rodrigues(aa):
    aa = np.asarray(aa, dtype=np.float64)
    theta = np.linalg.norm(aa)
    if theta < 1e-12:
        return np.eye(3)
    k = aa / theta
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(theta) * K + (1 - np.cos(theta)) * K @ K


def expose_aa(p, t, j):
    return [0.02 * j - 0.5, 0.3 * np.sin(j + t), 0.1 * (p + 1)]


def expose_joint(p, j):
    return [0.01 * (j - 27), 0.02 * ((j % 11) - 5), 0.001 * j + 0.1 * p]


def vibe_aa(k, i, j):
    return [0.03 * j - 0.4, 0.2 * np.cos(j + i), 0.05 * k]


def vibe_joint(k, i, r):
    return [0.01 * r - 0.2 + 0.05 * i, 0.02 * (r % 7) - 0.1, 0.003 * r + 0.01 * k]


def write_expose():
    video = "S001C002P003R001A010"
    out = os.path.join(ROOT, "expose", video)
    shutil.rmtree(out, ignore_errors=True)
    idx = 0
    for t, people in enumerate([[0], [0, 1], [0]]):
        for p in people:
            image = "%s_frame_%06d.jpg" % (video, t)
            fname = "%s_%03d" % (image, idx)
            idx += 1
            full = np.stack([rodrigues(expose_aa(p, t, j)) for j in range(55)]).astype(np.float32)
            joints = np.array([expose_joint(p, j) for j in range(127)], dtype=np.float32)
            transl = np.array([0.05 + 0.4 * p, 0.2 - 0.01 * t, 14.0 + 0.5 * t], dtype=np.float64)
            center = np.array([900 + 200 * p + 10 * t, 500 + 5 * t], dtype=np.float32)
            f = 5000.0
            folder = os.path.join(out, fname)
            os.makedirs(folder)
            # Keys in ExPose demo.py's order: the final stage's outputs, then
            # weak_persp_to_blender's camera.
            np.savez_compressed(
                os.path.join(folder, fname + "_params.npz"),
                fname=np.array(fname),
                global_orient=full[0:1],
                body_pose=full[1:22],
                left_hand_pose=full[25:40],
                right_hand_pose=full[40:55],
                jaw_pose=full[22:23],
                betas=np.array([0.1 * i - 0.3 * p for i in range(10)], dtype=np.float32),
                expression=np.zeros(10, dtype=np.float32),
                full_pose=full,
                joints=joints,
                vertices=np.zeros((10475, 3), dtype=np.float32),
                proj_joints=(joints[:, :2] * 0.1).astype(np.float32),
                v_shaped=np.array(None, dtype=object),
                shift_x=np.array(-(center[0] / 1920 - 0.5)),
                shift_y=np.array((center[1] - 540.0) / 1920),
                transl=transl,
                focal_length_in_mm=np.array(f / 1920 * 36),
                focal_length_in_px=np.array(f),
                center=center,
                sensor_width=np.array(36),
            )


def vibe_track(k, frames, fortran):
    n = len(frames)
    pose = np.array([[c for j in range(24) for c in vibe_aa(k, i, j)] for i in range(n)],
                    dtype=np.float32)
    joints3d = np.array([[vibe_joint(k, i, r) for r in range(49)] for i in range(n)],
                        dtype=np.float32)
    cam = []
    for i in range(n):
        s = 0.4 + 0.02 * i + 0.05 * k
        cam.append([s, s * 1920 / 1080, 0.1 * i - 0.2, 0.3 - 0.05 * k])
    orig_cam = np.array(cam, dtype=np.float64)
    if fortran:
        # VIBE stacks per-frame cameras column-wise and transposes.
        orig_cam = np.vstack([orig_cam[:, c] for c in range(4)]).T
        assert orig_cam.flags.f_contiguous and not orig_cam.flags.c_contiguous
    return {
        "pred_cam": np.array([[1.0, 0.01 * i, -0.01 * i] for i in range(n)], dtype=np.float32),
        "orig_cam": orig_cam,
        "verts": np.zeros((n, 0, 3), dtype=np.float32),
        "pose": pose,
        "betas": np.array([[0.01 * b + 0.1 * k - 0.02 * i for b in range(10)] for i in range(n)],
                          dtype=np.float32),
        "joints3d": joints3d,
        "joints2d": None,
        "joints2d_img_coord": (joints3d[:, :, :2] * 100).astype(np.float32),
        "bboxes": np.array([[800 + 10 * i + 50 * k, 540 - 5 * i, 300 + k, 300 + k]
                            for i in range(n)], dtype=np.float64),
        "frame_ids": np.array(frames, dtype=np.int64),
    }


def write_vibe():
    out = os.path.join(ROOT, "vibe")
    os.makedirs(out, exist_ok=True)
    results = {1: vibe_track(1, [0, 1, 2, 3], True), 3: vibe_track(3, [1, 2, 4], False)}
    joblib.dump(results, os.path.join(out, "vibe_output.pkl"))
    joblib.dump(results, os.path.join(out, "vibe_output_zlib3.pkl"), compress=3)


def tiny_model():
    V, S, K = 60, 10, 55
    v_template = np.array([[0.01 * i, 0.02 * (i % 13) - 0.1, -0.005 * i] for i in range(V)])
    shapedirs = np.zeros((V, 3, S))
    for i in range(V):
        for c in range(3):
            for s in range(S):
                shapedirs[i, c, s] = 0.001 * (i + 1) * (c + 1) * (-1) ** s / (s + 1)
    J = np.zeros((K, V))
    for j in range(K):
        J[j, j] += 0.5
        J[j, 55 + j % 5] += 0.5
    kintree = np.array([[4294967295] + SMPLX_PARENTS[1:], list(range(K))], dtype=np.int64)
    return {
        "v_template": v_template,
        "shapedirs": shapedirs,
        "J_regressor": J,
        "kintree_table": kintree,
        "f": np.array([[i, (i + 1) % V, (i + 2) % V] for i in range(V)], dtype=np.int64),
        "weights": np.abs(J.T),
    }


def write_body_model():
    out = os.path.join(ROOT, "body_model")
    os.makedirs(out, exist_ok=True)
    m = tiny_model()
    np.savez(os.path.join(out, "tiny_smplx.npz"), **m)
    m["J_regressor"] = scipy.sparse.csc_matrix(m["J_regressor"])
    np.savez(os.path.join(out, "sparse_jreg.npz"), **m)


def write_fuzz_seeds():
    out = os.path.join(ROOT, "..", "fuzz", "corpus", "fuzz_expose_params")
    shutil.rmtree(out, ignore_errors=True)
    os.makedirs(out)
    full = np.stack([rodrigues(expose_aa(0, 0, j)) for j in range(55)]).astype(np.float32)
    keys = {
        "full_pose": full,
        "joints": np.array([expose_joint(0, j) for j in range(55)], dtype=np.float32),
        "transl": np.array([0.05, 0.2, 14.0]),
        "center": np.array([900, 500], dtype=np.float32),
        "focal_length_in_px": np.array(5000.0),
        "betas": np.zeros(10, dtype=np.float32),
    }
    parts = dict(keys)
    del parts["full_pose"]
    parts.update(global_orient=full[0:1], body_pose=full[1:22], left_hand_pose=full[25:40],
                 right_hand_pose=full[40:55])
    batched = {k: v[None] for k, v in keys.items()}
    seeds = []
    for arrays in (keys, parts, batched):
        for save in (np.savez, np.savez_compressed):
            buf = io.BytesIO()
            save(buf, **arrays)
            seeds.append(buf.getvalue())
    video = os.path.join(ROOT, "expose", "S001C002P003R001A010")
    name = "S001C002P003R001A010_frame_000000.jpg_000"
    with open(os.path.join(video, name, name + "_params.npz"), "rb") as f:
        seeds.append(f.read())
    for data in seeds:
        with open(os.path.join(out, hashlib.sha1(data).hexdigest()), "wb") as f:
            f.write(data)


if __name__ == "__main__":
    write_expose()
    write_vibe()
    write_body_model()
    write_fuzz_seeds()
