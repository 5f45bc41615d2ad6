#!/usr/bin/env bash
# Creates (if absent) the Python venv .venv at the repo root and installs tests/python/requirements.txt
# (Eclipse Cyclone DDS Python binding, catkin_pkg, lxml) for the interop tests and monitors.
# Idempotent: when every pinned requirement is already installed it returns within a second or so.
#   tools/setup_python.sh            # set up / check
#   PYTHON=python3.11 tools/setup_python.sh
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/.venv"
req="$root/tests/python/requirements.txt"
py="${PYTHON:-python3}"

if [ ! -x "$venv/bin/python" ]; then
  echo "setup_python: creating $venv"
  if ! "$py" -m venv "$venv"; then
    echo "setup_python: '$py -m venv' failed (on Debian/Ubuntu: apt-get install python3-venv)" >&2
    exit 1
  fi
fi

# Fast path: all pinned requirements already satisfied (no network access needed).
if "$venv/bin/python" - "$req" <<'PY'
import sys
from importlib.metadata import version, PackageNotFoundError
ok = True
for line in open(sys.argv[1]):
    line = line.split("#", 1)[0].strip()
    if not line:
        continue
    name, _, want = line.partition("==")
    try:
        have = version(name.strip())
    except PackageNotFoundError:
        ok = False
        continue
    if want and have != want.strip():
        ok = False
sys.exit(0 if ok else 1)
PY
then
  echo "setup_python: $venv up to date"
else
  echo "setup_python: installing $req"
  "$venv/bin/python" -m pip install --disable-pip-version-check -q -r "$req"
fi
"$venv/bin/python" -c "import cyclonedds.idl, catkin_pkg, lxml" \
  || { echo "setup_python: imports failed" >&2; exit 1; }
