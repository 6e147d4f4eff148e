#!/bin/sh
# Fine-tunes the four models (first trained on the 4,000 tuples of runs/dynamics/train_snapshot_16, see
# train_all.sh) on all 12,000 tuples of data/train, 6 epochs at lr 5e-4, from their 4,000-tuple
# checkpoints, in the background, one torch thread each; rerun to resume.
#   sh results/dynamics/finetune_12k.sh MODEL...      (default: all four)
# The 4,000-tuple checkpoints are kept as runs/dynamics/<model>_4k.pt (copied from the package once).
set -e
cd "$(dirname "$0")/../.."
mkdir -p runs/dynamics/logs
for model in ${*:-argcn lgdec pointnet argcn3rel}; do
  [ -f runs/dynamics/${model}_4k.pt ] || cp garment_insertion_ros/data/checkpoints/$model.pt runs/dynamics/${model}_4k.pt
  nohup .venv/bin/garment-insertion train --model $model --data data/train --init runs/dynamics/${model}_4k.pt \
    --out runs/dynamics/${model}_12k.pt --epochs 6 --lr 5e-4 --threads 1 >> runs/dynamics/logs/finetune_12k_$model.log 2>&1 &
  echo "$model pid $! log runs/dynamics/logs/finetune_12k_$model.log"
done
