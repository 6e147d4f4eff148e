#!/usr/bin/env bash
# The demo (all four nodes over DDS) per scenario, seed and observation; one result line each.
cd "$(dirname "$0")/../../.."
out=${1:-demo-results.txt}
for scenario in gown_head jacket_hand sleeve_hand scarf_head; do
  for seed in 0 1 2; do
    for obs in perception ground_truth; do
      start=$(date +%s)
      line=$(timeout 700 .venv/bin/garment-insertion demo --scenario $scenario --seed $seed --observation $obs \
             --timeout 600 --output demo-output/${scenario}_${seed}_${obs} --domain-id 77 2>&1 | grep -E "^(result|no result)" | tail -n 1)
      echo "$scenario seed $seed $obs ($(( $(date +%s) - start )) s): $line" | tee -a $out
    done
  done
done
echo done >> $out
