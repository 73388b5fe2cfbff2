//! Distribution: the protocol, its transports, and the server and worker loops.
//!
//! - [`protocol`] is the `Message` enum and its binary encoding; it knows no transport.
//! - [`transport`] is the pair of traits the loops are written against; [`local`] (in-process
//!   channels), [`tcp`] and `mpi` (feature `mpi`) implement them.
//! - [`server`] is the one server loop: guided scheduling ([`schedule`]), checking results and
//!   filling the film. Around it: `start` (a fresh or resumed beginning), `peer` (what the
//!   server knows of each worker), `validate` (the checks of every result), `timeout` (stalled
//!   workers) and [`checkpoint`] (the file and the `Checkpointer` that writes it).
//! - [`worker`] is the one worker loop; [`bundle`] carries the scene's files to MPI ranks.
//! - A TCP worker without the scene's files fetches them: [`fetch`] (the worker's
//!   `SceneSource`), [`receive`] (its check of the chunks), [`cache`] (the folder that keeps
//!   them by hash) and [`upload`] (the server's side).
//!
//! Every render, `distray render` included, goes through these loops, so local, TCP and MPI
//! renders take one code path and give one image, bit for bit.
pub mod assembly;
pub mod bundle;
pub mod cache;
pub mod checkpoint;
pub mod fetch;
pub mod frame;
pub mod groups;
pub mod handshake;
pub mod hash;
mod hub;
pub mod local;
#[cfg(feature = "mpi")]
pub mod mpi;
pub mod passes;
mod peer;
pub mod pieces;
pub mod protocol;
pub mod receive;
pub mod recycle;
pub mod relay;
pub mod report;
mod run;
pub mod schedule;
pub mod server;
mod start;
pub mod tcp;
mod timeout;
pub mod token;
pub mod transport;
pub mod upload;
mod validate;
pub mod wire;
pub mod worker;

pub use fetch::Fetching;
pub use passes::{StopRule, Stopped};
pub use protocol::{Load, Message};
pub use run::{render_local, render_local_workers};
pub use server::{CheckpointPlan, ServeError, ServeOptions, serve};
pub use worker::{FromCopies, FromDisk, Preloaded, WorkerError, run_worker};
