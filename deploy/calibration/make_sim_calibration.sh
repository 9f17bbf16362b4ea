#!/usr/bin/env bash
# Regenerates the simulated cameras' calibrations in this folder from rendered fixture images,
# the way the lab calibrates the real ones (thesis 4.2-4.3): the renderer's true rig is never read
# for the cameras, only its mount (true_rig.yml's T_rover_leftcam, the rover's drawing) is copied.
#   sim_stereo_256x243.yml   34 chessboard views at the rover's working resolution
#   sim_stereo_512x486.yml   the same positions at full resolution
#   sim_sky.textproto        the 9 x 9 floor mat laid over the bare roaming yard, sky camera
# usage: deploy/calibration/make_sim_calibration.sh [ROVER_LAB]   (default build/bin/rover_lab)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
lab=${1:-$root/build/bin/rover_lab}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

for res in 256x243 512x486; do
  flag=(); [ "$res" = 512x486 ] && flag=(--full-res)
  "$lab" sim calibration-views --out "$work/$res" --count 34 --seed 1 "${flag[@]}"
  "$lab" calibrate --pattern chessboard:9x6:0.04 --left "$work/$res/left_*.png" --right "$work/$res/right_*.png" \
    --mount-from "$work/$res/true_rig.yml" --out "$here/sim_stereo_$res.yml"
done

"$lab" sim sky-views --world "$root/deploy/worlds/roaming_yard.textproto" --out "$work/sky" --seed 1
"$lab" sky calibrate --views "$work/sky/mats.txt" --camera-height-m 3.5 --out "$here/sim_sky.textproto"
