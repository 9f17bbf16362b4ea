#!/usr/bin/env bash
# Makes docs/images/ground_station_estimation.png: rover_server on the unobstructed-goal yard (soft
# soil, so dead reckoning drifts), the console under its own Xvfb display with the position-error
# tab open, a few drives and turns through rover_cli, then a grab of the console's window.
# Needs Xvfb, xdotool and ImageMagick's `import` (development tools, not project dependencies).
# Usage: docs/plots/ground_station_estimation.sh [OUT.png]
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-docs/images/ground_station_estimation.png}
bin=build/bin
display=:${ROVER_SHOT_DISPLAY:-97}
work=$(mktemp -d /tmp/rover-shot.XXXXXX)
pids=()
stop_all() { for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done; }
trap stop_all EXIT

Xvfb "$display" -screen 0 1600x1000x24 >"$work/xvfb.log" 2>&1 &
pids+=($!)
"$bin/rover_server" --port 0 --real-time 10 --world deploy/worlds/unobstructed_goal.textproto \
  >"$work/server.out" 2>"$work/server.log" &
pids+=($!)
for _ in $(seq 100); do grep -q '^listening on ' "$work/server.out" && break; sleep 0.1; done
port=$(sed -n 's/^listening on .*://p' "$work/server.out")
[ -n "$port" ] || { echo "rover_server did not start: $(tail -n 5 "$work/server.log")"; exit 1; }
DISPLAY=$display "$bin/ground_station" --port "$port" --tab "Position error" >"$work/console.log" 2>&1 &
pids+=($!)
window=""
for _ in $(seq 100); do
  window=$(DISPLAY=$display xdotool search --name "LSR ground station" 2>/dev/null | head -n 1) && [ -n "$window" ] && break
  sleep 0.1
done
[ -n "$window" ] || { echo "the console did not open a window"; exit 1; }

cli() { "$bin/rover_cli" --port "$port" --timeout 300 "$@" || true; }
cli take-authority
for step in "drive forward 1" "rotate -30" "drive forward 1" "rotate 30" "drive forward 1" "rotate 30" \
            "drive forward 0.6"; do
  # shellcheck disable=SC2086  # each step is a command and its arguments
  cli $step
done
sleep 1  # one more telemetry period reaches the console
DISPLAY=$display import -window "$window" "$out"
echo "wrote $out"
