#!/usr/bin/env bash
# A/B of the speed section: two mimic-bench binaries run alternately, ROUNDS times
# each (each run is itself the median of 5), so that load from elsewhere on the
# machine falls on both alike. Prints per case the median over rounds of the
# one-thread fps, the frames-ahead fps, the all-threads scalings (split, frames
# ahead and streams; each run's own, measured run by run beside its one-thread
# run; nan where a binary predates them), frames ahead over two streams in the
# same round, and the stage times.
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
print(f"{'case':38} {'1 thread':>15} {'frames ahead':>15} {'split x 1 thr':>15} {'ahead x 1 thr':>15} {'streams x 1 thr':>15} {'ahead / streams':>15}   stages ms (warp/jets/search/adjust)")
print(f"{'':38}" + f" {'before / after':>15}" * 6)
for case in runs["before"][0]:
    row = {}
    for s in ("before", "after"):
        c = [r[case] for r in runs[s]]
        m = lambda k: med([x.get(k, float("nan")) for x in c])
        st = {k: med([x["ms_per_frame_stage"][k] for x in c]) for k in ("warp", "jets", "search", "adjust")}
        row[s] = (m("fps_one_thread_median"), m("fps_one_stream_ahead_median"),
                  m("scaling_one_stream_ahead"), m("scaling_streams"), st, m("ahead_over_streams"),
                  m("scaling_one_stream_threads"))
    b, a = row["before"], row["after"]
    fmt = lambda st: "/".join(f"{v:.3f}" for v in st.values())
    print(f"{case:38} {b[0]:6.0f} / {a[0]:6.0f} {b[1]:6.0f} / {a[1]:6.0f} {b[6]:6.2f} / {a[6]:6.2f} {b[2]:6.2f} / {a[2]:6.2f} {b[3]:6.2f} / {a[3]:6.2f} {b[5]:6.2f} / {a[5]:6.2f}   {fmt(b[4])} -> {fmt(a[4])}")
PY
