#!/bin/sh
# Fine-tunes the shipped ARGCN (trained on runs/dynamics/train_snapshot_16, 4,000 upright tuples) on those
# tuples plus 4,000 tilted ones (config/datagen/tilted.yaml), in the background; rerun to resume.
#   sh results/dynamics/finetune_tilted.sh EPOCHS THREADS
# Data (from the repository root, deterministic, resumable):
#   garment-insertion generate --out data/train_tilted --tuples 4000 --objects train --seed 3 --workers 2 \
#     --config config/datagen/tilted.yaml
# The committed results/dynamics/checkpoints/argcn_tilted.pt is this run's output (8 epochs, 2 threads),
# copied there; its --init was a copy of the shipped argcn.pt (same sha256 86ac6e7e..., recorded).
set -e
cd "$(dirname "$0")/../.."
EPOCHS=${1:-8}
THREADS=${2:-2}
mkdir -p runs/dynamics/logs
nohup .venv/bin/garment-insertion train --model argcn --data runs/dynamics/train_snapshot_16 data/train_tilted \
  --init garment_insertion_ros/data/checkpoints/argcn.pt --out runs/dynamics/argcn_tilted.pt --epochs "$EPOCHS" --lr 5e-4 \
  --threads "$THREADS" >> runs/dynamics/logs/finetune_tilted.log 2>&1 &
echo "argcn fine-tuning pid $! log runs/dynamics/logs/finetune_tilted.log"
