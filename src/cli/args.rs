//! Flags shared by several commands, each declared, documented and checked once: the render
//! settings (`render`, `serve`, `converge`), the TCP options (`serve`, `work`), and the checks
//! of seconds, thread counts and image sizes.
use crate::dist::protocol::DEFAULT_MAX_FRAME;
use crate::dist::tcp::TcpConfig;
use crate::dist::token::Token;
use crate::os::Root;
use crate::render::Settings;
use crate::scene::desc::IntegratorKind;
use anyhow::{Result, bail};
use std::path::PathBuf;
use std::time::Duration;

/// The render settings a command line may override (`--spp` is each command's own: one count
/// for a render, a list for a study). A flag given wins over the scene's `[render]` value.
#[derive(clap::Args, Debug, Clone, Copy, Default)]
pub struct SettingsArgs {
    /// Image size, WIDTHxHEIGHT [default: the scene's, else 512x512].
    #[arg(long, value_parser = parse_size)]
    pub size: Option<(u32, u32)>,
    /// Seed of every random stream [default: the scene's, else 0].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Integrator [default: the scene's, else path].
    #[arg(long, value_enum)]
    pub integrator: Option<IntegratorKind>,
    /// Maximum path segments: 1 = emitters seen directly, 2 = direct lighting only
    /// [default: the scene's, else 8].
    #[arg(long)]
    pub max_depth: Option<u32>,
}

impl SettingsArgs {
    /// Overrides `settings` with every flag given (the caller validates the result).
    pub fn apply(&self, settings: &mut Settings) {
        if let Some((w, h)) = self.size {
            (settings.width, settings.height) = (w, h);
        }
        if let Some(v) = self.seed {
            settings.seed = v;
        }
        if let Some(v) = self.integrator {
            settings.integrator = v;
        }
        if let Some(v) = self.max_depth {
            settings.max_depth = v;
        }
    }
}

/// The options of a TCP connection, on the server's side (`serve`) and the worker's (`work`).
#[derive(clap::Args, Debug, Clone)]
pub struct TcpArgs {
    /// The shared secret the server and its workers hold, the same on both sides (at least 16
    /// bytes; surrounding whitespace is ignored) [default: $DISTRAY_TOKEN, if set].
    #[arg(long)]
    pub token_file: Option<PathBuf>,
    /// Read only files inside this folder: the server names the scene, camera and assets to
    /// workers relative to it, and a worker takes the server's paths relative to it, refusing
    /// absolute paths, `..` and symlinks leading out [default: the working directory].
    #[arg(long)]
    pub root: Option<PathBuf>,
    /// Seconds the other side has for its handshake, and a frame for its bytes once it has
    /// started; slower peers are dropped.
    #[arg(long, default_value_t = 30.0)]
    pub peer_timeout: f64,
    /// Largest frame accepted from the other side (a worker, or the server), in bytes.
    #[arg(long, default_value_t = DEFAULT_MAX_FRAME)]
    pub max_frame: usize,
}

impl TcpArgs {
    /// The checked connection settings and the folder files are confined to.
    pub fn resolve(&self) -> Result<(TcpConfig, Root)> {
        let peer_timeout = seconds_flag("--peer-timeout", self.peer_timeout)?;
        if peer_timeout.is_zero() {
            bail!("--peer-timeout must be positive");
        }
        let token = Token::from_args(self.token_file.as_deref()).map_err(anyhow::Error::msg)?;
        let root = Root::from_flag(self.root.as_deref()).map_err(anyhow::Error::msg)?;
        let config = TcpConfig {
            max_frame: self.max_frame,
            token,
            peer_timeout,
        };
        Ok((config, root))
    }
}

/// Parses `WxH`.
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("`{s}`: expected WIDTHxHEIGHT, e.g. 640x480"))?;
    let p = |v: &str| v.trim().parse::<u32>().map_err(|e| format!("`{s}`: {e}"));
    let (w, h) = (p(w)?, p(h)?);
    if w == 0 || h == 0 {
        return Err(format!("`{s}`: width and height must be positive"));
    }
    Ok((w, h))
}

/// A flag of seconds, checked: finite and not negative.
pub fn seconds_flag(flag: &str, v: f64) -> Result<Duration> {
    if !(v.is_finite() && v >= 0.0) {
        bail!("{flag} must be a number of seconds, not {v}");
    }
    Ok(Duration::from_secs_f64(v))
}

/// `--threads`, shared by `render`, `converge` and `work`.
#[derive(clap::Args, Debug, Clone, Copy, Default)]
pub struct ThreadsArg {
    /// Render threads [default: all cores; a rank of an MPI job shares its node's cores with
    /// the node's other worker ranks, or takes Slurm's --cpus-per-task].
    #[arg(long)]
    pub threads: Option<usize>,
}

impl ThreadsArg {
    /// The count given, checked (at least 1), or `None`.
    pub fn given(&self) -> Result<Option<usize>> {
        match self.threads {
            Some(0) => bail!("--threads must be at least 1"),
            t => Ok(t),
        }
    }

    /// The count given, checked, else every core of this process.
    pub fn or_all_cores(&self) -> Result<usize> {
        Ok(self.given()?.unwrap_or_else(crate::os::launch::all_cores))
    }
}
