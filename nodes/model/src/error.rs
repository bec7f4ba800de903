//! Errors of the model crate.

use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: invalid configuration: {message}", path.display())]
    Config { path: PathBuf, message: String },
    #[error("{}: invalid model manifest: {message}", path.display())]
    Manifest { path: PathBuf, message: String },
    #[error("torch: {0}")]
    Torch(#[from] tch::TchError),
    #[error(transparent)]
    Dataset(#[from] manigraph_datasets::DatasetError),
    #[error("{0}")]
    Invalid(String),
}

impl ModelError {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        Self::Io {
            path: path.to_owned(),
            source,
        }
    }
}

pub type Result<T, E = ModelError> = std::result::Result<T, E>;
