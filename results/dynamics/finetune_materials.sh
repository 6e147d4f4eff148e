#!/bin/sh
# Fine-tunes the shipped ARGCN (12,000 upright tuples, sha256 3cbbdedb...) on two data sets, in the
# background, one torch thread each; rerun to resume:
#   control:   data/train (the same 12,000 default tuples)            -> runs/dynamics/argcn_12k_more.pt
#   materials: data/train + data/train_materials (8,000 tuples, cloth -> runs/dynamics/argcn_materials.pt
#              drawn per rollout from config/datagen/materials.yaml)
# 6 epochs at lr 5e-4 each, as the 12,000-tuple stage (finetune_12k.sh). The --init is a copy of the
# shipped checkpoint taken once (runs/dynamics/argcn_12k.pt), so it stays the same after a new one ships.
# Data (from the repository root, deterministic, resumable):
#   garment-insertion generate --out data/train --tuples 12000 --objects train --seed 0 --workers 2
#   garment-insertion generate --out data/train_materials --tuples 8000 --objects train --seed 3 --workers 2 \
#     --config config/datagen/materials.yaml
set -e
cd "$(dirname "$0")/../.."
mkdir -p runs/dynamics/logs
[ -f runs/dynamics/argcn_12k.pt ] || cp garment_insertion_ros/data/checkpoints/argcn.pt runs/dynamics/argcn_12k.pt
train() {
  out=$1; shift
  nohup .venv/bin/garment-insertion train --model argcn --data "$@" --init runs/dynamics/argcn_12k.pt \
    --out runs/dynamics/$out.pt --epochs 6 --lr 5e-4 --threads 1 >> runs/dynamics/logs/finetune_$out.log 2>&1 &
  echo "$out pid $! log runs/dynamics/logs/finetune_$out.log"
}
train argcn_12k_more data/train
train argcn_materials data/train data/train_materials
