#!/usr/bin/env bash
# Refit of a cross-validation candidate: its line of CANDIDATES (a configs/cross_validation/
# file) trained on MANIAC's training + validation demonstrations for a fixed number of epochs
# (no held-out split is left to choose a checkpoint, so the count is fixed beforehand, e.g.
# the median best epoch of the candidate's fold models), once per seed, then the members
# scored on the test split once, as one ensemble. The candidate's cross_validation_* settings
# are dropped: they only choose a fold.
#   usage: scripts/refit.sh CANDIDATES NAME EPOCHS OUT_DIR
#   SEEDS (default "0 1 2") and WINDOW (default 4) as environment variables. Writes
#   OUT_DIR/seedS (one model each) and OUT_DIR/test.json (with window predictions and
#   10,000 bootstrap resamples of the test demonstrations).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$REPO_ROOT"
candidates="$1"; name="$2"; epochs="$3"; out="$4"
use_manigraph_binary
window="${WINDOW:-4}"
seeds="${SEEDS:-0 1 2}"
line="$(awk -v name="$name" '$1 == name' "$candidates")"
[ -n "$line" ] || { log "$candidates: no candidate named $name"; exit 2; }
read -r _ config sets <<<"$line"
args=()
for s in $sets; do
  [[ "$s" == cross_validation_* ]] && continue
  args+=(--set "$s")
done
members=()
for seed in $seeds; do
  dir="$out/seed$seed"
  members+=(--model "$dir")
  [ -f "$dir/manifest.json" ] && continue
  mkdir -p "$out"
  log "refit $name, seed $seed, $epochs epochs -> $dir"
  RUST_LOG=warn "$M" train --config "$config" --window "$window" --seed "$seed" --out "$dir" \
    --model-id "refit-$name-w$window-seed$seed" --train-on-validation --fixed-epochs "$epochs" \
    "${args[@]}" > "$dir.log" 2>&1
done
"$M" evaluate "${members[@]}" --dataset maniac --root "$MANIGRAPH_SHARED/datasets/maniac" \
  --split test --with-predictions --bootstrap 10000 --json "$out/test.json"
