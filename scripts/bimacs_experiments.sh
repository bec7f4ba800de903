#!/usr/bin/env bash
# Bimacs-format training and evaluation on the ZED recording: one model per
# leave-one-subject-out fold (both hands), each scored on its held-out subject.
#   usage: scripts/bimacs_experiments.sh [OUT_DIR (default runs/bimacs)] [CONFIG]
#   CONFIG: configs/bimacs_ours_action.yaml (the choice, default) or
#   configs/bimacs_ours_action_w4.yaml (the choice before the thirtieth session, and the base
#   of configs/bimacs_candidates.txt); the models go to OUT_DIR/<its name less "bimacs_">.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$REPO_ROOT"
out="${1:-runs/bimacs}"
config="${2:-configs/bimacs_ours_action.yaml}"
use_manigraph_binary
root="$MANIGRAPH_SHARED/datasets/bimacs_zed"
name="$(basename "$config" .yaml)"; name="${name#bimacs_}"
for subject in 2 3; do
  dir="$out/$name/test_subject$subject"
  mkdir -p "$dir"
  if [ ! -f "$dir/test.json" ]; then
    # The other subject's take 9 is its validation take.
    cfg="$dir.yaml"
    sed "s/^test_subject: .*/test_subject: $subject/" "$config" > "$cfg"
    RUST_LOG=warn "$M" train --config "$cfg" --out "$dir" --model-id "bimacs-${name//_/-}-test-subject$subject"
    RUST_LOG=warn "$M" evaluate --model "$dir" --dataset bimacs --root "$root" --split test --json "$dir/test.json"
  fi
done
