#!/usr/bin/env bash
# The main job on its built-in default input: sets up, then prints the MANIAC statistics
# (graphs per split and action, and demo-bounded windows of 4 graphs) from the shared data.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
bash "$REPO_ROOT/scripts/setup.sh"
cd "$REPO_ROOT"
exec ./target/release/manigraph dataset stats --dataset maniac \
  --root "$MANIGRAPH_SHARED/datasets/maniac" --window 4 "$@"
