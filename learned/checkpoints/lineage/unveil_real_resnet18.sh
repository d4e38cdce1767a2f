#!/usr/bin/env bash
# Rebuilds unveil_real_resnet18 (Resnet-DMP from random weights on the authors' real demo set,
# 128 px): one training and its float16 copy in $LINEAGE_OUT/unveil_real_resnet18 (default
# runs/checkpoints/). About 3.8 h on a 2-core CPU (1 thread). Resumable: run it again after an
# interruption. Needs the real set (not in the repo): $RGB2DMP_REAL_DATA, else
# ../shared/datasets/unveil_real beside the checkout.
source "$(dirname "$0")/common.sh"

# runs/real_resnet18_s2: 220 epochs x 10 augmented copies, rate halved every 44; ~227 min
# (33-47 s per epoch on one free core). The recorded command, without --max-minutes 228 (the
# limit of its two sittings together).
step rgb2dmp train --model resnet18_dmp --data "$REAL" --out runs/real_resnet18_s2 \
  --epochs 220 --batch-size 32 --lr 0.001 --lr-halve-every 44 --input-size 128 --copies 10 \
  --dev-copies 8 --n-kernels 10 --seed 0 --workers 1 --device cpu --threads 1 \
  --storage-dtype float32 --flip-p 0.5 --no-progress
# the shipped copy (float32 weights stored as float16); seconds
step rgb2dmp copy-checkpoint runs/real_resnet18_s2 "$CKPT/unveil_real_resnet18"
