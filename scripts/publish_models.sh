#!/usr/bin/env bash
# Copies the seed-0 models of scripts/experiments.sh into models/ (what the repository
# ships): manifest, weights, logs, curve, validation and test reports.
#   usage: scripts/publish_models.sh [RUNS_DIR (default runs/maniac)]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$REPO_ROOT"
runs="${1:-runs/maniac}"
for variant in ours_action ours_e2e_counts ours_action_steps ours_e2e_histogram ours_e2e_node_codes; do
  # Only the variants whose runs exist are published (rerun experiments.sh with VARIANTS=...).
  [ -d "$runs/$variant" ] || continue
  windows="1 2 4"
  # The step-feature variant matters at W = 4 (at W = 1 the step is a constant).
  [ "$variant" = ours_action_steps ] && windows="4"
  # The histogram and node-code variants are published at W = 4 (the goals' window) to keep
  # the clone small.
  [[ "$variant" == ours_e2e_histogram || "$variant" == ours_e2e_node_codes ]] && windows="4"
  for w in $windows; do
    src="$runs/$variant/demo-bounded/w$w/seed0"
    name="maniac-${variant//_/-}-w$w"
    dst="models/$name"
    [ -f "$src/test.json" ] || { log "skipping $name: $src has no test.json"; continue; }
    mkdir -p "$dst"
    cp "$src"/{manifest.json,weights.safetensors,training_log.csv,training_curve.png,validation.json,test.json,test.confusion.png} "$dst/"
    log "published $dst"
  done
done
