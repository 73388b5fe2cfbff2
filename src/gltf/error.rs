//! [`GltfError`]: what is wrong with a glTF file, naming the file and the JSON location.
use std::fmt;
use std::path::{Path, PathBuf};

/// An error in a glTF file or in a buffer or image it names. `Display` gives
/// `FILE: /json/pointer: message` (the pointer is left out for errors of the file as a whole).
#[derive(Debug)]
pub struct GltfError {
    /// The `.gltf` or `.glb` file.
    pub path: PathBuf,
    /// Where in the document, as a JSON pointer (`/meshes/3/primitives/0/attributes/POSITION`);
    /// empty for the file as a whole.
    pub pointer: String,
    pub message: String,
}

impl GltfError {
    /// An error at `pointer` of the file at `path`.
    pub fn at(path: &Path, pointer: impl Into<String>, message: impl Into<String>) -> Self {
        GltfError {
            path: path.to_path_buf(),
            pointer: pointer.into(),
            message: message.into(),
        }
    }
}

impl fmt::Display for GltfError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.pointer.is_empty() {
            write!(f, "{}: {}", self.path.display(), self.message)
        } else {
            write!(
                f,
                "{}: {}: {}",
                self.path.display(),
                self.pointer,
                self.message
            )
        }
    }
}

impl std::error::Error for GltfError {}

/// The JSON pointer of a path as the `gltf` crate's validation prints it
/// (`meshes[0].primitives[1].attributes["POSITION"]` → `/meshes/0/primitives/1/attributes/POSITION`).
pub fn pointer_of(validation_path: &str) -> String {
    let mut out = String::new();
    let mut chars = validation_path.chars().peekable();
    let mut at_start = true;
    while let Some(c) = chars.next() {
        match c {
            '.' => out.push('/'),
            '[' => {
                out.push('/');
                let quoted = chars.peek() == Some(&'"');
                if quoted {
                    chars.next();
                }
                for d in chars.by_ref() {
                    if d == ']' {
                        break;
                    }
                    if d != '"' {
                        out.push(d);
                    }
                }
            }
            _ => {
                if at_start {
                    out.push('/');
                }
                out.push(c);
            }
        }
        at_start = false;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_paths_become_json_pointers() {
        assert_eq!(
            pointer_of("meshes[3].primitives[0].attributes[\"POSITION\"]"),
            "/meshes/3/primitives/0/attributes/POSITION"
        );
        assert_eq!(pointer_of("nodes[2].children[0]"), "/nodes/2/children/0");
        assert_eq!(pointer_of("asset"), "/asset");
        assert_eq!(pointer_of(""), "");
        let e = GltfError::at(Path::new("a.glb"), "/nodes/1", "a cycle");
        assert_eq!(e.to_string(), "a.glb: /nodes/1: a cycle");
        assert_eq!(
            GltfError::at(Path::new("a.glb"), "", "x").to_string(),
            "a.glb: x"
        );
    }
}
