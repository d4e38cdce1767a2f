#!/usr/bin/env bash
# Rebuilds grasp_dense_resnet18 (the grasp policy of the dense clutter): grasp_sim_resnet18 by its
# script, dense segmentation scenes (seen shapes; the held-out shapes' test scenes apart) and 300
# sparse ones, its segmenter trained on with them, and the float16 copy in
# $LINEAGE_OUT/grasp_dense_resnet18: grasp_sim_resnet18's Resnet-DMP with that segmenter in its
# segmenter/. Resumable. DENSE_INIT=learned/checkpoints/grasp_sim_resnet18 starts from the shipped
# checkpoint instead, as the recorded run did. Times measured on the 2-core AMD EPYC beside
# other jobs.
source "$(dirname "$0")/common.sh"

INIT=${DENSE_INIT:-$CKPT/grasp_sim_resnet18}
if [ -z "${DENSE_INIT:-}" ]; then
  bash learned/checkpoints/lineage/grasp_sim_resnet18.sh  # about 3.5 h
fi

# data/seg_dense_v1: dense scenes from the default camera, train 400 / dev 50 / test 30;
# data/seg_dense_unseen_v1: 30 test scenes of held-out shapes; data/seg_sparse_v3: 300 / 30
# sparse ones (the first of data/seg_default_v2's seeds); ~1 s a scene (1 worker)
step rgb2dmp generate-segmentation --split dev --n 50 --seed 103150 --out data/seg_dense_v1 \
  --viewpoint default --clutter dense --workers 1
step rgb2dmp generate-segmentation --split test --n 30 --seed 103340 --out data/seg_dense_v1 \
  --viewpoint default --clutter dense --workers 1
step rgb2dmp generate-segmentation --split test --n 30 --seed 103370 \
  --out data/seg_dense_unseen_v1 --viewpoint default --clutter dense --shapes unseen --workers 1
step rgb2dmp generate-segmentation --split train --n 400 --seed 101500 --out data/seg_dense_v1 \
  --viewpoint default --clutter dense --workers 1
step rgb2dmp generate-segmentation --split train --n 300 --seed 100000 --out data/seg_sparse_v3 \
  --viewpoint default --workers 1
step rgb2dmp generate-segmentation --split dev --n 30 --seed 103000 --out data/seg_sparse_v3 \
  --viewpoint default --workers 1

# runs/segmenter_dense1: the shipped segmenter trained on with both; ~2 min an epoch (1 thread)
step rgb2dmp train-segmenter --data data/seg_dense_v1 data/seg_sparse_v3 \
  --out runs/segmenter_dense1 --epochs 10 --lr 0.0005 --lr-halve-every 4 \
  --init-from "$INIT/segmenter" --threads 1 --no-progress

# the shipped folder: the network (float16; the copy brings its old segmenter, replaced), then
# the new segmenter (float16) inside it; seconds
step rgb2dmp copy-checkpoint "$INIT" "$CKPT/grasp_dense_resnet18"
SEG="$CKPT/grasp_dense_resnet18/segmenter"
if ! grep -q "out runs/segmenter_dense1" "$SEG/config.json" 2>/dev/null; then rm -rf "$SEG"; fi
step rgb2dmp copy-checkpoint runs/segmenter_dense1 "$SEG"
