//! Test files for the image texture tests: a temporary folder, a 2×2 PNG and hand-built PNGs.
use super::{ColorSpace, ImageTexture};
use ::image::Rgb;
use glam::Vec3;
use std::path::{Path, PathBuf};

/// A folder under the system temp dir, unique to one test, removed on drop.
pub(super) struct TempDir(PathBuf);

impl TempDir {
    pub(super) fn new(name: &str) -> TempDir {
        let dir = std::env::temp_dir().join(format!(
            "distray-image-texture-{}-{name}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        TempDir(dir)
    }

    pub(super) fn join(&self, file: impl AsRef<Path>) -> PathBuf {
        self.0.join(file)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

pub(super) const A: [u8; 3] = [255, 0, 0];
pub(super) const B: [u8; 3] = [0, 255, 0];
pub(super) const C: [u8; 3] = [0, 0, 255];
pub(super) const D: [u8; 3] = [255, 255, 255];

/// A 2×2 PNG: top row A B, bottom row C D.
pub(super) fn write_quad(path: &Path) {
    let mut img = ::image::RgbImage::new(2, 2);
    img.put_pixel(0, 0, Rgb(A));
    img.put_pixel(1, 0, Rgb(B));
    img.put_pixel(0, 1, Rgb(C));
    img.put_pixel(1, 1, Rgb(D));
    img.save(path).unwrap();
}

pub(super) fn lin(c: [u8; 3]) -> Vec3 {
    Vec3::from_array(c.map(|c| f32::from(c) / 255.0))
}

pub(super) fn assert_close(got: Vec3, want: Vec3) {
    assert!(
        (got - want).abs().max_element() < 1e-6,
        "got {got}, want {want}"
    );
}

pub(super) fn quad_texture(dir: &TempDir) -> ImageTexture {
    let path = dir.join("quad.png");
    write_quad(&path);
    ImageTexture::load(&path, ColorSpace::Linear).unwrap()
}

// Hand-built PNGs, for what the image crate's encoder does not write (palettes, bad
// headers).

fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = 0xffff_ffff_u32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xedb8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

fn chunk(out: &mut Vec<u8>, kind: &[u8; 4], data: &[u8]) {
    out.extend_from_slice(&(data.len() as u32).to_be_bytes());
    let start = out.len();
    out.extend_from_slice(kind);
    out.extend_from_slice(data);
    let crc = crc32(&out[start..]);
    out.extend_from_slice(&crc.to_be_bytes());
}

/// A zlib stream of one stored (uncompressed) deflate block.
fn zlib_stored(data: &[u8]) -> Vec<u8> {
    let len = data.len() as u16;
    let mut out = vec![0x78, 0x01, 0x01];
    out.extend_from_slice(&len.to_le_bytes());
    out.extend_from_slice(&(!len).to_le_bytes());
    out.extend_from_slice(data);
    let (mut a, mut b) = (1u32, 0u32);
    for &byte in data {
        a = (a + u32::from(byte)) % 65521;
        b = (b + a) % 65521;
    }
    out.extend_from_slice(&((b << 16) | a).to_be_bytes());
    out
}

/// A PNG with the given header fields, optional palette and raw (filtered) scanlines.
pub(super) fn png(
    width: u32,
    height: u32,
    depth: u8,
    color: u8,
    plte: &[u8],
    raw: &[u8],
) -> Vec<u8> {
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&width.to_be_bytes());
    ihdr.extend_from_slice(&height.to_be_bytes());
    ihdr.extend_from_slice(&[depth, color, 0, 0, 0]);
    chunk(&mut out, b"IHDR", &ihdr);
    if !plte.is_empty() {
        chunk(&mut out, b"PLTE", plte);
    }
    chunk(&mut out, b"IDAT", &zlib_stored(raw));
    chunk(&mut out, b"IEND", &[]);
    out
}
