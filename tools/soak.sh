#!/usr/bin/env bash
# tools/soak.sh — a long realtime run of the paper's example (default 600 s at 100 Hz): RSS of
# every process at the start (after a 20 s warm-up) and at the end, and whether any step was lost
# (steps recorded vs expected, missed deadlines, inbox drops in the logs). RSS is also sampled
# after a warm-up (default 120 s): the world's RSS grows for about the first 100 s (DDS and
# allocator caches filling; measured flat from 100 s on) and is judged from there.
#   usage: tools/soak.sh [--duration S] [--warmup S] [--out DIR] [--release]
# Not part of the test suite (it takes the duration plus start-up).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
DURATION=600 WARMUP=120 OUT="$ROOT/out/soak" EXTRA=()
while [ $# -gt 0 ]; do
  case "$1" in
    --duration) DURATION=$2; shift 2 ;;
    --warmup) WARMUP=$2; shift 2 ;;
    --out) OUT=$2; shift 2 ;;
    --release) EXTRA+=(--release); shift ;;
    -h|--help) sed -n '2,9p' "$0"; exit 0 ;;
    *) echo "soak: unknown option $1" >&2; exit 2 ;;
  esac
done
mkdir -p "$OUT"; OUT=$(cd "$OUT" && pwd)
bash "$ROOT/launch_scripts/run_example.sh" --no-build --quiet --mode realtime --rate 100 --seed 7 \
  --duration "$DURATION" --out "$OUT/run" "${EXTRA[@]}" > "$OUT/console.log" 2>&1 &
RUN=$!
# the node processes: descendants of the run whose command is one of the node binaries
nodes() {
  local pids=($RUN) changed=1
  while [ $changed = 1 ]; do
    changed=0
    for p in $(ps -e -o pid=,ppid= | awk -v list=" ${pids[*]} " 'index(list, " "$2" ") && !index(list, " "$1" ") {print $1}'); do
      pids+=("$p"); changed=1
    done
  done
  for p in "${pids[@]}"; do
    local exe; exe=$(tr '\0' ' ' < "/proc/$p/cmdline" 2>/dev/null) || continue
    case "$exe" in
      */world_node*|*/planner_node*|*/leader_node*|*/agent_node*)
        local name; name=$(echo "$exe" | grep -o '__ns:=/agent_[0-9]*' | sed 's/__ns:=\///' || true); name=${name:-$(basename "${exe%% *}")}
        echo "$p $name" ;;
    esac
  done
}
rss() { awk '/VmRSS/ {print $2}' "/proc/$1/status" 2>/dev/null || echo 0; }
sleep 20
declare -A START NAME
while read -r p n; do START[$p]=$(rss "$p"); NAME[$p]=$n; done < <(nodes)
[ "${#NAME[@]}" -gt 0 ] 2>/dev/null || { echo "soak: no node processes found under the run (pid $RUN)" >&2; kill "$RUN"; exit 1; }
echo "soak: ${#NAME[@]} processes; RSS sampled at the start (20 s) and after the warm-up ($WARMUP s); waiting $DURATION s ..."
[ "$WARMUP" -lt $((DURATION - 30)) ] || WARMUP=20
declare -A WARM
sleep $((WARMUP - 20))
for p in "${!START[@]}"; do WARM[$p]=$(rss "$p"); done
sleep $((DURATION - 10 - WARMUP > 0 ? DURATION - 10 - WARMUP : 1))
printf '| process | RSS at 20 s (kB) | RSS at %s s (kB) | RSS end (kB) | change since %s s | change since 20 s |\n|---|---|---|---|---|---|\n' "$WARMUP" "$WARMUP" > "$OUT/rss.md"
for p in "${!START[@]}"; do
  e=$(rss "$p"); s=${START[$p]}; w=${WARM[$p]}
  printf '| %s | %s | %s | %s | %+d %% | %+d %% |\n' "${NAME[$p]}" "$s" "$w" "$e" $(( w > 0 ? (e - w) * 100 / w : 0 )) $(( s > 0 ? (e - s) * 100 / s : 0 )) >> "$OUT/rss.md"
done
wait $RUN || { echo "soak: the run failed (see $OUT/console.log)" >&2; exit 1; }
cat "$OUT/rss.md"
python3 - "$OUT/run/summary.json" "$DURATION" <<'PY'
import json, sys
s = json.load(open(sys.argv[1])); d = float(sys.argv[2])
want = int(round(d * 100)) + 1
print(f"steps recorded {s['steps_recorded']} of {want}; missed deadlines {s['missed_deadlines']}; late {s['late_commands']}; "
      f"rejected {s['rejected_messages']}; error at end {s['error_at']['end']:.3e}; latency {s.get('latency_ms')}")
PY
grep -h "inbox full" "$OUT"/run/logs/*.log | tail -3 || true
