#!/usr/bin/env bash
# Source this file: creates ./.venv if it is missing (or its pinned requirements
# changed), installs slipctl into it, activates it, and isolates ROS 2 traffic.
# Used by scripts/main and scripts/test; safe to source repeatedly (it sets no
# shell options, so an interactive shell is left as it was).
SLIPCTL_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${SLIPCTL_VENV:-$SLIPCTL_ROOT/.venv}"
PY="${PYTHON:-python3}"
stamp_of() { cat "$SLIPCTL_ROOT/requirements.txt" "$SLIPCTL_ROOT/requirements-dev.txt" "$SLIPCTL_ROOT/setup.py" | sha256sum | cut -d' ' -f1; }
want="$(stamp_of)"
if [ ! -x "$VENV/bin/python" ] || [ "$(cat "$VENV/.slipctl-stamp" 2>/dev/null)" != "$want" ]; then
  echo "slipctl: setting up $VENV (first run takes about a minute)..." >&2
  { [ -x "$VENV/bin/python" ] || "$PY" -m venv "$VENV"; } || return 1
  "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check \
    -r "$SLIPCTL_ROOT/requirements-dev.txt" 2> >(grep -v "^WARNING: Location" >&2) || return 1
  "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps \
    --no-build-isolation -e "$SLIPCTL_ROOT" 2> >(grep -v "^WARNING: Location" >&2) || return 1
  # compile the controller's numba kernels into their cache now, not at the first start
  "$VENV/bin/python" -m slipctl.ros.warmup \
    || echo "slipctl: kernel warm-up failed; the first start will compile them" >&2
  echo "$want" > "$VENV/.slipctl-stamp"
fi
# shellcheck disable=SC1091
source "$VENV/bin/activate" || return 1
# The ROS wheels' bootstrap (ros_wheels_bootstrapper.pth) re-executes every Python
# start once to put its libraries on LD_LIBRARY_PATH (about 0.1 s a start): exported
# here, as that re-executed interpreter has them, each process starts once.
case ":${LD_LIBRARY_PATH:-}:" in
  *":$VENV/lib:"*) ;;
  *) if ld="$(env -u _ROS_WHEELS_BOOTSTRAP_COMPLETE "$VENV/bin/python" -c \
          'import os; print(os.environ.get("LD_LIBRARY_PATH", ""))')"; then
       export LD_LIBRARY_PATH="$ld" _ROS_WHEELS_BOOTSTRAP_COMPLETE=1
     fi ;;
esac
export MPLBACKEND="${MPLBACKEND:-Agg}"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
cd "$SLIPCTL_ROOT" || return 1
