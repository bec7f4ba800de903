#!/usr/bin/env bash
# The whole test suite: setup, formatting, lints, then every Rust and Python-interop test.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
bash "$REPO_ROOT/scripts/setup.sh"
cd "$REPO_ROOT"
log "cargo fmt --check"
cargo fmt --all --check
log "cargo clippy -- -D warnings"
cargo clippy --release --workspace --all-targets --quiet -- -D warnings
log "cargo test"
cargo test --release --workspace
