#!/usr/bin/env bash
# Rebuilds grasp_paper_resnet18 (the grasp network in the paper's regime: 16 training demos and
# their scene variants, for a like-for-like comparison with the paper's 57/80) from scratch: the
# segmenter (shared with grasp_sim_resnet18), 20 demo slots (16 train, 4 dev), their variants,
# the network, copied to $LINEAGE_OUT/grasp_paper_resnet18 with the segmenter in its
# segmenter/. Resumable. Times measured on the 2-core Intel Xeon with AMX it was made on.
source "$(dirname "$0")/common.sh"

# data/seg_default_v2, data/seg_look_v1, runs/segmenter_v2, runs/segmenter_look2 (common.sh);
# about 90 min
grasp_segmenter

# data/grasp_demos_paper: 20 demos of the ground-truth demonstrator (16 train, 4 dev; 23 scenes
# tried); ~5 min (1 worker). NOTE: collected with the fingers open all the way in (before
# GraspOptions.approach_width); regenerated, other scenes may fill the slots.
step rgb2dmp generate-demos --task grasp --n 20 --seed 121080 --split 16,4,0 \
  --out data/grasp_demos_paper --workers 1
# data/grasp_variants_paper: 224 scene variants of the 20 demos, in the demo's split; ~1 min
step rgb2dmp vary-grasp-demos --data data/grasp_demos_paper --out data/grasp_variants_paper \
  --seed 3 --workers 1

# runs/grasp_paper: the network from random weights; 8 augmented copies of each sample an
# epoch, 32 s an epoch on the machine alone. NOTE: interrupted after epochs 1 and 2 and resumed
# from runs/grasp_paper/last/.
step rgb2dmp train --model resnet18_dmp --data data/grasp_demos_paper data/grasp_variants_paper \
  --out runs/grasp_paper --epochs 20 --batch-size 32 --lr 0.001 --lr-halve-every 8 \
  --input-size 128 --copies 8 --dev-copies 2 --n-kernels 10 --seed 0 --workers 0 --device cpu \
  --threads 2 --bfloat16 --no-progress

# the shipped folder: the network (float16), then the segmenter (float16) inside it; seconds
step rgb2dmp copy-checkpoint runs/grasp_paper "$CKPT/grasp_paper_resnet18"
step rgb2dmp copy-checkpoint runs/segmenter_look2 "$CKPT/grasp_paper_resnet18/segmenter"
