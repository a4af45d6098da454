#!/usr/bin/env bash
# `make bench`: run every benchmark under bench/ (each prints its figures). Expects setup.bash sourced.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-90}"
status=0
for b in bench/bench_*.py; do
  [ -e "$b" ] || continue
  echo "== $b"
  python "$b" || { echo "benchmark failed: $b" >&2; status=1; }
done
exit $status
