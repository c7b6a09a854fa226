#!/usr/bin/python3
"""Recomputes a `dsag metrics score` run with NumPy/SciPy from its --dump folder.

The dump holds the prepared joints, the classifier's features and logits and
every replication's draws; this script applies the reference formulas of
tests/metrics/reference.py (skelemoa/dsag MMD, pytorch-fid, action-to-motion
diversity) to them and compares each replication and summary of metrics.json.
Prints one JSON object: {"ok": bool, "worst_relative": float, "problems": [...]}.

usage: score_reference.py DUMP_DIR METRICS_JSON
"""
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "metrics"))
import reference  # noqa: E402


def main():
    dump, metrics_path = sys.argv[1], sys.argv[2]
    m = json.load(open(metrics_path))
    p = m["protocol"]
    load = lambda name: np.load(os.path.join(dump, name))
    real_j, gen_j = load("real_joints.npy").astype(np.float64), load("generated_joints.npy").astype(np.float64)
    real_c, gen_c = load("real_classes.npy"), load("generated_classes.npy")
    draws = np.load(os.path.join(dump, "draws.npz"))
    with_clf = p["with_classifier"]
    if with_clf:
        real_f = load("real_features.npy").astype(np.float64)
        gen_f = load("generated_features.npy").astype(np.float64)
        gen_l, gen_t = load("generated_logits.npy"), load("generated_target.npy")
        real_l, real_t = load("real_logits.npy"), load("real_target.npy")
    scored = draws["real_scored"]
    problems = []
    worst = [0.0]

    def check(what, ours, theirs, tol=1e-6):
        rel = abs(ours - theirs) / max(abs(theirs), 1e-12)
        worst[0] = max(worst[0], rel if abs(ours - theirs) > 1e-12 else 0.0)
        if abs(ours - theirs) > tol * max(abs(theirs), 1e-9) and abs(ours - theirs) > 1e-12:
            problems.append("%s: dsag %.17g, reference %.17g" % (what, ours, theirs))

    if with_clf:
        mu_r, sigma_r = np.mean(real_f[scored], axis=0), np.cov(real_f[scored], rowvar=False)
        acc_real = float(np.mean(np.argmax(real_l[scored], axis=1) == real_t[scored]))
        check("real_accuracy", m["real_accuracy"], acc_real)

    class_fid = {}  # class index -> per-replication FIDs (classes with more samples than dimensions)
    per_rep = {k: [] for k in ("mmd_a", "mmd_s", "fid", "diversity", "multimodality", "accuracy")}
    for r, rep in enumerate(m["replications"]):
        mg, mr = draws["mmd_generated_%d" % r], draws["mmd_real_%d" % r]
        # skelemoa/dsag pools the classes: one MMD over all the pairs.
        assert p["mmd_variant"] == "dsag"
        a = reference.dsag_mmd_function(gen_j[mg], real_j[mr], None, mode="MMDA")
        s = reference.dsag_mmd_function(gen_j[mg], real_j[mr], None, mode="MMDS")
        check("replication %d mmd_a" % r, rep["mmd_a"], a)
        check("replication %d mmd_s" % r, rep["mmd_s"], s)
        per_rep["mmd_a"].append(a)
        per_rep["mmd_s"].append(s)
        if not with_clf:
            continue
        g = draws["generated_%d" % r]
        x = gen_f[g]
        fid, _ = reference.calculate_frechet_distance(mu_r, sigma_r, np.mean(x, axis=0),
                                                      np.cov(x, rowvar=False))
        check("replication %d fid" % r, rep["fid"], float(fid), tol=1e-5)
        per_rep["fid"].append(float(fid))
        for c in m["classes"]:
            if c["fid_rank_deficient"]:
                continue
            k = c["index"]
            xr, xg = real_f[scored][real_c[scored] == k], x[gen_c[g] == k]
            f_c, _ = reference.calculate_frechet_distance(
                np.mean(xr, axis=0), np.cov(xr, rowvar=False), np.mean(xg, axis=0),
                np.cov(xg, rowvar=False))
            class_fid.setdefault(k, []).append(float(f_c))
        acc = float(np.mean(np.argmax(gen_l[g], axis=1) == gen_t[g]))
        check("replication %d accuracy" % r, rep["accuracy"], acc)
        per_rep["accuracy"].append(acc)
        seed = (p["seed"] + r) % 2**32
        ds = {}
        for side, feats, rows, classes in (("gen", gen_f, g, gen_c), ("real", real_f, scored, real_c)):
            present = sorted(set(classes[rows].tolist()))
            compact = np.array([present.index(c) for c in classes[rows]])
            np.random.seed(seed)
            d, mm = reference.calculate_diversity_multimodality(
                feats[rows], compact, len(present), p["diversity_pairs"], p["multimodality_pairs"])
            check("replication %d diversity_%s" % (r, side), rep["diversity_" + side], float(d))
            check("replication %d multimodality_%s" % (r, side), rep["multimodality_" + side],
                  float(mm))
            ds[side] = (float(d), float(mm))
        per_rep["diversity"].append(abs(ds["gen"][0] - ds["real"][0]))
        per_rep["multimodality"].append(abs(ds["gen"][1] - ds["real"][1]))

    for c in m["classes"]:
        if c["index"] in class_fid:
            check("class %s fid" % c["name"], c["fid"], float(np.mean(class_fid[c["index"]])), tol=1e-5)
    R = len(m["replications"])
    for name, values in per_rep.items():
        if not values:
            if name in m["summary"]:
                problems.append("summary has %s, the reference none" % name)
            continue
        v = np.array(values)
        sigma = float(np.std(v))  # population, as action-to-motion
        half = 1.96 * sigma / np.sqrt(R) if p["interval"] == "standard_error" else 1.96 * sigma**2
        check("summary %s mean" % name, m["summary"][name]["mean"], float(np.mean(v)), tol=1e-5)
        # The half-width of a near-constant metric is dominated by rounding: compare absolutely.
        if abs(m["summary"][name]["half_width"] - half) > 1e-6 * max(1.0, abs(float(np.mean(v)))):
            problems.append("summary %s half_width: dsag %.17g, reference %.17g" %
                            (name, m["summary"][name]["half_width"], half))
    print(json.dumps({"ok": not problems, "worst_relative": worst[0], "problems": problems[:20],
                      "replications": R, "classes_fid_checked": len(class_fid)}))


if __name__ == "__main__":
    main()
