#!/usr/bin/python3
"""MMD-A + MMD-S: dsag's C++ library side by side with the NumPy reference
formulation on the same data.

The NumPy side is the published reference's own code path (skelemoa/dsag
metrics/mmd.py: broadcast |z1[:, None] - z2|^2, one exp per bandwidth, MMD-A
looping over frames), which recomputes every distance for every bandwidth and
kernel. Its cost is exactly linear in frames x bandwidths, so by default it is
timed on --numpy-bandwidths of the 14 bandwidths and scaled to all 14 (the
report says so); --full times all of them. The MMD-S broadcast of
(N, N, T*D) does not fit in memory at N = 300 (7 GB per temporary), so it runs
over row chunks of z1 -- the same arithmetic, bounded memory.

  /usr/bin/python3 bench/mmd_vs_numpy.py --bench build/bench/mmd_bench

Prints one JSON object: timings, speed-ups, and the largest relative
difference between the two implementations at the bandwidths NumPy ran.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

BANDWIDTHS = [10.0 ** j for j in range(-4, 10)]


def make_set(n, frames, joints, seed, shift):
    """Joint-like values: a per-sequence offset plus per-frame noise, metres."""
    rs = np.random.RandomState(seed)
    offset = 0.2 * rs.randn(n, 1, 1, 1) + shift
    return offset + 0.1 * rs.randn(n, frames, joints, 3)


def rbf_kernel(z_1, z_2, bandwidth, chunk):
    """The reference's rbf_kernel; rows of z_1 in chunks when memory needs it."""
    out = np.empty((z_1.shape[0], z_2.shape[0]))
    for start in range(0, z_1.shape[0], chunk):
        z_1_expand = np.expand_dims(z_1[start:start + chunk], axis=1)
        dist_square = np.sum((z_1_expand - z_2) ** 2, axis=-1)
        out[start:start + chunk] = np.exp(-dist_square / bandwidth)
    return out


def rkhs_mmd(samples_1, samples_2, bandwidth, chunk):
    kxx = rbf_kernel(samples_1, samples_1, bandwidth, chunk)
    kyy = rbf_kernel(samples_2, samples_2, bandwidth, chunk)
    kxy = rbf_kernel(samples_1, samples_2, bandwidth, chunk)
    hxy = kxx + kyy - 2 * kxy
    return np.mean(hxy)


def calculate_mmd(sequence_1, sequence_2, bandwidth, mode, chunk):
    _, seq_len, dim = np.shape(sequence_1)
    result = 0.0
    if mode == "MMDA":
        for frames in range(seq_len):
            result += rkhs_mmd(sequence_1[:, frames, :], sequence_2[:, frames, :], bandwidth,
                               chunk) / seq_len
    else:
        flat_seq_1 = np.reshape(sequence_1, (-1, dim * seq_len))
        flat_seq_2 = np.reshape(sequence_2, (-1, dim * seq_len))
        result = rkhs_mmd(flat_seq_1, flat_seq_2, bandwidth, chunk)
    return result


def run_cpp(bench, real, generated, variant, repeats):
    runs = []
    for _ in range(repeats):
        out = subprocess.run([bench, "--files", real, generated, variant], check=True,
                             capture_output=True, text=True).stdout
        runs.append(json.loads(out))
    best = min(runs, key=lambda r: r["seconds"])
    best["all_seconds"] = [r["seconds"] for r in runs]
    return best


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--bench", default="build/bench/mmd_bench")
    parser.add_argument("--n", type=int, default=300)
    parser.add_argument("--frames", type=int, default=64)
    parser.add_argument("--joints", type=int, default=52)
    parser.add_argument("--repeats", type=int, default=3, help="C++ runs (best is kept)")
    parser.add_argument("--numpy-bandwidths", default="0,5",
                        help="indices into the 14 bandwidths NumPy times (default 1e-4 and 10)")
    parser.add_argument("--full", action="store_true", help="time NumPy on all 14 bandwidths")
    parser.add_argument("--chunk-s", type=int, default=10, help="MMD-S rows of z1 per chunk")
    args = parser.parse_args()

    real = make_set(args.n, args.frames, args.joints, 1, 0.0)
    generated = make_set(args.n, args.frames, args.joints, 2, 0.05)
    dim = args.joints * 3
    seq_real = real.reshape(args.n, args.frames, dim)
    seq_gen = generated.reshape(args.n, args.frames, dim)

    with tempfile.TemporaryDirectory() as folder:
        real_path = os.path.join(folder, "real.npy")
        gen_path = os.path.join(folder, "generated.npy")
        np.save(real_path, real)
        np.save(gen_path, generated)
        cpp = {v: run_cpp(args.bench, real_path, gen_path, v, args.repeats)
               for v in ("dsag", "sagcn")}

    indices = list(range(14)) if args.full else [int(i) for i in args.numpy_bandwidths.split(",")]
    numpy_seconds = {"MMDA": 0.0, "MMDS": 0.0}
    worst = 0.0
    for mode, key, chunk in (("MMDA", "curve_a", args.n), ("MMDS", "curve_s", args.chunk_s)):
        for b in indices:
            start = time.perf_counter()
            value = calculate_mmd(seq_gen, seq_real, BANDWIDTHS[b], mode, chunk)
            numpy_seconds[mode] += time.perf_counter() - start
            ours = cpp["dsag"][key][b]
            worst = max(worst, abs(ours - value) / max(abs(value), 1e-300))
            print(f"numpy {mode} bandwidth {BANDWIDTHS[b]:g}: {value:.12g} (C++ {ours:.12g})",
                  file=sys.stderr)
    measured = numpy_seconds["MMDA"] + numpy_seconds["MMDS"]
    full_estimate = measured * 14 / len(indices)
    cpp_seconds = cpp["dsag"]["seconds"]
    report = {
        "shape": [args.n, args.frames, args.joints, 3],
        "cpp_seconds_dsag": cpp_seconds,
        "cpp_cpu_seconds_dsag": cpp["dsag"]["cpu_seconds"],
        "cpp_seconds_sagcn": cpp["sagcn"]["seconds"],
        "cpp_all_seconds_dsag": cpp["dsag"]["all_seconds"],
        "cpp_peak_rss_MiB": cpp["dsag"]["peak_rss_MiB"],
        "numpy_bandwidths_timed": [BANDWIDTHS[b] for b in indices],
        "numpy_seconds_measured": {"mmd_a": numpy_seconds["MMDA"], "mmd_s": numpy_seconds["MMDS"]},
        "numpy_seconds_all_14": full_estimate,
        "numpy_all_14_is_extrapolated": not args.full,
        "speedup_all_14": full_estimate / cpp_seconds,
        "max_relative_difference": worst,
        "cpu_count": os.cpu_count(),
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
