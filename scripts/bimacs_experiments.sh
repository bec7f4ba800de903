#!/usr/bin/env bash
# Bimacs-format training and evaluation on the ZED recording: one model per
# leave-one-subject-out fold (both hands), each scored on its held-out subject.
#   usage: scripts/bimacs_experiments.sh [OUT_DIR (default runs/bimacs)]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$REPO_ROOT"
out="${1:-runs/bimacs}"
use_manigraph_binary
root="$MANIGRAPH_SHARED/datasets/bimacs_zed"
for subject in 2 3; do
  dir="$out/ours_action/w4/test_subject$subject"
  mkdir -p "$dir"
  if [ ! -f "$dir/test.json" ]; then
    # The other subject's take 9 is its validation take.
    cfg="$dir.yaml"
    sed "s/^test_subject: .*/test_subject: $subject/" configs/bimacs_ours_action.yaml > "$cfg"
    RUST_LOG=warn "$M" train --config "$cfg" --out "$dir" --model-id "bimacs-ours-w4-test-subject$subject"
    RUST_LOG=warn "$M" evaluate --model "$dir" --dataset bimacs --root "$root" --split test --json "$dir/test.json"
  fi
done
