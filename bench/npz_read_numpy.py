#!/usr/bin/python3
"""NumPy's side of the NPY/NPZ read benchmark (docs/BENCHMARKS.md).

Times np.load on the files bench/npz_read_bench leaves in $DSAG_BENCH_DIR
(default <tmp>/dsag_npz_bench): median CPU time (time.process_time) of 15 runs.
Run npz_read_bench first so the files exist.
"""
import os
import statistics
import sys
import tempfile
import time

import numpy as np

directory = os.environ.get("DSAG_BENCH_DIR", os.path.join(tempfile.gettempdir(), "dsag_npz_bench"))
cases = [
    ("npy", "joints.npy", lambda p: np.load(p)),
    ("stored npz", "joints_stored.npz", lambda p: np.load(p)["joints"]),
    ("deflated npz", "joints_deflated.npz", lambda p: np.load(p)["joints"]),
]
for name, file, load in cases:
    path = os.path.join(directory, file)
    if not os.path.exists(path):
        sys.exit(f"{path} is missing: run build/bench/npz_read_bench first")
    times = []
    for _ in range(15):
        start = time.process_time()
        array = load(path)
        times.append(time.process_time() - start)
    median = statistics.median(times)
    print(f"{name:13s} {median * 1e3:8.1f} ms  {array.nbytes / median / 1e6:7.0f} MB/s")
