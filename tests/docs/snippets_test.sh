#!/usr/bin/env bash
# Runs every ```sh and ```python block of a Markdown file, in order, in one
# fresh folder, with dsag on PATH: the docs' examples are tests. A block that
# cannot run in a test (it installs packages, builds the tree, needs another
# project's code) says so on the line before it, `<!-- not run: why -->`,
# and is counted, never silently skipped.
#   snippets_test.sh DOC.md DSAG_BIN_DIR PYTHON
set -euo pipefail
doc=$1 bin=$(cd "$2" && pwd) python=$3
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export PATH="$bin:$PATH"
n=0 skipped=0
while IFS= read -r -d '' block; do
  kind=${block%%$'\n'*}
  body=${block#*$'\n'}
  if [ "$kind" = skip ]; then
    skipped=$((skipped + 1))
    continue
  fi
  n=$((n + 1))
  printf '%s\n' "$body" > "$work/block$n"
  echo "--- block $n ($kind)"
  case "$kind" in
    sh) (cd "$work" && bash -euo pipefail "block$n") ;;
    python) (cd "$work" && "$python" "block$n") ;;
  esac
done < <(awk '
  /^```(sh|python)$/ && !inside {
    kind = (last ~ /^<!-- not run: .+-->$/) ? "skip" : substr($0, 4); body = ""; inside = 1; next
  }
  /^```/ && inside { printf "%s\n%s%c", kind, body, 0; inside = 0; next }
  inside { body = body $0 "\n"; next }
  /[^ ]/ { last = $0 }
' "$doc")
[ $((n + skipped)) -gt 0 ] || { echo "no sh or python block in $doc"; exit 1; }
echo "ran $n blocks of $doc ($skipped marked not run)"
