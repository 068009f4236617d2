#!/usr/bin/env bash
# How one stream's tracking scales with threads, against N independent streams (the
# most N threads give on this machine at that moment), for the issue's 16-core figure:
#   bench/scaling.sh [THREADS...]          (default: 2 4 8 16, capped at the cores)
# Per case (256×256 and 640×480, 38 points with assets/default/model.npz, 68 with
# model_ibug68.npz) and thread count: `threads_ab N … all` in one process, 60
# rounds of one block of 50 frames each for one thread, the frame split over N
# threads (the same track bit for bit), frames ahead (`Tracker::track_view_ahead`)
# and N streams, so that the four meet the same moment's load. Prints one line per
# case and count: × one thread for each (median over rounds). Needs a release build
# of the example (`cargo build --release -p mimic-tracker --example threads_ab`; this
# script builds it when missing).
set -euo pipefail
cd "$(dirname "$0")/.."
# THREADS_AB: a prebuilt example to run instead (a stripped copy carried to a machine
# that cannot build: `strip -o PATH target/release/examples/threads_ab`).
bin=${THREADS_AB:-target/release/examples/threads_ab}
[ -x "$bin" ] || cargo build --release -p mimic-tracker --example threads_ab >&2
cores=$(nproc)
counts=("$@")
[ ${#counts[@]} -gt 0 ] || counts=(2 4 8 16)
# The `all` table's "×one" column of a row.
col() { awk -v row="$1" '$0 ~ "^ +"row" " {print $(NF-4)}'; }
printf '%-22s %7s %8s %8s %8s\n' case threads split ahead streams
for c in "256 38 assets/default/model.npz" "256 68 assets/default/model_ibug68.npz" \
         "640 38 assets/default/model.npz"; do
  set -- $c
  for n in "${counts[@]}"; do
    [ "$n" -le "$cores" ] || continue
    table=$(MODEL=$3 "$bin" "$n" "$1" "$2" all)
    printf '%-22s %7s %8s %8s %8s\n' "${1}px ${2} pts +model" "$n" \
      "$(col split <<<"$table")" "$(col 'frames ahead' <<<"$table")" "$(col streams <<<"$table")"
  done
done
