#!/usr/bin/env bash
# One-hour soak of splatcastd on loopback (not in CI): 4 phones, 50 viewers, RSS/CPU/latency
# every 10 s to a CSV, memory growth at the end (target < 5 %). See docs/reliability.md.
#   scripts/soak.sh [seconds] [csv]      e.g. scripts/soak.sh 900 /tmp/soak.csv
# Environment: BUILD_DIR (build) or SPLATCASTD/SPLATCAST; SOAK_VIEWERS (50).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-3600}
csv=${2:-soak-$(date +%Y%m%d-%H%M%S).csv}
exec /usr/bin/python3 scripts/load/soak.py --seconds "$seconds" --viewers "${SOAK_VIEWERS:-50}" \
  --csv "$csv" --out "${csv%.csv}.json"
