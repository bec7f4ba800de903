#!/usr/bin/env bash
# Installs what manigraph needs on a fresh Debian 12 machine (idempotent, cached in
# $MANIGRAPH_CACHE, default ~/.cache/manigraph) and builds the workspace in release mode.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$REPO_ROOT"

if [ ! -d "$MANIGRAPH_SHARED/datasets" ]; then
  log "shared data not found at $MANIGRAPH_SHARED (set MANIGRAPH_SHARED)"
  exit 1
fi
command -v cargo >/dev/null || { log "cargo not found: install the Rust toolchain (1.95)"; exit 1; }

# Python test virtualenv, rebuilt when the pinned requirements change.
mkdir -p "$MANIGRAPH_CACHE"
requirements="$REPO_ROOT/scripts/requirements-test.txt"
stamp="$MANIGRAPH_CACHE/venv/.requirements.sha256"
want="$(sha256sum "$requirements" | cut -d' ' -f1)"
if [ ! -x "$MANIGRAPH_PYTHON" ] || [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  log "creating the test virtualenv in $MANIGRAPH_CACHE/venv"
  rm -rf "$MANIGRAPH_CACHE/venv"
  python3 -m venv "$MANIGRAPH_CACHE/venv"
  "$MANIGRAPH_PYTHON" -m pip install --quiet --disable-pip-version-check -r "$requirements"
  echo "$want" > "$stamp"
fi

log "building the workspace (release)"
cargo build --release --workspace --quiet
log "setup done"
