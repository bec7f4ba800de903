#!/usr/bin/env bash
# Demonstration-bootstrap intervals of the MANIAC test scores of the models of record, and
# paired comparisons between them (docs/results.md "How much the test split can tell").
# Nothing is trained: it reads the committed models and the fold / seed models that the
# commands in docs/results.md leave under runs/ (a missing one is named and skipped).
#   usage: scripts/bootstrap_test_scores.sh [OUT_DIR (default runs/bootstrap)] [RESAMPLES (default 10000)]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$REPO_ROOT"
out="${1:-runs/bootstrap}"; resamples="${2:-10000}"
use_manigraph_binary
mkdir -p "$out"
# name and model folders (a pattern for fold models)
models=(
  "thesis_network_w4 runs/thesis_w4/seed[0-9]"
  "action_steps_w4 models/maniac-ours-action-steps-w4"
  "refit_w4 models/maniac-ours-refit-w4"
  "reversed_put_on_top_leader_folds runs/cv_w4_scene/reversed_put_on_top_leader/seed[0-9]/fold[0-9]"
  "synthetic_scenes_20_folds runs/cv_w4_scene/synthetic_scenes_20_reversed_leader/seed[0-9]/fold[0-9]"
  "synthetic_scenes_20_occluded_sideways_seen_for_beside_held_folds runs/cv_w4_scene/synthetic_scenes_20_occluded_sideways_seen_for_beside_held_reversed_leader/seed[0-9]/fold[0-9]"
  "synthetic_scenes_20_occluded_sideways_drops_beside_held_flags_folds runs/cv_w4_scene/synthetic_scenes_20_occluded_sideways_drops_beside_held_flags_reversed_leader/seed[0-9]/fold[0-9]"
  "e2e_node_codes_w4 models/maniac-ours-e2e-node-codes-w4"
  "e2e_batch_64 runs/e2e_batch_64/seed[0-9]"
  "e2e_alpha_0.3 runs/sweep_e2e_alpha/alpha_0.3/seed[0-9]"
  "e2e_synthetic_scenes_20_folds runs/cv_w4_scene/e2e_leader_recipe_synthetic_scenes_20_batch_64/seed[0-9]/fold[0-9]"
  "e2e_synthetic_scenes_20_seed0_folds runs/cv_w4_scene/e2e_leader_recipe_synthetic_scenes_20_batch_64/seed0/fold[0-9]"
  "e2e_synthetic_scenes_20_occluded_sideways_drops_beside_held_flags_seeds_1_2_folds runs/cv_w4_scene/e2e_leader_recipe_synthetic_scenes_20_occluded_sideways_drops_beside_held_flags_batch_64/seed[12]/fold[0-9]"
  "e2e_synthetic_scenes_20_occluded_sideways_drops_beside_held_flags_seen_for_seed0_folds runs/cv_w4_scene/e2e_leader_recipe_synthetic_scenes_20_occluded_sideways_drops_beside_held_flags_seen_for_batch_64/seed0/fold[0-9]"
)
for entry in "${models[@]}"; do
  read -r name pattern <<< "$entry"
  # shellcheck disable=SC2206  # the pattern is meant to expand to the model folders
  dirs=($pattern)
  [ -e "${dirs[0]}" ] || { log "$name: no model at $pattern (run its command in docs/results.md first); skipped"; continue; }
  args=()
  for d in "${dirs[@]}"; do args+=(--model "$d"); done
  printf '%s: ' "$name"
  "$M" evaluate "${args[@]}" --dataset maniac --root "$MANIGRAPH_SHARED/datasets/maniac" \
    --split test --with-predictions --bootstrap "$resamples" --json "$out/$name.json" | grep -v '^reconstruction' | tr '\n' ' '
  echo
done
# second minus first
pairs=(
  "thesis_network_w4 reversed_put_on_top_leader_folds"
  "thesis_network_w4 e2e_alpha_0.3"
  "e2e_batch_64 e2e_alpha_0.3"
  "action_steps_w4 reversed_put_on_top_leader_folds"
  "refit_w4 reversed_put_on_top_leader_folds"
  "e2e_alpha_0.3 reversed_put_on_top_leader_folds"
  "reversed_put_on_top_leader_folds synthetic_scenes_20_folds"
  "synthetic_scenes_20_folds synthetic_scenes_20_occluded_sideways_seen_for_beside_held_folds"
  "synthetic_scenes_20_folds synthetic_scenes_20_occluded_sideways_drops_beside_held_flags_folds"
  "e2e_alpha_0.3 e2e_synthetic_scenes_20_folds"
  "reversed_put_on_top_leader_folds e2e_synthetic_scenes_20_folds"
  "e2e_synthetic_scenes_20_seed0_folds e2e_synthetic_scenes_20_occluded_sideways_drops_beside_held_flags_seen_for_seed0_folds"
)
for pair in "${pairs[@]}"; do
  read -r first second <<< "$pair"
  [ -f "$out/$first.json" ] && [ -f "$out/$second.json" ] || continue
  "$M" compare --first "$out/$first.json" --second "$out/$second.json" --resamples "$resamples" \
    --json "$out/compare_${second}_minus_${first}.json"
done
# The intervals against the goals, as PNG (rows top first; a missing report is left out).
rows=()
for entry in \
  "thesis network, 3 seeds=thesis_network_w4" \
  "ours_action_steps, seed 0=action_steps_w4" \
  "refit of the second cross-validation choice, 3 seeds=refit_w4" \
  "scene-grouped choice, 12 fold models=reversed_put_on_top_leader_folds" \
  "+ synthetic scenes, 12 fold models=synthetic_scenes_20_folds" \
  "+ sideways lifts, time in view beside held (not W = 4), 12 fold models=synthetic_scenes_20_occluded_sideways_seen_for_beside_held_folds" \
  "+ sideways lifts and drops, both beside-held flags, 12 fold models=synthetic_scenes_20_occluded_sideways_drops_beside_held_flags_folds" \
  "end to end, node codes, seed 0=e2e_node_codes_w4" \
  "end to end, batch 64, 3 seeds=e2e_batch_64" \
  "end to end, alpha 0.3, 3 seeds=e2e_alpha_0.3" \
  "end to end + synthetic scenes, 12 fold models=e2e_synthetic_scenes_20_folds" \
  "+ sideways lifts and drops, both flags, time in view beside held (not W = 4), seed 0's 4 fold models=e2e_synthetic_scenes_20_occluded_sideways_drops_beside_held_flags_seen_for_seed0_folds"; do
  [ -f "$out/${entry#*=}.json" ] && rows+=(--report "${entry%=*}=$out/${entry#*=}.json")
done
[ "${#rows[@]}" -gt 0 ] || { log "no report to draw"; exit 0; }
"$M" plot-intervals "${rows[@]}" --metric accuracy --goal 0.93 --goal 0.90 --out "$out/test_accuracy_intervals.png"
"$M" plot-intervals "${rows[@]}" --metric macro-f1 --goal 0.85 --out "$out/test_macro_f1_intervals.png"
