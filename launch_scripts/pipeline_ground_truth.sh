#!/usr/bin/env bash
# Runs launch_scripts/pipeline_ground_truth.yaml inside the private loopback-only network
# namespace; renders the built-in synthetic demonstration (put on top, seed 0) first if it
# is not there. Extra arguments go to the launcher (e.g. bag:=FILE truth:=FILE recording:=ID).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/../scripts/common.sh"
cd "$REPO_ROOT"
if [ ! -f runs/synth/synth_put_on_top_0.bag ]; then
  log "rendering the built-in demonstration into runs/synth/"
  ./target/release/manigraph synth --out runs/synth --actions "put on top" --seed 0 \
    --width 640 --height 480
fi
exec bash scripts/netns.sh ./target/release/manigraph_launch launch_scripts/pipeline_ground_truth.yaml "$@"
