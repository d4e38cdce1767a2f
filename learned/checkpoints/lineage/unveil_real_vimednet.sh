#!/usr/bin/env bash
# Rebuilds unveil_real_vimednet (VIMEDNet from random weights on the authors' real demo set, the
# paper's schedule): one training and its float32 copy in $LINEAGE_OUT/unveil_real_vimednet
# (default runs/checkpoints/). About 1 h on a 2-core CPU. Resumable: run it again after an
# interruption. Needs the real set (not in the repo): $RGB2DMP_REAL_DATA, else
# ../shared/datasets/unveil_real beside the checkout.
source "$(dirname "$0")/common.sh"

# runs/real_vimednet_s13: 150 epochs x 10 copies at 256 px, rate halved every 40; ~55 min
# (22 s per epoch, 2 threads). The recorded command, without --max-minutes 125 and
# --smooth-l1-beta 1.0 (the loss's fixed beta).
step rgb2dmp train --model vimednet --data "$REAL" --out runs/real_vimednet_s13 --epochs 150 \
  --batch-size 32 --lr 0.001 --lr-halve-every 40 --input-size 256 --copies 10 --dev-copies 8 \
  --n-kernels 10 --seed 0 --workers 1 --device cpu --threads 2 --storage-dtype float32 \
  --flip-p 0.5 --no-progress
# the shipped copy (float32 storage, 4.8 MB); seconds
step rgb2dmp copy-checkpoint runs/real_vimednet_s13 "$CKPT/unveil_real_vimednet" \
  --storage-dtype float32
