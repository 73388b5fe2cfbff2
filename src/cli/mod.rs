//! The command-line front end. `main` parses flags with clap and reports errors on stderr with
//! a non-zero exit; no input makes it panic.
mod args;
mod bench_rays;
mod converge;
mod diff;
mod info;
mod job;
mod mpi_run;
mod render;
mod serve;
pub mod stats;
mod work;

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// distray: a distributed, physically based ray tracer.
#[derive(Parser, Debug)]
#[command(name = "distray", version, about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render a scene to PNG or EXR (as an MPI job when started by mpirun or srun).
    Render(render::RenderArgs),
    /// Serve a render to TCP workers (`distray work`), then write the image.
    Serve(serve::ServeArgs),
    /// Render for a TCP server until it says Quit.
    Work(work::WorkArgs),
    /// A convergence study: error against run time over sample counts, as CSV (and SVG).
    Converge(converge::ConvergeArgs),
    /// Print what a scene contains and what it uses.
    Info {
        scene: PathBuf,
        /// Camera file (overrides the scene's default camera).
        #[arg(long)]
        camera: Option<PathBuf>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Compare two images: RMSE, relMSE (eps 1e-2, relative to B), max abs diff, NaN/Inf
    /// counts, and whether the files are bit-identical.
    Diff {
        a: PathBuf,
        b: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// Trace a file of rays against a mesh and report BVH build time and rays/s.
    #[command(hide = true)]
    BenchRays(bench_rays::BenchRaysArgs),
}

/// Runs the CLI and turns every error into a message and exit code 1.
/// The exit code of a render stopped by SIGUSR1 or SIGTERM, or for want of workers
/// (`--worker-wait`), after writing its checkpoint.
pub const INTERRUPTED: u8 = 3;

pub fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Err(e) = crate::render::isa::init() {
        eprintln!("distray: error: {e}");
        return ExitCode::FAILURE;
    }
    let result = match cli.command {
        Command::Render(a) => render::run(a),
        Command::Serve(a) => serve::run(a),
        Command::Work(a) => work::run(a),
        Command::Converge(a) => converge::run(a),
        Command::Info {
            scene,
            camera,
            json,
        } => info::run(&scene, camera.as_deref(), json),
        Command::Diff { a, b, json } => diff::run(&a, &b, json),
        Command::BenchRays(a) => bench_rays::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            if let Some(crate::dist::ServeError::Interrupted { path, share_done }) =
                e.downcast_ref::<crate::dist::ServeError>()
            {
                // Not a failure: the render is saved. A distinct code lets job scripts requeue.
                eprintln!(
                    "distray: stopped by a signal at {:.1}% of the render; resume with --resume {}",
                    100.0 * share_done,
                    path.display()
                );
                return ExitCode::from(INTERRUPTED);
            }
            if let Some(
                w @ crate::dist::ServeError::WorkerWait {
                    checkpoint: Some(_),
                    ..
                },
            ) = e.downcast_ref::<crate::dist::ServeError>()
            {
                // Saved too: a job script may requeue it, workers and all.
                eprintln!("distray: stopped: {w}");
                return ExitCode::from(INTERRUPTED);
            }
            eprintln!("distray: error: {}", error_text(&e));
            ExitCode::FAILURE
        }
    }
}

/// An error and its causes, each printed once: a cause whose text the message already holds
/// (distray's errors name their source in their own text) is not repeated.
pub fn error_text(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if out.contains(&text) {
            continue;
        }
        if !out.is_empty() {
            out += ": ";
        }
        out += &text;
    }
    out
}
