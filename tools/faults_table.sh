#!/usr/bin/env bash
# tools/faults_table.sh — max tracking error over 40–45 s of the paper's example (11 processes,
# 100 Hz) in an imperfect world (world_node/src/imperfect.rs): Gaussian noise on relative poses
# and GPS (0, 1 cm / 0.5°, 5 cm / 2°), sensor-message loss (0, 1 %, 10 %), added sense → act
# latency (0, 5, 20 ms) — each alone, and combined. Prints a table, writes it as CSV and a plot.
#
#   usage: tools/faults_table.sh [--mode lockstep|realtime] [--out DIR] [--grid] [--seed N]
#     --mode   lockstep (default: deterministic, independent of machine load) or realtime
#     --grid   all 27 combinations instead of one axis at a time (+ the combined corners)
#     --out    output folder (default out/faults): table.csv, table.md, faults.png, one run per row
# Needs the debug binaries (cargo build -p world_node -p planner_node -p leader_node -p agent_node
# -p formation_cli; cargo build -p world_node --example faults_plot for the plot).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
MODE=lockstep OUT="$ROOT/out/faults" GRID=0 SEED=7
while [ $# -gt 0 ]; do
  case "$1" in
    --mode) MODE=$2; shift 2 ;;
    --out) OUT=$2; shift 2 ;;
    --grid) GRID=1; shift ;;
    --seed) SEED=$2; shift 2 ;;
    -h|--help) sed -n '2,13p' "$0"; exit 0 ;;
    *) echo "faults_table: unknown option $1" >&2; exit 2 ;;
  esac
done
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
deg() { python3 -c "import math,sys; print(math.radians(float(sys.argv[1])))" "$1"; }
NOISES=("0 0" "0.01 0.5" "0.05 2")   # position σ (m), yaw σ (degrees)
LOSSES=(0 0.01 0.1)
LATENCIES=(0 0.005 0.02)
ROWS=()
if [ "$GRID" = 1 ]; then
  for n in "${NOISES[@]}"; do for l in "${LOSSES[@]}"; do for d in "${LATENCIES[@]}"; do ROWS+=("$n $l $d"); done; done; done
else
  for n in "${NOISES[@]}"; do ROWS+=("$n 0 0"); done
  for l in "${LOSSES[@]:1}"; do ROWS+=("0 0 $l 0"); done
  for d in "${LATENCIES[@]:1}"; do ROWS+=("0 0 0 $d"); done
  ROWS+=("0.01 0.5 0.1 0.02" "0.05 2 0.1 0.02")
fi
echo "noise_position_m,noise_yaw_deg,loss,latency_s,max_error_40_45,error_at_10,lost,steps,wall_s" > "$OUT/table.csv"
printf '| noise σ (pos, yaw) | loss | latency | max ‖g − g*‖ over 40–45 s | error at 10 s | sensor msgs lost |\n|---|---|---|---|---|---|\n' > "$OUT/table.md"
i=0
for row in "${ROWS[@]}"; do
  read -r np ny loss lat <<<"$row"
  i=$((i + 1))
  dir="$OUT/run_$i"
  start=$(date +%s.%N)
  if ! bash "$ROOT/launch_scripts/run_example.sh" --no-build --quiet --mode "$MODE" --rate 100 --seed "$SEED" --out "$dir" \
      --world-param "noise_pos:=$np" --world-param "noise_yaw:=$(deg "$ny")" \
      --world-param "loss:=$loss" --world-param "latency:=$lat" --world-param "noise_seed:=$SEED" > "$dir.console.log" 2>&1; then
    echo "faults_table: run $i ($row) failed, see $dir.console.log" >&2
    echo "$np,$ny,$loss,$lat,nan,nan,,," >> "$OUT/table.csv"
    continue
  fi
  wall=$(python3 -c "import time,sys; print(round(time.time()-float(sys.argv[1]),1))" "$start")
  python3 - "$dir/summary.json" "$np" "$ny" "$loss" "$lat" "$wall" "$OUT" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
np_, ny, loss, lat, wall, out = sys.argv[2:]
imp = s.get("imperfections", {})
lost = imp.get("counters", {}).get("lost", "")
e = s.get("max_error_window"); e10 = s.get("error_at", {}).get("10")
with open(out + "/table.csv", "a") as f:
    f.write(f"{np_},{ny},{loss},{lat},{e},{e10},{lost},{s.get('steps_recorded')},{wall}\n")
with open(out + "/table.md", "a") as f:
    f.write(f"| {float(np_)*100:g} cm, {float(ny):g}° | {float(loss)*100:g} % | {float(lat)*1000:g} ms | {e:.3e} | {e10:.3e} | {lost} |\n")
PY
  tail -n 1 "$OUT/table.md"
done
echo
echo "paper example, $MODE, 100 Hz, seed $SEED (tools/faults_table.sh --mode $MODE):"
cat "$OUT/table.md"
PLOT="${CARGO_TARGET_DIR:-$ROOT/target}/debug/examples/faults_plot"
if [ -x "$PLOT" ]; then "$PLOT" "$OUT/table.csv" "$OUT/faults.png" && echo "plot: $OUT/faults.png"; else echo "(no plot: cargo build -p world_node --example faults_plot)"; fi
