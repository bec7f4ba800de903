#!/usr/bin/env bash
# The learning curve over scenes (docs/results.md "A learning curve over scenes"): the
# scene-grouped action choice trained on a third, two thirds and all of each action's
# training scenes, 3 seeds x 4 scene-grouped folds each; the out-of-fold windows pooled per
# share with demonstration-bootstrap intervals (`manigraph pool`), the paired differences
# between neighbouring shares (`manigraph compare`) and one PNG. Nothing reads the test split.
# Trains what is not there yet (about 40 minutes on 2 cores with nothing trained; the "all"
# row is the choice's own cross-validation, re-scored with predictions if it was run before
# the cross-validation kept them).
#   usage: scripts/scene_learning_curve.sh [CV_DIR (default runs/cv_w4_scene)] [OUT_DIR (default runs/scene_curve)] [JOBS (default 2)]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$REPO_ROOT"
cv="${1:-runs/cv_w4_scene}"; out="${2:-runs/scene_curve}"; jobs="${3:-2}"
use_manigraph_binary
export SEEDS="0 1 2"
bash scripts/cross_validate.sh configs/cross_validation/maniac_w4_object_set_time_reversed_put_on_top.txt "$cv" "$jobs" > /dev/null
bash scripts/cross_validate.sh configs/cross_validation/maniac_w4_object_set_scene_curve.txt "$cv" "$jobs" > /dev/null
all=$(scene_choice_reports_with_predictions "$cv")
mkdir -p "$out"
# The 12 held-out reports of a candidate, seed by seed and fold by fold (the same order for
# every candidate, as `compare` pairs them window by window).
reports() {
  local flag="$1" dir="$2"
  for seed in $SEEDS; do
    for fold in 0 1 2 3; do printf -- '--%s %s/seed%s/fold%s/held_out.json ' "$flag" "$dir" "$seed" "$fold"; done
  done
}
declare -A dirs=([one_third]="$cv/scenes_one_third" [two_thirds]="$cv/scenes_two_thirds" [all]="$all")
for share in one_third two_thirds all; do
  # shellcheck disable=SC2046  # one word per flag and path
  "$M" pool $(reports report "${dirs[$share]}") --bootstrap 10000 --seed 0 --json "$out/$share.json"
done
# shellcheck disable=SC2046
"$M" compare $(reports first "${dirs[one_third]}") $(reports second "${dirs[two_thirds]}") \
  --resamples 10000 --seed 0 --json "$out/two_thirds_minus_one_third.json"
echo
# shellcheck disable=SC2046
"$M" compare $(reports first "${dirs[two_thirds]}") $(reports second "${dirs[all]}") \
  --resamples 10000 --seed 0 --json "$out/all_minus_two_thirds.json"
echo
# How many scenes and demonstrations the fold models trained on (their reports say it).
scenes_of() { grep -ho 'training on [0-9]* of [0-9]* scenes ([0-9]* demonstrations' "$1"/seed*/fold*/held_out.json | awk '{k += $3; n += $5; d += substr($7, 2); c++} END {printf "%.1f of %.1f scenes, %.1f demonstrations", k / c, n / c, d / c}'; }
one="$(scenes_of "${dirs[one_third]}")"; two="$(scenes_of "${dirs[two_thirds]}")"
echo "mean per fold model: a third $one; two thirds $two"
"$M" plot-intervals --metric accuracy --goal 0.93 \
  --report "a third of the scenes ($one)=$out/one_third.json" \
  --report "two thirds ($two)=$out/two_thirds.json" \
  --report "all the training folds' scenes=$out/all.json" \
  --title "Scene-grouped folds, out of fold (3 seeds), 95 % demonstration-bootstrap intervals" \
  --out docs/figures/maniac_scene_learning_curve.png
