#!/usr/bin/env bash
# The main job on its built-in default input: sets up, then runs launch_scripts/demo_maniac.yaml
# inside the private loopback-only network namespace: the MANIAC test split is replayed on
# /scene_graph, the GNN predictor (committed model) publishes /action_prediction and prints
# each prediction; the launcher stops both when the replay ends.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
bash "$REPO_ROOT/scripts/setup.sh"
# `run_demo.sh pipeline [NAME:=VALUE ...]`: the camera-to-prediction pipeline with the
# trained perception networks on the built-in synthetic demonstration instead.
if [ "${1:-}" = "pipeline" ]; then
  shift
  exec bash "$REPO_ROOT/launch_scripts/pipeline.sh" "$@"
fi
exec bash "$REPO_ROOT/launch_scripts/demo_maniac.sh" "$@"
