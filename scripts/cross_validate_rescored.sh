#!/usr/bin/env bash
# Re-scores the fold models of one scripts/cross_validate.sh candidate with other
# `manigraph evaluate` options (e.g. test-time class masks), seed by seed and fold by fold,
# without training anything: writes OUT_DIR/NAME/seed<S>/fold<k>/held_out.json (with the
# model's manifest and validation record beside it), which scripts/summarize_cross_validation.py
# then tabulates beside the candidate as it was scored.
#   usage: scripts/cross_validate_rescored.sh OUT_DIR NAME CANDIDATE EVALUATE_OPTION [...]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$REPO_ROOT"
out="$1"; name="$2"; candidate="$3"; shift 3
[ "$#" -ge 1 ] || { log "usage: $0 OUT_DIR NAME CANDIDATE EVALUATE_OPTION [...]"; exit 2; }
use_manigraph_binary
found=0
for dir in "$out/$candidate"/seed*/fold*/; do
  dir="${dir%/}"
  [ -f "$dir/held_out.json" ] || { log "$dir is not finished"; exit 2; }
  seed_fold="${dir#"$out/$candidate/"}"
  dest="$out/$name/$seed_fold"
  mkdir -p "$dest"
  # The summary reads the fold count from the manifest and the best epoch from the record.
  cp "$dir/manifest.json" "$dir/validation.json" "$dest/"
  "$M" evaluate --model "$dir" --dataset maniac --root "$MANIGRAPH_SHARED/datasets/maniac" \
    --split validation --json "$dest/held_out.json" "$@" > "$dest.log" 2>&1
  found=$((found + 1))
done
[ "$found" -gt 0 ] || { log "$out/$candidate holds no fold models"; exit 2; }
log "$name: $found fold models of $candidate re-scored with: $*"
"$MANIGRAPH_PYTHON" scripts/summarize_cross_validation.py "$out"
