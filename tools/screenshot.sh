#!/usr/bin/env bash
# Screenshot of a Rerun recording in the real viewer, headless (not run in CI).
#
#   tools/screenshot.sh RECORDING.rrd OUT.png [WAIT_S]
#
# Needs Debian's xvfb and mesa-vulkan-drivers (lavapipe software Vulkan):
#   apt-get install -y xvfb mesa-vulkan-drivers
# Starts Xvfb on display :99 (1600x1000) unless one is already running there, opens the
# recording with `rerun --renderer vulkan --screenshot-to OUT.png` (the GL renderer fails
# here: no R32Float render target) and waits up to WAIT_S seconds (default 180: software
# rendering is slow). Uses the rerun of the active Python environment (or $RERUN_BIN).
set -euo pipefail
if [ $# -lt 2 ]; then
  echo "usage: $0 RECORDING.rrd OUT.png [WAIT_S]" >&2
  exit 2
fi
rrd=$1
out=$2
wait_s=${3:-180}
[ -f "$rrd" ] || { echo "$0: no such recording: $rrd" >&2; exit 2; }
rerun_bin=${RERUN_BIN:-$(command -v rerun || true)}
[ -n "$rerun_bin" ] || { echo "$0: rerun not found (activate the venv or set RERUN_BIN)" >&2; exit 2; }
command -v Xvfb >/dev/null || { echo "$0: Xvfb not found (apt-get install -y xvfb mesa-vulkan-drivers)" >&2; exit 2; }
display=${SCREENSHOT_DISPLAY:-:99}
xvfb_pid=
if ! xdpyinfo -display "$display" >/dev/null 2>&1 && [ ! -e "/tmp/.X11-unix/X${display#:}" ]; then
  Xvfb "$display" -screen 0 "${SCREENSHOT_SIZE:-1920x1200}x24" >/dev/null 2>&1 &
  xvfb_pid=$!
  sleep 2
fi
cleanup() { [ -n "$xvfb_pid" ] && kill "$xvfb_pid" 2>/dev/null || true; }
trap cleanup EXIT
rm -f "$out"
RUST_LOG=${RUST_LOG:-error} DISPLAY=$display timeout "$wait_s" "$rerun_bin" "$rrd" --renderer vulkan --screenshot-to "$out" --window-size "${SCREENSHOT_SIZE:-1920x1200}" --hide-welcome-screen \
  >/tmp/screenshot-rerun.log 2>&1 || true
if [ -s "$out" ]; then
  echo "wrote $out"
else
  echo "$0: no screenshot after ${wait_s} s; see /tmp/screenshot-rerun.log" >&2
  exit 1
fi
