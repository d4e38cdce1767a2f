#!/usr/bin/env bash
# Rebuilds unveil_sim_image_only (Resnet-DMP from random weights on the mock-up vine's simulated
# demos only: default view, folded white sheet, the image alone, 128 px): two demo sets, one
# training and its float16 copy in $LINEAGE_OUT/unveil_sim_image_only (default
# runs/checkpoints/). About 35 min on a 2-core CPU. Resumable: run it again after an
# interruption.
source "$(dirname "$0")/common.sh"

demo_set unveil_mockup_dev unveil_mockup_train
# runs/mockup_image_only: from random weights, the best dev epoch kept; ~25 min (2 threads)
step rgb2dmp train --model resnet18_dmp --data data/unveil_mockup_train data/unveil_mockup_dev \
  --out runs/mockup_image_only --epochs 30 --batch-size 32 --lr 0.001 --lr-halve-every 10 \
  --input-size 128 --copies 4 --dev-copies 2 --n-kernels 10 --seed 0 --workers 1 --device cpu \
  --threads 2 --flip-p 0.5 --no-progress
# the shipped copy (float32 weights stored as float16); seconds
step rgb2dmp copy-checkpoint runs/mockup_image_only "$CKPT/unveil_sim_image_only"
