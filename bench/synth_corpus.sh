#!/usr/bin/env bash
# Times `dsag synth` on the default 20-class x 12-sequence corpus in each
# format (the issue's target: under 30 s on 2 cores) and reports its size.
#   bash bench/synth_corpus.sh [path/to/dsag] [scratch dir]
# Prints one line per run: format, variant, wall and CPU seconds, peak RSS,
# files, bytes (as dsag reports them) and the size on disk.
set -euo pipefail
dsag=${1:-build/cli/dsag}
scratch=${2:-$(mktemp -d)}
mkdir -p "$scratch"
run() {
  local name=$1
  shift
  local out="$scratch/$name"
  rm -rf "$out"
  /usr/bin/time -f "%e %U %S %M" -o "$scratch/time.txt" \
    "$dsag" synth --out "$out" --threads 2 -q --json "$@" > "$scratch/summary.json"
  read -r wall user sys rss < "$scratch/time.txt"
  local files bytes
  files=$(grep '"files"' "$scratch/summary.json" | tr -dc 0-9)
  bytes=$(grep '"bytes"' "$scratch/summary.json" | tr -dc 0-9)
  printf '%-12s wall %6.2f s  cpu %6.2f s  rss %4d MiB  files %6d  bytes %11d  disk %s\n' \
    "$name" "$wall" "$(echo "$user + $sys" | bc)" $((rss / 1024)) "$files" "$bytes" \
    "$(du -sh "$out" | cut -f1)"
  rm -rf "$out"
}
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg)"
run expose --format expose
run vibe --format vibe
run vibe-new --format vibe --joblib-variant new
printf 'vibe:\n  compress: none\n' > "$scratch/raw.yaml"
run vibe-raw --format vibe --config "$scratch/raw.yaml"
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg)"
