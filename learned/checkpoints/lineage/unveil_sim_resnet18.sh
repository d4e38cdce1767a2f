#!/usr/bin/env bash
# Rebuilds unveil_sim_resnet18 (the two-sided Resnet-DMP given the viewpoint) from scratch:
# nine simulated demo sets, then sim2 (from scratch) -> sim4 -> sim7 -> sim10 -> sim11, copied
# to $LINEAGE_OUT/unveil_sim_resnet18 (default runs/checkpoints/). About 5 h on a 2-core CPU.
# Resumable: run it again after an interruption. Times are those measured on the 2-core Intel
# Xeon the checkpoint was made on, often beside another job. Each training is its recorded
# command (config.json `command` / `init_from_command`, or the model card) without
# --max-minutes; where a run was stopped early, --epochs is the number of epochs it ran (the
# rate schedule depends on the epoch only). NOTE lines mark what is not known exactly.
source "$(dirname "$0")/common.sh"

# the nine simulated demo sets (common.sh lists them; about 2.5 h)
demo_set unveil_sim unveil_sim_extra unveil_sim_random unveil_sim_tool unveil_sim_foliage \
  unveil_sim_mixed unveil_sim_mixed2 unveil_sim_camera unveil_sim_camera_default
# runs/sim2_resnet18 -> runs/sim4_resnet18 (common.sh); about 1.5 h
sim_resnet18_pretraining
# runs/sim7_resnet18: fine-tuned on the first-try demos of the five tool-first sets; ~13 min
step rgb2dmp train --model resnet18_dmp --data data/unveil_sim data/unveil_sim_extra \
  data/unveil_sim_random data/unveil_sim_tool data/unveil_sim_foliage --out runs/sim7_resnet18 \
  --epochs 16 --batch-size 32 --lr 0.0001 --lr-halve-every 6 --input-size 128 --copies 1 \
  --dev-copies 2 --n-kernels 10 --seed 0 --workers 1 --device cpu --threads 1 \
  --storage-dtype float16 --flip-p 0.0 --first-try-only --init-from runs/sim4_resnet18 \
  --no-progress
# runs/sim10_twosided: two-sided, given the viewpoint, on the three random-view rule-"camera"
# sets; 24 epochs, ~25 min
step rgb2dmp train --model resnet18_dmp --data data/unveil_sim_mixed data/unveil_sim_mixed2 \
  data/unveil_sim_camera --out runs/sim10_twosided --epochs 24 --batch-size 32 --lr 0.0002 \
  --lr-halve-every 8 --input-size 128 --copies 1 --dev-copies 2 --n-kernels 10 --seed 0 \
  --workers 1 --device cpu --threads 2 --storage-dtype float16 --flip-p 0.0 \
  --init-from runs/sim7_resnet18 --view-features --no-progress
# runs/sim11_twosided: fine-tuned with the default-view set added; 12 epochs, ~8 min
step rgb2dmp train --model resnet18_dmp --data data/unveil_sim_mixed data/unveil_sim_mixed2 \
  data/unveil_sim_camera data/unveil_sim_camera_default --out runs/sim11_twosided --epochs 12 \
  --batch-size 32 --lr 0.0001 --lr-halve-every 6 --input-size 128 --copies 1 --dev-copies 2 \
  --n-kernels 10 --seed 0 --workers 1 --device cpu --threads 2 --storage-dtype float16 \
  --flip-p 0.0 --init-from runs/sim10_twosided --view-features --no-progress
# the shipped copy (float16, as the run stores it); seconds. NOTE: the shipped folder was
# copied by hand before copy-checkpoint existed, so its config.json has no shipped_from.
step rgb2dmp copy-checkpoint runs/sim11_twosided "$CKPT/unveil_sim_resnet18"
