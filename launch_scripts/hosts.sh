#!/usr/bin/env bash
# hosts.sh — many "hosts" on one machine: every process in its own network namespace, all joined
# by veth links to one Linux bridge (a plain Ethernet switch), inside an outer private namespace
# so nothing touches the real network. DDS discovers across it by ordinary multicast (SPDP to
# 239.255.0.1 over the bridge) — nothing a real LAN would not have: each host has one interface
# (eth0, 10.77.0.N/16, multicast on, the usual 224.0.0.0/4 route), the bridge floods multicast
# like an unmanaged switch.
#
#   usage: launch_scripts/hosts.sh lan [--netem "ARGS"] CMD [ARGS...]
#            make the outer namespace and the bridge, then run CMD in it (it is the "switch"
#            host, 10.77.0.1); inside, `hosts.sh host NAME CMD...` starts CMD on a new host.
#            --netem ARGS: a `tc qdisc ... netem ARGS` (e.g. "delay 5ms loss 1%") on every host's
#            link, both directions (needs sch_netem in the kernel; fails with the evidence if not).
#          launch_scripts/hosts.sh host NAME CMD [ARGS...]
#            (inside `lan`) run CMD on a new host NAME: exec's CMD in the same process, so a
#            caller's $! is CMD's pid (kill -9 works as on a real host).
#          launch_scripts/hosts.sh check
#            say whether veth, bridge and netem are available here.
# run_example.sh --hosts [--netem "ARGS"] uses it: world, planner and each agent on its own host.
set -euo pipefail
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
SELF="$HERE/hosts.sh"
BR=fbr0
SUBNET=10.77

die() { echo "hosts.sh: $*" >&2; exit 126; }

# Enable multicast and the multicast route on one interface (every host, and the switch host).
mcast_if() { # dev
  ip link set "$1" multicast on
  ip link set "$1" up
  ip route replace 224.0.0.0/4 dev "$1"
}

netem_ok() { # try a netem qdisc on a throwaway veth; prints the error if it fails
  ip link add fh_probe type veth peer name fh_probe2 2>/dev/null || return 1
  local err=0
  tc qdisc add dev fh_probe root netem delay 1ms 2>&1 || err=1
  ip link del fh_probe 2>/dev/null || true
  return $err
}

case "${1:-}" in
  check)
    exec unshare -rn bash -c '
      ip link add vA type veth peer name vB && echo "veth: ok" || echo "veth: NOT available"
      ip link add b0 type bridge && echo "bridge: ok" || echo "bridge: NOT available"
      ip link set vA up
      if tc qdisc add dev vA root netem delay 1ms 2>/tmp/hosts-netem.$$; then echo "netem: ok"
      else echo "netem: NOT available: $(cat /tmp/hosts-netem.$$)"
        [ -r /proc/config.gz ] && zcat /proc/config.gz | grep -E "CONFIG_NET_SCH_NETEM|CONFIG_MODULES" || true; fi
      rm -f /tmp/hosts-netem.$$'
    ;;
  lan)
    shift
    NETEM=""
    if [ "${1:-}" = --netem ]; then [ $# -ge 2 ] || die "--netem needs its arguments"; NETEM=$2; shift 2; fi
    [ $# -gt 0 ] || die "lan needs a command"
    command -v ip >/dev/null && command -v unshare >/dev/null && command -v nsenter >/dev/null \
      || die "needs iproute2 (ip, tc) and util-linux (unshare, nsenter)"
    if [ "${FORMATION_HOSTS:-}" != 1 ]; then
      # the outer namespace: a user namespace (uid 0 inside) with its own network
      exec unshare -rn -- env FORMATION_HOSTS=1 FORMATION_HOSTS_NETEM="$NETEM" "$SELF" lan "$@"
    fi
    ip link set lo up
    ip link set lo multicast on
    ip link add "$BR" type bridge
    # an unmanaged switch: no IGMP snooping (it floods multicast); no STP delay
    ip link set "$BR" type bridge stp_state 0 forward_delay 0 mcast_snooping 0
    ip addr add "$SUBNET.0.1/16" dev "$BR"
    mcast_if "$BR"
    if [ -n "${FORMATION_HOSTS_NETEM:-}" ]; then
      out=$(netem_ok) || die "--netem '$FORMATION_HOSTS_NETEM': tc netem is not available in this kernel: ${out:-error} (see 'hosts.sh check')"
    fi
    mkdir -p "${TMPDIR:-/tmp}/formation-hosts.$$"
    export FORMATION_NETNS=1 FORMATION_HOSTS_DIR="${TMPDIR:-/tmp}/formation-hosts.$$"
    trap 'rm -rf "$FORMATION_HOSTS_DIR"' EXIT
    # The command runs as a child; a SIGTERM or SIGINT to this process (a test stopping the run,
    # Ctrl-C) is passed on to it as SIGTERM, so that it stops its nodes. Otherwise this shell would
    # die alone and leave the command and its nodes running.
    "$@" &
    child=$!
    trap 'kill -TERM "$child" 2>/dev/null || true' TERM INT
    set +e
    wait "$child"; rc=$?
    # a trapped signal ends `wait` early: wait again until the child has exited
    while kill -0 "$child" 2>/dev/null; do wait "$child"; rc=$?; done
    exit "$rc"
    ;;
  host)
    shift
    [ "${FORMATION_HOSTS:-}" = 1 ] || die "'host' runs only inside 'hosts.sh lan'"
    [ $# -ge 2 ] || die "usage: hosts.sh host NAME CMD..."
    NAME=$1; shift
    # the next free host number (atomic: mkdir)
    n=2
    while ! mkdir "$FORMATION_HOSTS_DIR/$n" 2>/dev/null; do n=$((n + 1)); done
    echo "$NAME" > "$FORMATION_HOSTS_DIR/$n/name"
    [ "$n" -lt 65000 ] || die "too many hosts"
    ADDR="$SUBNET.$((n / 256)).$((n % 256))"
    LINK="fh$n"
    me=$$
    outer=$(readlink /proc/self/ns/net)
    # In the background, once this process is in its new namespace: plug its cable into the switch.
    (
      for _ in $(seq 500); do
        [ "$(readlink "/proc/$me/ns/net" 2>/dev/null)" != "$outer" ] && break
        sleep 0.01
      done
      ip link add "$LINK" type veth peer name eth0 netns "$me"
      ip link set "$LINK" master "$BR"
      ip link set "$LINK" up
      if [ -n "${FORMATION_HOSTS_NETEM:-}" ]; then
        # this side delays what goes to the host; the host's side what comes from it
        # shellcheck disable=SC2086
        tc qdisc add dev "$LINK" root netem $FORMATION_HOSTS_NETEM
      fi
    ) &
    # same process (no fork), new network namespace; then configure eth0 and exec CMD
    exec unshare -n -- bash -c '
      set -e
      for _ in $(seq 500); do ip link show eth0 >/dev/null 2>&1 && break; sleep 0.01; done
      ip link show eth0 >/dev/null 2>&1 || { echo "hosts.sh: host '"$NAME"': no link to the switch" >&2; exit 126; }
      ip link set lo up
      ip addr add '"$ADDR"'/16 dev eth0
      ip link set eth0 multicast on
      ip link set eth0 up
      ip route replace 224.0.0.0/4 dev eth0
      if [ -n "${FORMATION_HOSTS_NETEM:-}" ]; then tc qdisc add dev eth0 root netem $FORMATION_HOSTS_NETEM; fi
      # wait until the switch side is up (carrier), so the first discovery packets are not lost
      for _ in $(seq 200); do ip -o link show eth0 | grep -q LOWER_UP && break; sleep 0.01; done
      exec "$@"' hosts.sh "$@"
    ;;
  -h|--help|"")
    sed -n '2,21p' "$0" | sed 's/^# \{0,1\}//'
    ;;
  *) die "unknown subcommand '$1' (lan, host, check)" ;;
esac
