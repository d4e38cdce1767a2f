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

# NOTE: the first five sets (tool arm's side first) were made by older code and have not been
# regenerated since; the last four were regenerated with these commands and gave the shipped
# networks' dev RMSE to 0.01 px. No set reproduces the recorded data hash (older demos held
# their wall time).

# data/unveil_sim: 143 default-view demos, white backboard, tool arm's side first; ~7 min
step rgb2dmp generate-demos --task unveil --n 143 --seed 1000 --out data/unveil_sim --workers 1
# data/unveil_sim_extra: 400 more default-view demos, all training; ~20 min
step rgb2dmp generate-demos --task unveil --n 400 --seed 10000 --split 400,0,0 \
  --out data/unveil_sim_extra --workers 1
# data/unveil_sim_random: 500 random-view demos on white; ~25 min
step rgb2dmp generate-demos --task unveil --n 500 --seed 20000 --split 460,40,0 \
  --viewpoint random --out data/unveil_sim_random --workers 1
# data/unveil_sim_tool: 240 random-view demos, mixed backboards; ~9 min
step rgb2dmp generate-demos --task unveil --n 240 --seed 50000 --split 220,20,0 \
  --viewpoint random --background mixed --first-side tool --out data/unveil_sim_tool --workers 2
# data/unveil_sim_foliage: 360 random-view demos on the scene's foliage; ~25 min
step rgb2dmp generate-demos --task unveil --n 360 --seed 60000 --split 340,20,0 \
  --viewpoint random --background foliage --first-side tool --out data/unveil_sim_foliage \
  --workers 1
# data/unveil_sim_mixed: 480 random-view demos, mixed backboards, rule "camera"; ~20 min
step rgb2dmp generate-demos --task unveil --n 480 --seed 30000 --split 440,40,0 \
  --viewpoint random --background mixed --first-side camera --out data/unveil_sim_mixed --workers 2
# data/unveil_sim_mixed2: the same with another seed; ~20 min
step rgb2dmp generate-demos --task unveil --n 480 --seed 40000 --split 440,40,0 \
  --viewpoint random --background mixed --first-side camera --out data/unveil_sim_mixed2 --workers 2
# data/unveil_sim_camera: 400 more rule-"camera" random-view demos; ~20 min (40 beside training)
step rgb2dmp generate-demos --task unveil --n 400 --seed 70000 --split 380,20,0 \
  --viewpoint random --background mixed --first-side camera --out data/unveil_sim_camera --workers 1
# data/unveil_sim_camera_default: 160 rule-"camera" default-view demos; ~6 min
step rgb2dmp generate-demos --task unveil --n 160 --seed 80000 --split 150,10,0 \
  --viewpoint default --background mixed --first-side camera \
  --out data/unveil_sim_camera_default --workers 2

# runs/sim2_resnet18: ResNet18 from random weights on the first three sets, 128 px; ~75 min
# (1 thread). NOTE: recorded with --epochs 60 --max-minutes 75, stopped by the limit after 55.
step rgb2dmp train --model resnet18_dmp --data data/unveil_sim data/unveil_sim_extra \
  data/unveil_sim_random --out runs/sim2_resnet18 --epochs 55 --batch-size 32 --lr 0.001 \
  --lr-halve-every 15 --input-size 128 --copies 2 --dev-copies 2 --n-kernels 10 --seed 0 \
  --workers 1 --device cpu --threads 1 --storage-dtype float16 --flip-p 0.0 --no-progress
# runs/sim4_resnet18: fine-tuned with data/unveil_sim_tool added; 40 epochs, ~18 min
step rgb2dmp train --model resnet18_dmp --data data/unveil_sim data/unveil_sim_extra \
  data/unveil_sim_random data/unveil_sim_tool --out runs/sim4_resnet18 --epochs 40 \
  --batch-size 32 --lr 0.0002 --lr-halve-every 8 --input-size 128 --copies 1 --dev-copies 2 \
  --n-kernels 10 --seed 0 --workers 1 --device cpu --threads 2 --storage-dtype float16 \
  --flip-p 0.0 --init-from runs/sim2_resnet18 --no-progress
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
