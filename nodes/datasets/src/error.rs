//! Errors of the dataset loaders; every one names the file (and where in it).

use std::path::{Path, PathBuf};

/// Anything that can go wrong reading a dataset.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: malformed XML: {source}", path.display())]
    Xml {
        path: PathBuf,
        source: roxmltree::Error,
    },
    #[error("{}:{line}:{column}: <{element}>: {message}", path.display())]
    Element {
        path: PathBuf,
        line: u32,
        column: u32,
        element: String,
        message: String,
    },
    #[error("{}: at JSON path {json_path}: {message}", path.display())]
    Json {
        path: PathBuf,
        json_path: String,
        message: String,
    },
    #[error("{}:{line}: {message}", path.display())]
    Line {
        path: PathBuf,
        line: usize,
        message: String,
    },
    #[error("{}: {message}", path.display())]
    Layout { path: PathBuf, message: String },
}

impl DatasetError {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        Self::Io {
            path: path.to_owned(),
            source,
        }
    }

    pub(crate) fn layout(path: &Path, message: impl Into<String>) -> Self {
        Self::Layout {
            path: path.to_owned(),
            message: message.into(),
        }
    }

    pub(crate) fn json(
        path: &Path,
        json_path: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Self::Json {
            path: path.to_owned(),
            json_path: json_path.into(),
            message: message.into(),
        }
    }

    /// The file or folder the error is about.
    pub fn path(&self) -> &Path {
        match self {
            Self::Io { path, .. }
            | Self::Xml { path, .. }
            | Self::Element { path, .. }
            | Self::Json { path, .. }
            | Self::Line { path, .. }
            | Self::Layout { path, .. } => path,
        }
    }
}

pub type Result<T, E = DatasetError> = std::result::Result<T, E>;

pub(crate) fn read_to_string(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| DatasetError::io(path, e))
}

/// Sub-directories of `dir`, sorted by name.
pub(crate) fn sorted_subdirs(dir: &Path) -> Result<Vec<PathBuf>> {
    let entries = std::fs::read_dir(dir).map_err(|e| DatasetError::io(dir, e))?;
    let mut dirs = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| DatasetError::io(dir, e))?;
        let path = entry.path();
        if path.is_dir() {
            dirs.push(path);
        }
    }
    dirs.sort();
    Ok(dirs)
}

/// Parses JSON text into `T`, naming the JSON path of the first error.
pub(crate) fn parse_json<T: serde::de::DeserializeOwned>(path: &Path, text: &str) -> Result<T> {
    let mut de = serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let json_path = e.path().to_string();
        DatasetError::json(path, json_path, e.into_inner().to_string())
    })
}

pub(crate) fn file_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}
