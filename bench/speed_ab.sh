#!/usr/bin/env bash
# A/B of the speed section: two mimic-bench binaries run alternately, ROUNDS times
# each (each run is itself the median of 5), so that load from elsewhere on the
# machine falls on both alike. Prints per case the median over rounds of the
# one-thread fps, the all-threads fps and the stage times.
#   bench/speed_ab.sh BEFORE_BIN AFTER_BIN [ROUNDS] [extra mimic-bench args...]
set -euo pipefail
before=$1 after=$2 rounds=${3:-3}
shift $(( $# < 3 ? $# : 3 ))
out=${AB_OUT:-/tmp/speed_ab}
mkdir -p "$out"
for r in $(seq 1 "$rounds"); do
  for side in before after; do
    bin=$before; [ "$side" = after ] && bin=$after
    "$bin" --only speed "$@" -o "$out/$side.$r" >/dev/null 2>&1
    echo "round $r $side done" >&2
  done
done
python3 - "$out" "$rounds" <<'PY'
import json, statistics, sys
out, rounds = sys.argv[1], int(sys.argv[2])
runs = {s: [json.load(open(f"{out}/{s}.{r}/bench.json"))["speed"] for r in range(1, rounds + 1)]
        for s in ("before", "after")}
med = statistics.median
print(f"{'case':34} {'1 thread before':>15} {'after':>8} {'x':>5} {'all thr before':>15} {'after':>8}   stages ms (warp/jets/search/adjust) before -> after")
for case in runs["before"][0]:
    row = {}
    for s in ("before", "after"):
        c = [r[case] for r in runs[s]]
        st = {k: med([x["ms_per_frame_stage"][k] for x in c]) for k in ("warp", "jets", "search", "adjust")}
        row[s] = (med([x["fps_one_thread_median"] for x in c]), med([x["fps_all_threads"] for x in c]), st)
    b, a = row["before"], row["after"]
    fmt = lambda st: "/".join(f"{v:.3f}" for v in st.values())
    print(f"{case:34} {b[0]:15.0f} {a[0]:8.0f} {a[0]/b[0]:5.2f} {b[1]:15.0f} {a[1]:8.0f}   {fmt(b[2])} -> {fmt(a[2])}")
PY
