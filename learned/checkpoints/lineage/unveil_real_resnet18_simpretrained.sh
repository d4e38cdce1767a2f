#!/usr/bin/env bash
# Rebuilds unveil_real_resnet18_simpretrained (the best real-set Resnet-DMP) from scratch: four
# simulated demo sets and two sim trainings (sim2 from scratch -> sim4), then four trainings on
# the authors' real demo set (s4sim at 128 px -> s5_224 -> s8_bf16 -> s9_swa, weights
# averaged), copied to $LINEAGE_OUT/unveil_real_resnet18_simpretrained (default
# runs/checkpoints/). About 8 h on the 2-core Intel Xeon with AMX it was made on; the last two
# runs train in bfloat16, which a CPU without AMX or AVX512-BF16 emulates at less than half the
# float32 speed (4.8 against 11.3 images/s at 224 px: some 15 h more there). Resumable: run
# it again after an interruption. Each training is its recorded command (`command` and
# `init_from_command` of this folder's config.json, now and in git at eb3a877 and d91f8f0)
# without --max-minutes; where a run was stopped early, --epochs is the number of epochs it
# ran (the rate schedule depends on the epoch only).
# NOTE lines mark what is not known exactly. Needs the real set (not in the repo):
# $RGB2DMP_REAL_DATA, else ../shared/datasets/unveil_real beside the checkout.
source "$(dirname "$0")/common.sh"

# four simulated demo sets, runs/sim2_resnet18 -> runs/sim4_resnet18 (common.sh); about 4 h
sim_resnet18_pretraining
# runs/real_resnet18_s4sim: the sim model trained on the real set, 128 px; ~48 min (1 thread).
# NOTE: recorded with --epochs 80 --max-minutes 48, stopped by the limit after 74 (losses.csv
# in git at eb3a877); best dev epoch 56.
step rgb2dmp train --model resnet18_dmp --data "$REAL" --out runs/real_resnet18_s4sim \
  --epochs 74 --batch-size 32 --lr 0.001 --lr-halve-every 25 --input-size 128 --copies 10 \
  --dev-copies 8 --n-kernels 10 --seed 0 --workers 1 --device cpu --threads 1 \
  --storage-dtype float32 --flip-p 0.5 --init-from runs/sim4_resnet18 --no-progress
# its float16 copy, then shipped under this folder's name: the next run started from it; seconds
step rgb2dmp copy-checkpoint runs/real_resnet18_s4sim "$CKPT/real_resnet18_s4sim"
# runs/real_resnet18_s5_224: trained on at 224 px; ~95 min (1 thread, beside other jobs).
# NOTE: recorded with --epochs 60 --max-minutes 105 and --init-from
# learned/checkpoints/unveil_real_resnet18_simpretrained (then the copy above); the notebook
# says it ran 51 epochs (best 44) and not why it stopped; its losses.csv was not kept.
step rgb2dmp train --model resnet18_dmp --data "$REAL" --out runs/real_resnet18_s5_224 \
  --epochs 51 --batch-size 32 --lr 0.0005 --lr-halve-every 12 --input-size 224 --copies 10 \
  --dev-copies 8 --n-kernels 10 --seed 0 --workers 1 --device cpu --threads 1 \
  --storage-dtype float32 --flip-p 0.5 --init-from "$CKPT/real_resnet18_s4sim" --no-progress
# runs/real_resnet18_s8_bf16: 20 copies per epoch, bfloat16 trunk; 75 epochs, ~72 min with AMX
step rgb2dmp train --model resnet18_dmp --data "$REAL" --out runs/real_resnet18_s8_bf16 \
  --epochs 75 --batch-size 32 --lr 0.00025 --lr-halve-every 15 --input-size 224 --copies 20 \
  --dev-copies 8 --n-kernels 10 --seed 2 --workers 1 --device cpu --threads 2 \
  --storage-dtype float32 --flip-p 0.5 --init-from runs/real_resnet18_s5_224 --bfloat16 \
  --no-progress
# runs/real_resnet18_s9_swa: constant rate 1e-4, weights averaged from epoch 3; ~98 min with AMX.
# NOTE: recorded as --epochs 150 --max-minutes 158; it first ran 45 epochs under --epochs 45,
# was resumed with 150 and stopped by hand after 94; kept: the mean of epochs 3-74.
step rgb2dmp train --model resnet18_dmp --data "$REAL" --out runs/real_resnet18_s9_swa \
  --epochs 94 --batch-size 32 --lr 0.0001 --lr-halve-every 1000 --input-size 224 --copies 20 \
  --dev-copies 8 --n-kernels 10 --seed 4 --workers 1 --device cpu --threads 2 \
  --storage-dtype float32 --flip-p 0.5 --init-from runs/real_resnet18_s8_bf16 \
  --average-from 3 --bfloat16 --no-progress
# the shipped copy (float32 weights stored as float16); seconds
step rgb2dmp copy-checkpoint runs/real_resnet18_s9_swa "$CKPT/unveil_real_resnet18_simpretrained"
