#!/usr/bin/env bash
# DSAG generator throughput, dsag (libtorch) beside PyTorch eager (Debian's
# python3-torch, the restated release network) on the same network, threads
# and batch: training samples/s, sampling sequences/s, peak RSS; one JSON
# line each. PyTorch runs twice: with glibc tuned as dsag-torch tunes itself,
# and with OpenBLAS single-threaded as well (dsag-torch holds it so: the
# parallel work is libtorch's threads'; OpenBLAS's pool spins against them).
#
#   bash bench/dsag_train_vs_pytorch.sh [build] [seconds]
set -euo pipefail
build=${1:-build}
seconds=${2:-30}
here=$(dirname "$0")
tuned="MALLOC_MMAP_THRESHOLD_=1073741824 MALLOC_TRIM_THRESHOLD_=1073741824"
# The paper config (T 64, 2 actors, 22 + 30 joints, latent 768, K = C = 120), batch 100.
"$build/bench/dsag_train_bench" --config ntu_xpose --classes 120 --batch 100 --threads 2 --seconds "$seconds"
env $tuned /usr/bin/python3 "$here/dsag_train_pytorch.py" 64 2 22 30 768 120 120 100 2 "$seconds"
env $tuned OPENBLAS_NUM_THREADS=1 /usr/bin/python3 "$here/dsag_train_pytorch.py" 64 2 22 30 768 120 120 100 2 "$seconds"
# The tiny config (T 32, latent 64, K = C = 6), batch 16.
"$build/bench/dsag_train_bench" --config tiny --classes 6 --batch 16 --threads 2 --seconds "$seconds"
env $tuned /usr/bin/python3 "$here/dsag_train_pytorch.py" 32 2 22 30 64 6 6 16 2 "$seconds"
env $tuned OPENBLAS_NUM_THREADS=1 /usr/bin/python3 "$here/dsag_train_pytorch.py" 32 2 22 30 64 6 6 16 2 "$seconds"
