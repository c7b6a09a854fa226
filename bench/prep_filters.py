#!/usr/bin/env python3
"""Scores prep's front-facing and contact filters against the defects the
synth corpus planted (its manifest.csv), from the /rejects of a prep output.

  /usr/bin/python3 bench/prep_filters.py front CORPUS/manifest.csv OUT.h5
  /usr/bin/python3 bench/prep_filters.py contact CORPUS/manifest.csv OUT.h5

front:   truth = the sequence has a planted "side_view" defect; predicted =
         rejected as not_front_facing. Run prep with
         filters.front_facing.mode=geometric and filters.contact.enabled=false.
contact: truth = the manifest's contact flag (two-person classes with body
         contact); predicted = rejected as contact. Run prep with
         filters.front_facing.mode=off and classes_select=all.
Sequences rejected for another reason first (too short, gaps, ...) cannot be
scored and are counted apart. Prints one JSON object.
"""
import csv
import json
import sys

import h5py


def text(values):
    return [v.decode() if isinstance(v, bytes) else str(v) for v in values]


def main():
    kind, manifest, out = sys.argv[1], sys.argv[2], sys.argv[3]
    rows = list(csv.DictReader(open(manifest)))
    with h5py.File(out, "r") as f:
        kept = set(text(f["sequences/name"][()]))
        rejects = {}
        for name, reason in zip(text(f["rejects/name"][()]), text(f["rejects/reason"][()])):
            if "/" not in name:  # A whole sequence, not one of its files.
                rejects[name] = reason
    want = "not_front_facing" if kind == "front" else "contact"
    tp = fp = fn = tn = 0
    other = {}
    for r in rows:
        if kind == "front":
            truth = any(d.split(":")[0] == "side_view" for d in r["defects"].split(";") if d)
        else:
            if r["actors"] != "2":
                continue
            truth = r["contact"] == "1"
        name = r["name"]
        if name in kept:
            predicted = False
        elif rejects.get(name) == want:
            predicted = True
        else:
            reason = rejects.get(name, "missing")
            other[reason] = other.get(reason, 0) + 1
            continue
        tp += truth and predicted
        fp += (not truth) and predicted
        fn += truth and not predicted
        tn += (not truth) and not predicted
    print(json.dumps({
        "filter": kind,
        "scored": tp + fp + fn + tn,
        "positives": tp + fn,
        "tp": tp, "fp": fp, "fn": fn, "tn": tn,
        "precision": tp / (tp + fp) if tp + fp else None,
        "recall": tp / (tp + fn) if tp + fn else None,
        "not_scored": other,
    }))


if __name__ == "__main__":
    main()
