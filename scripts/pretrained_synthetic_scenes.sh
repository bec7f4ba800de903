#!/usr/bin/env bash
# The W = 4 choice pretrained on scripted demonstrations alone, then trained on every fold as
# the choice is (configs/cross_validation/maniac_w4_object_set_synthetic_scenes_20_occluded_sideways_drops_beside_held_flags_pretrained_varied_held.txt):
#   1. the drop scenes with varied held objects (VARIANT varied-held, the default) or the
#      choice's own drop scenes (VARIANT drops, the ablation:
#      ..._pretrained_drops.txt), written if missing;
#   2. per seed, one network trained on them alone (`synthetic_only`) for PRETRAIN_EPOCHS
#      (default 30) of the choice's schedule, with the rule line's own settings (its fold,
#      sequences and init_from settings aside), so the two stages build the same network; no
#      MANIAC demonstration is trained on and the fixed validation split is only logged;
#   3. the rule's candidate, each fold and seed starting from its seed's network;
#   4. the paired comparison with the choice's 12 held-out reports (trained if missing).
#   usage: scripts/pretrained_synthetic_scenes.sh [VARIANT] [OUT_DIR (default runs/cv_w4_scene)] [JOBS (default 2)]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$REPO_ROOT"
variant="${1:-varied-held}"; out="${2:-runs/cv_w4_scene}"; jobs="${3:-2}"
rules=configs/cross_validation
choice_rule=$rules/maniac_w4_object_set_synthetic_scenes_20_occluded_sideways_drops_beside_held_flags.txt
varied=runs/synth_scenes/drawn_bystanders_occluded_sideways_drops_varied_held_20.json
drops=runs/synth_scenes/drawn_bystanders_occluded_sideways_drops_20.json
case "$variant" in
  varied-held) pretrain_on=$varied; pretrained=runs/pretrained/drops_varied_held_20
    variant_id=drops-varied-held ;;
  drops) pretrain_on=$drops; pretrained=runs/pretrained/drops_20; variant_id=drops ;;
  *) log "VARIANT must be varied-held or drops, got $variant"; exit 2 ;;
esac
rule=$rules/maniac_w4_object_set_synthetic_scenes_20_occluded_sideways_drops_beside_held_flags_pretrained_${variant//-/_}.txt
use_manigraph_binary
draw=(--seed 10000000 --count 20 --drawn-bystanders --sideways-cover-lifts
  --detections-config launch_scripts/config/ground_truth_detections_occluded.yaml --sideways-cover-drops)
mkdir -p runs/synth_scenes
[ -f "$drops" ] || "$M" evaluate-demos "${draw[@]}" --save-sequences "$drops" --json "${drops%.json}_scores.json"
[ "$variant" != varied-held ] || [ -f "$varied" ] || "$M" evaluate-demos "${draw[@]}" --varied-held-objects \
  --save-sequences "$varied" --json "${varied%.json}_scores.json"

read -r name config sets < <(grep -v '^#' "$rule" | grep -v '^[[:space:]]*$')
pretrain_sets=(--set synthetic_only=true --set "synthetic_training_sequences=$pretrain_on"
  --set "fixed_epochs=${PRETRAIN_EPOCHS:-30}")
for s in $sets; do
  case "$s" in
    cross_validation_grouping=*|synthetic_training_sequences=*|init_from=*) ;;
    *) pretrain_sets+=(--set "$s") ;;
  esac
done
pretrain_one() {
  local seed="$1" dir="$pretrained/seed$1"
  [ -f "$dir/manifest.json" ] && return 0
  mkdir -p "$pretrained"
  RUST_LOG=warn "$M" train --config "$config" --window 4 --seed "$seed" --out "$dir" \
    --model-id "pretrained-$variant_id-w4-seed$seed" "${pretrain_sets[@]}" > "$dir.log" 2>&1
  log "pretrained $dir"
}
# Two at a time, as the folds are trained; `wait PID` passes on a failure.
pretrain_one 0 & first_pid=$!
pretrain_one 1 & second_pid=$!
wait "$first_pid"; wait "$second_pid"
pretrain_one 2

SEEDS="0 1 2" bash scripts/cross_validate.sh "$choice_rule" "$out" "$jobs" > /dev/null
SEEDS="0 1 2" bash scripts/cross_validate.sh "$rule" "$out" "$jobs"
compare_with_leader "$out/synthetic_scenes_20_occluded_sideways_drops_beside_held_flags_reversed_leader" \
  "$out/$name" \
  "runs/cv_w4_scene_predictions/compare_${name%_reversed_leader}_minus_synthetic_scenes_20_occluded_sideways_drops_beside_held_flags.json"
