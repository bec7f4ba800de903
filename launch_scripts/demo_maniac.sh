#!/usr/bin/env bash
# Runs launch_scripts/demo_maniac.yaml inside the private loopback-only network namespace.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/../scripts/common.sh"
cd "$REPO_ROOT"
exec bash scripts/netns.sh ./target/release/manigraph_launch launch_scripts/demo_maniac.yaml "$@"
