//! Where the shared data lives: one setting for every test, bench and default.

use std::path::PathBuf;

/// Environment variable that points at the shared folder (datasets, models, docs).
pub const SHARED_DIR_ENV: &str = "MANIGRAPH_SHARED";

/// The shared folder: `$MANIGRAPH_SHARED`, else `../shared` next to the workspace root.
pub fn shared_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os(SHARED_DIR_ENV) {
        return PathBuf::from(dir);
    }
    // nodes/core -> workspace root -> its parent
    let workspace = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    workspace.join("../shared")
}

/// `shared_dir()/datasets/maniac`.
pub fn maniac_dir() -> PathBuf {
    shared_dir().join("datasets/maniac")
}

/// `shared_dir()/datasets/bimacs_zed`.
pub fn bimacs_zed_dir() -> PathBuf {
    shared_dir().join("datasets/bimacs_zed")
}
