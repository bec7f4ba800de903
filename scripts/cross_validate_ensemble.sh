#!/usr/bin/env bash
# Out-of-fold score of an ensemble: for every fold of a scripts/cross_validate.sh run, the
# models of the given candidates (every seed) that held that fold out are averaged as one
# ensemble and scored on it, so the ensemble that is later scored on test (all fold models)
# has a held-out estimate too. Writes OUT_DIR/NAME/seed0/fold<k>/held_out.json (with every
# window's prediction, for `manigraph compare`), which scripts/summarize_cross_validation.py
# then tabulates beside the single models.
#   usage: scripts/cross_validate_ensemble.sh OUT_DIR NAME CANDIDATE [CANDIDATE ...]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$REPO_ROOT"
out="$1"; name="$2"; shift 2
[ "$#" -ge 1 ] || { log "usage: $0 OUT_DIR NAME CANDIDATE [CANDIDATE ...]"; exit 2; }
use_manigraph_binary
folds=$(ls -d "$out/$1"/seed0/fold*/ 2>/dev/null | wc -l)
[ "$folds" -ge 2 ] || { log "$out/$1/seed0 holds no folds"; exit 2; }
for fold in $(seq 0 $((folds - 1))); do
  members=()
  for candidate in "$@"; do
    for dir in "$out/$candidate"/seed*/"fold$fold"; do
      [ -f "$dir/held_out.json" ] || { log "$dir is not finished"; exit 2; }
      members+=(--model "$dir")
    done
  done
  dest="$out/$name/seed0/fold$fold"
  mkdir -p "$dest"
  # The first member's manifest tells the summary how many folds make the pool.
  cp "${members[1]}/manifest.json" "$dest/manifest.json"
  "$M" evaluate "${members[@]}" --dataset maniac --root "$MANIGRAPH_SHARED/datasets/maniac" \
    --split validation --with-predictions --json "$dest/held_out.json" > "$dest.log" 2>&1
  log "fold $fold: ensemble of $(( ${#members[@]} / 2 )) models"
done
"$MANIGRAPH_PYTHON" scripts/summarize_cross_validation.py "$out"
