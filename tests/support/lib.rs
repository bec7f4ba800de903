//! Helpers for the cross-process system tests in `tests/`.

use std::path::PathBuf;

/// Environment variable naming the Python interpreter of the test virtualenv.
pub const PYTHON_ENV: &str = "MANIGRAPH_PYTHON";

/// The per-user cache that `scripts/setup.sh` fills (`$MANIGRAPH_CACHE` or
/// `~/.cache/manigraph`).
pub fn cache_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("MANIGRAPH_CACHE") {
        return PathBuf::from(dir);
    }
    let home = std::env::var_os("HOME").map_or_else(|| PathBuf::from("/root"), PathBuf::from);
    home.join(".cache/manigraph")
}

/// The test virtualenv's Python (`$MANIGRAPH_PYTHON`, else the one `scripts/setup.sh` made).
/// Panics with the fix if it is missing: these tests must run, not skip.
pub fn python() -> PathBuf {
    let python = std::env::var_os(PYTHON_ENV)
        .map_or_else(|| cache_dir().join("venv/bin/python"), PathBuf::from);
    assert!(
        python.exists(),
        "{} not found: run `bash scripts/setup.sh` (or set {PYTHON_ENV})",
        python.display()
    );
    python
}

/// The workspace root (where `tests/` lives).
pub fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}
