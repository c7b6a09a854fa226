#!/usr/bin/env bash
# Classifier throughput, dsag (libtorch) beside PyTorch eager (Debian's
# python3-torch) on the same network, threads and batch; one JSON line each.
# PyTorch runs twice: as users run it, and tuned the way dsag-torch tunes
# itself (glibc keeps large blocks in the heap; OpenBLAS single-threaded, the
# parallel work left to libtorch's threads), so the comparison is of the
# networks' code and not of the allocator or the BLAS thread pool.
#
#   bash bench/classifier_vs_pytorch.sh [build] [seconds]
set -euo pipefail
build=${1:-build}
seconds=${2:-10}
here=$(dirname "$0")
tuned="MALLOC_MMAP_THRESHOLD_=1073741824 MALLOC_TRIM_THRESHOLD_=1073741824 OPENBLAS_NUM_THREADS=1"
run() {  # arch topology batch mode
  local extra=()
  [ "$4" = train ] && extra=(--train)
  "$build/bench/classifier_bench" --arch "$1" --topology "$2" --batch "$3" --threads 2 --seconds "$seconds" "${extra[@]}"
  /usr/bin/python3 "$here/classifier_pytorch.py" "$1" "$2" "$3" 2 "$seconds" "$4"
  env $tuned /usr/bin/python3 "$here/classifier_pytorch.py" "$1" "$2" "$3" 2 "$seconds" "$4"
}
run ctrgcn-lite smplh52 16 features
run ctrgcn-lite smplh52 16 train
run ctrgcn ntu25 16 features
run ctrgcn smplh52 4 features
run ctrgcn smplh52 4 train
run a2m-gru smplh52 16 features
run a2m-gru smplh52 16 train
