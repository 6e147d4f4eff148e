#!/bin/sh
# Trains the four dynamics models on a frozen snapshot of the simulator's training shards, one torch
# thread each, in the background; rerunning the same command resumes every model from its checkpoint.
#   sh results/dynamics/train_all.sh SHARDS EPOCHS
# SHARDS: how many of data/train/shard-*.npz (in name order) go into the snapshot (the data set keeps
# growing while the generator runs; a snapshot keeps the recorded data exact and resumable).
set -e
cd "$(dirname "$0")/../.."
SHARDS=${1:?number of shards}
EPOCHS=${2:?epochs}
SNAPSHOT=runs/dynamics/train_snapshot_$SHARDS
mkdir -p "$SNAPSHOT" runs/dynamics/logs garment_insertion_ros/data/checkpoints
for f in $(ls data/train/shard-*.npz | head -n "$SHARDS"); do ln -sf "$(realpath "$f")" "$SNAPSHOT/"; done
for model in argcn lgdec pointnet argcn3rel; do
  nohup .venv/bin/garment-insertion train --model $model --data "$SNAPSHOT" \
    --out garment_insertion_ros/data/checkpoints/$model.pt --epochs "$EPOCHS" --threads 1 \
    >> runs/dynamics/logs/train_$model.log 2>&1 &
  echo "$model pid $! log runs/dynamics/logs/train_$model.log"
done
