#!/usr/bin/env bash
# Build planner_node against rustdds 0.15.1 with rustdds-0.15.1-preemptive-acknack.patch applied,
# without touching the repository: the crate is copied from the cargo registry into DIR, patched
# there, and used through `cargo --config 'patch.crates-io.rustdds.path=...'` with its own target
# directory (DIR/target). Run outside any network namespace (cargo may need the registry).
#   docs/upstream/try_patched_rustdds.sh [DIR]        # default DIR: /tmp/rustdds-patched
# then measure (README, "Real ROS 2 here"):
#   launch_scripts/netns.sh bash -c '. tools/ros_env.sh && CARGO_TARGET_DIR=DIR/target \
#       python tools/goal_loss.py --system planner --count 100 --sender process --keep-alive 0.1'
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../.." && pwd)
dir=${1:-/tmp/rustdds-patched}
src=$(ls -d "${CARGO_HOME:-$HOME/.cargo}"/registry/src/*/rustdds-0.15.1 2>/dev/null | head -n 1)
if [ -z "$src" ]; then
  (cd "$root" && cargo fetch -q)
  src=$(ls -d "${CARGO_HOME:-$HOME/.cargo}"/registry/src/*/rustdds-0.15.1 | head -n 1)
fi
mkdir -p "$dir"
rm -rf "$dir/rustdds-0.15.1"
cp -a "$src" "$dir/rustdds-0.15.1"
(cd "$dir/rustdds-0.15.1" && patch -p1 -s < "$here/rustdds-0.15.1-preemptive-acknack.patch")
cp "$root/Cargo.lock" "$dir/Cargo.lock.orig"
trap 'cp "$dir/Cargo.lock.orig" "$root/Cargo.lock"' EXIT   # the patch entry must not stay in our lock file
(cd "$root" && CARGO_TARGET_DIR="$dir/target" cargo build -q -p planner_node \
   --config "patch.crates-io.rustdds.path=\"$dir/rustdds-0.15.1\"")
echo "patched planner_node: $dir/target/debug/planner_node (use CARGO_TARGET_DIR=$dir/target)"
