#!/bin/sh
# Evaluates the four checkpoints on the seen- and unseen-shape test sets (Fig. 5 / Sec. VII-A) and
# regenerates the committed numbers the shipped-checkpoint test compares against.
#   sh results/dynamics/evaluate_all.sh [SEEN_DIR UNSEEN_DIR]
set -e
cd "$(dirname "$0")/../.."
SEEN=${1:-data/test_seen}
UNSEEN=${2:-data/test_unseen}
CKPT=garment_insertion_ros/data/checkpoints
.venv/bin/garment-insertion evaluate-model --data "$SEEN" "$UNSEEN" \
  --models $CKPT/argcn.pt $CKPT/argcn3rel.pt $CKPT/lgdec.pt $CKPT/pointnet.pt --scale 0.1 \
  --json results/dynamics/evaluation.json --markdown results/dynamics/evaluation.md \
  --plot results/dynamics/errors_boxplot.png
.venv/bin/garment-insertion evaluate-model --data garment_insertion_ros/data/test_shards \
  --models $CKPT/argcn.pt --no-static --json garment_insertion_ros/data/test_shards/expected_argcn.json
