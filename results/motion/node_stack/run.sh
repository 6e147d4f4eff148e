#!/bin/bash
# The scarf on a head stepping back, through all four nodes (results/motion/README.md, "through the nodes").
#   bash results/motion/node_stack/run.sh OUT_DIR [--wall-clock]
# One demo at a time (the real-time factor depends on the load): steps starting 8 and 12 s of robot time in,
# scene seeds 0-4, planned from the simulator's ground truth; one result line per run in OUT_DIR/runs.txt.
set -u
out=$1; shift
mkdir -p "$out"
for start in 8 12; do
  for seed in 0 1 2 3 4; do
    name=start${start}_seed${seed}
    .venv/bin/garment-insertion demo --scenario scarf_head --observation ground_truth --body-motion step_back \
      --body-motion-start "$start" --seed "$seed" --output "$out/$name" "$@" > "$out/$name.log" 2>&1
    echo "$name: $(grep -h 'result:\|no result' "$out/$name.log")" >> "$out/runs.txt"
  done
done
