#!/usr/bin/env bash
# The prep benchmarks of docs/BENCHMARKS.md on the synth corpus:
#   bash bench/prep_bench.sh [path/to/dsag] [scratch dir] [per_class]
# 1. actor assignment accuracy (dsag compare against truth.h5), ExPose and VIBE;
# 2. front-facing (geometric) and contact filters against the planted defects
#    (bench/prep_filters.py);
# 3. throughput with and without refinement on 1 and 2 threads, with peak RSS;
# 4. peak RSS on the same corpus x4 (streaming: it must not grow).
# Needs /usr/bin/python3 with h5py. The default corpus is 20 classes x 12
# (per_class); the x4 corpus has 4 x per_class sequences per class.
set -euo pipefail
dsag=$(realpath "${1:-build/cli/dsag}")
scratch=${2:-$(mktemp -d)}
per_class=${3:-12}
here=$(dirname "$(realpath "$0")")
mkdir -p "$scratch"
cd "$scratch"
export SOURCE_DATE_EPOCH=1700000000
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg)"

corpus() {  # name format per_class
  [ -f "$1/manifest.csv" ] || "$dsag" synth --out "$1" --format "$2" --per-class "$3" -q > /dev/null
}
# Runs prep under /usr/bin/time; prints frames/s and peak RSS.
timed() {  # label threads args...
  local label=$1 threads=$2
  shift 2
  /usr/bin/time -f "%e %U %S %M" -o time.txt "$dsag" prep --threads "$threads" -q --json "$@" > prep.json || true
  read -r wall user sys rss < time.txt
  local frames seconds
  frames=$(grep '"frames"' prep.json | tr -dc 0-9)
  printf '%-28s threads %d  frames %6d  wall %6.2f s  cpu %6.2f s  %7.0f frames/s  rss %4d MiB\n' \
    "$label" "$threads" "$frames" "$wall" "$(echo "$user + $sys" | bc)" \
    "$(echo "$frames / $wall" | bc -l)" $((rss / 1024))
}

corpus expose expose "$per_class"
corpus vibe vibe "$per_class"

echo "== actor assignment (everything kept that can be)"
for src in expose vibe; do
  "$dsag" prep --in $src --source $src --out $src-all.h5 -q \
    --set filters.front_facing.mode=off filters.contact.enabled=false classes_select=all > /dev/null
  "$dsag" compare --reference $src/truth.h5 --candidate $src-all.h5 --json |
    /usr/bin/python3 -c "import json,sys; r=json.load(sys.stdin); print('$src', {k: r[k] for k in ['matched','missing','actor_frames','actor_assignment_accuracy','actor_order_accuracy','mpjpe_mm','body_mpjpe_mm','hand_mpjpe_mm','accel_error_mm','finger_off_axis_deg','axis_error_deg']})"
done

echo "== filters against the planted defects"
for src in expose vibe; do
  "$dsag" prep --in $src --source $src --out $src-front.h5 -q --no-refine \
    --set filters.front_facing.mode=geometric filters.contact.enabled=false classes_select=all > /dev/null || true
  /usr/bin/python3 "$here/prep_filters.py" front $src/manifest.csv $src-front.h5
  "$dsag" prep --in $src --source $src --out $src-contact.h5 -q --no-refine \
    --set filters.front_facing.mode=off classes_select=all > /dev/null || true
  /usr/bin/python3 "$here/prep_filters.py" contact $src/manifest.csv $src-contact.h5
done

echo "== throughput"
for src in expose vibe; do
  for threads in 1 2; do
    timed "$src no-refine" $threads --in $src --source $src --out t.h5 --no-refine \
      --set filters.front_facing.mode=off
    timed "$src refine" $threads --in $src --source $src --out t.h5 \
      --set filters.front_facing.mode=off
  done
done

echo "== peak memory, corpus x4"
/usr/bin/time -f "%M" -o time.txt "$dsag" version > /dev/null
echo "baseline (dsag version: the binary and its libraries, no work): rss $(($(cat time.txt) / 1024)) MiB"
corpus expose4 expose $((per_class * 4))
timed "expose x1 refine" 2 --in expose --out t.h5 --set filters.front_facing.mode=off
timed "expose x4 refine" 2 --in expose4 --out t.h5 --set filters.front_facing.mode=off
