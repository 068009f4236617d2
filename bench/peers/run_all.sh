#!/usr/bin/env bash
# The side-by-side with the peers, start to end (bench/peers/README.md):
#   1. .venv-peers/ with dlib and MediaPipe (bench/peers/setup.sh; idempotent)
#   2. target/release/tracker (built if missing)
#   3. bench/peers/compare.py: the stills' sequences, franck (first 1000 frames)
#      and hamilton through every system, then the people clips (every
#      shared/data/people/videos clip, plus franck and hamilton) through mimic's
#      defaults and MediaPipe; one thread on one CPU
#   4. out/peers/peers.{json,md,png} and the README section "## Compared with the peers"
# Extra arguments go to compare.py (e.g. --franck-frames 300, --stills 4,
# --people-clips 2, --no-people, --reuse, --readme /tmp/README.copy.md: the last
# --readme given wins).
# 7.5 to 10 minutes on a loaded 2-core machine (see bench/peers/README.md).
set -euo pipefail
cd "$(dirname "$0")/../.."
DATA="${DATA:-../shared/data}"
if [ ! -d "$DATA/stills" ]; then
    echo "run_all.sh: $DATA/stills not found (set DATA=...): nothing to compare on" >&2
    exit 2
fi
bash bench/peers/setup.sh
if [ ! -x target/release/tracker ]; then
    cargo build --release -p mimic-tracker
fi
if [ ! -x .venv/bin/python ]; then
    echo "run_all.sh: .venv missing: run bash scripts/setup first" >&2
    exit 2
fi
.venv/bin/python bench/peers/compare.py --data "$DATA" --out out/peers --readme README.md "$@"
