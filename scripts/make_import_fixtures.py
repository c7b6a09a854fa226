#!/usr/bin/python3
"""Writes the fixtures of `dsag import` with the real producers (NumPy, pickle).

Run with Debian's interpreter (numpy 1.24), from the repo root:
    /usr/bin/python3 scripts/make_import_fixtures.py

Deterministic: no random numbers; every value follows a formula below. Beside
each input it writes what a reader must make of it, computed here with NumPy
(an independent restatement of the rules in prep/import.h), which
tests/prep/import_test.cc compares against:

  tests/fixtures/import/ntu/S001C002P003R001A050.skeleton   (LF line ends)
  tests/fixtures/import/ntu/S017C001P008R002A001.skeleton   (CRLF line ends)
  tests/fixtures/import/ntu/S002C003P004R001A002.skeleton   (0 frames: a reject)
      NTU RGB+D Kinect v2 text as the dataset ships it: frame count; per frame
      a body count, per body the 10-value body line, "25" and 25 lines of 12
      values, numbers as '%.7g'. A050 (two actors): bodies X (large motion),
      Y (some motion), Z (3 frames: noise); A001: P (arm waving, from frame 2),
      Q (almost still, every frame), and frames 5 and 6 with no body.
  tests/fixtures/import/ntu_expected.npz
      per file stem: <stem>_joints (T, P, 25, 3) after the turn to y up
      (x, y, z) -> (-x, y, -z), <stem>_valid (T, P), <stem>_ids (P,) str.
  tests/fixtures/import/amass/CMU/01/01_01_poses.npz   (SMPL+H release)
  tests/fixtures/import/amass/CMU/01/shape.npz         (betas + gender: not motion)
  tests/fixtures/import/amass/KIT/3/walk_stageii.npz   (SMPL-X release, with an
      object member stageii_debug_details as MoSh++ writes, never to be read)
      np.savez with AMASS's keys, dtypes and shapes (poses float64, 0-d
      mocap_framerate / mocap_frame_rate, 0-d unicode gender).
  tests/fixtures/import/amass_expected.npz
      FK joints (T, 52, 3) of both files with the body model
      tests/fixtures/body_model/tiny_smplx.npz (rest joints from the betas,
      root = trans + rest pelvis, turned z up -> y up by (x, y, z) -> (x, z, -y)).
  tests/fixtures/import/humanact12poses.pkl
      pickle.dump (protocol 4) of ACTOR's dict: poses list of (T, 72) float32,
      joints3D list of (T, 24, 3) float32 (FK of the poses in a y-down camera
      frame), y list of Python ints; three sequences.
  tests/fixtures/import/humanact12_expected.npz
      joints_<i> (T, 24, 3): joints3D turned y-down -> y-up ((x, y, z) -> (x, -y, -z)).
  tests/fixtures/import/data_3d_h36m.npz
      What VideoPose3D's data/prepare_data_h36m.py writes: np.savez_compressed
      with positions_3d = a dict subject -> action -> (T, 32, 3) float32 metres,
      world frame z up, stored by NumPy as a pickled 0-d object array. S1 has
      "Directions 1", "TakingPhoto" and "Walking"; S9 "WalkDog 1"; S11 "Dance"
      (no such action: a reject).
  tests/fixtures/import/h36m_expected.npz
      <subject>__<action> (T, 32, 3): the positions turned z up -> y up.
  tests/fixtures/import/uestc/vibe_cache_refined.pkl, uestc/info/*.txt
      ACTOR's UESTC folder: pickle.dump (protocol 4) of {"pose": [(T,72)
      float32], "joints3d": [(T,49,3) float32], "orig_cam": [(T,4) float32]}
      with VIBE's y-down camera frame (the root turned 180 degrees about x),
      and info/names.txt (a<action>_d<view>_p<subject>_c<side>_color.avi),
      num_frames_min.txt (fewer frames than the poses for the first video),
      action_classes.txt (40 names). Videos: a0_d1_p001_c1 (side 1),
      a5_d3_p003_c2 (side 2: turned by -3 * 45 degrees about y),
      a12_d8_p002_c2 (view 8 of side 2: left out).
  tests/fixtures/import/babel/train.json, babel/val.json
      BABEL's layout (json.dump of entries keyed by babel_sid): 7001 labels the
      SMPL+H file by frame_ann (feat_p with AMASS's doubled folder
      "CMU/CMU/01/..."): walk 0-0.04 s, [t pose, clap] 0.04-0.1 s, a
      "transition" (no category), [jump] 0.2-0.3 s (past the 0.1 s of motion);
      7002 (val) labels the SMPL-X file by seq_ann [stand]; 7003 names a file
      that is not there.
  tests/fixtures/import/uestc_expected.npz
      <name>_root (T, 3): ACTOR's get_trans_from_vibe(use_z=True) (its get_z
      with the joints3d), turned like the poses; <name>_orient (T, 3, 3):
      y-down -> y-up turn @ view turn @ the file's root rotation.
"""

import os
import pickle

import numpy as np

OUT = "tests/fixtures/import"


def rodrigues(aa):
    t = np.linalg.norm(aa)
    if t < 1e-12:
        return np.eye(3)
    k = aa / t
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(t) * K + (1 - np.cos(t)) * K @ K


def fk(parents, rots, offsets, root):
    """rots (J,3,3) local, offsets (J,3), root (3,) -> joints (J,3)."""
    J = len(parents)
    G = [None] * J
    x = np.zeros((J, 3))
    for j in range(J):
        p = parents[j]
        if p < 0:
            G[j] = rots[j]
            x[j] = root
        else:
            G[j] = G[p] @ rots[j]
            x[j] = x[p] + G[p] @ offsets[j]
    return x


# ---------------------------------------------------------------- NTU Kinect
# Kinect v2 joints (0-based SpineBase..) standing, camera space, metres.
KINECT_REST = np.array([
    [0.00, 0.00, 0], [0.00, 0.30, 0], [0.00, 0.55, 0], [0.00, 0.70, 0],
    [-0.18, 0.50, 0], [-0.25, 0.25, 0], [-0.28, 0.02, 0], [-0.29, -0.05, 0],
    [0.18, 0.50, 0], [0.25, 0.25, 0], [0.28, 0.02, 0], [0.29, -0.05, 0],
    [-0.09, -0.02, 0], [-0.10, -0.45, 0], [-0.10, -0.85, 0], [-0.10, -0.90, 0.08],
    [0.09, -0.02, 0], [0.10, -0.45, 0], [0.10, -0.85, 0], [0.10, -0.90, 0.08],
    [0.00, 0.50, 0], [-0.30, -0.12, 0], [-0.26, -0.06, 0.03], [0.30, -0.12, 0],
    [0.26, -0.06, 0.03]])


def body_pose(base_x, t, wave, sway):
    j = KINECT_REST.copy()
    j[:, 0] += base_x + sway * np.sin(0.3 * t)
    j[:, 2] += 3.0 + 0.01 * t
    # Left forearm and hand swing up and down.
    for k in (6, 7, 21, 22):
        j[k, 1] += wave * np.sin(0.7 * t)
    return j


def fmt(v):
    return "%.7g" % v


def write_skeleton(path, frames, crlf):
    """frames: list of lists of (body_id, joints (25,3))."""
    nl = "\r\n" if crlf else "\n"
    lines = [str(len(frames))]
    for bodies in frames:
        lines.append(str(len(bodies)))
        for body_id, joints in bodies:
            lines.append(f"{body_id} 0 1 1 1 1 0 0.02764709 -0.05745083 2")
            lines.append("25")
            for k, (x, y, z) in enumerate(joints):
                depth = (256 + 300 * x / z, 212 - 300 * y / z)
                color = (960 + 1000 * x / z, 540 - 1000 * y / z)
                lines.append(" ".join(fmt(v) for v in (x, y, z, depth[0], depth[1], color[0], color[1],
                                                        0.9508213, 0.03270987, -0.2649325, -0.1559449)) +
                             " " + ("2" if k % 7 else "1"))
    with open(path, "w", newline="") as f:
        f.write(nl.join(lines) + nl)


def parsed(j):
    return np.array([[float(fmt(v)) for v in row] for row in j])


def expected_bodies(frames, count, min_frames=11):
    """The rule of prep/ntu_skeleton.h SelectBodies, restated."""
    order, data = [], {}
    for f, bodies in enumerate(frames):
        for body_id, joints in bodies:
            if body_id not in data:
                order.append(body_id)
                data[body_id] = ([], [])
            data[body_id][0].append(f)
            data[body_id][1].append(parsed(joints))
    longest = max(len(d[0]) for d in data.values())
    keep = [b for b in order if len(data[b][0]) >= min(min_frames, longest)]
    motion = {b: sum(np.stack(data[b][1])[:, :, c].std() for c in range(3)) for b in keep}
    keep.sort(key=lambda b: -motion[b])  # stable: ties keep first appearance
    keep = keep[:count]
    used = sorted(set(f for b in keep for f in data[b][0]))
    T, P = len(used), len(keep)
    joints = np.zeros((T, P, 25, 3))
    valid = np.zeros((T, P), np.uint8)
    for p, b in enumerate(keep):
        fr, js = data[b]
        for t, f in enumerate(used):
            k = max([i for i, g in enumerate(fr) if g <= f], default=0)
            valid[t, p] = fr[k] == f
            joints[t, p] = js[k] * np.array([-1, 1, -1])
    return joints, valid, np.array(keep)


def make_ntu():
    os.makedirs(f"{OUT}/ntu", exist_ok=True)
    expected = {}
    # A050, two actors.
    frames = []
    for t in range(16):
        bodies = [("72057594037931101", body_pose(-0.5, t, 0.30, 0.10)),
                  ("72057594037931102", body_pose(0.6, t, 0.05, 0.02))]
        if 4 <= t < 7:
            bodies.append(("72057594037931999", body_pose(1.5, t, 0.5, 0.5)))
        frames.append(bodies)
    stem = "S001C002P003R001A050"
    write_skeleton(f"{OUT}/ntu/{stem}.skeleton", frames, crlf=False)
    j, v, ids = expected_bodies(frames, 2)
    expected[f"{stem}_joints"], expected[f"{stem}_valid"], expected[f"{stem}_ids"] = j, v, ids
    # A001, one actor: the energetic body wins; frames 5, 6 hold no body.
    frames = []
    for t in range(20):
        bodies = []
        if t in (5, 6):
            frames.append(bodies)
            continue
        bodies.append(("72057594037930001", body_pose(0.4, t, 0.01, 0.005)))
        if t >= 2:
            bodies.append(("72057594037930002", body_pose(-0.2, t, 0.40, 0.05)))
        frames.append(bodies)
    stem = "S017C001P008R002A001"
    write_skeleton(f"{OUT}/ntu/{stem}.skeleton", frames, crlf=True)
    j, v, ids = expected_bodies(frames, 1)
    expected[f"{stem}_joints"], expected[f"{stem}_valid"], expected[f"{stem}_ids"] = j, v, ids
    # A sample with no frame (NTU lists such "missing skeletons").
    write_skeleton(f"{OUT}/ntu/S002C003P004R001A002.skeleton", [], crlf=False)
    np.savez(f"{OUT}/ntu_expected.npz", **expected)


# ---------------------------------------------------------------- AMASS
def model_rest_joints(betas):
    m = np.load("tests/fixtures/body_model/tiny_smplx.npz")
    S = m["shapedirs"].shape[2]
    assert not np.any(betas[S:]), "betas beyond the model's shape directions must be 0"
    v = m["v_template"] + m["shapedirs"] @ betas[:S]
    return m["J_regressor"] @ v


SMPLH52_FROM_SMPLX55 = list(range(22)) + list(range(25, 55))
BODY_PARENTS = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19]


def hand_parents(wrist, first):
    out = []
    for finger in range(5):
        base = first + 3 * finger
        out += [wrist, base, base + 1]
    return out


SMPLH52_PARENTS = BODY_PARENTS + hand_parents(20, 22) + hand_parents(21, 37)
ZUP_TO_YUP = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], float)


def amass_pose(t, j, n):
    return np.array([0.05 * np.sin(0.3 * t + j), 0.04 * np.cos(0.2 * t + 2 * j), 0.03 * ((j % 5) - 2)]) \
        + (np.array([1.4, 0.1, 0.2]) if j == 0 else 0)


def amass_expected(poses, trans, betas, joint_of):
    rest55 = model_rest_joints(betas)
    rest = rest55[SMPLH52_FROM_SMPLX55]
    offsets = np.zeros((52, 3))
    for j in range(1, 52):
        offsets[j] = rest[j] - rest[SMPLH52_PARENTS[j]]
    out = []
    for t in range(poses.shape[0]):
        rots = np.stack([rodrigues(poses[t, 3 * joint_of[j]:3 * joint_of[j] + 3]) for j in range(52)])
        rots[0] = ZUP_TO_YUP @ rots[0]
        root = ZUP_TO_YUP @ (trans[t] + rest55[0])
        out.append(fk(SMPLH52_PARENTS, rots, offsets, root))
    return np.stack(out)


def make_amass():
    os.makedirs(f"{OUT}/amass/CMU/01", exist_ok=True)
    os.makedirs(f"{OUT}/amass/KIT/3", exist_ok=True)
    T = 12
    betas = np.zeros(16)
    betas[:10] = [0.1 * (i - 4) for i in range(10)]  # the tiny model has 10 directions
    poses = np.array([[v for j in range(52) for v in amass_pose(t, j, 52)] for t in range(T)])
    trans = np.array([[0.01 * t, 0.02 * t, 0.9] for t in range(T)])
    np.savez(f"{OUT}/amass/CMU/01/01_01_poses.npz", trans=trans, gender=np.array("male"),
             mocap_framerate=np.array(120.0), betas=betas, dmpls=np.zeros((T, 8)), poses=poses)
    np.savez(f"{OUT}/amass/CMU/01/shape.npz", betas=betas, gender=np.array("male"))
    expected = {"CMU/01/01_01_poses": amass_expected(poses, trans, betas, list(range(52)))}
    T = 8
    poses_x = np.array([[v for j in range(55) for v in amass_pose(t, j, 55)] for t in range(T)])
    trans_x = np.array([[0.0, -0.03 * t, 0.95] for t in range(T)])
    np.savez(f"{OUT}/amass/KIT/3/walk_stageii.npz", gender=np.array("female"),
             surface_model_type=np.array("smplx"), mocap_frame_rate=np.array(60.0),
             mocap_time_length=np.array(T / 60.0), betas=betas, trans=trans_x, poses=poses_x,
             root_orient=poses_x[:, :3], pose_body=poses_x[:, 3:66],
             stageii_debug_details=np.array({"stageii_errs": [0.1]}, dtype=object))
    expected["KIT/3/walk_stageii"] = amass_expected(poses_x, trans_x, betas, SMPLH52_FROM_SMPLX55)
    np.savez(f"{OUT}/amass_expected.npz", **{k.replace("/", "__"): v for k, v in expected.items()})


# ---------------------------------------------------------------- HumanAct12
SMPL24_PARENTS = BODY_PARENTS + [20, 21]
SMPL24_OFFSETS = np.array([
    [0, 0, 0], [0.06, -0.09, 0], [-0.06, -0.09, 0], [0, 0.11, -0.02], [0.04, -0.38, 0],
    [-0.04, -0.38, 0], [0, 0.13, 0.02], [-0.01, -0.40, -0.04], [0.01, -0.40, -0.04],
    [0, 0.05, 0.02], [0.03, -0.06, 0.12], [-0.03, -0.06, 0.12], [0, 0.21, -0.03],
    [0.08, 0.12, -0.01], [-0.08, 0.12, -0.01], [0, 0.09, 0.05], [0.12, 0.04, -0.02],
    [-0.12, 0.04, -0.02], [0.26, -0.01, -0.02], [-0.26, -0.01, -0.02], [0.25, 0.01, 0],
    [-0.25, 0.01, 0], [0.08, -0.01, -0.01], [-0.08, -0.01, -0.01]])
YUP_TO_YDOWN = np.array([[1, 0, 0], [0, -1, 0], [0, 0, -1]], float)  # its own inverse


def make_humanact12():
    poses, joints, ys, expected = [], [], [], {}
    for i, (T, y) in enumerate([(14, 1), (9, 4), (11, 10)]):
        p = np.array([[v for j in range(24) for v in amass_pose(t + 3 * i, j, 24) * (0.2 if j == 0 else 1)]
                      for t in range(T)], np.float32)
        # Camera frame, y down: the pose's root turned too, as a camera sees it.
        js = []
        for t in range(T):
            rots = np.stack([rodrigues(p[t, 3 * j:3 * j + 3].astype(float)) for j in range(24)])
            up = fk(SMPL24_PARENTS, rots, SMPL24_OFFSETS, np.array([0.1 * i, 0.9, 3.0 + 0.02 * t]))
            js.append(up)
        js = np.stack(js)
        expected[f"joints_{i}"] = js.astype(np.float32).astype(float)
        cam = (js @ YUP_TO_YDOWN.T).astype(np.float32)
        # The pose's global orientation in the same camera frame.
        for t in range(T):
            R = YUP_TO_YDOWN @ rodrigues(p[t, :3].astype(float))
            ang = np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))
            axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / (2 * np.sin(ang))
            p[t, :3] = (axis * ang).astype(np.float32)
        poses.append(p)
        joints.append(cam)
        ys.append(y)
    # Expected joints: the y-up FK (the camera frame turned back).
    with open(f"{OUT}/humanact12poses.pkl", "wb") as f:
        pickle.dump({"poses": poses, "joints3D": joints, "y": ys}, f, protocol=4)
    np.savez(f"{OUT}/humanact12_expected.npz", **expected)


# ---------------------------------------------------------------- Human3.6M
H36M_PARENTS = [-1, 0, 1, 2, 3, 4, 0, 6, 7, 8, 9, 0, 11, 12, 13, 14, 12, 16, 17, 18, 19, 20, 19, 22,
                12, 24, 25, 26, 27, 28, 27, 30]


def h36m_rest():
    """A standing 32-joint skeleton, y up (metres, child minus parent)."""
    off = np.zeros((32, 3))
    for side, sign in ((1, -1), (6, 1)):  # right leg (x < 0), left leg
        off[side] = [0.13 * sign, 0, 0]
        off[side + 1] = [0, -0.45, 0]
        off[side + 2] = [0, -0.44, 0]
        off[side + 3] = [0, -0.05, 0.14]
        off[side + 4] = [0, 0, 0.05]
    off[11] = [0, 0.23, 0]
    off[12] = [0, 0.25, 0]
    off[13] = [0, 0.12, 0.02]
    off[14] = [0, 0.10, 0]
    off[15] = [0, 0.10, 0]
    for base, sign in ((16, 1), (24, -1)):
        off[base] = [0, 0, 0]  # H3.6M's collar joints sit on the thorax
        off[base + 1] = [0.16 * sign, 0, 0]
        off[base + 2] = [0.28 * sign, 0, 0]
        off[base + 3] = [0.25 * sign, 0, 0]
        off[base + 4] = [0.03 * sign, 0, 0.03]
        off[base + 5] = [0, 0, 0]
        off[base + 6] = [0.08 * sign, 0, 0]
        off[base + 7] = [0, 0, 0]
    return off


def make_h36m():
    off = h36m_rest()
    YUP_TO_ZUP = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], float)  # inverse of (x, z, -y)
    data, expected = {}, {}
    for subject, action, T in [("S1", "Directions 1", 6), ("S1", "TakingPhoto", 4), ("S1", "Walking", 5),
                               ("S9", "WalkDog 1", 7), ("S11", "Dance", 3)]:
        frames = []
        for t in range(T):
            x = np.zeros((32, 3))
            for j in range(32):
                p = H36M_PARENTS[j]
                if p < 0:
                    x[j] = [0.1 * t, 0.93, 0.01 * len(action)]
                else:
                    bend = np.array([0, 0.02 * np.sin(t + j), 0.01 * j % 3 * 0.01])
                    x[j] = x[p] + off[j] + (bend if j in (18, 19, 26, 27) else 0)
            frames.append(x)
        yup = np.stack(frames).astype(np.float32)
        data.setdefault(subject, {})[action] = (yup.astype(float) @ YUP_TO_ZUP.T).astype(np.float32)
        expected[f"{subject}__{action}"] = yup
    np.savez_compressed(f"{OUT}/data_3d_h36m.npz", positions_3d=data)
    np.savez(f"{OUT}/h36m_expected.npz", **expected)


# ---------------------------------------------------------------- UESTC
def get_z(cam_s, cam_pos, joints, img_size, flength):
    """ACTOR's src/datasets/uestc.py get_z, restated."""
    joints_orth_target = (cam_s * (joints[:, :2] + cam_pos) + 1) * 0.5 * img_size
    height3d = np.linalg.norm(np.max(joints[:, :2], axis=0) - np.min(joints[:, :2], axis=0))
    height2d = np.linalg.norm(np.max(joints_orth_target, axis=0) - np.min(joints_orth_target, axis=0))
    return float(flength * (height3d / height2d))


def rot_y(theta):
    c, s_ = np.cos(theta), np.sin(theta)
    return np.array([[c, 0, s_], [0, 1, 0], [-s_, 0, c]])


def make_uestc():
    os.makedirs(f"{OUT}/uestc/info", exist_ok=True)
    videos = [("a0_d1_p001_c1_color.avi", 7, 6), ("a5_d3_p003_c2_color.avi", 5, 5),
              ("a12_d8_p002_c2_color.avi", 5, 5)]
    poses, joints, cams, expected = [], [], [], {}
    FLIP = np.diag([1.0, -1.0, -1.0])  # y down <-> y up
    for v, (name, T, used) in enumerate(videos):
        p = np.array([[val for j in range(24) for val in amass_pose(t + v, j, 24) * (0.3 if j == 0 else 1)]
                      for t in range(T)])
        for t in range(T):  # the root as a camera sees a standing person: turned about x
            R = FLIP @ rodrigues(p[t, :3])
            ang = np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))
            axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / (2 * np.sin(ang))
            p[t, :3] = axis * ang
        p = p.astype(np.float32)
        j3d = np.array([[[0.01 * k + 0.002 * t, 0.02 * (k % 7) - 0.3, 0.1] for k in range(49)]
                        for t in range(T)], np.float32)
        cam = np.array([[0.8 + 0.01 * t, 0.8 + 0.01 * t, 0.05 * t - 0.1, 0.2 - 0.02 * t] for t in range(T)],
                       np.float32)
        poses.append(p)
        joints.append(j3d)
        cams.append(cam)
        side, view = int(name.split("_")[3][1:]), int(name.split("_")[1][1:])
        turn = rot_y(-view * np.pi / 4) if side != 1 else np.eye(3)
        trans = np.array([[cam[t, 2], cam[t, 3], get_z(cam[t, 0], cam[t, 2:4], j3d[t], 540, 500)]
                          for t in range(used)], float)
        trans = trans - trans[0]
        stem = name[:-4]
        expected[f"{stem}_root"] = (FLIP @ turn @ trans.T).T
        expected[f"{stem}_orient"] = np.stack([FLIP @ turn @ rodrigues(p[t, :3].astype(float))
                                               for t in range(used)])
    with open(f"{OUT}/uestc/vibe_cache_refined.pkl", "wb") as f:
        pickle.dump({"pose": poses, "joints3d": joints, "orig_cam": cams}, f, protocol=4)
    with open(f"{OUT}/uestc/info/names.txt", "w") as f:
        f.write("\n".join(v[0] for v in videos) + "\n")
    with open(f"{OUT}/uestc/info/num_frames_min.txt", "w") as f:
        f.write("\n".join(str(v[2]) for v in videos) + "\n")
    with open(f"{OUT}/uestc/info/action_classes.txt", "w") as f:
        f.write("\n".join(f"uestc action {i}" for i in range(40)) + "\n")
    np.savez(f"{OUT}/uestc_expected.npz", **expected)


# ---------------------------------------------------------------- BABEL
def make_babel():
    import json
    os.makedirs(f"{OUT}/babel", exist_ok=True)

    def label(cats, seg, start=None, end=None):
        d = {"act_cat": cats, "proc_label": " ".join(cats or []), "raw_label": "x", "seg_id": seg}
        if start is not None:
            d["start_t"], d["end_t"] = start, end
        return d
    train = {"7001": {"babel_sid": 7001, "feat_p": "CMU/CMU/01/01_01_poses.npz", "dur": 0.1, "url": "",
                      "seq_ann": {"babel_lid": "a", "anntr_id": "b", "mul_act": True,
                                  "labels": [label(["walk"], "s0")]},
                      "frame_ann": {"babel_lid": "c", "anntr_id": "d", "mul_act": True,
                                    "labels": [label(["walk"], "f0", 0.0, 0.04),
                                               label(["t pose", "clap"], "f1", 0.04, 0.1),
                                               label(None, "f2", 0.0, 0.1),
                                               label(["jump"], "f3", 0.2, 0.3)]}},
             "7003": {"babel_sid": 7003, "feat_p": "CMU/CMU/09/09_09_poses.npz", "dur": 2.0, "url": "",
                      "seq_ann": {"labels": [label(["run"], "s9")]}, "frame_ann": None}}
    val = {"7002": {"babel_sid": 7002, "feat_p": "KIT/3/walk_stageii.npz", "dur": 8 / 60, "url": "",
                    "seq_ann": {"labels": [label(["stand"], "s1")]}, "frame_ann": None}}
    json.dump(train, open(f"{OUT}/babel/train.json", "w"), indent=2)
    json.dump(val, open(f"{OUT}/babel/val.json", "w"), indent=2)


if __name__ == "__main__":
    make_babel()
    make_uestc()
    make_h36m()
    make_ntu()
    make_amass()
    make_humanact12()
