//! The folder a TCP render is confined to: every file it reads must lie inside it.
//!
//! A `distray serve` reads only the scene, camera and assets inside its `--root` (by default
//! its working directory), and a `distray work` only files inside its own `--root`. Paths
//! from the wire must be relative and free of `..`; every path, from the wire or named by a
//! scene, is resolved with symlinks followed before it is opened, and refused if it lands
//! outside. A scene from elsewhere, or a hostile server, thus cannot make either side read
//! `/etc/shadow` or a private key, even through a symlink.
use std::path::{Component, Path, PathBuf};

/// A confining folder, canonical.
#[derive(Clone, Debug)]
pub struct Root {
    dir: PathBuf,
}

impl Root {
    /// `dir`, which must exist.
    pub fn new(dir: &Path) -> Result<Root, String> {
        let dir = dir
            .canonicalize()
            .map_err(|e| format!("{}: cannot use as the root folder: {e}", dir.display()))?;
        Ok(Root { dir })
    }

    /// The working directory.
    pub fn current() -> Result<Root, String> {
        let cwd = std::env::current_dir()
            .map_err(|e| format!("cannot find the working directory: {e}"))?;
        Root::new(&cwd)
    }

    /// `dir` if given, else the working directory (a `--root` flag).
    pub fn from_flag(dir: Option<&Path>) -> Result<Root, String> {
        match dir {
            Some(d) => Root::new(d),
            None => Root::current(),
        }
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// A file a scene names, or given on the command line: its real path (symlinks
    /// followed), which must lie inside the root.
    pub fn check(&self, p: &Path) -> Result<PathBuf, String> {
        let real = p
            .canonicalize()
            .map_err(|e| format!("{}: cannot read: {e}", p.display()))?;
        if !real.starts_with(&self.dir) {
            let via = if real.as_path() == p {
                String::new()
            } else {
                format!(" (it resolves to {})", real.display())
            };
            return Err(format!(
                "{}: outside the served folder {}{via}; only files inside it are read (--root)",
                p.display(),
                self.dir.display()
            ));
        }
        Ok(real)
    }

    /// A path from the wire: relative, without `..`, and inside the root once resolved.
    pub fn resolve_wire(&self, wire: &str) -> Result<PathBuf, String> {
        let p = Path::new(wire);
        for c in p.components() {
            match c {
                Component::Normal(_) | Component::CurDir => {}
                Component::ParentDir => {
                    return Err(format!(
                        "`{wire}`: a `..` path is refused (it could leave --root)"
                    ));
                }
                Component::RootDir | Component::Prefix(_) => {
                    return Err(format!(
                        "`{wire}`: an absolute path is refused; the server must send paths relative to its --root"
                    ));
                }
            }
        }
        if wire.is_empty() {
            return Err("an empty path".into());
        }
        self.check(&self.dir.join(p))
    }

    /// How a file inside the root is named on the wire: its real path relative to the root.
    pub fn wire(&self, p: &Path) -> Result<String, String> {
        let real = self.check(p)?;
        let rel = real.strip_prefix(&self.dir).expect("checked to be inside");
        rel.to_str()
            .map(str::to_owned)
            .ok_or_else(|| format!("{}: the path is not valid UTF-8", p.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tree() -> (PathBuf, Root) {
        let base = std::env::temp_dir().join(format!("distray-root-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&base);
        std::fs::create_dir_all(base.join("root/scenes")).unwrap();
        std::fs::write(base.join("root/scenes/a.toml"), "x").unwrap();
        std::fs::write(base.join("secret"), "s").unwrap();
        #[cfg(unix)]
        std::os::unix::fs::symlink(base.join("secret"), base.join("root/scenes/link")).unwrap();
        let root = Root::new(&base.join("root")).unwrap();
        (base, root)
    }

    #[test]
    fn confinement() {
        let (base, root) = tree();
        assert!(root.resolve_wire("scenes/a.toml").is_ok());
        assert_eq!(
            root.wire(&base.join("root/scenes/../scenes/a.toml"))
                .unwrap(),
            "scenes/a.toml"
        );
        let e = root.resolve_wire("scenes/../../secret").unwrap_err();
        assert!(e.contains("`..`"), "{e}");
        let e = root
            .resolve_wire(base.join("secret").to_str().unwrap())
            .unwrap_err();
        assert!(e.contains("absolute"), "{e}");
        let e = root
            .check(&base.join("root/scenes/../../secret"))
            .unwrap_err();
        assert!(e.contains("outside the served folder"), "{e}");
        #[cfg(unix)]
        {
            let e = root.resolve_wire("scenes/link").unwrap_err();
            assert!(e.contains("outside") && e.contains("resolves to"), "{e}");
        }
        assert!(root.resolve_wire("").is_err());
        assert!(
            root.resolve_wire("scenes/missing.toml")
                .unwrap_err()
                .contains("cannot read")
        );
        let _ = std::fs::remove_dir_all(base);
    }
}
