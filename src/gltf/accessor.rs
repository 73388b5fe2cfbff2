//! Reading accessors, with every offset, stride and count checked against its buffer view and
//! buffer first (so a malformed file is an error naming the accessor, never a panic), sparse
//! substitution applied, and normalised integers mapped to floats as the spec says
//! (`c / 255` for UNSIGNED_BYTE, `max(c / 127, -1)` for BYTE, and so on).
use super::error::GltfError;
use super::source::Source;
use ::gltf::accessor::{DataType, Dimensions};
use std::path::Path;

/// The most elements an accessor without a buffer view may have (its size is not bounded by
/// any bytes in the file).
pub const MAX_VIEWLESS: usize = 1 << 26;

/// A read accessor: `count × dims` values, row by row.
pub struct Values {
    pub dims: usize,
    pub data: Vec<f64>,
}

impl Values {
    /// The number of elements.
    pub fn count(&self) -> usize {
        self.data.len() / self.dims.max(1)
    }

    /// Element `i` as `N` floats (the first `N` components).
    pub fn get<const N: usize>(&self, i: usize) -> [f32; N] {
        std::array::from_fn(|k| self.data[i * self.dims + k] as f32)
    }
}

/// Reads accessor `acc`, which `at` (a JSON pointer) names, requiring one of `dims`
/// components per element.
pub fn read(
    src: &Source,
    path: &Path,
    acc: &::gltf::Accessor,
    at: &str,
    dims: &[usize],
) -> Result<Values, GltfError> {
    let me = format!("/accessors/{}", acc.index());
    let err = |m: String| GltfError::at(path, format!("{at} ({me})"), m);
    let d = match acc.dimensions() {
        Dimensions::Scalar => 1,
        Dimensions::Vec2 => 2,
        Dimensions::Vec3 => 3,
        Dimensions::Vec4 => 4,
        other => {
            return Err(err(format!(
                "a {other:?} accessor, where {dims:?} components are expected"
            )));
        }
    };
    if !dims.contains(&d) {
        return Err(err(format!(
            "{d} components per element, where {dims:?} are expected"
        )));
    }
    let ty = acc.data_type();
    let count = acc.count();
    let mut data = match acc.view() {
        Some(view) => {
            let bytes = src.view_bytes(path, &view)?;
            let elem = ty.size() * d;
            let stride = view.stride().unwrap_or(elem);
            if stride < elem {
                return Err(err(format!(
                    "byteStride {stride} is smaller than an element ({elem} bytes)"
                )));
            }
            let need = match count {
                0 => Some(0),
                n => (n - 1)
                    .checked_mul(stride)
                    .and_then(|s| s.checked_add(elem))
                    .and_then(|s| s.checked_add(acc.offset())),
            };
            match need {
                Some(n) if n <= bytes.len() => {}
                _ => {
                    return Err(err(format!(
                        "{count} elements of {elem} bytes (stride {stride}) from byte {} lie past the end of buffer view {} ({} bytes)",
                        acc.offset(),
                        view.index(),
                        bytes.len()
                    )));
                }
            }
            let mut out = try_vec(count * d).map_err(&err)?;
            for i in 0..count {
                let base = acc.offset() + i * stride;
                for k in 0..d {
                    out.push(component(bytes, base + k * ty.size(), ty));
                }
            }
            out
        }
        None => {
            // Without a buffer view every element is zero until sparse values replace some:
            // nothing in the file bounds the count, so distray does.
            if count > MAX_VIEWLESS {
                return Err(err(format!(
                    "{count} elements without a buffer view (at most {MAX_VIEWLESS} are read)"
                )));
            }
            let mut out = try_vec(count * d).map_err(&err)?;
            out.resize(count * d, 0.0);
            out
        }
    };
    if let Some(sparse) = acc.sparse() {
        let n = sparse.count();
        let idx = sparse.indices();
        let idx_ty = match idx.index_type() {
            ::gltf::accessor::sparse::IndexType::U8 => DataType::U8,
            ::gltf::accessor::sparse::IndexType::U16 => DataType::U16,
            ::gltf::accessor::sparse::IndexType::U32 => DataType::U32,
        };
        let ib = src.view_bytes(path, &idx.view())?;
        let vb = src.view_bytes(path, &sparse.values().view())?;
        let elem = ty.size() * d;
        let fits = |bytes: &[u8], offset: usize, size: usize| {
            n.checked_mul(size)
                .and_then(|s| s.checked_add(offset))
                .is_some_and(|end| end <= bytes.len())
        };
        if !fits(ib, idx.offset(), idx_ty.size()) || !fits(vb, sparse.values().offset(), elem) {
            return Err(err(format!(
                "its {n} sparse indices or values lie past the end of their buffer views"
            )));
        }
        for s in 0..n {
            let target = component(ib, idx.offset() + s * idx_ty.size(), idx_ty) as usize;
            if target >= count {
                return Err(err(format!(
                    "sparse index {target} out of range (the accessor has {count} elements)"
                )));
            }
            for k in 0..d {
                data[target * d + k] =
                    component(vb, sparse.values().offset() + s * elem + k * ty.size(), ty);
            }
        }
    }
    if acc.normalized() {
        for v in &mut data {
            *v = normalise(*v, ty);
        }
    }
    Ok(Values { dims: d, data })
}

/// Reads an index accessor: unsigned scalars (u8, u16 or u32), each below `vertices`.
pub fn read_indices(
    src: &Source,
    path: &Path,
    acc: &::gltf::Accessor,
    at: &str,
    vertices: usize,
) -> Result<Vec<u32>, GltfError> {
    let me = format!("/accessors/{}", acc.index());
    if !matches!(
        acc.data_type(),
        DataType::U8 | DataType::U16 | DataType::U32
    ) || acc.normalized()
    {
        return Err(GltfError::at(
            path,
            format!("{at} ({me})"),
            "indices must be unsigned integers (u8, u16 or u32)",
        ));
    }
    let v = read(src, path, acc, at, &[1])?;
    let mut out = try_vec(v.data.len()).map_err(|m| GltfError::at(path, at, m))?;
    for (i, &x) in v.data.iter().enumerate() {
        if x as usize >= vertices {
            return Err(GltfError::at(
                path,
                format!("{at} ({me})"),
                format!(
                    "index {} (element {i}) out of range: the primitive has {vertices} vertices",
                    x as u64
                ),
            ));
        }
        out.push(x as u32);
    }
    Ok(out)
}

/// A vector with room for `n` values, or an error saying how much did not fit.
fn try_vec<T>(n: usize) -> Result<Vec<T>, String> {
    let mut v = Vec::new();
    crate::os::alloc::try_reserve(&mut v, n, || "accessor values".to_string())
        .map_err(|e| e.to_string())?;
    Ok(v)
}

/// One little-endian component at byte `at` (checked by the caller to fit).
fn component(bytes: &[u8], at: usize, ty: DataType) -> f64 {
    let b = |n: usize| &bytes[at..at + n];
    match ty {
        DataType::I8 => b(1)[0] as i8 as f64,
        DataType::U8 => b(1)[0] as f64,
        DataType::I16 => i16::from_le_bytes([b(2)[0], b(2)[1]]) as f64,
        DataType::U16 => u16::from_le_bytes([b(2)[0], b(2)[1]]) as f64,
        DataType::U32 => u32::from_le_bytes(b(4).try_into().expect("4 bytes")) as f64,
        DataType::F32 => f32::from_le_bytes(b(4).try_into().expect("4 bytes")) as f64,
    }
}

/// A normalised integer as the spec maps it to a float.
fn normalise(v: f64, ty: DataType) -> f64 {
    match ty {
        DataType::I8 => (v / 127.0).max(-1.0),
        DataType::U8 => v / 255.0,
        DataType::I16 => (v / 32767.0).max(-1.0),
        DataType::U16 => v / 65535.0,
        DataType::U32 => v / 4294967295.0,
        DataType::F32 => v,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalised_integers_map_as_the_spec_says() {
        assert_eq!(normalise(255.0, DataType::U8), 1.0);
        assert_eq!(normalise(-128.0, DataType::I8), -1.0);
        assert_eq!(normalise(-127.0, DataType::I8), -1.0);
        assert_eq!(normalise(32767.0, DataType::I16), 1.0);
        assert_eq!(normalise(0.5, DataType::F32), 0.5);
        assert_eq!(component(&[0, 0, 128, 63], 0, DataType::F32), 1.0);
        assert_eq!(component(&[9, 0xff, 0xff], 1, DataType::U16), 65535.0);
    }
}
