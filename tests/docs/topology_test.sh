#!/usr/bin/env bash
# docs/TOPOLOGY.md's tables are `dsag topology --markdown`, generated from
# core's skeleton tables, so they cannot drift.
#   topology_test.sh DSAG_BINARY TOPOLOGY.md
set -euo pipefail
dsag=$1 doc=$2
diff <("$dsag" topology --markdown) <(awk '/^## smplh52$/ { p = 1 } p' "$doc") ||
  { echo "docs/TOPOLOGY.md is stale: regenerate its tables with 'dsag topology --markdown'"; exit 1; }
echo "TOPOLOGY.md matches dsag topology --markdown"
