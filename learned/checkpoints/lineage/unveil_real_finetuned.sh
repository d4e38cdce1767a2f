#!/usr/bin/env bash
# Rebuilds unveil_real_finetuned (unveil_sim_image_only trained on the real set's train split,
# 128 px) by unveil_sim_image_only.sh, one training on the real set and the float16 copy in
# $LINEAGE_OUT/unveil_real_finetuned (default runs/checkpoints/). About 50 min on a 2-core CPU.
# Resumable: run it again after an interruption. Needs the real set (not in the repo):
# $RGB2DMP_REAL_DATA, else ../shared/datasets/unveil_real beside the checkout. Its comparison
# from random weights is this training without --init-from (--out runs/real_from_scratch).
source "$(dirname "$0")/common.sh"

bash learned/checkpoints/lineage/unveil_sim_image_only.sh
# runs/real_from_sim: the real train split from the sim network; ~20 min (1 thread)
step rgb2dmp train --model resnet18_dmp --data "$REAL" --out runs/real_from_sim --epochs 20 \
  --batch-size 32 --lr 0.001 --lr-halve-every 10 --input-size 128 --copies 4 --dev-copies 4 \
  --n-kernels 10 --seed 0 --workers 1 --device cpu --threads 1 --flip-p 0.5 --no-progress \
  --init-from runs/mockup_image_only
# the shipped copy (float32 weights stored as float16); seconds
step rgb2dmp copy-checkpoint runs/real_from_sim "$CKPT/unveil_real_finetuned"
