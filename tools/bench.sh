#!/usr/bin/env bash
# tools/bench.sh — realtime/lockstep benchmark of the distributed loop (not part of the test suite).
# Builds the release binaries (outside any namespace), then runs everything inside a private network
# namespace (launch_scripts/netns.sh) and prints one table; writes docs/BENCHMARKS.md.
#
#   usage: bash tools/bench.sh [--quick] [--no-build] [--baseline REV] [--out DIR] [--no-doc]
#     --quick        paper example only, no rate sweep (about 12 min with --repeat 1, 35 with 3)
#     --repeat N     runs of every realtime row (default 3): the table gives their medians, the
#                    worst run (missed ticks, error ratio, p99) and the steal of each run
#     --baseline REV also run REV's binaries (built in a temporary worktree) for the "before" CPU
#                    and error columns, e.g. --baseline c0aace6 (the commit before issue 7)
#     --baseline-timing T  timing of the baseline rows (default reactive, which every revision has)
#     --out DIR      run folders (default out/bench)
#     --no-doc       do not (re)write docs/BENCHMARKS.md
# Timings mean something only on an otherwise idle machine: the table records the load average.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
BUILD=1 BASELINE="" ARGS=()
while [ $# -gt 0 ]; do
  case "$1" in
    --no-build) BUILD=0; shift ;;
    --baseline) BASELINE=$2; shift 2 ;;
    *) ARGS+=("$1"); shift ;;
  esac
done
TARGET="${CARGO_TARGET_DIR:-$ROOT/target}"
if [ "$BUILD" = 1 ]; then
  echo "== build (release)"
  cargo build -q --release -p world_node -p planner_node -p leader_node -p agent_node -p formation_cli
  cargo build -q --release -p formation_node --bin pingpong
fi
BASEBIN=""
if [ -n "$BASELINE" ]; then
  BDIR="$TARGET/bench-baseline-$BASELINE"
  if [ ! -x "$BDIR/target/release/world_node" ]; then
    echo "== build baseline $BASELINE (release, in $BDIR)"
    rm -rf "$BDIR/src"; mkdir -p "$BDIR"
    git worktree add --detach "$BDIR/src" "$BASELINE" >/dev/null
    (cd "$BDIR/src" && CARGO_TARGET_DIR="$BDIR/target" cargo build -q --release -p world_node -p planner_node -p leader_node -p agent_node -p formation_cli)
    git worktree remove --force "$BDIR/src"
  fi
  BASEBIN="$BDIR/target/release"
  ARGS+=(--baseline-bin "$BASEBIN" --baseline-rev "$BASELINE")
fi
exec launch_scripts/netns.sh python3 "$ROOT/tools/bench.py" --bin "$TARGET/release" "${ARGS[@]}"
