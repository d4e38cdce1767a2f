#!/usr/bin/env bash
# Rebuilds unveil_sim_vimednet (VIMEDNet by the sim Resnet-DMP's recipe) from scratch: the same
# nine simulated demo sets as unveil_sim_resnet18.sh (shared: made once for both), then sim2
# (from scratch) -> sim4 -> sim7 -> sim10 -> sim11, copied to $LINEAGE_OUT/unveil_sim_vimednet
# (default runs/checkpoints/). About 5 h on a 2-core CPU. Resumable: run it again after an
# interruption. Times are those measured on the 2-core Intel Xeon the checkpoint was made on,
# often beside another job. Each training is its recorded command (config.json, or the model
# card) without --max-minutes; where a run was stopped early, --epochs is the number of epochs
# it ran (the rate schedule depends on the epoch only). NOTE lines mark what is not known exactly.
source "$(dirname "$0")/common.sh"

# the nine simulated demo sets (common.sh lists them; about 2.5 h)
demo_set unveil_sim unveil_sim_extra unveil_sim_random unveil_sim_tool unveil_sim_foliage \
  unveil_sim_mixed unveil_sim_mixed2 unveil_sim_camera unveil_sim_camera_default

# runs/sim2_vimednet: VIMEDNet from random weights on the first three sets, 240 px; 60 epochs,
# ~60 min (1 thread). NOTE: no config.json records this command; the notebook gives it as the
# sim2 Resnet-DMP command "with --model vimednet --input-size 240 --out runs/sim2_vimednet".
step rgb2dmp train --model vimednet --data data/unveil_sim data/unveil_sim_extra \
  data/unveil_sim_random --out runs/sim2_vimednet --epochs 60 --batch-size 32 --lr 0.001 \
  --lr-halve-every 15 --input-size 240 --copies 2 --dev-copies 2 --n-kernels 10 --seed 0 \
  --workers 1 --device cpu --threads 1 --storage-dtype float16 --flip-p 0.0 --no-progress
# runs/sim4_vimednet: fine-tuned with data/unveil_sim_tool added; ~12 min (2 threads).
# NOTE: recorded with --epochs 40 --max-minutes 12, stopped by the limit after 31.
step rgb2dmp train --model vimednet --data data/unveil_sim data/unveil_sim_extra \
  data/unveil_sim_random data/unveil_sim_tool --out runs/sim4_vimednet --epochs 31 \
  --batch-size 32 --lr 0.0002 --lr-halve-every 8 --input-size 240 --copies 1 --dev-copies 2 \
  --n-kernels 10 --seed 0 --workers 1 --device cpu --threads 2 --storage-dtype float16 \
  --flip-p 0.0 --init-from runs/sim2_vimednet --no-progress
# runs/sim7_vimednet: fine-tuned on the first-try demos of the five tool-first sets; ~12 min
step rgb2dmp train --model vimednet --data data/unveil_sim data/unveil_sim_extra \
  data/unveil_sim_random data/unveil_sim_tool data/unveil_sim_foliage --out runs/sim7_vimednet \
  --epochs 16 --batch-size 32 --lr 0.0001 --lr-halve-every 6 --input-size 240 --copies 1 \
  --dev-copies 2 --n-kernels 10 --seed 0 --workers 1 --device cpu --threads 1 \
  --storage-dtype float16 --flip-p 0.0 --first-try-only --init-from runs/sim4_vimednet \
  --no-progress
# runs/sim10_vimednet: two-sided, given the viewpoint, on the three random-view rule-"camera"
# sets; 24 epochs, ~31 min (1 thread)
step rgb2dmp train --model vimednet --data data/unveil_sim_mixed data/unveil_sim_mixed2 \
  data/unveil_sim_camera --out runs/sim10_vimednet --epochs 24 --batch-size 32 --lr 0.0002 \
  --lr-halve-every 8 --input-size 240 --copies 1 --dev-copies 2 --n-kernels 10 --seed 0 \
  --workers 1 --device cpu --threads 1 --storage-dtype float16 --flip-p 0.0 \
  --init-from runs/sim7_vimednet --view-features --no-progress
# runs/sim11_vimednet: fine-tuned with the default-view set added; 12 epochs, ~15 min
step rgb2dmp train --model vimednet --data data/unveil_sim_mixed data/unveil_sim_mixed2 \
  data/unveil_sim_camera data/unveil_sim_camera_default --out runs/sim11_vimednet --epochs 12 \
  --batch-size 32 --lr 0.0001 --lr-halve-every 6 --input-size 240 --copies 1 --dev-copies 2 \
  --n-kernels 10 --seed 0 --workers 1 --device cpu --threads 1 --storage-dtype float16 \
  --flip-p 0.0 --init-from runs/sim10_vimednet --view-features --no-progress
# the shipped copy (float16, as the run stores it); seconds. NOTE: the shipped folder was
# copied by hand before copy-checkpoint existed, so its config.json has no shipped_from.
step rgb2dmp copy-checkpoint runs/sim11_vimednet "$CKPT/unveil_sim_vimednet"
