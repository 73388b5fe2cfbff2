//! What `render` and `serve` share: the scene and render flags, loading and checking the job,
//! the progress bar, and writing the image and statistics.
use super::args::SettingsArgs;
use super::stats::RenderStats;
use crate::dist::Load;
use crate::dist::checkpoint::WriteCost;
use crate::dist::hash::{hash_files_named, wire_path};
use crate::dist::passes::{PassRecord, StopRule};
use crate::dist::report::{DistReport, TaskRecord};
use crate::dist::server::{CheckpointPlan, ServeOptions};
use crate::image::{RgbImage, read_image, write_image};
use crate::os::Root;
use crate::render::{Film, Settings};
use crate::scene::{Camera, LoadedScene, load_scene_with};
use crate::study::reference::against_reference;
use anyhow::{Context, Result, bail};
use std::path::PathBuf;

#[derive(clap::Args, Debug, Clone)]
pub struct JobArgs {
    /// Scene file: TOML, or glTF 2.0 (`.gltf`, `.glb`).
    pub scene: PathBuf,
    /// Camera file, relative to the working directory (overrides the scene's camera).
    #[arg(long)]
    pub camera: Option<PathBuf>,
    /// A glTF scene's camera: the one on the node of this name [default: the scene's first
    /// camera, else one that frames the scene].
    #[arg(long, value_name = "NAME")]
    pub camera_node: Option<String>,
    /// Output image; the extension picks the format (.png or .exr).
    #[arg(short, long, default_value = "out.png")]
    pub output: PathBuf,
    /// Samples per pixel [default: the scene's `[render]` value, else 16].
    #[arg(long)]
    pub spp: Option<u32>,
    #[command(flatten)]
    pub settings: SettingsArgs,
    /// A quick look: a quarter of the width and height and at most 4 samples per pixel
    /// (explicit --size and --spp still win).
    #[arg(long)]
    pub preview: bool,
    /// Write the render's statistics as JSON.
    #[arg(long)]
    pub stats: Option<PathBuf>,
    /// Write one CSV line per finished task (where, who, how long): the scaling model's input.
    #[arg(long)]
    pub task_log: Option<PathBuf>,
    /// Render in passes (4, 8, 16, ... samples per pixel, up to --spp) until the estimated
    /// relMSE is at most this. The same bytes on any number of ranks or threads.
    #[arg(long)]
    pub target_error: Option<f64>,
    /// Render in passes and stop at the first pass boundary after this many seconds.
    #[arg(long)]
    pub time_limit: Option<f64>,
    /// A reference image (.exr, or .png) of the same size: the summary and `--stats` then
    /// also give the true `rmse` and `rel_mse` against it.
    #[arg(long)]
    pub reference: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Where checkpoints go [default: OUTPUT.ckpt beside the output image]. A checkpoint is
    /// written every --checkpoint-every seconds and on SIGUSR1 or SIGTERM (which then stop
    /// the render), and removed when the image is written.
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// Seconds between checkpoints.
    #[arg(long, default_value_t = 60.0)]
    pub checkpoint_every: f64,
    /// No periodic checkpoints (a signal still writes one).
    #[arg(long)]
    pub no_checkpoint: bool,
    /// Go on from this checkpoint: the same scene files, settings and stop rule, or it is
    /// refused saying which differs. The output is byte-identical to an uninterrupted render.
    #[arg(long)]
    pub resume: Option<PathBuf>,
}

/// A loaded, checked job.
pub struct Job {
    pub args: JobArgs,
    /// The `--reference` image, read and checked before rendering.
    pub reference: Option<RgbImage>,
    pub loaded: LoadedScene,
    pub settings: Settings,
    pub camera: Camera,
    pub load_seconds: f64,
    /// The checkpoint to resume from, checked against this job.
    pub resume: Option<crate::dist::checkpoint::Checkpoint>,
    /// The folder the job's files are confined to (`serve --root`): `Load` then names them
    /// relative to it.
    pub root: Option<Root>,
}

impl Job {
    /// Checks the flags, loads the scene and camera, and settles the settings.
    pub fn prepare(args: &JobArgs) -> Result<Job> {
        Job::prepare_in(args, None)
    }

    /// As [`prepare`](Self::prepare), reading only files inside `root` when given.
    pub fn prepare_in(args: &JobArgs, root: Option<Root>) -> Result<Job> {
        let ext = args
            .output
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        if !matches!(ext.as_deref(), Some("png" | "exr")) {
            bail!(
                "{}: the output must end in .png or .exr",
                args.output.display()
            );
        }
        let start = std::time::Instant::now();
        let loaded = load_scene_with(
            &args.scene,
            args.camera.as_deref(),
            args.camera_node.as_deref(),
            root.as_ref(),
        )?;
        loaded.print_warnings();
        let mut settings = Settings::from_scene(&loaded.defaults);
        if args.preview {
            settings.width = (settings.width / 4).max(1);
            settings.height = (settings.height / 4).max(1);
            settings.spp = settings.spp.min(4);
        }
        args.settings.apply(&mut settings);
        if let Some(v) = args.spp {
            settings.spp = v;
        }
        settings.validate().map_err(anyhow::Error::msg)?;
        for (flag, v) in [
            ("--target-error", args.target_error),
            ("--time-limit", args.time_limit),
        ] {
            if let Some(v) = v
                && !(v.is_finite() && v > 0.0)
            {
                bail!("{flag} must be a positive number, not {v}");
            }
        }
        let camera = Camera::new(&loaded.camera, settings.width, settings.height)
            .map_err(|m| anyhow::anyhow!("{}: {m}", loaded.camera_path.display()))?;
        let reference = match &args.reference {
            None => None,
            Some(path) => Some(read_reference(path, &settings, "the render is")?),
        };
        if !(args.checkpoint_every.is_finite() && args.checkpoint_every > 0.0) {
            bail!(
                "--checkpoint-every must be a positive number of seconds, not {}",
                args.checkpoint_every
            );
        }
        let mut job = Job {
            args: args.clone(),
            reference,
            loaded,
            settings,
            camera,
            load_seconds: 0.0,
            resume: None,
            root,
        };
        if let Some(path) = &args.resume {
            let ck = crate::dist::checkpoint::Checkpoint::read(path)?;
            let pass_ends = job.stop_rule().pass_ends(job.settings.spp);
            ck.check_matches(path, &job.load_message()?, &pass_ends)?;
            job.resume = Some(ck);
        }
        job.load_seconds = start.elapsed().as_secs_f64();
        Ok(job)
    }

    /// Where checkpoints go: `--checkpoint`, or OUTPUT.ckpt.
    pub fn checkpoint_path(&self) -> PathBuf {
        self.args.checkpoint.clone().unwrap_or_else(|| {
            let mut p = self.args.output.as_os_str().to_owned();
            p.push(".ckpt");
            PathBuf::from(p)
        })
    }

    /// The `Load` message: paths as this process sees them, and every file's hash.
    /// With a root, paths are relative to it.
    pub fn load_message(&self) -> Result<Load> {
        let name = |p: &std::path::Path| match &self.root {
            Some(r) => r.wire(p),
            None => Ok(wire_path(p)),
        };
        let files = hash_files_named(self.loaded.files.iter().map(PathBuf::as_path), name)
            .map_err(anyhow::Error::msg)?;
        Ok(Load {
            scene: name(&self.loaded.scene_path).map_err(anyhow::Error::msg)?,
            camera: name(&self.loaded.camera_path).map_err(anyhow::Error::msg)?,
            camera_node: self.args.camera_node.clone().unwrap_or_default(),
            settings: self.settings,
            files,
        })
    }

    /// When the render stops: `--target-error` and `--time-limit`.
    pub fn stop_rule(&self) -> StopRule {
        StopRule {
            target_error: self.args.target_error,
            time_limit: self.args.time_limit,
        }
    }

    /// The progress bar and the callbacks of the server that drive it.
    pub fn watch(&self) -> Watch {
        let bar = self.progress_bar();
        let b = bar.clone();
        let progress = Box::new(move |n: u64, est: f64| {
            b.inc(n);
            b.set_message(format!("est. relMSE {est:.2e}"));
        });
        let b = bar.clone();
        let on_pass = Box::new(move |p: &PassRecord| {
            b.println(format!(
                "pass done: {} spp in {:.2} s, est. relMSE {:.3e}",
                p.spp, p.seconds, p.est_rel_mse
            ));
        });
        let load = self.load_message().ok();
        let bar2 = bar.clone();
        Watch {
            bar,
            progress,
            on_pass,
            stop: self.stop_rule(),
            checkpoint: load.map(|load| WatchCheckpoint {
                path: self.checkpoint_path(),
                every: (!self.args.no_checkpoint)
                    .then(|| std::time::Duration::from_secs_f64(self.args.checkpoint_every)),
                load,
                interrupt: interrupt_flag(),
                resume: self.resume.clone(),
                on_write: Box::new(move |c: &WriteCost| {
                    bar2.suspend(|| {
                        eprintln!(
                            "distray: checkpoint written in {:.3} s ({:.1} MB; CPU {:.3} s, the film's copy {:.3} s of it)",
                            c.seconds,
                            c.bytes as f64 / 1e6,
                            c.cpu_seconds,
                            c.copy_cpu_seconds
                        )
                    });
                }),
            }),
        }
    }

    /// A progress bar over camera samples (hidden with `--quiet`).
    pub fn progress_bar(&self) -> indicatif::ProgressBar {
        let s = &self.settings;
        let total = s.width as u64 * s.height as u64 * s.spp as u64;
        if self.args.quiet {
            return indicatif::ProgressBar::hidden();
        }
        let b = indicatif::ProgressBar::new(total);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {wide_bar} {percent:>3}% {human_pos}/{human_len} samples, {per_sec}, ETA {eta}, {msg}",
            )
            .expect("a valid template"),
        );
        b
    }

    /// Writes the image and the statistics, and prints the summary.
    pub fn finish(&self, film: &Film, report: &DistReport) -> Result<()> {
        let mut stats = RenderStats::new(&self.settings, report);
        stats.load_seconds = self.load_seconds;
        stats.warnings = self.loaded.warnings.clone();
        stats.bvh_build_seconds = self.loaded.scene.info.bvh_build_seconds;
        let image = film.image(report.spp)?;
        if let (Some(r), Some(path)) = (&self.reference, &self.args.reference) {
            let error = against_reference(&image, r)
                .map_err(|m| anyhow::anyhow!("{}: {m}", path.display()))?;
            stats.reference = Some((&error).into());
        }
        write_image(&self.args.output, &image)?;
        if let Some(path) = &self.args.stats {
            let json = serde_json::to_string_pretty(&stats)?;
            std::fs::write(path, json + "\n")
                .with_context(|| format!("{}: cannot write the statistics", path.display()))?;
        }
        if let Some(path) = &self.args.task_log {
            let mut csv = String::from(TaskRecord::CSV_HEADER);
            csv.push('\n');
            for t in &report.task_log {
                csv += &t.csv();
                csv.push('\n');
            }
            std::fs::write(path, csv)
                .with_context(|| format!("{}: cannot write the task log", path.display()))?;
        }
        eprintln!("{}", stats.summary());
        // The image is written: the render's checkpoint has served.
        let _ = std::fs::remove_file(self.checkpoint_path());
        Ok(())
    }
}

/// A progress bar with the callbacks that drive it, the stop rule and checkpointing: what
/// `serve` needs.
pub struct Watch {
    pub bar: indicatif::ProgressBar,
    progress: Box<dyn Fn(u64, f64)>,
    on_pass: Box<dyn Fn(&PassRecord)>,
    stop: StopRule,
    checkpoint: Option<WatchCheckpoint>,
}

struct WatchCheckpoint {
    path: PathBuf,
    every: Option<std::time::Duration>,
    load: Load,
    interrupt: std::sync::Arc<std::sync::atomic::AtomicBool>,
    resume: Option<crate::dist::checkpoint::Checkpoint>,
    on_write: Box<dyn Fn(&WriteCost)>,
}

impl Watch {
    /// Options for `serve`, waiting for `start_with` workers.
    pub fn options(&self, start_with: usize) -> ServeOptions<'_> {
        ServeOptions {
            start_with,
            stop: self.stop,
            progress: &*self.progress,
            on_pass: &*self.on_pass,
            checkpoint: self.checkpoint.as_ref().map(|c| CheckpointPlan {
                path: c.path.clone(),
                every: c.every,
                load: &c.load,
                interrupt: &c.interrupt,
                resume: c.resume.clone(),
                on_write: &*c.on_write,
            }),
            task_timeout: None,
            worker_wait: None,
            send_files: None,
        }
    }
}

/// Reads the reference image at `path`, which must have the size of `settings`; `renders`
/// names what it is compared with in the error ("the render is", "the renders are").
pub(super) fn read_reference(
    path: &std::path::Path,
    settings: &Settings,
    renders: &str,
) -> Result<RgbImage> {
    let r = read_image(path)?;
    if (r.width, r.height) != (settings.width, settings.height) {
        bail!(
            "{}: the reference is {}x{} but {renders} {}x{}",
            path.display(),
            r.width,
            r.height,
            settings.width,
            settings.height
        );
    }
    Ok(r)
}

/// A flag that SIGUSR1 and SIGTERM set (once per process): the server then writes a
/// checkpoint and stops. Workers register it too, so that a signal meant for the job (SLURM
/// sends one before the time limit) does not kill them before the server has written.
pub fn interrupt_flag() -> std::sync::Arc<std::sync::atomic::AtomicBool> {
    use std::sync::{Arc, OnceLock, atomic::AtomicBool};
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        #[cfg(unix)]
        for sig in [signal_hook::consts::SIGUSR1, signal_hook::consts::SIGTERM] {
            if let Err(e) = signal_hook::flag::register(sig, flag.clone()) {
                eprintln!("distray: warning: cannot handle signal {sig}: {e}");
            }
        }
        flag
    })
    .clone()
}
