#!/bin/sh
# On-policy fine-tune of the shipped ARGCN (round 7; results/control/README.md "Round 7"). Rerun to resume.
#   data/train12k:  the first 12,000 default tuples (shards 0-47 of data/train, the shipped model's data), as links
#   data/onpolicy:  6,000 tuples from the shipped model's own MPC episodes on training bodies
#                   (garment-insertion collect-onpolicy, config/datagen/onpolicy.yaml)
# 6 epochs at lr 5e-4 from a copy of the shipped checkpoint, as the round-6 fine-tunes (finetune_materials.sh).
# Data (from the repository root, deterministic, resumable):
#   garment-insertion generate --out data/train --tuples 12000 --objects train --seed 0 --workers 2
#   garment-insertion collect-onpolicy --out data/onpolicy --tuples 6000 --seed 0 --workers 2 \
#     --config config/datagen/onpolicy.yaml      (no --checkpoint: the shipped model, sha256 3cbbdedb...)
set -e
cd "$(dirname "$0")/../.."
mkdir -p runs/dynamics/logs data/train12k
[ -f runs/dynamics/argcn_12k.pt ] || cp garment_insertion_ros/data/checkpoints/argcn.pt runs/dynamics/argcn_12k.pt
for i in $(seq 0 47); do f=$(printf "shard-%05d.npz" "$i"); ln -sf "../train/$f" "data/train12k/$f"; done
.venv/bin/garment-insertion train --model argcn --data data/train12k data/onpolicy --init runs/dynamics/argcn_12k.pt \
  --out runs/dynamics/argcn_onpolicy.pt --epochs 6 --lr 5e-4 --threads "${THREADS:-2}" \
  >> runs/dynamics/logs/finetune_argcn_onpolicy.log 2>&1
