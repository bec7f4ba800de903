#!/usr/bin/env bash
# Synthetic scenes as extra training data on the scene-grouped folds
# (configs/cross_validation/maniac_w4_object_set_synthetic_scenes.txt has the rule): writes
# the scripted demonstrations' sequences if missing, trains the candidate's 12 fold models
# (3 seeds x 4 folds, what is missing), and compares their pooled held-out windows with the
# scene-grouped choice's. Nothing here reads the test split.
# 40 per action is compared with 20 per action (the choice since the twelfth session).
#   usage: scripts/synthetic_scenes.sh [COUNT (demonstrations per action: 10, 20 or 40, default 10)]
#          [OUT_DIR (default runs/cv_w4_scene)] [JOBS (default 2)]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$REPO_ROOT"
count="${1:-10}"; out="${2:-runs/cv_w4_scene}"; jobs="${3:-2}"
case "$count" in
  10) candidates=configs/cross_validation/maniac_w4_object_set_synthetic_scenes.txt; name=synthetic_scenes_reversed_leader ;;
  20) candidates=configs/cross_validation/maniac_w4_object_set_synthetic_scenes_20.txt; name=synthetic_scenes_20_reversed_leader ;;
  40) candidates=configs/cross_validation/maniac_w4_object_set_synthetic_scenes_40.txt; name=synthetic_scenes_40_reversed_leader ;;
  *) log "COUNT must be 10, 20 or 40 (the candidates of configs/cross_validation/), got $count"; exit 2 ;;
esac
use_manigraph_binary
sequences=runs/synth_scenes/drawn_bystanders_$count.json
if [ ! -f "$sequences" ]; then
  mkdir -p "$(dirname "$sequences")"
  "$M" evaluate-demos --seed 10000000 --count "$count" --drawn-bystanders \
    --save-sequences "$sequences" --json "${sequences%.json}_scores.json"
fi
SEEDS="0 1 2" bash scripts/cross_validate.sh "$candidates" "$out" "$jobs"
# The choice's fold models (trained if missing) and their held-out reports with window
# predictions.
SEEDS="0 1 2" bash scripts/cross_validate.sh configs/cross_validation/maniac_w4_object_set_time_reversed_put_on_top.txt "$out" "$jobs" > /dev/null
if [ "$count" = 40 ]; then
  # Against the choice it would replace: 20 per action (trained here if missing).
  bash "$0" 20 "$out" "$jobs" > /dev/null
  leader="$out/synthetic_scenes_20_reversed_leader"; leader_name=synthetic_scenes_20
else
  leader=$(scene_choice_reports_with_predictions "$out"); leader_name=leader
fi
first=(); second=()
for s in 0 1 2; do
  for k in 0 1 2 3; do
    first+=(--first "$leader/seed$s/fold$k/held_out.json")
    second+=(--second "$out/$name/seed$s/fold$k/held_out.json")
  done
done
"$M" compare "${first[@]}" "${second[@]}" --resamples 10000 --seed 0 \
  --json "runs/cv_w4_scene_predictions/compare_${name%_reversed_leader}_minus_$leader_name.json"
