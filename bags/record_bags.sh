#!/usr/bin/env bash
# Re-creates the sample bags in bags/ with the package's own executables: one MOVING episode per bag.
# fake_robot_node runs the scenario; perception_node, dynamics_node (shipped ARGCN) and mpc_node
# (controller mpc, perception in the loop) plan and command it: the four processes of `garment-insertion
# demo`, with the same parameters. `garment-insertion record` writes the camera, camera pose, ground
# truth, gripper poses, targets and status topics from before the first frame until the planner ends the
# episode (mpc_node logs "episode ended") or MAX_SECONDS pass.
#
# Usage: bags/record_bags.sh [NAME ...]   (run from anywhere, after `make setup`; default: every bag below)
#   env: CAMERA_RATE_HZ (default 10, the node's default), MAX_SECONDS (default 60)
set -euo pipefail
cd "$(dirname "$0")/.."
bin=.venv/bin
camera_rate=${CAMERA_RATE_HZ:-10.0}
max_seconds=${MAX_SECONDS:-60}
# bag name = scenario (config/scenes/), seed of the scene and of the planner, storage plugin
bags=("gown_head 0 mcap"
      "jacket_hand 0 sqlite3")
topics=(/camera/color/image_raw /camera/aligned_depth_to_color/image_raw /camera/color/camera_info /camera/pose
        /sim/opening_points /sim/body_points /sim/task_status /ee_poses /bimanual_target /mpc_node/status
        /robot/motion_status)

# A ROS domain no test or benchmark holds (the package's flock lease, garment_insertion_ros/ros/domains.py).
lock_dir=$("$bin/python" -c 'from garment_insertion_ros.ros.domains import LOCK_DIR; print(LOCK_DIR)')
mkdir -p "$lock_dir"
domain=
for candidate in $(seq 1 200 | shuf); do
  exec 9>>"$lock_dir/$candidate.lock"
  if flock -n 9; then domain=$candidate; break; fi
  exec 9>&-
done
[ -n "$domain" ] || { echo "no free ROS domain" >&2; exit 1; }
export ROS_DOMAIN_ID=$domain ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST PYTHONUNBUFFERED=1

pids=()
stop_pid() {  # SIGINT like Ctrl-C, then SIGTERM, then SIGKILL
  local pid=$1
  for sig in INT TERM KILL; do
    kill -"$sig" "$pid" 2>/dev/null || return 0
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break 2; sleep 0.2; done
  done
  wait "$pid" 2>/dev/null || true
}
stop_all() {
  for pid in "${pids[@]}"; do stop_pid "$pid"; done
  pids=()
}
trap stop_all EXIT

for entry in "${bags[@]}"; do
  read -r scene seed storage <<<"$entry"
  if [ $# -gt 0 ] && [[ " $* " != *" $scene "* ]]; then continue; fi
  logs=$(mktemp -d)
  rm -rf "bags/$scene"
  "$bin/garment-insertion" record --out "bags/$scene" --storage "$storage" --compress --duration "$max_seconds" \
    --topics "${topics[@]}" >"$logs/record.log" 2>&1 &
  recorder=$!
  "$bin/fake_robot_node" --ros-args -p "scene:=$scene" -p "seed:=$seed" -p "camera_rate_hz:=$camera_rate" \
    >"$logs/fake_robot_node.log" 2>&1 &
  pids+=($!)
  "$bin/perception_node" >"$logs/perception_node.log" 2>&1 &
  pids+=($!)
  "$bin/dynamics_node" >"$logs/dynamics_node.log" 2>&1 &
  pids+=($!)
  "$bin/mpc_node" --ros-args -p "scenario:=$scene" -p controller:=mpc -p observation_source:=perception \
    -p "seed:=$seed" >"$logs/mpc_node.log" 2>&1 &
  pids+=($!)
  start=$(date +%s)
  while kill -0 "$recorder" 2>/dev/null && ! grep -q 'episode ended' "$logs/mpc_node.log"; do sleep 0.2; done
  sleep 1  # the settled frames and a status after the last motion
  kill -INT "$recorder" 2>/dev/null || true
  wait "$recorder" || { cat "$logs/record.log"; exit 1; }
  ended=$(grep -h -o 'episode ended.*' "$logs/mpc_node.log" || echo "episode did not end (logs in $logs)")
  echo "$scene (seed $seed, camera $camera_rate Hz, $storage): $(( $(date +%s) - start )) s wall; $ended"
  tail -n 1 "$logs/record.log"
  stop_all
  grep -q 'episode ended' "$logs/mpc_node.log" && rm -rf "$logs"
  du -sh "bags/$scene"
done
