# Sourced by the lineage scripts beside it (not run on its own): strict mode, the repository
# root as working folder (data/ and runs/ as in the recorded commands, both git-ignored), the
# venv's rgb2dmp first on PATH, and `step`.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../../.."
export PATH="$PWD/.venv/bin:$PATH"
# The authors' real demo set (not in the repo), as the tests look for it.
REAL=${RGB2DMP_REAL_DATA:-../shared/datasets/unveil_real}
# Where the rebuilt shipped copies go; learned/checkpoints/ itself is never written.
CKPT=${LINEAGE_OUT:-runs/checkpoints}

# step rgb2dmp SUBCOMMAND ARGS...: runs the command unless its output is complete:
#   generate-demos  OUT/generation.json (written at the end; an unfinished set resumes)
#   redraw-demos    the OUT folder (delete a half-written one before rerunning)
#   train(-side)    OUT/losses.csv with a row for each of --epochs (an unfinished run resumes
#                   from OUT/last/)
#   copy-checkpoint OUT/config.json (written as SRC OUT, options after them)
#   train-segmenter OUT/losses.csv as for train
# generate-segmentation and vary-grasp-demos always run: they skip the samples already complete.
step() {
  local sub=$2 out="" epochs=0 prev="" complete=false
  for arg in "$@"; do
    case $prev in --out) out=$arg ;; --epochs) epochs=$arg ;; esac
    prev=$arg
  done
  if [ "$sub" = copy-checkpoint ]; then out=$4; fi # rgb2dmp copy-checkpoint SRC OUT [...]
  case $sub in
    generate-demos) if [ -f "$out/generation.json" ]; then complete=true; fi ;;
    redraw-demos) if [ -d "$out" ]; then complete=true; fi ;;
    train | train-side | train-segmenter)
      if [ -f "$out/losses.csv" ] && [ $(($(wc -l <"$out/losses.csv") - 1)) -ge "$epochs" ]; then
        complete=true
      fi ;;
    copy-checkpoint) if [ -f "$out/config.json" ]; then complete=true; fi ;;
  esac
  if $complete; then
    echo "== done: $out"
  else
    echo "== $*"
    "$@"
  fi
}

# demo_set NAME...: generates each named simulated demo set into data/NAME (a step each).
# The unveil_mockup sets are the mock-up vine's (--vine mockup). NOTE: the five sets of the tool
# arm's side first (unveil_sim, _extra, _random, _tool,
# _foliage) were made by older code and have not been regenerated since; the four rule-"camera"
# sets were regenerated with these commands and gave the shipped networks' dev RMSE to 0.01 px.
# No set reproduces a recorded data hash (older demos held their wall time).
demo_set() {
  for name in "$@"; do
    case $name in
    unveil_sim)
      # data/unveil_sim: 143 default-view demos, white backboard, tool arm's side first; ~7 min
      step rgb2dmp generate-demos --task unveil --n 143 --seed 1000 --out data/unveil_sim --workers 1 ;;
    unveil_sim_extra)
      # data/unveil_sim_extra: 400 more default-view demos, all training; ~20 min
      step rgb2dmp generate-demos --task unveil --n 400 --seed 10000 --split 400,0,0 \
        --out data/unveil_sim_extra --workers 1 ;;
    unveil_sim_random)
      # data/unveil_sim_random: 500 random-view demos on white; ~25 min
      step rgb2dmp generate-demos --task unveil --n 500 --seed 20000 --split 460,40,0 \
        --viewpoint random --out data/unveil_sim_random --workers 1 ;;
    unveil_sim_tool)
      # data/unveil_sim_tool: 240 random-view demos, mixed backboards; ~9 min
      step rgb2dmp generate-demos --task unveil --n 240 --seed 50000 --split 220,20,0 \
        --viewpoint random --background mixed --first-side tool --out data/unveil_sim_tool --workers 2 ;;
    unveil_sim_foliage)
      # data/unveil_sim_foliage: 360 random-view demos on the scene's foliage; ~25 min
      step rgb2dmp generate-demos --task unveil --n 360 --seed 60000 --split 340,20,0 \
        --viewpoint random --background foliage --first-side tool --out data/unveil_sim_foliage \
        --workers 1 ;;
    unveil_sim_mixed)
      # data/unveil_sim_mixed: 480 random-view demos, mixed backboards, rule "camera"; ~20 min
      step rgb2dmp generate-demos --task unveil --n 480 --seed 30000 --split 440,40,0 \
        --viewpoint random --background mixed --first-side camera --out data/unveil_sim_mixed --workers 2 ;;
    unveil_sim_mixed2)
      # data/unveil_sim_mixed2: the same with another seed; ~20 min
      step rgb2dmp generate-demos --task unveil --n 480 --seed 40000 --split 440,40,0 \
        --viewpoint random --background mixed --first-side camera --out data/unveil_sim_mixed2 --workers 2 ;;
    unveil_sim_camera)
      # data/unveil_sim_camera: 400 more rule-"camera" random-view demos; ~20 min (40 beside training)
      step rgb2dmp generate-demos --task unveil --n 400 --seed 70000 --split 380,20,0 \
        --viewpoint random --background mixed --first-side camera --out data/unveil_sim_camera --workers 1 ;;
    unveil_sim_camera_default)
      # data/unveil_sim_camera_default: 160 rule-"camera" default-view demos; ~6 min
      step rgb2dmp generate-demos --task unveil --n 160 --seed 80000 --split 150,10,0 \
        --viewpoint default --background mixed --first-side camera \
        --out data/unveil_sim_camera_default --workers 2 ;;
    unveil_mockup_dev)
      # data/unveil_mockup_dev: 20 default-view demos of the mock-up vine, all dev; ~2 min
      step rgb2dmp generate-demos --task unveil --vine mockup --n 20 --seed 92000 \
        --out data/unveil_mockup_dev --workers 2 --max-tries 6 --split 0,20,0 ;;
    unveil_mockup_train)
      # data/unveil_mockup_train: 100 default-view demos of the mock-up vine, all train; ~6 min
      step rgb2dmp generate-demos --task unveil --vine mockup --n 100 --seed 90000 \
        --out data/unveil_mockup_train --workers 2 --max-tries 6 --split 100,0,0 ;;
    unveil_mockup_random)
      # data/unveil_mockup_random: 160 random-view mock-up demos, mixed boards; ~20 min
      step rgb2dmp generate-demos --task unveil --vine mockup --n 160 --seed 91000 \
        --out data/unveil_mockup_random --workers 2 --max-tries 6 --split 150,10,0 \
        --viewpoint random --background mixed --first-side tool ;;
    *) echo "demo_set: unknown set $name" >&2; return 2 ;;
    esac
  done
}

# sim_resnet18_pretraining: runs/sim2_resnet18 (from scratch) and runs/sim4_resnet18, the sim
# Resnet-DMP both the sim and the sim-pretrained real checkpoints start from.
sim_resnet18_pretraining() {
  demo_set unveil_sim unveil_sim_extra unveil_sim_random unveil_sim_tool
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
}

# grasp_segmenter: the segmentation scenes and the segmenter of the grasp checkpoints (their
# segmenter/), steps shared by the grasp lineage scripts.
grasp_segmenter() {
  # data/seg_default_v2: 800 / 100 / 100 clutter scenes from the default camera, labelled from
  # Drake's label image; ~12 min (1 worker)
  for split in train dev test; do
    n=100
    if [ "$split" = train ]; then n=800; fi
    step rgb2dmp generate-segmentation --split "$split" --n "$n" --out data/seg_default_v2 \
      --viewpoint default --workers 1
  done
  # runs/segmenter_v2: the U-Net from random weights, 320 x 240; ~22 min (1 thread)
  step rgb2dmp train-segmenter --data data/seg_default_v2 --out runs/segmenter_v2 --epochs 12 \
    --lr-halve-every 5 --threads 1 --no-progress
  # data/seg_look_v1: the look's images of ground-truth grasp episodes (the lifted hand holding
  # what it grasped), 40 / 300 / 40 scenes (70 / 544 / 76 images); ~35 min (2 workers). NOTE:
  # made with the fingers open all the way in (before GraspOptions.approach_width), so some
  # hands then held a neighbour where they now hold the target.
  step rgb2dmp generate-segmentation --scenes look --split dev --n 40 --seed 103100 \
    --out data/seg_look_v1 --workers 2
  step rgb2dmp generate-segmentation --scenes look --split train --n 300 --seed 101000 \
    --out data/seg_look_v1 --workers 2
  step rgb2dmp generate-segmentation --scenes look --split test --n 40 --seed 103300 \
    --out data/seg_look_v1 --workers 2
  # runs/segmenter_look2: segmenter_v2 trained on with both sets; ~16 min (2 threads)
  step rgb2dmp train-segmenter --data data/seg_default_v2 data/seg_look_v1 \
    --out runs/segmenter_look2 --epochs 16 --lr 0.0005 --lr-halve-every 5 \
    --init-from runs/segmenter_v2 --threads 2 --no-progress
}
