#!/usr/bin/env bash
# Bimacs-format candidates (configs/bimacs_candidates.txt has them and their rule): trains
# CANDIDATE's two leave-one-subject-out folds (what is missing) and prints each fold's
# validation scores beside the choice's (scripts/bimacs_experiments.sh trains the choice if
# missing). Nothing here reads the test subjects.
#   usage: scripts/bimacs_candidates.sh CANDIDATE [OUT_DIR (default runs/bimacs)]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$REPO_ROOT"
candidate="${1:?usage: scripts/bimacs_candidates.sh CANDIDATE [OUT_DIR]}"
out="${2:-runs/bimacs}"
use_manigraph_binary
line="$(grep -v '^#' configs/bimacs_candidates.txt | awk -v name="$candidate" '$1 == name')"
[ -n "$line" ] || { log "no candidate $candidate in configs/bimacs_candidates.txt"; exit 2; }
sets=()
for override in ${line#"$candidate"}; do sets+=(--set "$override"); done
[ -f "$out/ours_action/w4/test_subject3/validation.json" ] || bash scripts/bimacs_experiments.sh "$out"
for subject in 2 3; do
  dir="$out/candidates/$candidate/test_subject$subject"
  if [ ! -f "$dir/validation.json" ]; then
    mkdir -p "$dir"
    cfg="$dir.yaml"
    sed "s/^test_subject: .*/test_subject: $subject/" configs/bimacs_ours_action.yaml > "$cfg"
    RUST_LOG=warn "$M" train --config "$cfg" "${sets[@]}" --out "$dir" --model-id "bimacs-$candidate-test-subject$subject"
  fi
done
"$MANIGRAPH_PYTHON" - "$out" "$candidate" <<'PY'
import json, sys
out, candidate = sys.argv[1], sys.argv[2]
print(f"validation (the training subject's take 9): the choice against {candidate}")
print("test subject | windows | choice accuracy / weighted F1 / macro F1 | candidate accuracy / weighted F1 / macro F1")
for subject in (2, 3):
    rows = [json.load(open(f"{out}/{d}/test_subject{subject}/validation.json"))["validation"]
            for d in ("ours_action/w4", f"candidates/{candidate}")]
    cells = [" / ".join(f"{r[k]:.3f}" for k in ("accuracy", "weighted_f1", "macro_f1")) for r in rows]
    print(f"{subject} | {rows[1]['n_samples']} | {cells[0]} | {cells[1]}")
PY
