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
    /// followed), which must lie inside the root. A path that a
    /// [`Redirect`](super::files::Redirect) under the root serves (a worker's fetched copy)
    /// is its normal form, with no disk access: it need not exist here.
    pub fn check(&self, p: &Path) -> Result<PathBuf, String> {
        if let Some(served) = super::files::redirected(p)
            && served.starts_with(&self.dir)
        {
            return Ok(served);
        }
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
        self.check(&self.place_wire(wire)?)
    }

    /// Where a path from the wire lies under the root, checked as [`resolve_wire`] checks it
    /// but without touching the disk: relative, without `..`, in its normal form.
    ///
    /// [`resolve_wire`]: Self::resolve_wire
    pub fn place_wire(&self, wire: &str) -> Result<PathBuf, String> {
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
        if wire.is_empty() || p.components().all(|c| c == Component::CurDir) {
            return Err(format!("`{wire}`: an empty path"));
        }
        Ok(super::files::normal(&self.dir.join(p)))
    }

    /// A path from the wire placed under the root ([`place_wire`](Self::place_wire)), and its
    /// real path if the file is there; `None` if it cannot be read here (missing), an error if
    /// the path is refused or leads out of the root (a symlink).
    pub fn find_wire(&self, wire: &str) -> Result<(PathBuf, Option<PathBuf>), String> {
        let placed = self.place_wire(wire)?;
        if placed.canonicalize().is_err() {
            return Ok((placed, None));
        }
        let real = self.check(&placed)?;
        Ok((placed, Some(real)))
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
        assert!(root.place_wire("./.").is_err());
        // Placing touches no disk: a missing file is placed, and found missing.
        let placed = root.place_wire("new/./dir/f.obj").unwrap();
        assert_eq!(placed, root.dir().join("new/dir/f.obj"));
        assert_eq!(root.find_wire("new/dir/f.obj").unwrap(), (placed, None));
        let (_, real) = root.find_wire("scenes/a.toml").unwrap();
        assert_eq!(real.unwrap(), root.dir().join("scenes/a.toml"));
        assert!(root.find_wire("../secret").unwrap_err().contains("`..`"));
        #[cfg(unix)]
        assert!(
            root.find_wire("scenes/link")
                .unwrap_err()
                .contains("outside")
        );
        assert!(
            root.resolve_wire("scenes/missing.toml")
                .unwrap_err()
                .contains("cannot read")
        );
        let _ = std::fs::remove_dir_all(base);
    }
}
