# Shared settings of the project scripts; sourced, not run.
# shellcheck shell=bash
REPO_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# Shared data (datasets, models, docs): one setting, default ../shared beside the repo.
export MANIGRAPH_SHARED="${MANIGRAPH_SHARED:-$(cd "$REPO_ROOT/.." && pwd)/shared}"
# Heavy installs are cached per user, outside the clone, keyed by version.
export MANIGRAPH_CACHE="${MANIGRAPH_CACHE:-$HOME/.cache/manigraph}"
export MANIGRAPH_PYTHON="$MANIGRAPH_CACHE/venv/bin/python"
log() { printf '[manigraph] %s\n' "$*" >&2; }
