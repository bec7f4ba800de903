#!/usr/bin/env bash
# Reproduces the MANIAC tables of docs/results.md: every variant x window x seed is trained
# (checkpoint chosen on validation), then scored once on the test split.
#   usage: scripts/experiments.sh [OUT_DIR (default runs/maniac)] [JOBS (default 2)]
# Each run writes OUT_DIR/<variant>/<mode>/w<W>/seed<S>/{manifest.json,...,test.json}.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$REPO_ROOT"
out="${1:-runs/maniac}"
jobs="${2:-2}"
use_manigraph_binary
seeds="${SEEDS:-0 1 2}"
windows="${WINDOWS:-1 2 4}"
variants="${VARIANTS:-thesis_action thesis_e2e ours_action ours_action_steps ours_e2e ours_e2e_counts ours_e2e_histogram ours_e2e_node_codes ours_e2e_cross_validated}"
tasks=()
for variant in $variants; do
  modes="demo-bounded"
  [ "$variant" = thesis_action ] && modes="demo-bounded thesis"
  for mode in $modes; do
    for w in $windows; do
      mode_seeds="$seeds"
      # The thesis-compatible window count is for comparison only: one seed.
      [ "$mode" = thesis ] && mode_seeds="${THESIS_MODE_SEEDS:-0}"
      for seed in $mode_seeds; do
        tasks+=("$variant $mode $w $seed")
      done
    done
  done
done
run_one() {
  set -euo pipefail
  read -r variant mode w seed <<<"$1"
  dir="$out/$variant/$mode/w$w/seed$seed"
  if [ -f "$dir/test.json" ]; then return 0; fi
  extra=()
  # The thesis trained single graphs with lr 0.001.
  if [ "$w" = 1 ] && [[ "$variant" == thesis_* ]]; then extra+=(--learning-rate 0.001); fi
  RUST_LOG=warn "$M" train --config "configs/maniac_$variant.yaml" --window "$w" --window-mode "$mode" \
    --seed "$seed" --out "$dir" --model-id "maniac-$variant-$mode-w$w-seed$seed" "${extra[@]}" > "$dir.log" 2>&1
  RUST_LOG=warn "$M" evaluate --model "$dir" --dataset maniac --root "$MANIGRAPH_SHARED/datasets/maniac" \
    --split test --json "$dir/test.json" >> "$dir.log" 2>&1
  tail -n 2 "$dir.log"
}
export -f run_one
export out M MANIGRAPH_SHARED
mkdir -p "$out"
for t in "${tasks[@]}"; do
  read -r variant mode w seed <<<"$t"
  mkdir -p "$out/$variant/$mode/w$w"
done
printf '%s\n' "${tasks[@]}" | xargs -P "$jobs" -I{} bash -c 'run_one "$@"' _ {}
# Seed ensembles (average of the seeds' probabilities), scored on validation and test.
for group in "$out"/*/demo-bounded/w*; do
  members=()
  for m in "$group"/seed*/manifest.json; do members+=(--model "$(dirname "$m")"); done
  [ "${#members[@]}" -ge 4 ] || continue
  for split in validation test; do
    [ -f "$group/ensemble_$split.json" ] || RUST_LOG=warn "$M" evaluate "${members[@]}" --dataset maniac \
      --root "$MANIGRAPH_SHARED/datasets/maniac" --split "$split" --json "$group/ensemble_$split.json"
  done
done
"$MANIGRAPH_PYTHON" scripts/summarize_runs.py "$out"
