#!/usr/bin/env bash
# Scores Bimacs-format models on their held-out subjects (what is missing) and prints top-1 and
# top-3 micro / macro / weighted F1 per subject. Each MODELS_DIR holds test_subject2 and
# test_subject3 (scripts/bimacs_experiments.sh, scripts/bimacs_candidates.sh). This reads the
# test subjects: run it only on what a rule says is scored.
#   usage: scripts/bimacs_test_scores.sh MODELS_DIR [MODELS_DIR ...]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$REPO_ROOT"
[ "$#" -ge 1 ] || { log "usage: scripts/bimacs_test_scores.sh MODELS_DIR [MODELS_DIR ...]"; exit 2; }
use_manigraph_binary
root="$MANIGRAPH_SHARED/datasets/bimacs_zed"
for models in "$@"; do
  for subject in 2 3; do
    dir="$models/test_subject$subject"
    [ -f "$dir/manifest.json" ] || { log "no trained model in $dir"; exit 2; }
    [ -f "$dir/test.json" ] || RUST_LOG=warn "$M" evaluate --model "$dir" --dataset bimacs --root "$root" --split test --json "$dir/test.json"
  done
done
"$MANIGRAPH_PYTHON" - "$@" <<'PY'
import json, sys
print("models | test subject | windows | top-1 micro / macro / weighted F1 | top-3 micro / macro / weighted F1")
for models in sys.argv[1:]:
    for subject in (2, 3):
        r = json.load(open(f"{models}/test_subject{subject}/test.json"))
        top1 = [r["micro"]["f1"], r["macro"]["f1"], r["weighted"]["f1"]]
        # Top-3 micro F1 is the top-3 accuracy: every window is one prediction set.
        top3 = [r["top3_accuracy"], r["top3"]["macro"]["f1"], r["top3"]["weighted"]["f1"]]
        cells = [" / ".join(f"{v:.3f}" for v in row) for row in (top1, top3)]
        print(f"{models} | {subject} | {r['n_samples']} | {cells[0]} | {cells[1]}")
PY
