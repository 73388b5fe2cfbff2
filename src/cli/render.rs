//! `distray render`.
use crate::image::write_image;
use crate::render::{Settings, render_local};
use crate::scene::desc::IntegratorKind;
use crate::scene::{Camera, load_scene};
use anyhow::{Context, Result, bail};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    /// Scene file (TOML).
    pub scene: PathBuf,
    /// Camera file, relative to the working directory (overrides the scene's camera).
    #[arg(long)]
    pub camera: Option<PathBuf>,
    /// Output image; the extension picks the format (.png or .exr).
    #[arg(short, long, default_value = "out.png")]
    pub output: PathBuf,
    /// Samples per pixel [default: the scene's `[render]` value, else 16].
    #[arg(long)]
    pub spp: Option<u32>,
    /// Image size, WIDTHxHEIGHT [default: the scene's, else 512x512].
    #[arg(long, value_parser = parse_size)]
    pub size: Option<(u32, u32)>,
    /// Render threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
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
    /// Write the render's statistics as JSON.
    #[arg(long)]
    pub stats: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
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

pub fn run(a: RenderArgs) -> Result<()> {
    let ext = a
        .output
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    if !matches!(ext.as_deref(), Some("png" | "exr")) {
        bail!(
            "{}: the output must end in .png or .exr",
            a.output.display()
        );
    }
    let load_start = std::time::Instant::now();
    let loaded = load_scene(&a.scene, a.camera.as_deref())?;
    let mut settings = Settings::from_scene(&loaded.defaults);
    if let Some((w, h)) = a.size {
        settings.width = w;
        settings.height = h;
    }
    if let Some(v) = a.spp {
        settings.spp = v;
    }
    if let Some(v) = a.seed {
        settings.seed = v;
    }
    if let Some(v) = a.integrator {
        settings.integrator = v;
    }
    if let Some(v) = a.max_depth {
        settings.max_depth = v;
    }
    settings.validate().map_err(anyhow::Error::msg)?;
    let camera = Camera::new(&loaded.camera, settings.width, settings.height)
        .map_err(|m| anyhow::anyhow!("{}: {m}", loaded.camera_path.display()))?;
    let load_seconds = load_start.elapsed().as_secs_f64();
    let threads = match a.threads {
        Some(0) => bail!("--threads must be at least 1"),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };

    let total = settings.width as u64 * settings.height as u64 * settings.spp as u64;
    let bar = if a.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(total);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {wide_bar} {percent:>3}% {human_pos}/{human_len} samples, {per_sec}, ETA {eta}",
            )
            .expect("a valid template"),
        );
        b
    };
    let (film, mut stats) =
        render_local(&loaded.scene, &camera, &settings, threads, &|n| bar.inc(n));
    bar.finish_and_clear();
    stats.load_seconds = load_seconds;
    stats.bvh_build_seconds = loaded.scene.info.bvh_build_seconds;
    write_image(&a.output, &film.image(settings.spp))?;
    if let Some(path) = &a.stats {
        let json = serde_json::to_string_pretty(&stats)?;
        std::fs::write(path, json + "\n")
            .with_context(|| format!("{}: cannot write the statistics", path.display()))?;
    }
    eprintln!("{}", stats.summary());
    Ok(())
}
