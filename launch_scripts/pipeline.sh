#!/usr/bin/env bash
# Runs launch_scripts/pipeline.yaml (camera -> DOPE + hand networks -> sync -> builder ->
# predictor) inside the private loopback-only network namespace; renders the built-in
# synthetic demonstration first if it is missing. Extra arguments go to the launcher.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/../scripts/common.sh"
cd "$REPO_ROOT"
if [ ! -f runs/synth/synth_pushing_0.bag ]; then
  log "rendering the built-in demonstration into runs/synth/"
  ./target/release/manigraph synth --out runs/synth --actions pushing --seed 0 \
    --width 640 --height 480
fi
exec bash scripts/netns.sh ./target/release/manigraph_launch launch_scripts/pipeline.yaml "$@"
