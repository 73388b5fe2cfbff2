//! Scene errors: every one names the file, and the line where it has one.
use std::path::PathBuf;

/// An error in a scene or camera file, or in an asset they reference.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// A syntax error, an unknown key or a bad value, located at a line.
    #[error("{}:{line}: {message}", path.display())]
    At {
        path: PathBuf,
        line: usize,
        message: String,
    },
    /// A mesh file that could not be loaded, referenced from a scene line.
    #[error("{}:{line}: {source}", path.display())]
    Mesh {
        path: PathBuf,
        line: usize,
        source: crate::mesh::MeshError,
    },
    /// An error that belongs to the file as a whole.
    #[error("{}: {message}", path.display())]
    File { path: PathBuf, message: String },
}

/// The 1-based line of a byte offset in `text`.
pub fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}
