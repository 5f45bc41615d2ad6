#!/usr/bin/env bash
# run_example.sh — the paper's example as separate ROS 2 processes:
#   world_node, planner_node, one leader_node per leader, one agent_node per follower.
#
# By default everything runs in a private network namespace (launch_scripts/netns.sh), so DDS
# discovery never leaves this machine; --host-network joins the host network instead, to meet a
# real ROS 2 graph (set ROS_DOMAIN_ID as usual).
#
# usage: launch_scripts/run_example.sh [--mode lockstep|realtime] [--rate HZ] [--law tracking|gain]
#          [--timing reactive|predictive|pipelined|pipelined_3|pipelined_4|auto] [--out DIR] [--scenario FILE] [--formation FILE]
#          [--duration S] [--real-time-factor X] [--seed N] [--host-network] [--release|--debug]
#          [--no-build] [--reverse-order] [--late ID:SECONDS] [--noise-pos M] [--noise-yaw RAD]
#          [--loop-qos reliable|best_effort] [--quiet] [--hosts [--netem "delay 5ms"]] [--world-param NAME:=VALUE]... [--planner-param NAME:=VALUE]... [--installed]
#          [--platform single_integrator|omni|diff_drive_payload] [--supervise [--join ID:T[:X,Y,PHI]] [--rate-steps "T:M,..."] [--rate-adapt]] [--secure] [--max-input-age S|auto|off]
# --secure: DDS Security (issue 20): builds the nodes with the cargo feature `security` (OpenSSL
#   compiled from source by openssl-src: a C compiler, make, perl), makes the formation's keystore in OUT/keystore
#   (tools/make_keystore.sh: one identity per node, permissions from the formation's graph; the
#   build goes to target/secure unless CARGO_TARGET_DIR is set) and
#   runs every node with ROS_SECURITY_ENABLE=true, ROS_SECURITY_STRATEGY=Enforce,
#   ROS_SECURITY_KEYSTORE=OUT/keystore (each node's enclave is its node name). A node whose
#   enclave is missing or wrong refuses to start. --keystore DIR (with --secure): use this keystore
#   (made by tools/make_keystore.sh for the same formation) instead of making one.
# --supervise: every agent publishes /agent_<k>/status heartbeats (status_period 0.2 s), the
#   planner runs the supervisor (supervise:=true), and every agent and the world follow its
#   /formation/design (follow_design:=true): an agent lost for good is detected, the survivors'
#   design announced, and the team switches to it at the announced tick (issue 19).
#   --join ID:T: spare ID of the formation file (formation.spares) is started (agent_node
#   join:=true, no parameter file) once the world reaches t = T s (the first of its progress lines,
#   every 5 s, at or after T); it asks to join, and the team
#   switches to the supervisor's design with it. ID:T:X,Y,PHI: the spare announces that nominal
#   pose (nominal_pose:=[X, Y, PHI]); the supervisor declines one that is not the file's.
#   --rate-steps "T:M,...": the supervisor steps the team's control rate to the nominal one / M
#   from the first control tick at or after T s (announced 2 s ahead; the tick numbering stays
#   nominal; M = 1: back to the nominal rate) (issue 21). --rate-adapt: it adopts its rate rule's
#   advice (down when more than 5 % of the agent-ticks are late over 1 s, back up after 10 s
#   below 0.5 %); without it the advice is only said.
# --platform: every agent on this robot base model (README, "Driving real bases"): the formation file
#   plus `platform: KIND`, written to OUT/formation.yaml and used by every process.
# --installed: the executables of the colcon-built packages, each where `ros2 run PKG EXE` finds it:
#   the first prefix on AMENT_PREFIX_PATH whose ament index lists PKG, then lib/PKG/EXE (after
#   tools/setup_colcon.sh and `. tools/ros_env.sh`: .ros/install/<pkg>/lib/<pkg>/); no cargo build;
#   the paths used are in OUT/logs/executables.txt.
# --hosts: every process on its own "host" (network namespace) behind one bridge (launch_scripts/hosts.sh).
# --timing: pipelined (default in realtime) computes each command two ticks ahead (each sweep has
#   two periods; the planner publishes two ticks ahead); predictive one tick ahead; reactive
#   (default in lockstep, today's behaviour in realtime) answers each tick's measurements;
#   pipelined_3 / pipelined_4 three or four ticks ahead, for a sweep whose critical path
#   (`formation check` prints it) does not fit in two periods; auto: the depth `formation check
#   FILE --rate RATE` chooses from that path (said on stderr).
# --loop-qos: reliability of the in-loop readers (measurements, sweep, cmd_vel_stamped); default
#   reliable; best_effort saves the ACKNACK traffic (about 20 % of an agent's CPU, measured) but
#   loses samples under overload (see docs/BENCHMARKS.md).
# --max-input-age S|auto|off: every agent sheds, unprocessed, an input stamped more than S s before the
#   world's clock (issue 21, an experiment: a node that fell behind skips to the present instead
#   of working through a backlog; counted as `shed` in summary.json's agents_closing); auto:
#   (ticks ahead + 3) periods; default off (the agents' own bound, 64 periods: only a replayed
#   history is that old). Measured in docs/DESIGN.md ("Shedding old inputs"): it does not keep a
#   team above its capacity from the all-missed state, and a tight bound cuts the prediction chain.
# Build profile: realtime uses the release build unless --debug; lockstep the debug build unless
#   --release.
# Leaves in the output folder: logs/*.log, params/*.yaml, trajectory.csv, summary.json, *.png.
# --record FILE.mcap: formation_record (started first, stopped by SIGINT after the world) records
#   every topic of the README's table into FILE (ROS 2 schemas, CDR; `ros2 bag info`, Foxglove);
#   with --supervise also /formation/design and every /agent_<k>/status.
set -euo pipefail

HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
ROOT=$(dirname "$HERE")

MODE=lockstep RATE=100 LAW="" OUT="$ROOT/out/example" SCENARIO="" FORMATION="$ROOT/config/paper_example.yaml"
DURATION="" RTF=1 SEED="" HOSTNET=0 PROFILE="" BUILD=1 REVERSE=0 LATE="" QUIET=0 TIMING=""
NOISE_POS=0 NOISE_YAW=0 LOOP_QOS=""
MAX_AGE=""
STEP_TIMEOUT=5 STARTUP_TIMEOUT=90 HOSTS=0 NETEM="" WORLD_EXTRA=() PLANNER_EXTRA=() INSTALLED=0
RECORD="" PLATFORM="" SUPERVISE=0 SECURE=0 KEYSTORE="" JOIN="" RATE_STEPS="" RATE_ADAPT=0

die() { echo "run_example: $*" >&2; exit 2; }
need() { [ $# -ge 2 ] || die "$1 needs a value"; }
ORIG_ARGS=("$@")
while [ $# -gt 0 ]; do
  case "$1" in
    --mode) need "$@"; MODE=$2; shift 2 ;;
    --rate) need "$@"; RATE=$2; shift 2 ;;
    --law) need "$@"; LAW=$2; shift 2 ;;
    --timing) need "$@"; TIMING=$2; shift 2 ;;
    --noise-pos) need "$@"; NOISE_POS=$2; shift 2 ;;
    --loop-qos) need "$@"; LOOP_QOS=$2; shift 2 ;;
    --max-input-age) need "$@"; MAX_AGE=$2; shift 2 ;;
    --noise-yaw) need "$@"; NOISE_YAW=$2; shift 2 ;;
    --out) need "$@"; OUT=$2; shift 2 ;;
    --scenario) need "$@"; SCENARIO=$2; shift 2 ;;
    --formation) need "$@"; FORMATION=$2; shift 2 ;;
    --duration) need "$@"; DURATION=$2; shift 2 ;;
    --real-time-factor) need "$@"; RTF=$2; shift 2 ;;
    --seed) need "$@"; SEED=$2; shift 2 ;;
    --late) need "$@"; LATE=$2; shift 2 ;;
    --step-timeout) need "$@"; STEP_TIMEOUT=$2; shift 2 ;;
    --host-network) HOSTNET=1; shift ;;
    --release) PROFILE=release; shift ;;
    --debug) PROFILE=debug; shift ;;
    --no-build) BUILD=0; shift ;;
    --reverse-order) REVERSE=1; shift ;;
    --quiet) QUIET=1; shift ;;
    --hosts) HOSTS=1; shift ;;
    --netem) need "$@"; NETEM=$2; shift 2 ;;
    --world-param) need "$@"; WORLD_EXTRA+=(-p "$2"); shift 2 ;;
    --planner-param) need "$@"; PLANNER_EXTRA+=(-p "$2"); shift 2 ;;
    --installed) INSTALLED=1 BUILD=0; shift ;;
    --record) need "$@"; RECORD=$2; shift 2 ;;
    --secure) SECURE=1; shift ;;
    --keystore) need "$@"; KEYSTORE=$2; shift 2 ;;
    --platform) need "$@"; PLATFORM=$2; shift 2 ;;
    --supervise) SUPERVISE=1; shift ;;
    --join) need "$@"; JOIN=$2; shift 2 ;;
    --rate-steps) need "$@"; RATE_STEPS=$2; shift 2 ;;
    --rate-adapt) RATE_ADAPT=1; shift ;;
    -h|--help) awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$0"; exit 0 ;;
    *) die "unknown option '$1' (see --help)" ;;
  esac
done
case "$MODE" in lockstep|realtime) ;; *) die "--mode must be lockstep or realtime, not '$MODE'" ;; esac
case "$LAW" in ""|tracking|gain) ;; *) die "--law must be tracking or gain, not '$LAW'" ;; esac
[ -z "$NETEM" ] || [ "$HOSTS" = 1 ] || die "--netem needs --hosts"
[ -n "$TIMING" ] || { [ "$MODE" = realtime ] && TIMING=pipelined || TIMING=reactive; }
case "$TIMING" in predictive|pipelined|pipelined_3|pipelined_4|reactive|auto) ;; *) die "--timing must be reactive, predictive, pipelined, pipelined_3, pipelined_4 or auto, not '$TIMING'" ;; esac
[ -n "$LOOP_QOS" ] || LOOP_QOS=reliable
case "$LOOP_QOS" in reliable|best_effort) ;; *) die "--loop-qos must be reliable or best_effort, not '$LOOP_QOS'" ;; esac
[ -n "$PROFILE" ] || { [ "$MODE" = realtime ] && PROFILE=release || PROFILE=debug; }
[ -f "$FORMATION" ] || die "formation file '$FORMATION' not found"
[ -z "$SCENARIO" ] || [ -f "$SCENARIO" ] || die "scenario file '$SCENARIO' not found"
FORMATION=$(cd "$(dirname "$FORMATION")" && pwd)/$(basename "$FORMATION")
[ -z "$KEYSTORE" ] || [ "$SECURE" = 1 ] || die "--keystore needs --secure"
if [ -n "$RATE_STEPS" ] || [ "$RATE_ADAPT" = 1 ]; then
  [ "$SUPERVISE" = 1 ] || die "--rate-steps and --rate-adapt need --supervise (the supervisor announces a rate step)"
fi
if [ -n "$JOIN" ]; then
  [ "$SUPERVISE" = 1 ] || die "--join needs --supervise (the supervisor adds the spare)"
  [ "$SECURE" = 0 ] || die "--join with --secure: the keystore (tools/make_keystore.sh) has no identity for a spare yet"
  NUM='-?[0-9]+(\.[0-9]+)?'
  [[ "$JOIN" =~ ^[0-9]+:[0-9]+(\.[0-9]+)?(:$NUM,$NUM,$NUM)?$ ]] ||
    die "--join must be ID:T or ID:T:X,Y,PHI (a spare's id, a time in s, its nominal pose), not '$JOIN'"
  grep -qE "^  spares:" "$FORMATION" || die "--join $JOIN: $FORMATION lists no spares (formation.spares)"
fi
[ -z "$SCENARIO" ] || SCENARIO=$(cd "$(dirname "$SCENARIO")" && pwd)/$(basename "$SCENARIO")
case "$PLATFORM" in ""|single_integrator|omni|diff_drive_payload) ;; *) die "--platform must be single_integrator, omni or diff_drive_payload, not '$PLATFORM'" ;; esac
if [ -n "$PLATFORM" ] && grep -q '^platform:' "$FORMATION"; then
  die "--platform $PLATFORM: $FORMATION already has a top-level platform: (edit the file instead)"
fi
if [ -n "$RECORD" ]; then
  mkdir -p "$(dirname "$RECORD")" || die "cannot create the folder of --record $RECORD"
  RECORD=$(cd "$(dirname "$RECORD")" && pwd)/$(basename "$RECORD")
fi

say() { [ "$QUIET" = 1 ] || echo "$*"; }
# --secure: the nodes built with the feature `security` live in their own target dir, so the open
# and the secured builds never replace each other's binaries
[ "$SECURE" = 1 ] && export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$ROOT/target/secure}"

# Build first, outside any network namespace: cargo may need the registry, and a private
# namespace has no network.
if [ "$BUILD" = 1 ]; then
  if [ "${FORMATION_NETNS:-}" = 1 ]; then
    say "note: already inside a private network namespace; building offline (cargo --offline)"
    offline=(--offline)
  else
    offline=()
  fi
  say "building (cargo, $PROFILE) ..."
  flags=(); [ "$PROFILE" = release ] && flags=(--release)
  [ "$SECURE" = 1 ] && flags+=(--features world_node/security,planner_node/security,leader_node/security,agent_node/security)
  (cd "$ROOT" && cargo build -q "${offline[@]}" "${flags[@]}" -p world_node -p planner_node -p leader_node -p agent_node -p formation_cli)
fi

# Then into the private network namespace (unless asked for the host network), or onto many
# hosts (launch_scripts/hosts.sh), without building again.
if [ "$HOSTS" = 1 ] && [ "${FORMATION_HOSTS:-}" != 1 ]; then
  exec "$HERE/hosts.sh" lan ${NETEM:+--netem "$NETEM"} "$0" "${ORIG_ARGS[@]}" --no-build
fi
HOST=(); [ "$HOSTS" = 1 ] && HOST=("$HERE/hosts.sh" host)
if [ "$HOSTNET" = 0 ] && [ "${FORMATION_NETNS:-}" != 1 ]; then
  exec "$HERE/netns.sh" "$0" "${ORIG_ARGS[@]}" --no-build
fi
# EXE[name]: the executable of each node and of the CLI (`formation`)
declare -A EXE
if [ "$INSTALLED" = 1 ]; then
  ament_exe() { # package executable: what `ros2 run` starts (ros2run: get_package_prefix + lib/<pkg>/)
    local pkg=$1 exe=$2 prefix
    local IFS=:
    for prefix in ${AMENT_PREFIX_PATH:-}; do
      [ -n "$prefix" ] && [ -e "$prefix/share/ament_index/resource_index/packages/$pkg" ] || continue
      [ -x "$prefix/lib/$pkg/$exe" ] || die "package $pkg (prefix $prefix) has no executable lib/$pkg/$exe"
      EXE[$exe]="$prefix/lib/$pkg/$exe"
      return 0
    done
    die "package '$pkg' is not in the ament index (AMENT_PREFIX_PATH='${AMENT_PREFIX_PATH:-}'; run tools/setup_colcon.sh, then . tools/ros_env.sh)"
  }
  for pe in world_node:world_node planner_node:planner_node leader_node:leader_node agent_node:agent_node \
            formation_cli:formation; do
    ament_exe "${pe%%:*}" "${pe#*:}"
  done
else
  BIN="${CARGO_TARGET_DIR:-$ROOT/target}/$PROFILE"
  for b in world_node planner_node leader_node agent_node formation; do
    [ -x "$BIN/$b" ] || die "missing binary $BIN/$b (run without --no-build)"
    EXE[$b]="$BIN/$b"
  done
fi

if [ -n "$RECORD" ]; then # formation_record is a world_node executable
  if [ "$INSTALLED" = 1 ]; then ament_exe world_node formation_record; else EXE[formation_record]="$BIN/formation_record"; fi
  [ -x "${EXE[formation_record]}" ] || die "missing executable ${EXE[formation_record]} (run without --no-build)"
fi
mkdir -p "$OUT/logs" "$OUT/params"
OUT=$(cd "$OUT" && pwd)
rm -f "$OUT"/logs/*.log "$OUT"/params/*.yaml "$OUT/summary.json" "$OUT/trajectory.csv"
for b in world_node planner_node leader_node agent_node formation; do echo "$b ${EXE[$b]}"; done > "$OUT/logs/executables.txt"
if [ -n "$PLATFORM" ]; then
  # the formation file with every agent on this platform (one more top-level line), used by every process
  { cat "$FORMATION"; printf '\nplatform: %s\n' "$PLATFORM"; } > "$OUT/formation.yaml"
  FORMATION="$OUT/formation.yaml"
fi

"${EXE[formation]}" check "$FORMATION" --rate "$RATE" > "$OUT/check.txt" || { cat "$OUT/check.txt"; die "the formation is not admissible"; }
if [ "$TIMING" = auto ]; then # the pipeline depth the sweep's critical path asks for at this rate
  PIPE=$(grep '^pipeline at ' "$OUT/check.txt") || die "formation check printed no pipeline line"
  TIMING=$(sed -E 's/.*timing ([a-z_0-9]+) .*/\1/' <<< "$PIPE")
  echo "run_example: --timing auto: $PIPE" >&2
fi
"${EXE[formation]}" params "$FORMATION" --all --out-dir "$OUT/params" > /dev/null

if [ "$SECURE" = 1 ]; then # the formation's keystore; every node started below is secured (Enforce)
  if [ -z "$KEYSTORE" ]; then
    KEYSTORE="$OUT/keystore"
    FORMATION_BIN="${EXE[formation]}" "$ROOT/tools/make_keystore.sh" "$FORMATION" "$KEYSTORE" > "$OUT/logs/keystore.log" 2>&1 \
      || { cat "$OUT/logs/keystore.log" >&2; die "making the keystore failed"; }
    say "$(tail -n 1 "$OUT/logs/keystore.log")"
  fi
  [ -d "$KEYSTORE/enclaves" ] || die "--keystore $KEYSTORE: no enclaves/ folder (make it with tools/make_keystore.sh)"
  export ROS_SECURITY_KEYSTORE="$(cd "$KEYSTORE" && pwd)" ROS_SECURITY_ENABLE=true ROS_SECURITY_STRATEGY=Enforce
  unset ROS_SECURITY_ENCLAVE_OVERRIDE
fi

LEADERS=() FOLLOWERS=()
shopt -s nullglob
PARAM_FILES=("$OUT"/params/agent_*.yaml)
shopt -u nullglob
[ ${#PARAM_FILES[@]} -gt 0 ] || die "'formation params $FORMATION --all' wrote no agent_*.yaml into $OUT/params"
for f in "${PARAM_FILES[@]}"; do
  id=$(basename "$f" .yaml); id=${id#agent_}
  if grep -q 'role: *leader' "$f"; then LEADERS+=("$id"); else FOLLOWERS+=("$id"); fi
done
mapfile -t LEADERS < <(printf '%s\n' "${LEADERS[@]}" | sort -n)
mapfile -t FOLLOWERS < <(printf '%s\n' "${FOLLOWERS[@]}" | sort -n)

PIDS=() NAMES=()
stop_all() { # SIGTERM to every process started, up to 5 s to say their closing lines, then SIGKILL
  for pid in "${PIDS[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
  for _ in $(seq 50); do
    local alive=0
    for pid in "${PIDS[@]}"; do kill -0 "$pid" 2>/dev/null && alive=1; done
    [ "$alive" = 0 ] && break
    sleep 0.1
  done
  for pid in "${PIDS[@]}"; do kill -KILL "$pid" 2>/dev/null || true; done
  wait 2>/dev/null || true
}
cleanup() {
  local rc=$?
  trap - EXIT INT TERM
  stop_all
  exit "$rc"
}
trap cleanup EXIT
trap 'echo "run_example: interrupted, stopping all processes" >&2; exit 130' INT TERM

NSTARTED=0
start() { # name cmd...
  local name=$1; shift
  local pin=()
  # FORMATION_PIN=1 (experiment): each process on one CPU, round robin
  if [ "${FORMATION_PIN:-0}" = 1 ]; then pin=(taskset -c $((NSTARTED % $(nproc)))); fi
  NSTARTED=$((NSTARTED + 1))
  "${HOST[@]}" ${HOST:+"$name"} "${pin[@]}" "$@" > "$OUT/logs/$name.log" 2>&1 &
  PIDS+=($!) NAMES+=("$name")
  say "  started $name (pid $!)"
  # --secure: one start at a time (rustdds 0.15.1 loses some handshakes of participants that
  # start together: docs/DESIGN.md, "Security (issue 20)")
  [ "$SECURE" = 1 ] && sleep "${FORMATION_SECURE_STAGGER:-1}"
  return 0
}

SIM=(-p use_sim_time:=true)
SCEN=(); [ -n "$SCENARIO" ] && SCEN=(-p "scenario_file:=$SCENARIO")
LAWP=(); [ -n "$LAW" ] && LAWP=(-p "law:=$LAW")
WORLD=(-p "formation_file:=$FORMATION" "${SCEN[@]}" -p "mode:=$MODE" -p "rate:=$RATE" -p "out_dir:=$OUT"
       -p "real_time_factor:=$RTF" -p "step_timeout:=$STEP_TIMEOUT" -p "startup_timeout:=$STARTUP_TIMEOUT"
       -p "timing:=$TIMING" -p "noise_pos:=$NOISE_POS" -p "noise_yaw:=$NOISE_YAW" -p "loop_qos:=$LOOP_QOS")
[ -n "$DURATION" ] && WORLD+=(-p "duration:=$DURATION")
[ -n "$SEED" ] && WORLD+=(-p "seed:=$SEED")
[ -n "$LAW" ] && WORLD+=(-p "law:=$LAW")
[ "$SUPERVISE" = 1 ] && WORLD+=(-p "follow_design:=true")
WORLD+=("${WORLD_EXTRA[@]}")
SYNC=false; [ "$MODE" = lockstep ] && SYNC=true
# predictive: the leader waits for the planner's sample of t_{k+1} (published at t_k), at most
# half a period in realtime
MTIMEOUT=1.0
LOOKAHEAD=1
if [ "$TIMING" != reactive ]; then
  SYNC=true
  case "$TIMING" in pipelined) LOOKAHEAD=2 ;; pipelined_3) LOOKAHEAD=3 ;; pipelined_4) LOOKAHEAD=4 ;; esac
  [ "$MODE" = realtime ] && MTIMEOUT=$(awk -v r="$RATE" 'BEGIN { printf "%.6f", 0.5 / r }')
fi
# every agent runs at the world's rate (T = 1 / rate for the prediction)
AGENT=(-p "timing:=$TIMING" -p "control_rate:=$RATE" -p "loop_qos:=$LOOP_QOS")
# bounded input age (issue 21, --max-input-age): auto = (ticks ahead + 3) periods
[ -n "$MAX_AGE" ] || MAX_AGE=off
if [ "$MAX_AGE" = auto ]; then
  AHEAD=0
  case "$TIMING" in predictive) AHEAD=1 ;; pipelined) AHEAD=2 ;; pipelined_3) AHEAD=3 ;; pipelined_4) AHEAD=4 ;; esac
  MAX_AGE=$(awk -v a="$AHEAD" -v r="$RATE" 'BEGIN { printf "%.6f", (a + 3) / r }')
fi
case "$MAX_AGE" in
  off) ;;
  *) awk -v x="$MAX_AGE" 'BEGIN { exit !(x + 0 > 0) }' || die "--max-input-age must be a positive number of seconds, auto or off, not '$MAX_AGE'"
     AGENT+=(-p "max_input_age:=$MAX_AGE") ;;
esac
FOLLOWER_EXTRA=()
if [ "$SUPERVISE" = 1 ]; then
  AGENT+=(-p "status_period:=0.2" -p "follow_design:=true")
  PLANNER_EXTRA+=(-p "supervise:=true")
  [ -z "$RATE_STEPS" ] || PLANNER_EXTRA+=(-p "rate_steps:=$RATE_STEPS")
  [ "$RATE_ADAPT" = 0 ] || PLANNER_EXTRA+=(-p "rate_adapt:=true")
  # a follower marked gps: true may be promoted to leader (issue 19): it runs with the leaders' knobs then
  FOLLOWER_EXTRA=(-p "sync_maneuver:=$SYNC" -p "maneuver_timeout:=$MTIMEOUT")
fi

start_agent() { # id
  local id=$1
  if [[ " ${LEADERS[*]} " == *" $id "* ]]; then
    start "leader_$id" "${EXE[leader_node]}" --ros-args -r __node:=leader_node -r "__ns:=/agent_$id" \
      --params-file "$OUT/params/agent_$id.yaml" "${SIM[@]}" "${AGENT[@]}" -p "sync_maneuver:=$SYNC" -p "maneuver_timeout:=$MTIMEOUT"
  else
    start "agent_$id" "${EXE[agent_node]}" --ros-args -r __node:=agent_node -r "__ns:=/agent_$id" \
      --params-file "$OUT/params/agent_$id.yaml" "${SIM[@]}" "${AGENT[@]}" "${LAWP[@]}" "${FOLLOWER_EXTRA[@]}"
  fi
}

LATE_ID=${LATE%%:*} LATE_S=${LATE#*:}
ORDER=("${LEADERS[@]}" "${FOLLOWERS[@]}")
[ "$REVERSE" = 1 ] && mapfile -t ORDER < <(printf '%s\n' "${ORDER[@]}" | tac)

say "formation: $FORMATION (${#LEADERS[@]} leaders, ${#FOLLOWERS[@]} followers); mode $MODE at $RATE Hz, timing $TIMING, $([ "$INSTALLED" = 1 ] && echo "the installed executables (ament index)" || echo "$PROFILE build"); output $OUT"
RECORD_PID=""
if [ -n "$RECORD" ]; then
  RECORD_EXTRA=() # --supervise: the supervision topics too
  [ "$SUPERVISE" = 1 ] && RECORD_EXTRA=(-p "supervise:=true")
  start record "${EXE[formation_record]}" --ros-args -r __node:=formation_record -p "formation_file:=$FORMATION" \
    -p "output:=$RECORD" "${SIM[@]}" "${RECORD_EXTRA[@]}"
  RECORD_PID=$!
  for _ in $(seq 100); do # its subscriptions exist before any publisher starts
    grep -q "recording" "$OUT/logs/record.log" 2>/dev/null && break
    kill -0 "$RECORD_PID" 2>/dev/null || die "formation_record exited at start: $(tail -n 5 "$OUT/logs/record.log")"
    sleep 0.1
  done
fi
[ "$REVERSE" = 1 ] || start world "${EXE[world_node]}" --ros-args -r __node:=world_node "${WORLD[@]}"
[ "$REVERSE" = 1 ] || start planner "${EXE[planner_node]}" --ros-args -r __node:=planner_node -p "formation_file:=$FORMATION" "${SCEN[@]}" "${SIM[@]}" -p "publish_rate:=$RATE" -p "lookahead_ticks:=$LOOKAHEAD" "${PLANNER_EXTRA[@]}"
for id in "${ORDER[@]}"; do
  [ -n "$LATE" ] && [ "$id" = "$LATE_ID" ] && continue
  start_agent "$id"
done
if [ "$REVERSE" = 1 ]; then
  start planner "${EXE[planner_node]}" --ros-args -r __node:=planner_node -p "formation_file:=$FORMATION" "${SCEN[@]}" "${SIM[@]}" -p "publish_rate:=$RATE" -p "lookahead_ticks:=$LOOKAHEAD" "${PLANNER_EXTRA[@]}"
  start world "${EXE[world_node]}" --ros-args -r __node:=world_node "${WORLD[@]}"
fi
if [ -n "$LATE" ]; then
  say "  agent $LATE_ID starts ${LATE_S} s late"
  sleep "$LATE_S"
  start_agent "$LATE_ID"
fi
WORLD_PID=""
for i in "${!NAMES[@]}"; do [ "${NAMES[$i]}" = world ] && WORLD_PID=${PIDS[$i]}; done
if [ -n "$JOIN" ]; then # a spare joins once the world reaches t = T s
  JOIN_ID=${JOIN%%:*} JOIN_T=${JOIN#*:} JOIN_POSE=()
  if [[ "$JOIN_T" == *:* ]]; then
    P=${JOIN_T#*:} JOIN_T=${JOIN_T%%:*}
    JOIN_POSE=(-p "nominal_pose:=[${P//,/, }]")
  fi
  say "  spare $JOIN_ID starts when the world reaches t = $JOIN_T s (its first progress line at or after it)"
  # the world's progress lines ("t =   5.0 s ...") come every 5 s of world time
  until awk -v T="$JOIN_T" '/ t = *[0-9.]+ s/ { sub(/.* t = */, ""); if ($1 + 0 >= T + 0) f = 1 } END { exit !f }' \
    "$OUT/logs/world.log" 2>/dev/null; do
    kill -0 "$WORLD_PID" 2>/dev/null || break
    sleep 0.05
  done
  start "agent_$JOIN_ID" "${EXE[agent_node]}" --ros-args -r __node:=agent_node -r "__ns:=/agent_$JOIN_ID" \
    -p "agent_id:=$JOIN_ID" -p join:=true "${JOIN_POSE[@]}" "${SIM[@]}" "${AGENT[@]}" "${LAWP[@]}" "${FOLLOWER_EXTRA[@]}"
fi
say "running ${#PIDS[@]} processes; progress (world log):"

# Progress: the world's periodic lines, until it exits.
if [ "$QUIET" = 0 ]; then
  tail -n +1 -F --pid="$WORLD_PID" "$OUT/logs/world.log" 2>/dev/null | grep --line-buffered -E "t = |timeout|done|wrote|ERROR|error" &
fi
set +e
wait "$WORLD_PID"; WORLD_RC=$?
set -e
sleep 0.2
# a node that died early is an error worth seeing
for i in "${!NAMES[@]}"; do
  if ! kill -0 "${PIDS[$i]}" 2>/dev/null && [ "${NAMES[$i]}" != world ] && [ "${NAMES[$i]}" != record ]; then
    echo "run_example: ${NAMES[$i]} exited early; its log:" >&2; tail -n 20 "$OUT/logs/${NAMES[$i]}.log" >&2
  fi
done
if [ -n "$RECORD_PID" ]; then # SIGINT: formation_record finishes the file (summary, indexes)
  kill -INT "$RECORD_PID" 2>/dev/null || true
  set +e; wait "$RECORD_PID"; RECORD_RC=$?; set -e
  [ "$RECORD_RC" = 0 ] || { echo "run_example: formation_record failed (exit $RECORD_RC); its log:" >&2; tail -n 20 "$OUT/logs/record.log" >&2; }
  say "recorded: $RECORD ($(grep -o 'wrote .*' "$OUT/logs/record.log" | tail -n 1))"
fi
[ "$WORLD_RC" = 0 ] || { echo "run_example: world_node failed (exit $WORLD_RC); last lines:" >&2; tail -n 30 "$OUT/logs/world.log" >&2; exit 1; }
[ -f "$OUT/summary.json" ] || die "world_node wrote no summary.json"
# the agents' closing counters (what each shed, issue 21) into summary.json, once they stopped
stop_all
"${EXE[formation]}" collect "$OUT" > "$OUT/logs/collect.log" 2>&1 || echo "run_example: collecting the agents' counters failed (see $OUT/logs/collect.log)" >&2
"${EXE[formation]}" plot "$OUT" --formation "$FORMATION" > "$OUT/logs/plot.log" 2>&1 || echo "run_example: plotting failed (see $OUT/logs/plot.log)" >&2
say "summary ($OUT/summary.json):"
[ "$QUIET" = 1 ] || cat "$OUT/summary.json"
say ""
say "plots: $(ls "$OUT"/*.png 2>/dev/null | tr '\n' ' ')"
