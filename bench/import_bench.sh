#!/usr/bin/env bash
# The import benchmark of docs/BENCHMARKS.md ("Import"):
#   bash bench/import_bench.sh [path/to/dsag] [scratch dir] [sequences]
# Writes an AMASS-like corpus with NumPy (SMPL+H npz files as AMASS ships
# them: 120 fps, poses (T,156), trans, betas, gender, dmpls; T from 240 to 720
# frames, 2 to 6 s), imports it on 1 and 2 threads (frames/s of input frames,
# peak RSS), then the same corpus x4 (peak RSS must not grow: streaming), and
# an NTU-like Kinect .skeleton corpus. Needs /usr/bin/python3 with numpy.
set -euo pipefail
dsag=$(realpath "${1:-build/cli/dsag}")
scratch=${2:-$(mktemp -d)}
count=${3:-1000}
mkdir -p "$scratch"
cd "$scratch"
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg)"

make_amass() {  # folder sequences
  [ -f "$1/done" ] && return
  /usr/bin/python3 - "$1" "$2" <<'EOF'
import os, sys
import numpy as np
root, n = sys.argv[1], int(sys.argv[2])
rng = np.random.default_rng(0)
frames = 0
for i in range(n):
    T = 240 + (i * 37) % 481
    d = f"{root}/S{i // 50:03d}"
    os.makedirs(d, exist_ok=True)
    t = np.arange(T)[:, None] / 120.0
    poses = 0.3 * np.sin(2 * np.pi * 0.5 * t + rng.uniform(0, 6, 156)) * rng.uniform(0, 1, 156)
    poses[:, 0] += np.pi / 2
    np.savez(f"{d}/seq{i:05d}_poses.npz", poses=poses, trans=np.hstack([0.5 * t, 0 * t, 0.9 + 0 * t]),
             betas=rng.normal(0, 1, 16), gender=np.array("female"), mocap_framerate=np.array(120.0),
             dmpls=np.zeros((T, 8)))
    frames += T
open(f"{root}/done", "w").write(str(frames))
EOF
}

make_ntu() {  # folder sequences
  [ -f "$1/done" ] && return
  /usr/bin/python3 - "$1" "$2" <<'EOF'
import os, sys
import numpy as np
root, n = sys.argv[1], int(sys.argv[2])
os.makedirs(root, exist_ok=True)
rng = np.random.default_rng(0)
for i in range(n):
    T = 60 + (i * 13) % 240
    action = 1 + i % 60
    two = 50 <= action <= 60
    bodies = 3 if two else 2
    base = rng.uniform(-0.5, 0.5, (bodies, 25, 3)) + [0, 0, 3.0]
    lines = [str(T)]
    for t in range(T):
        lines.append(str(bodies))
        for b in range(bodies):
            lines += [f"7205759403793{b:04d} 0 1 1 1 1 0 0.02 -0.05 2", "25"]
            xyz = base[b] + (b + 1) * 0.05 * np.sin(0.1 * t + np.arange(25))[:, None]
            for x, y, z in xyz:
                lines.append(f"{x:.7g} {y:.7g} {z:.7g} 250 200 950 500 0.9 0.1 0.2 0.3 2")
    name = f"S{1 + i % 17:03d}C{1 + i % 3:03d}P{1 + i % 40:03d}R{1 + i % 2:03d}A{action:03d}"
    open(f"{root}/{name}_{i:05d}.skeleton", "w").write("\n".join(lines) + "\n")
open(f"{root}/done", "w").write("")
EOF
}

timed() {  # label threads args...
  local label=$1 threads=$2
  shift 2
  /usr/bin/time -f "%e %U %S %M" -o time.txt "$dsag" import --threads "$threads" -q --json "$@" > import.json
  read -r wall user sys rss < time.txt
  local sequences frames
  sequences=$(/usr/bin/python3 -c "import json; print(json.load(open('import.json'))['sequences'])")
  frames=$(/usr/bin/python3 -c "import json; print(json.load(open('import.json'))['frames'])")
  printf '%-26s threads %d  sequences %5d  frames %8d  wall %6.2f s  cpu %6.2f s  %8.0f frames/s  rss %4d MiB\n' \
    "$label" "$threads" "$sequences" "$frames" "$wall" "$(echo "$user + $sys" | bc)" \
    "$(echo "$frames / $wall" | bc -l)" $((rss / 1024))
}

make_amass amass "$count"
make_amass amass4 $((4 * count))
echo "AMASS-like corpus: $count files, $(cat amass/done) frames at 120 fps ($(du -sh amass | cut -f1))"
for threads in 1 2; do
  timed "amass (120 fps kept)" "$threads" --source amass --in amass --out amass.h5
done
timed "amass --fps 30" 2 --source amass --in amass --out amass30.h5 --fps 30
timed "amass x4 (120 fps kept)" 2 --source amass --in amass4 --out amass4.h5

make_ntu ntu "$count"
for threads in 1 2; do
  timed "ntu-kinect" "$threads" --source ntu-kinect --in ntu --out ntu.h5 --min-frames 1
done
