//! Fallible allocation of the large buffers: the film, the checkpoint's bytes, the output
//! image and mesh arrays. Their sizes come from the user (`--size`, a mesh's vertex count), so
//! running out of memory is bad input, not a bug: it gets an error that says what needed how
//! much, instead of the allocator's abort with a backtrace.
use std::fmt;

/// A buffer could not be allocated.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("not enough memory for {what}: it needs {} ({bytes} bytes)", Bytes(*.bytes))]
pub struct OutOfMemory {
    /// What the buffer was for, e.g. "the film of 16384×16384 pixels".
    pub what: String,
    pub bytes: u64,
}

/// An empty vector with room for `len` elements, or the error naming `what`.
pub fn try_with_capacity<T>(
    len: usize,
    what: impl FnOnce() -> String,
) -> Result<Vec<T>, OutOfMemory> {
    let mut v = Vec::new();
    v.try_reserve_exact(len).map_err(|_| OutOfMemory {
        what: what(),
        bytes: (len as u64).saturating_mul(size_of::<T>() as u64),
    })?;
    Ok(v)
}

/// Room in `v` for `additional` more elements, or the error naming `what`.
pub fn try_reserve<T>(
    v: &mut Vec<T>,
    additional: usize,
    what: impl FnOnce() -> String,
) -> Result<(), OutOfMemory> {
    v.try_reserve(additional).map_err(|_| OutOfMemory {
        what: what(),
        bytes: (v.len().saturating_add(additional) as u64).saturating_mul(size_of::<T>() as u64),
    })
}

/// `len` copies of `value`, or the error naming `what`.
pub fn try_filled<T: Clone>(
    len: usize,
    value: T,
    what: impl FnOnce() -> String,
) -> Result<Vec<T>, OutOfMemory> {
    let mut v = try_with_capacity(len, what)?;
    v.resize(len, value);
    Ok(v)
}

/// A byte count in binary units, for messages: "12.0 GiB".
struct Bytes(u64);

impl fmt::Display for Bytes {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        const UNITS: [&str; 5] = ["bytes", "KiB", "MiB", "GiB", "TiB"];
        let mut v = self.0 as f64;
        let mut unit = 0;
        while v >= 1024.0 && unit + 1 < UNITS.len() {
            v /= 1024.0;
            unit += 1;
        }
        if unit == 0 {
            write!(f, "{} bytes", self.0)
        } else {
            write!(f, "{v:.1} {}", UNITS[unit])
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_buffer_that_fits_is_filled() {
        let v = try_filled(5, 7u8, || "five bytes".into()).unwrap();
        assert_eq!(v, [7; 5]);
        assert!(
            try_with_capacity::<u64>(3, || "three".into())
                .unwrap()
                .capacity()
                >= 3
        );
    }

    #[test]
    fn an_impossible_buffer_is_an_error_naming_it() {
        // More bytes than any address space: the reservation fails before the allocator runs.
        let e = try_filled(usize::MAX / 2, 0u64, || {
            "the film of a very large frame".into()
        })
        .unwrap_err();
        assert_eq!(e.bytes, u64::MAX, "the count saturates");
        let text = e.to_string();
        assert!(
            text.starts_with("not enough memory for the film of a very large frame: it needs "),
            "{text}"
        );
        assert!(text.contains(" TiB ("), "{text}");
    }

    #[test]
    fn sizes_read_in_binary_units() {
        assert_eq!(Bytes(512).to_string(), "512 bytes");
        assert_eq!(Bytes(12_884_901_888).to_string(), "12.0 GiB");
        assert_eq!(Bytes(3 << 19).to_string(), "1.5 MiB");
    }
}
