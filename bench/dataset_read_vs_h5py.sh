#!/usr/bin/env bash
# Reads all of /frames/joints of a >= 1 GB dataset file with dsag and with
# h5py (f['frames/joints'][...]), alternating the two REPS times, and prints
# the median of each (warm page cache: the file was just written). Then runs
# the Google Benchmark suite on the same file. The file is deleted at the end.
#
#   bench/dataset_read_vs_h5py.sh [BENCH_BINARY]
#
# Environment: FRAMES (default 800000, about 1.1 GB), CHUNK_FRAMES (default:
# the writer's), REPS (default 5), DIR (default: a fresh folder under /tmp),
# PYTHON (default /usr/bin/python3, which has h5py), CPUS (e.g. "0" to pin
# both readers to one core with taskset).
set -euo pipefail

BIN=${1:-build/bench/dataset_read_bench}
FRAMES=${FRAMES:-800000}
REPS=${REPS:-5}
PYTHON=${PYTHON:-/usr/bin/python3}
if [[ -z "${DIR:-}" ]]; then
  DIR=$(mktemp -d /tmp/dsag_read_bench.XXXXXX)
  trap 'rm -f "$FILE"; rmdir "$DIR"' EXIT
else
  trap 'rm -f "$FILE"' EXIT
fi
FILE="$DIR/dataset_read_bench.h5"

PIN=()
if [[ -n "${CPUS:-}" ]]; then PIN=(taskset -c "$CPUS"); fi

MAKE=("$BIN" "--make=$FILE" "--frames=$FRAMES")
if [[ -n "${CHUNK_FRAMES:-}" ]]; then MAKE+=("--chunk_frames=$CHUNK_FRAMES"); fi
"${MAKE[@]}"
ls -l "$FILE"

H5PY_READ='
import sys, time, h5py
t = time.perf_counter()
with h5py.File(sys.argv[1], "r") as f:
    joints = f["frames/joints"][...]
print("%.4f %d" % (time.perf_counter() - t, joints.size))
'

ours=()
theirs=()
for ((i = 0; i < REPS; ++i)); do
  read -r t n_ours < <("${PIN[@]}" "$BIN" "--once=$FILE")
  ours+=("$t")
  read -r t n_theirs < <("${PIN[@]}" "$PYTHON" -c "$H5PY_READ" "$FILE")
  theirs+=("$t")
  if [[ "$n_ours" != "$n_theirs" ]]; then
    echo "element counts differ: dsag $n_ours, h5py $n_theirs" >&2
    exit 1
  fi
done

median() { printf '%s\n' "$@" | sort -g | awk '{a[NR] = $1} END {print a[int((NR + 1) / 2)]}'; }
m_ours=$(median "${ours[@]}")
m_theirs=$(median "${theirs[@]}")
bytes=$((n_ours * 4))
echo "all of /frames/joints, $n_ours floats ($((bytes / 1000000)) MB), $REPS runs each, warm cache${CPUS:+, cpus $CPUS}"
echo "  dsag ReadAllJoints: ${ours[*]} s; median $m_ours s ($(awk -v b=$bytes -v t=$m_ours 'BEGIN {printf "%.0f", b / t / 1e6}') MB/s)"
echo "  h5py [...]        : ${theirs[*]} s; median $m_theirs s ($(awk -v b=$bytes -v t=$m_theirs 'BEGIN {printf "%.0f", b / t / 1e6}') MB/s)"
awk -v a="$m_ours" -v b="$m_theirs" 'BEGIN {printf "  dsag / h5py time: %.2f\n", a / b}'

"${PIN[@]}" "$BIN" "--file=$FILE" --benchmark_repetitions="$REPS" \
  --benchmark_report_aggregates_only=true --benchmark_min_time=0.1
