#!/usr/bin/env bash
# Rebuilds grasp_sim_resnet18 (the grasp-in-clutter policy: the 4-channel, 3-DoF Resnet-DMP and
# its segmenter) from scratch: the segmentation scenes, the segmenter, two grasp demo sets and
# their scene variants, the network, copied to $LINEAGE_OUT/grasp_sim_resnet18 with the
# segmenter in its segmenter/ (default runs/checkpoints/). Resumable: run it again after an
# interruption. Times are those measured on the 2-core Intel Xeon with AMX it was made on,
# beside the other jobs of this script.
source "$(dirname "$0")/common.sh"

# data/seg_default_v2, data/seg_look_v1, runs/segmenter_v2, runs/segmenter_look2 (common.sh);
# about 90 min
grasp_segmenter

# data/grasp_demos_v1: 240 demo slots (train/dev/test 192/24/24) of the ground-truth
# demonstrator, kept when its first attempt grasps and lifts the target; ~30 min (2 workers).
# NOTE: collected before the success was read from the fingers' contacts (a tool-frame box
# then), which rejected some fingertip grasps the demonstrator now keeps. NOTE: all demo sets
# here were collected with the fingers open all the way in (before GraspOptions.approach_width);
# regenerated, more of the demonstrator's first attempts grasp, so the sets differ.
step rgb2dmp generate-demos --task grasp --n 240 --seed 120000 --split 192,24,24 \
  --out data/grasp_demos_v1 --workers 2
# data/grasp_demos_v2: 120 more training demos; ~15 min
step rgb2dmp generate-demos --task grasp --n 120 --seed 120720 --split 120,0,0 \
  --out data/grasp_demos_v2 --workers 2
# data/grasp_variants_v1, _v2: 5-20 scene variants of every demo, in the demo's split; ~10 min
step rgb2dmp vary-grasp-demos --data data/grasp_demos_v1 --out data/grasp_variants_v1 --seed 1 \
  --workers 1
step rgb2dmp vary-grasp-demos --data data/grasp_demos_v2 --out data/grasp_variants_v2 --seed 2 \
  --workers 2 --splits train

# runs/grasp_v1: the network from random weights on the demos and their variants; 42 min
step rgb2dmp train --model resnet18_dmp --data data/grasp_demos_v1 data/grasp_variants_v1 \
  data/grasp_demos_v2 data/grasp_variants_v2 --out runs/grasp_v1 --epochs 30 --batch-size 32 \
  --lr 0.001 --lr-halve-every 12 --input-size 128 --copies 1 --dev-copies 2 --n-kernels 10 \
  --seed 0 --workers 0 --device cpu --threads 2 --bfloat16 --no-progress

# data/grasp_demos_v3: 240 more training demo slots (231 kept); ~20 min (2 workers). Its
# variants, data/grasp_variants_v3 (2865); ~2 min
step rgb2dmp generate-demos --task grasp --n 240 --seed 121200 --split 240,0,0 \
  --out data/grasp_demos_v3 --workers 2
step rgb2dmp vary-grasp-demos --data data/grasp_demos_v3 --out data/grasp_variants_v3 --seed 3 \
  --workers 2 --splits train

# runs/grasp_v2: grasp_v1 trained on with the three demo sets (the same dev set); 15 epochs at
# 5e-4 halved every 5, 87-104 s each, kept epoch 13; 24 min
step rgb2dmp train --model resnet18_dmp --data data/grasp_demos_v1 data/grasp_variants_v1 \
  data/grasp_demos_v2 data/grasp_variants_v2 data/grasp_demos_v3 data/grasp_variants_v3 \
  --out runs/grasp_v2 --epochs 15 --batch-size 32 --lr 0.0005 --lr-halve-every 5 \
  --input-size 128 --copies 1 --dev-copies 2 --n-kernels 10 --seed 0 --workers 0 --device cpu \
  --threads 2 --bfloat16 --init-from runs/grasp_v1 --max-minutes 50 --no-progress

# the shipped folder: the network (float16), then its segmenter (float16) inside it; seconds
step rgb2dmp copy-checkpoint runs/grasp_v2 "$CKPT/grasp_sim_resnet18"
step rgb2dmp copy-checkpoint runs/segmenter_look2 "$CKPT/grasp_sim_resnet18/segmenter"
