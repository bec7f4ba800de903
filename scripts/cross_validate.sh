#!/usr/bin/env bash
# K-fold cross-validation on MANIAC's training + validation demonstrations: every candidate
# of CANDIDATES (lines "name CONFIG key=value ...", see configs/cross_validation/; "{seed}" in
# a value is the run's seed) is trained once per fold and seed with that fold held out, scored
# on it, and the out-of-fold windows are pooled per candidate
# (scripts/summarize_cross_validation.py). Nothing here reads the test split.
#   usage: scripts/cross_validate.sh CANDIDATES OUT_DIR [JOBS (default 2)]
#   FOLDS (default 4), WINDOW (default 4) and SEEDS (default "0") as environment variables.
#   NESTED_EPOCHS=FILE (written by scripts/cv_selection_bias.py --epochs-json) trains each
#   fold for exactly the epochs the file names for it (the epoch the other folds' held-out
#   curves choose) and keeps the last, as candidate NAME_nested_epochs: no held-out window
#   then chose its own fold's checkpoint. Training repeats exactly on one host, so these are
#   the early-stopped runs read at that epoch.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$REPO_ROOT"
candidates="$1"; out="$2"; jobs="${3:-2}"
use_manigraph_binary
folds="${FOLDS:-4}"
window="${WINDOW:-4}"
seeds="${SEEDS:-0}"
tasks=()
while read -r name config sets; do
  [[ -z "$name" || "$name" == \#* ]] && continue
  [ -f "$config" ] || { log "$candidates: $name: no config $config"; exit 2; }
  for seed in $seeds; do
    for fold in $(seq 0 $((folds - 1))); do
      if [ -n "${NESTED_EPOCHS:-}" ]; then
        epochs=$("$MANIGRAPH_PYTHON" -c 'import json, sys; print(json.load(open(sys.argv[1]))[sys.argv[2]]["seed" + sys.argv[3]]["fold" + sys.argv[4]])' \
          "$NESTED_EPOCHS" "$name" "$seed" "$fold") || { log "$NESTED_EPOCHS: no epoch for $name seed $seed fold $fold"; exit 2; }
        tasks+=("${name}_nested_epochs $config $seed $fold $sets fixed_epochs=$epochs")
      else
        tasks+=("$name $config $seed $fold $sets")
      fi
    done
  done
done < "$candidates"
fold_one() {
  set -euo pipefail
  read -r name config seed fold sets <<<"$1"
  dir="$out/$name/seed$seed/fold$fold"
  [ -f "$dir/held_out.json" ] && return 0
  mkdir -p "$(dirname "$dir")"
  args=(--set "cross_validation_folds=$folds" --set "cross_validation_fold=$fold")
  # "{seed}" in a setting stands for the run's seed (a per-seed init_from folder).
  for s in $sets; do args+=(--set "${s//"{seed}"/$seed}"); done
  RUST_LOG=warn "$M" train --config "$config" --window "$window" --seed "$seed" --out "$dir" \
    --model-id "cv-$name-w$window-seed$seed-fold$fold" "${args[@]}" > "$dir.log" 2>&1
  # The model's manifest carries the fold, so `--split validation` is the held-out fold. The
  # window predictions let `manigraph compare` pool two candidates' folds.
  "$M" evaluate --model "$dir" --dataset maniac --root "$MANIGRAPH_SHARED/datasets/maniac" \
    --split validation --with-predictions --json "$dir/held_out.json" >> "$dir.log" 2>&1
  grep "best epoch" "$dir.log" | cut -c1-160
}
export -f fold_one
export out M window folds MANIGRAPH_SHARED
printf '%s\n' "${tasks[@]}" | xargs -P "$jobs" -I{} bash -c 'fold_one "$@"' _ {}
"$MANIGRAPH_PYTHON" scripts/summarize_cross_validation.py "$out"
