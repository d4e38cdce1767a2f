#!/usr/bin/env bash
# Rebuilds unveil_sim_side_net (the side network beside unveil_sim_resnet18): its path network
# by unveil_sim_resnet18.sh, the four rule-"camera" demo sets relabelled by rule "neighbours",
# train-side, and the copy in $LINEAGE_OUT/unveil_sim_side_net (default runs/checkpoints/),
# which names its path network ../unveil_sim_resnet18 and that network's SHA-256. About 6 h on
# a 2-core CPU, 1.5 h of it after the path network. Resumable: run it again after an
# interruption. Times are those measured on the 2-core Intel Xeon the checkpoint was made on.
# SIDE_NET_PATHS=learned/checkpoints/unveil_sim_resnet18 trains beside the shipped path network
# instead, as the recorded run did, and rebuilds only the four demo sets it needs.
source "$(dirname "$0")/common.sh"

PATHS=${SIDE_NET_PATHS:-$CKPT/unveil_sim_resnet18}
if [ -z "${SIDE_NET_PATHS:-}" ]; then
  # the path network and its nine demo sets; about 5 h
  bash learned/checkpoints/lineage/unveil_sim_resnet18.sh
fi

# the four rule-"camera" demo sets (made already when unveil_sim_resnet18.sh ran)
demo_set unveil_sim_mixed unveil_sim_mixed2 unveil_sim_camera unveil_sim_camera_default

# data/<set>_nb: each set relabelled by rule "neighbours" (sides changed on 170 of 1520 demos,
# each demo's neighbour_balance recorded); ~9 min for the four
for set in unveil_sim_mixed unveil_sim_mixed2 unveil_sim_camera unveil_sim_camera_default; do
  step rgb2dmp redraw-demos --data "data/$set" --out "data/${set}_nb" --first-side neighbours \
    --workers 2
done
# runs/sim16_side: the side network beside the frozen path network; 30 epochs, ~46 min
# (85-105 s per epoch, 2 threads). NOTE: the recorded run (--paths
# learned/checkpoints/unveil_sim_resnet18 --max-minutes 45) was stopped after epoch 12 and
# resumed once the per-epoch choice of min_probability had been added, so its epochs 1-12 were
# judged at min_probability 0 only; here every epoch is, and an early epoch could be kept.
step rgb2dmp train-side --paths "$PATHS" --data data/unveil_sim_mixed_nb \
  data/unveil_sim_mixed2_nb data/unveil_sim_camera_nb data/unveil_sim_camera_default_nb \
  --out runs/sim16_side --epochs 30 --lr 0.001 --lr-halve-every 10 --batch-size 32 \
  --start-jitter 0.005 --seed 0 --threads 2 --no-progress
# the shipped copy: float32, its path checkpoint's relative path rewritten; seconds.
# NOTE: with SIDE_NET_PATHS set, the copy names that folder by its path relative to the copy.
step rgb2dmp copy-checkpoint runs/sim16_side "$CKPT/unveil_sim_side_net" --storage-dtype float32
