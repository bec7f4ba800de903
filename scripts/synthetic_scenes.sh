#!/usr/bin/env bash
# Synthetic scenes as extra training data on the scene-grouped folds
# (configs/cross_validation/maniac_w4_object_set_synthetic_scenes*.txt have the rules): writes
# the scripted demonstrations' sequences if missing, trains the candidate's 12 fold models
# (3 seeds x 4 folds, what is missing), and compares their pooled held-out windows with the
# choice each rule names. Nothing here reads the test split.
#   usage: scripts/synthetic_scenes.sh [CANDIDATE] [OUT_DIR (default runs/cv_w4_scene)] [JOBS (default 2)]
#   CANDIDATE (demonstrations per action among drawn bystanders): 10 (default) or 20, against
#   the scene-grouped choice before them; 40, 20-stacked (20 whose put on top / take down
#   also draw the stacked pair), 20-pushed (20 whose pushing also draws the pushed object) or
#   20-class-dropout-0.4 (the choice with class dropout 0.4 instead of 0.6), 20-occluded (the
#   20 seen through occlusion: covered objects left out), 20-occluded-seen-for (those, and
#   each node's time in view), 20-occluded-seen-for-near-held (that time in view only on
#   held objects and those touching one) or 20-occluded-seen-for-beside-held (only on those
#   touching a held object), 20-appears-beside-held (the 20 as they were, and a flag for
#   an object that comes into view touching a held one),
#   20-occluded-sideways-appears-beside-held (that flag, with the 20 seen through occlusion
#   and each uncover's bowl lifted up and aside) or 20-occluded-sideways-seen-for-beside-held
#   (those 20, and the time in view only on objects touching a held one),
#   20-occluded-sideways (those 20 scenes and no new input), or
#   20-occluded-sideways-drops-beside-held-flags (those 20 with each hiding's bowl brought
#   down beside the ball and slid over it, the appears-beside-held flag and its mirror for an
#   object going out of view beside a held one), against 20 (the choice since the twelfth
#   session); or 20-occluded-sideways-drops-beside-held-flags-seen-for (those 20 scenes, both
#   flags and the time in view beside held objects), against
#   20-occluded-sideways-seen-for-beside-held (the choice beside the W = 4 goal since the
#   seventeenth session, trained here if missing); or the two ablations of the W = 4 choice
#   since the nineteenth session (20-occluded-sideways-drops-beside-held-flags, trained here if
#   missing and compared against): 20-occluded-sideways-drops (its scenes, neither flag) and
#   20-occluded-sideways-drops-vanishes-beside-held (its scenes, the vanishes flag alone);
#   or 20-occluded-sideways-drops-held-class-dropout-0.5 (that choice with each held object's
#   class hidden in half the training windows), or 20-occluded-sideways-drops-varied-held
#   (its scenes with put on top's, take down's and pushing's held object drawn from the
#   wider catalogue lists, `--varied-held-objects`), or
#   20-occluded-sideways-drops-held-class-prior (that choice blind to held objects' classes,
#   with a smoothed p(held class | action) added at inference), or
#   20-occluded-sideways-drops-held-group-balance-0.5 (that choice with each window's loss
#   weighed so the action's held classes count closer to alike),
#   20-occluded-sideways-drops-held-role-classes (with a class token of their own for held
#   objects) or 20-occluded-sideways-drops-held-role-dropout-0.5 (that token emptied in half
#   the training windows), against the same choice.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$REPO_ROOT"
candidate="${1:-10}"; out="${2:-runs/cv_w4_scene}"; jobs="${3:-2}"
rules=configs/cross_validation
draw_flags=(); sequences_suffix=""
case "$candidate" in
  10) rule=$rules/maniac_w4_object_set_synthetic_scenes.txt; name=synthetic_scenes_reversed_leader ;;
  20) rule=$rules/maniac_w4_object_set_synthetic_scenes_20.txt; name=synthetic_scenes_20_reversed_leader ;;
  40) rule=$rules/maniac_w4_object_set_synthetic_scenes_40.txt; name=synthetic_scenes_40_reversed_leader ;;
  20-stacked) rule=$rules/maniac_w4_object_set_synthetic_scenes_20_stacked.txt
    name=synthetic_scenes_20_stacked_reversed_leader
    draw_flags=(--drawn-stacked-pairs); sequences_suffix=_stacked_pairs ;;
  20-pushed) rule=$rules/maniac_w4_object_set_synthetic_scenes_20_pushed.txt
    name=synthetic_scenes_20_pushed_reversed_leader
    draw_flags=(--drawn-pushed-objects); sequences_suffix=_pushed_objects ;;
  20-class-dropout-0.4) rule=$rules/maniac_w4_object_set_synthetic_scenes_20_class_dropout_0.4.txt
    name=synthetic_scenes_20_class_dropout_0.4_reversed_leader ;;
  20-occluded) rule=$rules/maniac_w4_object_set_synthetic_scenes_20_occluded.txt
    name=synthetic_scenes_20_occluded_reversed_leader
    draw_flags=("${occluded[@]}"); sequences_suffix=_occluded ;;
  20-occluded-seen-for) rule=$rules/maniac_w4_object_set_synthetic_scenes_20_occluded_seen_for.txt
    name=synthetic_scenes_20_occluded_seen_for_reversed_leader
    draw_flags=("${occluded[@]}"); sequences_suffix=_occluded ;;
  20-occluded-seen-for-near-held) rule=$rules/maniac_w4_object_set_synthetic_scenes_20_occluded_seen_for_near_held.txt
    name=synthetic_scenes_20_occluded_seen_for_near_held_reversed_leader
    draw_flags=("${occluded[@]}"); sequences_suffix=_occluded ;;
  20-occluded-seen-for-beside-held) rule=$rules/maniac_w4_object_set_synthetic_scenes_20_occluded_seen_for_beside_held.txt
    name=synthetic_scenes_20_occluded_seen_for_beside_held_reversed_leader
    draw_flags=("${occluded[@]}"); sequences_suffix=_occluded ;;
  20-appears-beside-held) rule=$rules/maniac_w4_object_set_synthetic_scenes_20_appears_beside_held.txt
    name=synthetic_scenes_20_appears_beside_held_reversed_leader ;;
  20-occluded-sideways-appears-beside-held) rule=$rules/maniac_w4_object_set_synthetic_scenes_20_occluded_sideways_appears_beside_held.txt
    name=synthetic_scenes_20_occluded_sideways_appears_beside_held_reversed_leader
    draw_flags=("${occluded_sideways[@]}"); sequences_suffix=_occluded_sideways ;;
  20-occluded-sideways-seen-for-beside-held) rule=$rules/maniac_w4_object_set_synthetic_scenes_20_occluded_sideways_seen_for_beside_held.txt
    name=synthetic_scenes_20_occluded_sideways_seen_for_beside_held_reversed_leader
    draw_flags=("${occluded_sideways[@]}"); sequences_suffix=_occluded_sideways ;;
  20-occluded-sideways) rule=$rules/maniac_w4_object_set_synthetic_scenes_20_occluded_sideways.txt
    name=synthetic_scenes_20_occluded_sideways_reversed_leader
    draw_flags=("${occluded_sideways[@]}"); sequences_suffix=_occluded_sideways ;;
  20-occluded-sideways-drops-beside-held-flags) rule=$rules/maniac_w4_object_set_synthetic_scenes_20_occluded_sideways_drops_beside_held_flags.txt
    name=synthetic_scenes_20_occluded_sideways_drops_beside_held_flags_reversed_leader
    draw_flags=("${occluded_sideways_drops[@]}"); sequences_suffix=_occluded_sideways_drops ;;
  20-occluded-sideways-drops-beside-held-flags-seen-for) rule=$rules/maniac_w4_object_set_synthetic_scenes_20_occluded_sideways_drops_beside_held_flags_seen_for.txt
    name=synthetic_scenes_20_occluded_sideways_drops_beside_held_flags_seen_for_reversed_leader
    draw_flags=("${occluded_sideways_drops[@]}"); sequences_suffix=_occluded_sideways_drops ;;
  20-occluded-sideways-drops) rule=$rules/maniac_w4_object_set_synthetic_scenes_20_occluded_sideways_drops.txt
    name=synthetic_scenes_20_occluded_sideways_drops_reversed_leader
    draw_flags=("${occluded_sideways_drops[@]}"); sequences_suffix=_occluded_sideways_drops ;;
  20-occluded-sideways-drops-vanishes-beside-held) rule=$rules/maniac_w4_object_set_synthetic_scenes_20_occluded_sideways_drops_vanishes_beside_held.txt
    name=synthetic_scenes_20_occluded_sideways_drops_vanishes_beside_held_reversed_leader
    draw_flags=("${occluded_sideways_drops[@]}"); sequences_suffix=_occluded_sideways_drops ;;
  20-occluded-sideways-drops-held-class-dropout-0.5|20-occluded-sideways-drops-held-class-prior|20-occluded-sideways-drops-held-group-balance-0.5|20-occluded-sideways-drops-held-role-classes|20-occluded-sideways-drops-held-role-dropout-0.5)
    # The W = 4 choice's scenes with one training or model option; the rule and the
    # fold models are named after it, dashes as underscores.
    option="${candidate#20-occluded-sideways-drops-}"; option="${option//-/_}"
    rule=$rules/maniac_w4_object_set_synthetic_scenes_20_occluded_sideways_drops_beside_held_flags_$option.txt
    name=synthetic_scenes_20_occluded_sideways_drops_beside_held_flags_${option}_reversed_leader
    draw_flags=("${occluded_sideways_drops[@]}"); sequences_suffix=_occluded_sideways_drops ;;
  20-occluded-sideways-drops-varied-held) rule=$rules/maniac_w4_object_set_synthetic_scenes_20_occluded_sideways_drops_varied_held_beside_held_flags.txt
    name=synthetic_scenes_20_occluded_sideways_drops_varied_held_beside_held_flags_reversed_leader
    draw_flags=("${occluded_sideways_drops[@]}" --varied-held-objects); sequences_suffix=_occluded_sideways_drops_varied_held ;;
  *) log "CANDIDATE must be 10, 20, 40, 20-stacked, 20-pushed, 20-class-dropout-0.4, 20-occluded, 20-occluded-seen-for, 20-occluded-seen-for-near-held, 20-occluded-seen-for-beside-held, 20-appears-beside-held, 20-occluded-sideways-appears-beside-held, 20-occluded-sideways-seen-for-beside-held, 20-occluded-sideways, 20-occluded-sideways-drops-beside-held-flags, 20-occluded-sideways-drops-beside-held-flags-seen-for, 20-occluded-sideways-drops, 20-occluded-sideways-drops-vanishes-beside-held, 20-occluded-sideways-drops-held-class-dropout-0.5, 20-occluded-sideways-drops-varied-held, 20-occluded-sideways-drops-held-class-prior, 20-occluded-sideways-drops-held-group-balance-0.5, 20-occluded-sideways-drops-held-role-classes or 20-occluded-sideways-drops-held-role-dropout-0.5 (the rules of $rules/), got $candidate"; exit 2 ;;
esac
# The demonstrations per action: the number before the first dash.
count="${candidate%%-*}"
use_manigraph_binary
write_sequences "$count" "$sequences_suffix" "${draw_flags[@]}"
SEEDS="0 1 2" bash scripts/cross_validate.sh "$rule" "$out" "$jobs"
case "$candidate" in
  10|20)
    # The choice's fold models (trained if missing) and their held-out reports with window
    # predictions.
    SEEDS="0 1 2" bash scripts/cross_validate.sh $rules/maniac_w4_object_set_time_reversed_put_on_top.txt "$out" "$jobs" > /dev/null
    leader=$(scene_choice_reports_with_predictions "$out"); leader_name=leader ;;
  20-occluded-sideways-drops-beside-held-flags-seen-for)
    # Against the choice beside the W = 4 goal it would replace (trained here if missing).
    write_sequences 20 _occluded_sideways "${occluded_sideways[@]}"
    SEEDS="0 1 2" bash scripts/cross_validate.sh $rules/maniac_w4_object_set_synthetic_scenes_20_occluded_sideways_seen_for_beside_held.txt "$out" "$jobs" > /dev/null
    leader="$out/synthetic_scenes_20_occluded_sideways_seen_for_beside_held_reversed_leader"
    leader_name=synthetic_scenes_20_occluded_sideways_seen_for_beside_held ;;
  20-occluded-sideways-drops|20-occluded-sideways-drops-vanishes-beside-held|20-occluded-sideways-drops-held-class-dropout-0.5|20-occluded-sideways-drops-varied-held|20-occluded-sideways-drops-held-class-prior|20-occluded-sideways-drops-held-group-balance-0.5|20-occluded-sideways-drops-held-role-classes|20-occluded-sideways-drops-held-role-dropout-0.5)
    # Against the W = 4 choice they ablate or add to (trained here if missing, with its
    # sequences).
    write_sequences 20 _occluded_sideways_drops "${occluded_sideways_drops[@]}"
    SEEDS="0 1 2" bash scripts/cross_validate.sh $rules/maniac_w4_object_set_synthetic_scenes_20_occluded_sideways_drops_beside_held_flags.txt "$out" "$jobs" > /dev/null
    leader="$out/synthetic_scenes_20_occluded_sideways_drops_beside_held_flags_reversed_leader"
    leader_name=synthetic_scenes_20_occluded_sideways_drops_beside_held_flags ;;
  *)
    # Against the choice it would replace: 20 per action (trained here if missing).
    write_sequences 20 ""
    SEEDS="0 1 2" bash scripts/cross_validate.sh $rules/maniac_w4_object_set_synthetic_scenes_20.txt "$out" "$jobs" > /dev/null
    leader="$out/synthetic_scenes_20_reversed_leader"; leader_name=synthetic_scenes_20 ;;
esac
compare_with_leader "$leader" "$out/$name" \
  "runs/cv_w4_scene_predictions/compare_${name%_reversed_leader}_minus_$leader_name.json"
