#!/usr/bin/env bash
# How one stream's tracking scales with threads, against N independent streams (the
# most N threads give on this machine at that moment), for the issue's 16-core figure:
#   bench/scaling.sh [THREADS...]          (default: 2 4 8 16, capped at the cores)
# Per case (256×256 and 640×480, 38 points with assets/default/model.npz, 68 with
# model_ibug68.npz) and thread count: `threads_ab` in one process, 40 alternating
# blocks of 50 frames against one thread, for the frame split over N threads (the
# same track bit for bit), frames ahead (`Tracker::track_view_ahead`) and N streams.
# Prints one line per case and count: × one thread for each. Needs a release build
# of the example (`cargo build --release -p mimic-tracker --example threads_ab`; this
# script builds it when missing).
set -euo pipefail
cd "$(dirname "$0")/.."
bin=target/release/examples/threads_ab
[ -x "$bin" ] || cargo build --release -p mimic-tracker --example threads_ab >&2
cores=$(nproc)
counts=("$@")
[ ${#counts[@]} -gt 0 ] || counts=(2 4 8 16)
ratio() { grep -o '(×[0-9.]*)' | head -n 1 | tr -d '()×'; }
printf '%-22s %7s %8s %8s %8s\n' case threads split ahead streams
for c in "256 38 assets/default/model.npz" "256 68 assets/default/model_ibug68.npz" \
         "640 38 assets/default/model.npz"; do
  set -- $c
  for n in "${counts[@]}"; do
    [ "$n" -le "$cores" ] || continue
    split=$(MODEL=$3 "$bin" "$n" "$1" "$2" | ratio)
    ahead=$(MODEL=$3 "$bin" "$n" "$1" "$2" ahead | ratio)
    streams=$(MODEL=$3 "$bin" "$n" "$1" "$2" streams | ratio)
    printf '%-22s %7s %8s %8s %8s\n' "${1}px ${2} pts +model" "$n" "$split" "$ahead" "$streams"
  done
done
