#!/usr/bin/env bash
# The nested choice of the smoothing decay on a cross-validation's held-out reports
# (configs/smoothing/maniac_w4_object_set_smoothing.txt has the rule): for each family, seed
# and held-out fold, the decay with the best pooled accuracy on the seed's other folds smooths
# that fold; then the nested-smoothed reports are compared with the plain ones, and the decay
# that is best over all the family's reports is printed (the one a test score would use).
# Nothing is trained and nothing of the test split is read.
#   usage: scripts/smoothing_choice.sh [RULE_FILE] [OUT_DIR (default runs/smoothing)]
#   SEEDS (default "0 1 2") as an environment variable: the seeds whose held-out folds are read.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$REPO_ROOT"
rule="${1:-configs/smoothing/maniac_w4_object_set_smoothing.txt}"; out="${2:-runs/smoothing}"
decays=(0 0.25 0.5 0.75 0.9)
read -r -a seeds <<< "${SEEDS:-0 1 2}"; folds=(0 1 2 3)
use_manigraph_binary
accuracy() { "$MANIGRAPH_PYTHON" -c 'import json, sys; print(json.load(open(sys.argv[1]))["accuracy"])' "$1"; }
# The decay with the highest accuracy of `pool` over the given reports (ties: the first, smaller).
best_decay() {
  local where="$1"; shift
  local best="" best_accuracy=-1 d a
  mkdir -p "$where"
  for d in "${decays[@]}"; do
    "$M" pool "$@" --bootstrap 0 --smoothing-decay "$d" --json "$where/decay_$d.json" > /dev/null
    a=$(accuracy "$where/decay_$d.json")
    if "$MANIGRAPH_PYTHON" -c 'import sys; sys.exit(not float(sys.argv[1]) > float(sys.argv[2]))' "$a" "$best_accuracy"; then
      best="$d"; best_accuracy="$a"
    fi
  done
  echo "$best"
}
grep -v '^#' "$rule" | while read -r family reports; do
  [ -n "$family" ] || continue
  plain=(); nested=()
  for s in "${seeds[@]}"; do
    for k in "${folds[@]}"; do
      others=()
      for j in "${folds[@]}"; do
        [ "$j" = "$k" ] || others+=(--report "$reports/seed$s/fold$j/held_out.json")
      done
      d=$(best_decay "$out/$family/choice/seed$s/fold$k" "${others[@]}")
      dest="$out/$family/nested/seed$s/fold$k/held_out.json"
      "$M" pool --report "$reports/seed$s/fold$k/held_out.json" --bootstrap 0 \
        --smoothing-decay "$d" --with-predictions --json "$dest" > /dev/null
      echo "$family seed $s fold $k: decay $d (chosen on the other folds)"
      plain+=("$reports/seed$s/fold$k/held_out.json"); nested+=("$dest")
    done
  done
  first=(); second=()
  for r in "${plain[@]}"; do first+=(--first "$r"); done
  for r in "${nested[@]}"; do second+=(--second "$r"); done
  "$M" compare "${first[@]}" "${second[@]}" --resamples 10000 --seed 0 \
    --json "$out/$family/compare_nested_smoothing_minus_plain.json"
  pooled=(); for r in "${plain[@]}"; do pooled+=(--report "$r"); done
  "$M" pool "${pooled[@]}" --json "$out/$family/plain_pooled.json"
  "$M" pool "${nested[@]/#/--report=}" --json "$out/$family/nested_pooled.json"
  echo "$family: decay over all ${#plain[@]} reports: $(best_decay "$out/$family/all" "${pooled[@]}")"
done
