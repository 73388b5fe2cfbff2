//! OBJ material libraries (`.mtl`), read only as far as a diffuse material needs: `newmtl`,
//! `Kd` and `map_Kd`. Everything else (`Ka`, `Ks`, `Ns`, `d`, `illum`, other maps) is
//! skipped, as it has no counterpart in a diffuse BSDF.
//!
//! A mesh object takes these materials only when the scene gives it no `material` of its
//! own, so a scene that overrides them never opens the library.
//!
//! - Names and file names are the rest of the line, trimmed: `map_Kd fuze uv.jpg` names the
//!   file `fuze uv.jpg`, as the files in the wild (Meshlab, Blender) write them.
//! - `map_Kd` options: `-s u [v [w]]` (a uniform scale of the UVs: u must equal v),
//!   `-clamp on|off`, and `-blendu`, `-blendv`, `-bm`, `-imfchan` (ignored: they do not change
//!   a colour map here). Any other option (`-o`, `-t`, `-mm`, `-cc`, `-texres`) is an error
//!   rather than a silently different image.
//! - The colour is `Kd` times the map when both are given (the MTL specification), `Kd`
//!   alone, or the map alone; `Kd` defaults to 1 with a map and to 0.8 without (Blender's
//!   default diffuse).
//! - Every error names the library and the line: `fuze.obj.mtl:9: ...`.
use super::{Location, MeshError, shown};
use glam::Vec3;
use std::path::{Path, PathBuf};

/// One material of a library.
#[derive(Clone, Debug, PartialEq)]
pub struct MtlMaterial {
    pub name: String,
    /// Linear RGB in [0, 1].
    pub diffuse: Vec3,
    pub diffuse_map: Option<DiffuseMap>,
}

/// A `map_Kd` image.
#[derive(Clone, Debug, PartialEq)]
pub struct DiffuseMap {
    /// Resolved against the library's folder.
    pub path: PathBuf,
    /// UV repeats (`-s`), default 1.
    pub scale: f32,
    /// `-clamp on`.
    pub clamp: bool,
    /// The library and the line of the `map_Kd`, for errors about the image.
    pub library: PathBuf,
    pub line: usize,
}

/// Reads the library at `path`.
pub fn load(path: &Path) -> Result<Vec<MtlMaterial>, MeshError> {
    let bytes = crate::os::files::read(path).map_err(|e| MeshError::io(path, e))?;
    parse(path, &String::from_utf8_lossy(&bytes))
}

/// Parses library text; `path` names it in errors and anchors its relative map paths.
pub fn parse(path: &Path, text: &str) -> Result<Vec<MtlMaterial>, MeshError> {
    let mut out: Vec<MtlMaterial> = Vec::new();
    // Whether the current material set its Kd.
    let mut kd_set = false;
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    for (i, line) in text.lines().enumerate() {
        let at = || Location::line(i + 1);
        let content = line
            .split_once('#')
            .map_or(line, |(before, _)| before)
            .trim();
        let Some((keyword, rest)) = content
            .split_once(|c: char| c.is_ascii_whitespace())
            .map(|(k, r)| (k, r.trim()))
            .or_else(|| (!content.is_empty()).then_some((content, "")))
        else {
            continue;
        };
        let err = |message: String| MeshError::parse(path, at(), message);
        if keyword == "newmtl" {
            if rest.is_empty() {
                return Err(err("`newmtl` needs a name".into()));
            }
            if out.iter().any(|m| m.name == rest) {
                return Err(err(format!("material `{}` is defined twice", shown(rest))));
            }
            finish_material(out.last_mut(), kd_set);
            out.push(MtlMaterial {
                name: rest.to_string(),
                diffuse: Vec3::splat(f32::NAN),
                diffuse_map: None,
            });
            kd_set = false;
            continue;
        }
        if !matches!(keyword, "Kd" | "map_Kd") {
            continue;
        }
        let Some(current) = out.last_mut() else {
            return Err(err(format!("`{keyword}` before any `newmtl`")));
        };
        if keyword == "Kd" {
            current.diffuse = parse_kd(rest).map_err(err)?;
            kd_set = true;
        } else {
            current.diffuse_map = Some(parse_map(path, i + 1, rest).map_err(err)?);
        }
    }
    finish_material(out.last_mut(), kd_set);
    Ok(out)
}

/// Fills in the default `Kd` of a material that gave none.
fn finish_material(m: Option<&mut MtlMaterial>, kd_set: bool) {
    if let Some(m) = m
        && !kd_set
    {
        m.diffuse = Vec3::splat(if m.diffuse_map.is_some() { 1.0 } else { 0.8 });
    }
}

/// `Kd r g b` (or `Kd r`, a grey). `Kd spectral` and `Kd xyz` are refused.
fn parse_kd(rest: &str) -> Result<Vec3, String> {
    let words: Vec<&str> = rest.split_ascii_whitespace().collect();
    if words
        .first()
        .is_some_and(|w| *w == "spectral" || *w == "xyz")
    {
        return Err(format!(
            "`Kd {}` is not supported: give `Kd r g b`",
            words[0]
        ));
    }
    let values = words
        .iter()
        .map(|w| {
            w.parse::<f32>()
                .map_err(|_| format!("`{}` is not a number (in a `Kd` line)", shown(w)))
        })
        .collect::<Result<Vec<f32>, String>>()?;
    let c = match values[..] {
        [g] => Vec3::splat(g),
        [r, g, b] => Vec3::new(r, g, b),
        _ => {
            return Err(format!(
                "a `Kd` line needs 1 or 3 values, found {}",
                values.len()
            ));
        }
    };
    if !c.is_finite() || c.min_element() < 0.0 || c.max_element() > 1.0 {
        return Err(format!("`Kd` must be in [0, 1], not {c}"));
    }
    Ok(c)
}

/// `map_Kd [options] file name with spaces`.
fn parse_map(library: &Path, line: usize, rest: &str) -> Result<DiffuseMap, String> {
    let dir = library.parent().unwrap_or(Path::new(""));
    let mut scale = 1.0;
    let mut clamp = false;
    let mut rest = rest;
    // Splits off the next whitespace-separated word.
    fn word(s: &str) -> (&str, &str) {
        let s = s.trim_start();
        match s.split_once(|c: char| c.is_ascii_whitespace()) {
            Some((w, r)) => (w, r.trim_start()),
            None => (s, ""),
        }
    }
    while rest.starts_with('-') {
        let (option, after) = word(rest);
        rest = after;
        let numbers = |rest: &mut &str, max: usize| -> Vec<f32> {
            let mut v = Vec::new();
            while v.len() < max {
                let (w, after) = word(rest);
                match w.parse::<f32>() {
                    Ok(x) => {
                        v.push(x);
                        *rest = after;
                    }
                    Err(_) => break,
                }
            }
            v
        };
        match option {
            "-s" => {
                let v = numbers(&mut rest, 3);
                let (u, w) = match v[..] {
                    [u] => (u, u),
                    [u, w, ..] => (u, w),
                    _ => return Err("`map_Kd -s` needs 1 to 3 numbers".into()),
                };
                if u != w || !(u.is_finite() && u > 0.0) {
                    return Err(format!(
                        "`map_Kd -s {u} {w}`: only a positive scale equal in u and v is supported"
                    ));
                }
                scale = u;
            }
            "-clamp" => {
                let (w, after) = word(rest);
                rest = after;
                clamp = match w {
                    "on" => true,
                    "off" => false,
                    _ => return Err(format!("`map_Kd -clamp` is on or off, not `{}`", shown(w))),
                };
            }
            "-blendu" | "-blendv" | "-imfchan" => rest = word(rest).1,
            "-bm" => {
                numbers(&mut rest, 1);
            }
            other => {
                return Err(format!(
                    "`map_Kd` option `{}` is not supported (only -s, -clamp, -blendu, -blendv, -bm, -imfchan)",
                    shown(other)
                ));
            }
        }
    }
    let file = rest.trim();
    if file.is_empty() {
        return Err("`map_Kd` needs a file name".into());
    }
    Ok(DiffuseMap {
        path: dir.join(file),
        scale,
        clamp,
        library: library.to_path_buf(),
        line,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse_str(text: &str) -> Result<Vec<MtlMaterial>, MeshError> {
        parse(Path::new("models/lib.mtl"), text)
    }

    #[test]
    fn names_and_maps_with_spaces() {
        let m = parse_str(
            "# c\nnewmtl\ta-super-duper-material\t\t\nKa 0.2 0.2 0.2\nKd 1 1 1\nmap_Kd fuze uv.jpg\n",
        )
        .unwrap();
        assert_eq!(m.len(), 1);
        assert_eq!(m[0].name, "a-super-duper-material");
        assert_eq!(m[0].diffuse, Vec3::ONE);
        let map = m[0].diffuse_map.as_ref().unwrap();
        assert_eq!(map.path, Path::new("models/fuze uv.jpg"));
        assert_eq!((map.scale, map.clamp), (1.0, false));
    }

    #[test]
    fn defaults_options_and_several_materials() {
        let m = parse_str(
            "newmtl a\nmap_Kd -s 2 2 1 -clamp on -bm 0.5 wood grain.png\nnewmtl b\nnewmtl c\nKd 0.25\n",
        )
        .unwrap();
        assert_eq!(m[0].diffuse, Vec3::ONE, "a map alone: Kd 1");
        let map = m[0].diffuse_map.as_ref().unwrap();
        assert_eq!(map.path, Path::new("models/wood grain.png"));
        assert_eq!((map.scale, map.clamp), (2.0, true));
        assert_eq!(m[1].diffuse, Vec3::splat(0.8), "no Kd, no map: 0.8");
        assert_eq!(m[2].diffuse, Vec3::splat(0.25));
    }

    #[test]
    fn errors_name_the_line() {
        for (text, line, needle) in [
            ("Kd 1 1 1\n", 1, "before any `newmtl`"),
            ("newmtl a\n\nKd 1 x 1\n", 3, "not a number"),
            ("newmtl a\nKd 1 1\n", 2, "1 or 3 values"),
            ("newmtl a\nKd 1 2 1\n", 2, "[0, 1]"),
            ("newmtl a\nKd nan 1 1\n", 2, "[0, 1]"),
            ("newmtl a\nKd spectral x.spd\n", 2, "not supported"),
            ("newmtl a\nmap_Kd -o 1 1 1 x.png\n", 2, "option `-o`"),
            ("newmtl a\nmap_Kd -s 1 2 x.png\n", 2, "equal in u and v"),
            ("newmtl a\nmap_Kd -clamp x.png\n", 2, "on or off"),
            ("newmtl a\nmap_Kd\n", 2, "needs a file name"),
            ("newmtl a\nmap_Kd -s 2\n", 2, "needs a file name"),
            ("newmtl\n", 1, "needs a name"),
            ("newmtl a\nnewmtl a\n", 2, "defined twice"),
        ] {
            let e = parse_str(text).unwrap_err();
            let s = e.to_string();
            assert!(
                s.starts_with(&format!("models/lib.mtl:{line}:")),
                "{text:?}: {s}"
            );
            assert!(s.contains(needle), "{text:?}: {s}");
        }
    }

    #[test]
    fn other_statements_are_skipped_and_garbage_never_panics() {
        let m = parse_str("newmtl a\nillum 2\nNs 0\nmap_Bump -bm 2 n.png\nd 0.5\n").unwrap();
        assert_eq!(m[0].diffuse, Vec3::splat(0.8));
        for text in [
            "map_Kd -s",
            "newmtl a\nmap_Kd -s",
            "newmtl a\nmap_Kd -clamp",
            "\u{feff}",
        ] {
            let _ = parse_str(text);
        }
    }
}
