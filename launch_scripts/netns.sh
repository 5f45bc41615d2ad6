#!/usr/bin/env bash
# netns.sh — run a command in a fresh, private network namespace that has only the loopback
# interface (up, multicast on, route 224.0.0.0/4 via lo), so DDS discovery and data never
# leave this machine and never meet other test runs.
#
#   usage: launch_scripts/netns.sh CMD [ARGS...]
#   e.g.   launch_scripts/netns.sh cargo test -p formation_node --test interop
#
# * As root (or with CAP_SYS_ADMIN): `unshare --net`.
# * As a normal user, where unprivileged user namespaces are allowed:
#   `unshare --user --map-root-user --net` (the command then runs as uid 0 *inside* the user
#   namespace only; files it creates belong to you).
# * Neither possible: exits 126 with an explanation.
# * Already inside a namespace made by this script (FORMATION_NETNS=1): just execs CMD.
#
# Every process CMD starts lives in that namespace; it disappears when they have all exited.
set -euo pipefail

if [ $# -eq 0 ] || [ "${1:-}" = "-h" ] || [ "${1:-}" = "--help" ]; then
  sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//' >&2
  [ $# -eq 0 ] && exit 2 || exit 0
fi

if [ "${FORMATION_NETNS:-}" = "1" ]; then
  exec "$@"
fi

# The part that runs inside the new namespace: bring lo up, enable multicast, add the route.
inner='
set -e
if command -v ip >/dev/null 2>&1; then
  ip link set lo up
  ip link set lo multicast on
  ip route add 224.0.0.0/4 dev lo 2>/dev/null || ip route replace 224.0.0.0/4 dev lo
else
  echo "netns.sh: the \"ip\" command (iproute2) is needed inside the namespace" >&2
  exit 126
fi
export FORMATION_NETNS=1
exec "$@"'

try_unshare() {
  # $@: unshare options. Probe first with a no-op so that a failure to create the namespace
  # is told apart from CMD failing.
  unshare "$@" -- true 2>/dev/null
}

if ! command -v unshare >/dev/null 2>&1; then
  echo "netns.sh: 'unshare' (util-linux) not found; cannot create a private network namespace" >&2
  exit 126
fi

if [ "$(id -u)" = "0" ] && try_unshare --net; then
  exec unshare --net -- bash -c "$inner" netns.sh "$@"
fi
if try_unshare --user --map-root-user --net; then
  exec unshare --user --map-root-user --net -- bash -c "$inner" netns.sh "$@"
fi
if try_unshare -rn; then
  exec unshare -rn -- bash -c "$inner" netns.sh "$@"
fi

cat >&2 <<MSG
netns.sh: cannot create a private network namespace.
  - not root (uid $(id -u)), or 'unshare --net' was refused (no CAP_SYS_ADMIN), and
  - unprivileged user namespaces are not available
    (check: sysctl kernel.unprivileged_userns_clone / user.max_user_namespaces,
     or an AppArmor restriction: kernel.apparmor_restrict_unprivileged_userns).
Run as root, enable user namespaces, or use /work/shared/bin/netns-run.
MSG
exit 126
