//! Reading a glTF document and its buffers: `.gltf` (JSON) or `.glb` (binary container), its
//! buffers from the GLB's BIN chunk, from `data:` URIs or from files beside it, and where
//! each image's bytes are.
//!
//! Files named by URIs are relative to the glTF file and percent-decoded. Under a
//! [`Root`] (`serve --root`, a worker) a URI with `..`, an absolute one or one whose file
//! resolves outside the root (a symlink out) is refused; every file read is listed in
//! [`Source::files`], so that a distributed render hashes it.
use super::error::{GltfError, pointer_of};
use crate::os::Root;
use base64::Engine;
use std::path::{Component, Path, PathBuf};
use std::sync::Arc;

/// A parsed and validated document with its buffers.
pub struct Source {
    pub doc: ::gltf::Document,
    /// Per buffer, its bytes (at least the declared `byteLength`).
    pub buffers: Vec<Vec<u8>>,
    /// The files read besides the glTF file itself: external buffers.
    pub files: Vec<PathBuf>,
}

/// Where an image's encoded bytes are.
#[derive(Clone, Debug)]
pub enum ImageSource {
    /// A PNG or JPEG file beside the glTF file (decoded as any texture file is).
    File(PathBuf),
    /// Bytes inside the glTF (a buffer view of a `.glb`, or a `data:` URI), with a name for
    /// errors and the texture cache (`model.glb#/images/2`).
    Bytes { name: PathBuf, bytes: Arc<[u8]> },
}

/// Reads the document at `path` (its bytes already read) and its buffers.
pub fn read(path: &Path, bytes: &[u8], root: Option<&Root>) -> Result<Source, GltfError> {
    let whole = |m: String| GltfError::at(path, "", m);
    let error = |e: ::gltf::Error| match e {
        ::gltf::Error::Validation(list) => {
            let (p, what) = &list[0];
            let more = match list.len() {
                1 => String::new(),
                n => format!(" (and {} more problems)", n - 1),
            };
            GltfError::at(
                path,
                pointer_of(p.as_str()),
                format!("{}{more}", validation(what)),
            )
        }
        ::gltf::Error::Binary(b) => whole(format!("not a valid .glb container: {b}")),
        ::gltf::Error::Deserialize(j) => whole(format!(
            "not valid glTF JSON: {j} (line {}, column {})",
            j.line(),
            j.column()
        )),
        other => whole(other.to_string()),
    };
    // Parsed first and validated after distray's own check: the crate's validation indexes a
    // POSITION accessor before it checks the index (a panic on a file whose accessor is
    // missing, found by the fuzzer).
    // The crate subtracts the header's size from the GLB's declared length unchecked.
    if bytes.starts_with(b"glTF") {
        let declared = bytes
            .get(8..12)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]));
        match declared {
            Some(n) if n >= 12 => {}
            Some(n) => {
                return Err(whole(format!(
                    "not a valid .glb container: its header declares {n} bytes, fewer than the 12-byte header"
                )));
            }
            None => {
                return Err(whole(
                    "not a valid .glb container: the header is truncated".into(),
                ));
            }
        }
    }
    let raw = ::gltf::Gltf::from_slice_without_validation(bytes).map_err(error)?;
    let json = raw.document.into_json();
    positions_exist(path, &json)?;
    let gltf = ::gltf::Gltf {
        document: ::gltf::Document::from_json(json).map_err(error)?,
        blob: raw.blob,
    };
    let dir = path.parent().unwrap_or(Path::new(""));
    let mut buffers = Vec::new();
    let mut files = Vec::new();
    for b in gltf.document.buffers() {
        let at = format!("/buffers/{}", b.index());
        let data = match b.source() {
            ::gltf::buffer::Source::Bin => gltf.blob.clone().ok_or_else(|| {
                GltfError::at(
                    path,
                    &at,
                    "names the GLB's BIN chunk, which the file does not have",
                )
            })?,
            ::gltf::buffer::Source::Uri(uri) => match data_uri(uri) {
                Some(d) => d.map_err(|m| GltfError::at(path, format!("{at}/uri"), m))?,
                None => {
                    let file = file_uri(dir, uri, root)
                        .map_err(|m| GltfError::at(path, format!("{at}/uri"), m))?;
                    let data = crate::os::files::read(&file)
                        .map(|d| d.into_vec())
                        .map_err(|e| {
                            GltfError::at(
                                path,
                                format!("{at}/uri"),
                                format!("{}: {e}", file.display()),
                            )
                        })?;
                    files.push(file);
                    data
                }
            },
        };
        if data.len() < b.length() {
            return Err(GltfError::at(
                path,
                format!("{at}/byteLength"),
                format!(
                    "the buffer holds {} bytes, fewer than its byteLength {}",
                    data.len(),
                    b.length()
                ),
            ));
        }
        buffers.push(data);
    }
    Ok(Source {
        doc: gltf.document,
        buffers,
        files,
    })
}

impl Source {
    /// Where image `image`'s bytes are, checked to lie inside their buffer.
    pub fn image(
        &self,
        path: &Path,
        image: &::gltf::Image,
        root: Option<&Root>,
    ) -> Result<ImageSource, GltfError> {
        let at = format!("/images/{}", image.index());
        let name = PathBuf::from(format!("{}#{at}", path.display()));
        match image.source() {
            ::gltf::image::Source::View { view, .. } => {
                let bytes = self.view_bytes(path, &view)?;
                Ok(ImageSource::Bytes {
                    name,
                    bytes: bytes.into(),
                })
            }
            ::gltf::image::Source::Uri { uri, .. } => match data_uri(uri) {
                Some(d) => {
                    let bytes = d.map_err(|m| GltfError::at(path, format!("{at}/uri"), m))?;
                    Ok(ImageSource::Bytes {
                        name,
                        bytes: bytes.into(),
                    })
                }
                None => {
                    let dir = path.parent().unwrap_or(Path::new(""));
                    let file = file_uri(dir, uri, root)
                        .map_err(|m| GltfError::at(path, format!("{at}/uri"), m))?;
                    Ok(ImageSource::File(file))
                }
            },
        }
    }

    /// The bytes of a buffer view, checked to lie inside its buffer.
    pub fn view_bytes(&self, path: &Path, view: &::gltf::buffer::View) -> Result<&[u8], GltfError> {
        let buffer = &self.buffers[view.buffer().index()];
        let end = view.offset().checked_add(view.length());
        match end {
            Some(end) if end <= buffer.len() => Ok(&buffer[view.offset()..end]),
            _ => Err(GltfError::at(
                path,
                format!("/bufferViews/{}", view.index()),
                format!(
                    "bytes {}..{} lie past the end of buffer {} ({} bytes)",
                    view.offset(),
                    view.offset() as u128 + view.length() as u128,
                    view.buffer().index(),
                    buffer.len()
                ),
            )),
        }
    }
}

/// Every primitive's POSITION names an accessor that exists.
fn positions_exist(path: &Path, json: &::gltf::json::Root) -> Result<(), GltfError> {
    use ::gltf::json::mesh::Semantic;
    use ::gltf::json::validation::Checked;
    for (m, mesh) in json.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            if let Some(i) = prim.attributes.get(&Checked::Valid(Semantic::Positions))
                && i.value() >= json.accessors.len()
            {
                return Err(GltfError::at(
                    path,
                    format!("/meshes/{m}/primitives/{p}/attributes/POSITION"),
                    validation(&::gltf::json::validation::Error::IndexOutOfBounds),
                ));
            }
        }
    }
    Ok(())
}

/// What a validation error means, in words.
fn validation(e: &::gltf::json::validation::Error) -> &'static str {
    use ::gltf::json::validation::Error as E;
    match e {
        E::IndexOutOfBounds => "index out of range",
        E::Invalid => "invalid value",
        E::Missing => "required value missing",
        E::Oversize => "size or offset too large",
        E::Unsupported => "a required extension distray does not support",
    }
}

/// The bytes of a `data:` URI (`None` when `uri` is not one). Only base64 data URIs carry
/// binary data in glTF.
fn data_uri(uri: &str) -> Option<Result<Vec<u8>, String>> {
    let rest = uri.strip_prefix("data:")?;
    Some(match rest.split_once(',') {
        Some((meta, data)) if meta.ends_with(";base64") => {
            base64::engine::general_purpose::STANDARD
                .decode(data.trim_end())
                .map_err(|e| format!("a data URI with bad base64: {e}"))
        }
        Some(_) => Err("a data URI that is not base64".into()),
        None => Err("a data URI without a `,`".into()),
    })
}

/// The file a relative URI names, percent-decoded, relative to `dir`. Under a root, a `..`
/// component, an absolute path or a file outside the root is refused.
fn file_uri(dir: &Path, uri: &str, root: Option<&Root>) -> Result<PathBuf, String> {
    if uri.contains("://") {
        return Err(format!(
            "`{uri}`: only relative file URIs and data URIs are read"
        ));
    }
    let decoded = percent_encoding::percent_decode_str(uri)
        .decode_utf8()
        .map_err(|_| format!("`{uri}`: the URI is not valid UTF-8 once decoded"))?;
    let rel = Path::new(decoded.as_ref());
    if let Some(r) = root {
        for c in rel.components() {
            match c {
                Component::ParentDir => {
                    return Err(format!(
                        "`{uri}`: a `..` URI is refused (it could leave --root)"
                    ));
                }
                Component::RootDir | Component::Prefix(_) => {
                    return Err(format!("`{uri}`: an absolute URI is refused under --root"));
                }
                _ => {}
            }
        }
        r.check(&dir.join(rel))?;
    }
    Ok(dir.join(rel))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn data_uris_decode_and_bad_ones_are_errors() {
        assert_eq!(
            data_uri("data:application/octet-stream;base64,AAEC")
                .unwrap()
                .unwrap(),
            vec![0, 1, 2]
        );
        assert!(
            data_uri("data:application/octet-stream;base64,@@")
                .unwrap()
                .is_err()
        );
        assert!(data_uri("data:text/plain,abc").unwrap().is_err());
        assert!(data_uri("model.bin").is_none());
    }

    #[test]
    fn file_uris_are_percent_decoded_and_confined_under_a_root() {
        let dir = Path::new("scenes");
        assert_eq!(
            file_uri(dir, "my%20model.bin", None).unwrap(),
            dir.join("my model.bin")
        );
        assert!(file_uri(dir, "http://example.com/a.bin", None).is_err());
        let root = Root::current().unwrap();
        let e = file_uri(dir, "../secret.bin", Some(&root)).unwrap_err();
        assert!(e.contains("`..`"), "{e}");
        let e = file_uri(dir, "/etc/passwd", Some(&root)).unwrap_err();
        assert!(e.contains("absolute"), "{e}");
    }
}
