//! Reading scene and camera files into their plain descriptions.
use super::desc::{CameraFile, SceneDesc};
use super::error::{SceneError, line_of};
use serde::de::DeserializeOwned;
use std::path::{Path, PathBuf};

/// A parsed file: its description, its path and its text (for locating later errors).
pub struct Parsed<T> {
    pub desc: T,
    pub path: PathBuf,
    pub text: String,
}

impl<T> Parsed<T> {
    /// An error at a byte span of this file.
    pub fn error_at(&self, span: std::ops::Range<usize>, message: impl Into<String>) -> SceneError {
        SceneError::At {
            path: self.path.clone(),
            line: line_of(&self.text, span.start),
            message: message.into(),
        }
    }

    /// The folder that relative paths in this file resolve against.
    pub fn dir(&self) -> &Path {
        self.path.parent().unwrap_or(Path::new(""))
    }
}

fn parse_file<T: DeserializeOwned>(path: &Path) -> Result<Parsed<T>, SceneError> {
    let text = crate::os::files::read_to_string(path).map_err(|source| SceneError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_str(path, text)
}

/// Parses `text` as if read from `path`.
pub fn parse_str<T: DeserializeOwned>(path: &Path, text: String) -> Result<Parsed<T>, SceneError> {
    match toml::from_str::<T>(&text) {
        Ok(desc) => Ok(Parsed {
            desc,
            path: path.to_path_buf(),
            text,
        }),
        Err(e) => {
            let line = e.span().map(|s| line_of(&text, s.start)).unwrap_or(1);
            Err(SceneError::At {
                path: path.to_path_buf(),
                line,
                message: e.message().trim().to_string(),
            })
        }
    }
}

/// Reads a scene file.
pub fn parse_scene(path: &Path) -> Result<Parsed<SceneDesc>, SceneError> {
    parse_file(path)
}

/// Reads a camera file.
pub fn parse_camera(path: &Path) -> Result<Parsed<CameraFile>, SceneError> {
    parse_file(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene_err(text: &str) -> String {
        match parse_str::<SceneDesc>(Path::new("s.toml"), text.to_string()) {
            Ok(_) => panic!("expected an error"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn a_misspelled_key_names_file_line_and_key() {
        let msg = scene_err("[materials.white]\ntype = \"diffuse\"\nalbdo = [1, 1, 1]\n");
        assert!(msg.starts_with("s.toml:3:"), "{msg}");
        assert!(msg.contains("albdo"), "{msg}");
    }

    #[test]
    fn an_unknown_type_names_its_line() {
        let msg = scene_err("\n\n[[objects]]\ntype = \"cube\"\nmaterial = \"m\"\n");
        assert!(msg.starts_with("s.toml:4:"), "{msg}");
        assert!(msg.contains("cube"), "{msg}");
    }

    #[test]
    fn a_syntax_error_names_its_line() {
        let msg = scene_err("[render]\nwidth = 10\nheight = = 3\n");
        assert!(msg.starts_with("s.toml:3:"), "{msg}");
    }

    #[test]
    fn integers_are_accepted_where_floats_are_expected() {
        let p = parse_str::<SceneDesc>(
            Path::new("s.toml"),
            "[[lights]]\ntype = \"point\"\nposition = [0, 1, 2]\nintensity = [1, 1, 1]\n".into(),
        )
        .unwrap();
        assert_eq!(p.desc.lights[0].get_ref().position, Some([0.0, 1.0, 2.0]));
    }
}
