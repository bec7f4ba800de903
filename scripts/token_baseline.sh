#!/usr/bin/env bash
# The token baseline (`manigraph baseline`, no graph network) on the W = 4 action choice's
# scene-grouped folds, and its ensemble with the choice; the rule is in
# configs/cross_validation/maniac_w4_token_baseline.txt. Fits the baseline on each fold's
# training windows with the choice's data settings and scores the held-out fold; writes the
# choice's scripted demonstrations and trains its 12 fold models where missing; then pairs
# the baseline, and the ensemble, with the choice. Only with --test does it read the test
# split, which the rule allows once: the baseline's 4 fold fits averaged, and the ensemble if
# the rule took it.
#   usage: scripts/token_baseline.sh [OUT_DIR (default runs/cv_w4_scene)] [--test] [JOBS (default 2)]
#   (--test and JOBS in either order)
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$REPO_ROOT"
out="${1:-runs/cv_w4_scene}"; test_too=""; jobs=2
for arg in "${@:2}"; do
  case "$arg" in --test) test_too=--test ;; *) jobs="$arg" ;; esac
done
rule=configs/cross_validation/maniac_w4_token_baseline.txt
read -r _ _ choice_rule choice_name < <(grep '^# choice: ' "$rule")
read -r _ config sets < <(grep "^$choice_name " "$choice_rule")
use_manigraph_binary
maniac="$MANIGRAPH_SHARED/datasets/maniac"
compared=runs/cv_w4_scene_predictions
write_sequences 20 _occluded_sideways_drops "${occluded_sideways_drops[@]}"
SEEDS="0 1 2" bash scripts/cross_validate.sh "$choice_rule" "$out" "$jobs" > /dev/null
choice="$out/$choice_name"
baseline="$out/token_baseline"
settings=()
for s in $sets; do settings+=(--set "$s"); done
# The baseline fitted on fold K's training windows and scored on SPLIT, into JSON.
#   usage: fit_fold K SPLIT JSON
fit_fold() {
  "$M" baseline --config "$config" --window 4 "${settings[@]}" \
    --set cross_validation_folds=4 --set cross_validation_fold="$1" \
    --split "$2" --with-predictions --json "$3"
}
for k in 0 1 2 3; do fit_fold "$k" validation "$baseline/fold$k/held_out.json"; done
# 1. The baseline against the choice: its fold reports repeated once per seed, so each side
# has the same 12 reports' windows in the same order.
compare_with_leader "$choice" "$baseline" "$compared/compare_token_baseline_minus_choice.json"
# 2. The ensemble: the choice's 3 seeds averaged per fold, then 1:1 with the baseline.
bash scripts/cross_validate_ensemble.sh "$out" ensemble_drop_scenes_choice "$choice_name" > /dev/null
first=(); second=()
for k in 0 1 2 3; do
  dest="$out/ensemble_choice_and_token_baseline/seed0/fold$k"
  "$M" average --report "$out/ensemble_drop_scenes_choice/seed0/fold$k/held_out.json" \
    --report "$baseline/fold$k/held_out.json" --with-predictions --json "$dest/held_out.json"
  # The summary reads the fold count off a member's manifest.
  cp "$out/ensemble_drop_scenes_choice/seed0/fold$k/manifest.json" "$dest/manifest.json"
  first+=(--first "$out/ensemble_drop_scenes_choice/seed0/fold$k/held_out.json")
  second+=(--second "$dest/held_out.json")
done
"$M" compare "${first[@]}" "${second[@]}" --resamples 10000 --seed 0 \
  --json "$compared/compare_ensemble_choice_and_token_baseline_minus_choice_ensemble.json"
pooled=(); for k in 0 1 2 3; do pooled+=(--report "$baseline/fold$k/held_out.json"); done
"$M" pool "${pooled[@]}" --json "$compared/token_baseline_pooled.json"
[ "$test_too" = "--test" ] || exit 0
# The test split, once: the 4 fold fits averaged.
tests=()
for k in 0 1 2 3; do
  fit_fold "$k" test "$baseline/fold$k/test.json"
  tests+=(--report "$baseline/fold$k/test.json")
done
"$M" average "${tests[@]}" --with-predictions --json "$baseline/test.json"
taken=$("$MANIGRAPH_PYTHON" -c 'import json,sys; print(int(json.load(open(sys.argv[1]))["paired_bootstrap"]["accuracy_difference"]["low"] > 0))' \
  "$compared/compare_ensemble_choice_and_token_baseline_minus_choice_ensemble.json")
if [ "$taken" = 1 ]; then
  members=(); for dir in "$choice"/seed*/fold*/; do members+=(--model "${dir%/}"); done
  "$M" evaluate "${members[@]}" --dataset maniac --root "$maniac" --split test \
    --with-predictions --json "$out/ensemble_drop_scenes_choice/test.json"
  "$M" average --report "$out/ensemble_drop_scenes_choice/test.json" \
    --report "$baseline/test.json" --with-predictions \
    --json "$out/ensemble_choice_and_token_baseline/test.json"
else
  log "the ensemble was not taken out of fold: no test score for it"
fi
