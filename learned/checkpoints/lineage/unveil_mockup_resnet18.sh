#!/usr/bin/env bash
# Rebuilds unveil_mockup_resnet18 (the two-sided, viewpoint-given Resnet-DMP of the mock-up
# vine): unveil_sim_resnet18 by its script, three mock-up demo sets, one training from it and
# the float16 copy in $LINEAGE_OUT/unveil_mockup_resnet18 (default runs/checkpoints/). About
# 6 h on a 2-core CPU, 1 h of it after unveil_sim_resnet18. Resumable: run it again after an
# interruption. MOCKUP_INIT=learned/checkpoints/unveil_sim_resnet18 starts from the shipped
# network instead, as the recorded run did, and rebuilds only the mock-up sets.
source "$(dirname "$0")/common.sh"

INIT=${MOCKUP_INIT:-$CKPT/unveil_sim_resnet18}
if [ -z "${MOCKUP_INIT:-}" ]; then
  # the sparse vine's two-sided network and its nine demo sets; about 5 h
  bash learned/checkpoints/lineage/unveil_sim_resnet18.sh
fi

demo_set unveil_mockup_dev unveil_mockup_train unveil_mockup_random
# runs/mockup_twosided: the sparse vine's network trained on in the mock-up; ~35 min (2 threads,
# 140 s an epoch beside another training). NOTE: recorded with --epochs 20, stopped by hand
# after 14 (the rate schedule depends on the epoch only); kept: its best dev epoch, 10 of 0-13.
step rgb2dmp train --model resnet18_dmp --data data/unveil_mockup_random data/unveil_mockup_train \
  data/unveil_mockup_dev --out runs/mockup_twosided --epochs 14 --batch-size 32 --lr 0.0005 \
  --lr-halve-every 7 --input-size 128 --copies 3 --dev-copies 2 --n-kernels 10 --seed 0 \
  --workers 1 --device cpu --threads 2 --storage-dtype float16 --flip-p 0.0 \
  --init-from "$INIT" --view-features --no-progress
# the shipped copy; seconds
step rgb2dmp copy-checkpoint runs/mockup_twosided "$CKPT/unveil_mockup_resnet18"
