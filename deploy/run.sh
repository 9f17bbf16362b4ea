#!/usr/bin/env bash
# The main job: installs what is missing, builds, starts rover_server on the built-in simulated
# rover and the ground_station console connected to it. Without a display it runs a short scripted
# demo mission through rover_cli instead and prints what happened. Ctrl-C stops everything cleanly.
#
# Environment: ROVER_PORT (default 47800; 0 = any free port), ROVER_REAL_TIME (simulated-time
# pace, default 10 = ten times faster than life), ROVER_MISSION (the demo script).
# Extra arguments go to rover_server.
set -euo pipefail
cd "$(dirname "$0")/.."

./deploy/install-deps.sh
./deploy/build.sh

bin=build/bin
port=${ROVER_PORT:-47800}
pace=${ROVER_REAL_TIME:-10}
mission=${ROVER_MISSION:-deploy/demo/mission.txt}
logdir=$(mktemp -d /tmp/rover-run.XXXXXX)
server_pid="" console_pid=""

stop_all() {
  trap - INT TERM EXIT
  [ -n "$console_pid" ] && kill "$console_pid" 2>/dev/null || true
  if [ -n "$server_pid" ] && kill -0 "$server_pid" 2>/dev/null; then
    kill -INT "$server_pid" 2>/dev/null || true
    for _ in $(seq 50); do kill -0 "$server_pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$server_pid" 2>/dev/null || true
  fi
  echo "run: stopped (server log: $logdir/rover_server.log)"
}
trap 'stop_all; exit 130' INT TERM
trap stop_all EXIT

"$bin/rover_server" --port "$port" --real-time "$pace" "$@" >"$logdir/server.out" 2>"$logdir/rover_server.log" &
server_pid=$!
for _ in $(seq 200); do
  grep -q '^listening on ' "$logdir/server.out" 2>/dev/null && break
  kill -0 "$server_pid" 2>/dev/null || { echo "run: rover_server failed to start:"; tail -n 20 "$logdir/rover_server.log"; exit 1; }
  sleep 0.05
done
address=$(sed -n 's/^listening on //p' "$logdir/server.out")
[ -n "$address" ] || { echo "run: rover_server did not report its port in 10 s"; exit 1; }
port=${address##*:}
echo "run: rover_server on the simulated rover is listening on $address (pace x$pace)"

if [ -n "${DISPLAY:-}${WAYLAND_DISPLAY:-}" ]; then
  echo "run: starting the ground station; close its window or press Ctrl-C to stop"
  "$bin/ground_station" --host 127.0.0.1 --port "$port" &
  console_pid=$!
  wait "$console_pid" || true
  console_pid=""
else
  echo "run: no display, so running the demo mission $mission through rover_cli"
  echo
  set +e
  "$bin/rover_cli" --port "$port" script "$mission"
  code=$?
  echo
  "$bin/rover_cli" --port "$port" status
  set -e
  echo
  if [ $code -eq 0 ]; then echo "run: demo mission completed"; else echo "run: demo mission ended with exit code $code"; fi
  exit $code
fi
