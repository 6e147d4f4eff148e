#!/usr/bin/env bash
# Re-creates the sample bags in bags/ with the package's own commands: fake_robot_node runs a scenario,
# `garment-insertion record` writes its camera, camera pose, ground-truth and status topics.
# Usage: bags/record_bags.sh [SECONDS]   (run from anywhere, after `make setup`)
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-6}
bin=.venv/bin
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-91} ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
topics=(/camera/color/image_raw /camera/aligned_depth_to_color/image_raw /camera/color/camera_info /camera/pose
        /sim/opening_points /sim/body_points /sim/task_status /ee_poses)
for scene in scarf_head sleeve_hand; do
  rm -rf "bags/$scene"
  log=$(mktemp)
  "$bin/fake_robot_node" --ros-args -p "scene:=$scene" >"$log" 2>&1 &
  robot=$!
  trap 'kill -INT $robot 2>/dev/null || true' EXIT
  for _ in $(seq 600); do grep -q 'fake robot ready' "$log" && break; sleep 0.1; done
  grep -q 'fake robot ready' "$log" || { cat "$log"; echo "fake_robot_node did not start" >&2; exit 1; }
  "$bin/garment-insertion" record --out "bags/$scene" --storage mcap --compress --duration "$seconds" \
    --topics "${topics[@]}"
  kill -INT $robot
  wait $robot || true
  trap - EXIT
  rm -f "$log"
done
du -sh bags/scarf_head bags/sleeve_hand
