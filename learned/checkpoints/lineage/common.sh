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
    train | train-side)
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
