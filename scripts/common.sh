# Shared settings of the project scripts; sourced, not run.
# shellcheck shell=bash
REPO_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# Shared data (datasets, models, docs): one setting, default ../shared beside the repo.
export MANIGRAPH_SHARED="${MANIGRAPH_SHARED:-$(cd "$REPO_ROOT/.." && pwd)/shared}"
# Heavy installs are cached per user, outside the clone, keyed by version.
export MANIGRAPH_CACHE="${MANIGRAPH_CACHE:-$HOME/.cache/manigraph}"
export MANIGRAPH_PYTHON="$MANIGRAPH_CACHE/venv/bin/python"
# libtorch allocates each training step's large tensors afresh; glibc's defaults hand freed
# memory back to the kernel, so the next step pays page faults again (about a tenth of an
# end-to-end training step, `perf record`). Keeping it changes no result. 32 MiB is the
# largest mmap threshold glibc takes.
export GLIBC_TUNABLES="${GLIBC_TUNABLES:-glibc.malloc.mmap_threshold=33554432:glibc.malloc.trim_threshold=1073741824}"
log() { printf '[manigraph] %s\n' "$*" >&2; }
# Sets M to the manigraph binary (MANIGRAPH_BIN, or the release build), building the project
# with setup.sh first when it is missing.
use_manigraph_binary() {
  M="${MANIGRAPH_BIN:-$REPO_ROOT/target/release/manigraph}"
  [ -x "$M" ] || bash "$REPO_ROOT/scripts/setup.sh"
}
# Prints the folder of the scene-grouped choice's 12 held-out reports with window predictions
# (`manigraph compare` and `pool` need them): CV_DIR's own when they have them, else its fold
# models re-scored once into CV_DIR_predictions (its first reports were written without them).
scene_choice_reports_with_predictions() {
  local cv="$1"
  local own="$cv/reversed_put_on_top_leader"
  local rescored="${cv}_predictions/reversed_put_on_top_leader_predictions"
  if grep -q '"predictions"' "$own/seed0/fold0/held_out.json"; then echo "$own"; return; fi
  if [ ! -f "$rescored/seed2/fold3/held_out.json" ]; then
    bash "$REPO_ROOT/scripts/cross_validate_rescored.sh" "$cv" reversed_put_on_top_leader_predictions reversed_put_on_top_leader --with-predictions > /dev/null
    mkdir -p "$(dirname "$rescored")"
    mv "$cv/reversed_put_on_top_leader_predictions" "$rescored"
  fi
  echo "$rescored"
}
# The paired rule's comparison: the 12 seed-fold held-out reports (seeds 0-2, folds 0-3,
# seed-major on both sides) of LEADER_DIR against CANDIDATE_DIR, `manigraph compare` with
# 10,000 resamples and seed 0, written to JSON. Needs M (use_manigraph_binary).
#   usage: compare_with_leader LEADER_DIR CANDIDATE_DIR JSON
compare_with_leader() {
  local leader="$1" candidate="$2" json="$3" s k
  local first=() second=()
  for s in 0 1 2; do
    for k in 0 1 2 3; do
      first+=(--first "$leader/seed$s/fold$k/held_out.json")
      # A candidate fitted once per fold (the token baseline: nothing random) stands beside
      # every seed of the leader with the same fold report.
      if [ -d "$candidate/seed$s" ]; then
        second+=(--second "$candidate/seed$s/fold$k/held_out.json")
      else
        second+=(--second "$candidate/fold$k/held_out.json")
      fi
    done
  done
  mkdir -p "$(dirname "$json")"
  "$M" compare "${first[@]}" "${second[@]}" --resamples 10000 --seed 0 --json "$json"
}
# The scripted demonstrations' drawing flags (`evaluate-demos`): the scenes seen through
# occlusion (covered objects left out), those with each uncover's bowl lifted up and aside as
# well, and those with each hiding's bowl also brought down beside the ball.
occluded=(--detections-config launch_scripts/config/ground_truth_detections_occluded.yaml)
occluded_sideways=(--sideways-cover-lifts "${occluded[@]}")
occluded_sideways_drops=("${occluded_sideways[@]}" --sideways-cover-drops)
# Writes runs/synth_scenes/drawn_bystanders<SUFFIX>_<COUNT>.json if missing (run from the
# repository root; needs M, see use_manigraph_binary).
#   usage: write_sequences COUNT SUFFIX [EVALUATE_DEMOS_FLAGS...]
write_sequences() {
  local count="$1" suffix="$2"; shift 2
  local sequences=runs/synth_scenes/drawn_bystanders${suffix}_$count.json
  [ -f "$sequences" ] && return 0
  mkdir -p "$(dirname "$sequences")"
  "$M" evaluate-demos --seed 10000000 --count "$count" --drawn-bystanders "$@" \
    --save-sequences "$sequences" --json "${sequences%.json}_scores.json"
}
