//! The two sides of a transport, as the server and worker loops see them.
//!
//! The loops in [`super::server`] and [`super::worker`] are written once against these traits;
//! `local`, `tcp` and `mpi` implement them.
use super::protocol::{Message, Traced};
use std::sync::mpsc::Receiver;
use std::time::Duration;

/// A worker as the server names it: a connection number or an MPI rank.
pub type PeerId = u32;

/// What the server waits for.
#[derive(Debug)]
pub enum ServerEvent {
    /// A worker is there; the server answers with `Load`.
    Joined {
        peer: PeerId,
        name: String,
    },
    Message {
        peer: PeerId,
        msg: Message,
    },
    /// The worker is gone or sent something that is not a message; its tasks go back.
    Left {
        peer: PeerId,
        reason: String,
    },
}

/// Why a transport cannot go on.
#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    #[error("{0}")]
    Io(#[from] std::io::Error),
    #[error("the peer is gone: {0}")]
    Gone(String),
    #[error("{0}")]
    Other(String),
}

/// Bytes on the wire, counted at the server.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Traffic {
    pub sent: u64,
    pub received: u64,
}

/// The server's side: its [`Peers`], and what the server loop needs to know of the transport.
pub trait ServerTransport {
    /// What carries the messages: the transport itself (MPI), or the
    /// [`Hub`](super::hub::Hub) that the channel-driven transports (local, TCP) share.
    type Peers: Peers;
    /// `"local"`, `"tcp"` or `"mpi"`.
    fn name(&self) -> &'static str;
    /// Processes in the job, server included, when the transport fixes them (MPI's world,
    /// one process for in-process workers); `None` when workers come and go (TCP), and the
    /// server counts those that took part.
    fn ranks(&self) -> Option<usize>;
    /// Whether workers can still join: if so, a server left with no worker waits for one
    /// instead of failing.
    fn open_membership(&self) -> bool;
    /// The workers' event stream and their senders.
    fn peers(&mut self) -> &mut Self::Peers;
    /// Called once the render is over and every known peer was sent `Quit`: stop accepting,
    /// and send `Quit` to peers that joined too late to be seen.
    fn finish(&mut self) {}
    /// CPU time of the transport's own threads (TCP readers), beyond the server loop's thread.
    fn helper_cpu_seconds(&self) -> f64 {
        0.0
    }
    /// Connections refused before they were workers (failed handshakes), where there are any.
    fn refused_connections(&self) -> u64 {
        0
    }
}

/// The server's peers: one event stream from every worker, and a way to answer each.
pub trait Peers {
    /// Blocks until something happens, or for at most `timeout`: `None` then.
    fn next_event(
        &mut self,
        timeout: Option<Duration>,
    ) -> Result<Option<ServerEvent>, TransportError>;
    /// Sends one message; an error means the peer is gone.
    fn send(&mut self, peer: PeerId, msg: &Message) -> Result<(), TransportError>;
    /// Forgets a peer (closing its connection where there is one).
    fn drop_peer(&mut self, peer: PeerId);
    fn traffic(&self) -> Traffic;
}

/// What a worker's main thread waits for.
#[derive(Debug)]
pub enum WorkerEvent {
    Server(Message),
    /// A render thread finished a task.
    Done(Box<Traced>),
    /// A render thread panicked; the worker must not go on.
    Panicked(String),
    /// The server closed the connection or sent something unreadable.
    ServerGone(String),
}

/// The worker's side: its link to the server.
pub trait WorkerLink {
    fn send(&mut self, msg: &Message) -> Result<(), TransportError>;
    /// Blocks until the server sends something or a render thread posts to `inbox`.
    /// Channel-based links (local, TCP) have the server's messages posted to `inbox` too, so
    /// they keep this default: the next event in `inbox`.
    fn next_event(&mut self, inbox: &Receiver<WorkerEvent>) -> Result<WorkerEvent, TransportError> {
        inbox
            .recv()
            .map_err(|_| TransportError::Gone("the inbox closed".into()))
    }
}
