//! Dataset loaders: MANIAC keyframe graphs and Bimacs-format recordings.
//!
//! Every error names the file and, where it can, the XML element (line:column) or the
//! JSON path that is wrong.

pub mod bimacs;
pub mod error;
pub mod maniac;
pub mod sec;
pub mod stats;

pub use error::{DatasetError, Result};
