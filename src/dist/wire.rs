//! Little-endian field writer and bounds-checked reader for the protocol's binary encoding.
//!
//! The reader never allocates more than the bytes it holds: every length is checked against
//! what remains before a buffer is reserved, so a hostile length costs nothing. Its errors,
//! [`DecodeError`], are the protocol's (re-exported there).

/// Why a payload is not a message.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum DecodeError {
    #[error("empty frame")]
    Empty,
    #[error("protocol version {got}, but this build speaks version {want}")]
    Version { got: u16, want: u16 },
    #[error("unknown message kind {0}")]
    UnknownKind(u8),
    #[error("truncated frame: {what} needs {need} bytes, {have} left")]
    Truncated {
        what: &'static str,
        need: usize,
        have: usize,
    },
    #[error("{0} bytes after the end of the message")]
    Trailing(usize),
    #[error("invalid field: {0}")]
    Invalid(String),
    #[error("frame of {len} bytes exceeds the limit of {limit}")]
    TooLarge { len: usize, limit: usize },
}

/// Appends little-endian fields to a byte buffer.
#[derive(Default)]
pub struct Writer {
    pub bytes: Vec<u8>,
}

impl Writer {
    pub fn u8(&mut self, v: u8) {
        self.bytes.push(v);
    }
    pub fn u16(&mut self, v: u16) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
    pub fn u32(&mut self, v: u32) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
    pub fn u64(&mut self, v: u64) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
    pub fn f64(&mut self, v: f64) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
    pub fn f32s(&mut self, v: &[[f32; 3]]) {
        // Sized once and filled in place: a loop the compiler vectorises, with no capacity
        // check per value (a result carries millions of them).
        let start = self.bytes.len();
        self.bytes.resize(start + v.len() * 12, 0);
        let dst = self.bytes[start..].chunks_exact_mut(4);
        for (d, c) in dst.zip(v.as_flattened()) {
            d.copy_from_slice(&c.to_le_bytes());
        }
    }
    /// Three values per item as bfloat16 (the upper half of each `f32`, rounded to nearest
    /// even by [`bf16_bits`]): 6 bytes per item.
    pub fn bf16s(&mut self, v: &[[f32; 3]]) {
        let start = self.bytes.len();
        self.bytes.resize(start + v.len() * 6, 0);
        let dst = self.bytes[start..].chunks_exact_mut(2);
        for (d, c) in dst.zip(v.as_flattened()) {
            d.copy_from_slice(&bf16_bits(*c).to_le_bytes());
        }
    }
    pub fn raw(&mut self, v: &[u8]) {
        self.bytes.extend_from_slice(v);
    }
    /// A u32 length, then UTF-8 bytes.
    pub fn str(&mut self, s: &str) {
        self.u32(s.len() as u32);
        self.raw(s.as_bytes());
    }
}

/// Reads little-endian fields from a byte slice; every read is bounds-checked.
pub struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    pub fn new(bytes: &'a [u8]) -> Self {
        Reader { bytes, pos: 0 }
    }

    pub fn remaining(&self) -> usize {
        self.bytes.len() - self.pos
    }

    pub fn take(&mut self, n: usize, what: &'static str) -> Result<&'a [u8], DecodeError> {
        if n > self.remaining() {
            return Err(DecodeError::Truncated {
                what,
                need: n,
                have: self.remaining(),
            });
        }
        let s = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    fn array<const N: usize>(&mut self, what: &'static str) -> Result<[u8; N], DecodeError> {
        let s = self.take(N, what)?;
        Ok(s.try_into().expect("take returned N bytes"))
    }
    pub fn u8(&mut self, what: &'static str) -> Result<u8, DecodeError> {
        Ok(self.array::<1>(what)?[0])
    }
    pub fn u16(&mut self, what: &'static str) -> Result<u16, DecodeError> {
        Ok(u16::from_le_bytes(self.array(what)?))
    }
    pub fn u32(&mut self, what: &'static str) -> Result<u32, DecodeError> {
        Ok(u32::from_le_bytes(self.array(what)?))
    }
    pub fn u64(&mut self, what: &'static str) -> Result<u64, DecodeError> {
        Ok(u64::from_le_bytes(self.array(what)?))
    }
    pub fn f64(&mut self, what: &'static str) -> Result<f64, DecodeError> {
        Ok(f64::from_le_bytes(self.array(what)?))
    }
    pub fn digest(&mut self, what: &'static str) -> Result<[u8; 32], DecodeError> {
        self.array(what)
    }

    /// `n` RGB triples; `n` is checked against the bytes left before anything is allocated.
    pub fn f32s(&mut self, n: usize, what: &'static str) -> Result<Vec<[f32; 3]>, DecodeError> {
        let bytes = self.take(
            n.checked_mul(12).ok_or(DecodeError::Invalid(what.into()))?,
            what,
        )?;
        let mut v = super::recycle::take(n);
        v.extend(bytes.chunks_exact(12).map(|c| {
            let f = |i: usize| f32::from_le_bytes(c[i..i + 4].try_into().expect("4 bytes"));
            [f(0), f(4), f(8)]
        }));
        Ok(v)
    }

    /// Items written by [`Writer::bf16s`], as `f32`s (exactly the rounded values).
    pub fn bf16s(&mut self, n: usize, what: &'static str) -> Result<Vec<[f32; 3]>, DecodeError> {
        let bytes = self.take(
            n.checked_mul(6).ok_or(DecodeError::Invalid(what.into()))?,
            what,
        )?;
        let mut v = super::recycle::take(n);
        v.extend(bytes.chunks_exact(6).map(|c| {
            // The upper half of the f32, bit for bit (NaN payloads too).
            let f =
                |i: usize| f32::from_bits(u32::from(u16::from_le_bytes([c[i], c[i + 1]])) << 16);
            [f(0), f(2), f(4)]
        }));
        Ok(v)
    }

    pub fn str(&mut self, what: &'static str) -> Result<String, DecodeError> {
        let n = self.u32(what)? as usize;
        let b = self.take(n, what)?;
        String::from_utf8(b.to_vec())
            .map_err(|_| DecodeError::Invalid(format!("{what}: not UTF-8")))
    }

    /// Fails unless every byte was read.
    pub fn finish(&self) -> Result<(), DecodeError> {
        if self.remaining() != 0 {
            return Err(DecodeError::Trailing(self.remaining()));
        }
        Ok(())
    }
}

/// `v` rounded to bfloat16 (8 significant bits, `f32`'s range), nearest even, as its bits. A
/// finite value saturates at bfloat16's largest instead of rounding to infinity. Values already
/// rounded are kept exactly, so rounding at the source and again on the wire agree.
pub fn bf16_bits(v: f32) -> u16 {
    let bits = v.to_bits();
    if bits & 0xffff == 0 {
        // Already a bfloat16 (any NaN payload included): kept bit for bit, so that decoding
        // and encoding again gives the same bytes.
        return (bits >> 16) as u16;
    }
    let b = half::bf16::from_f32(v);
    if b.is_infinite() && v.is_finite() {
        half::bf16::MAX.copysign(b).to_bits()
    } else {
        b.to_bits()
    }
}

/// `v` rounded as [`bf16_bits`] does, as an `f32`.
pub fn round_bf16(v: f32) -> f32 {
    f32::from_bits(u32::from(bf16_bits(v)) << 16)
}
