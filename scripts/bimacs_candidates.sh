#!/usr/bin/env bash
# Bimacs-format candidates (configs/bimacs_candidates.txt has them and their rule): trains
# CANDIDATE's two leave-one-subject-out folds (what is missing) and prints each fold's
# validation scores beside those of their base, configs/bimacs_ours_action_w4.yaml (the
# choice when the rule was set). Only the base's own run reads the test subjects:
# scripts/bimacs_experiments.sh, called where its models are missing, also scores it on test,
# as that former choice already was; the candidates are never scored here.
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
base=configs/bimacs_ours_action_w4.yaml
[ -f "$out/ours_action_w4/test_subject3/validation.json" ] || bash scripts/bimacs_experiments.sh "$out" "$base"
for subject in 2 3; do
  dir="$out/candidates/$candidate/test_subject$subject"
  if [ ! -f "$dir/validation.json" ]; then
    mkdir -p "$dir"
    cfg="$dir.yaml"
    sed "s/^test_subject: .*/test_subject: $subject/" "$base" > "$cfg"
    RUST_LOG=warn "$M" train --config "$cfg" "${sets[@]}" --out "$dir" --model-id "bimacs-$candidate-test-subject$subject"
  fi
done
"$MANIGRAPH_PYTHON" - "$out" "$candidate" <<'PY'
import json, sys
out, candidate = sys.argv[1], sys.argv[2]
print(f"validation (the training subject's take 9): the base (W = 4) against {candidate}")
print("test subject | base windows | base accuracy / weighted F1 / macro F1 | candidate windows | candidate accuracy / weighted F1 / macro F1")
for subject in (2, 3):
    rows = [json.load(open(f"{out}/{d}/test_subject{subject}/validation.json"))["validation"]
            for d in ("ours_action_w4", f"candidates/{candidate}")]
    cells = [" / ".join(f"{r[k]:.3f}" for k in ("accuracy", "weighted_f1", "macro_f1")) for r in rows]
    print(f"{subject} | {rows[0]['n_samples']} | {cells[0]} | {rows[1]['n_samples']} | {cells[1]}")
PY
