//! The MPI transport (feature `mpi`): rank 0 serves, every other rank works.
//!
//! Each message is one MPI message of bytes whose tag is the message kind. MPI is initialised
//! with `Threading::Funneled` and only the main thread calls it; render threads post results to
//! the main thread's inbox.
//!
//! **Waiting without burning a core.** Open MPI's blocking receive and probe spin at 100% CPU
//! until a message arrives, which would cost rank 0 a whole core and take one from each
//! worker's render threads. So both sides wait with a non-blocking matched probe followed by a
//! short sleep that doubles up to a cap of 1 ms (a worker's main thread also wakes at once when
//! a render thread posts a result). The sleep happens only when no message is pending: a result
//! waits at most the cap to be collected, which the second task each worker holds absorbs (a
//! task is at least 5 ms of its threads' time). An idle rank 0 thus wakes at most 1,000 times a
//! second; with the 200 µs cap of earlier versions it was 5,000. `DISTRAY_MPI_WAIT=spin` restores MPI's own blocking
//! probe at rank 0, to measure the difference.
//!
//! Every call here goes through rsmpi's safe API; this module contains no `unsafe`.
use super::protocol::{Kind, Message};
use super::relay::{RelayEvent, RelayTransport};
use super::transport::{
    PeerId, Peers, ServerEvent, ServerTransport, Traffic, TransportError, WorkerEvent, WorkerLink,
};
use crate::os::affinity::{self, CpuMask};
use crate::os::host;
use mpi::Threading;
use mpi::environment::Universe;
use mpi::point_to_point::{MatchedReceiveVec, Status};
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use std::collections::{HashSet, VecDeque};
use std::sync::OnceLock;
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

/// Server's cap on the sleep between probes.
const SERVER_CAP: Duration = Duration::from_millis(1);
/// Worker's cap (its main thread also wakes on every finished task).
const WORKER_CAP: Duration = Duration::from_millis(1);
/// Probes made back to back before the first sleep.
const SPINS: u32 = 32;

static MAIN_THREAD: OnceLock<std::thread::ThreadId> = OnceLock::new();

/// An initialised MPI job.
pub struct Mpi {
    _universe: Universe,
    world: SimpleCommunicator,
    /// Worker ranks on this node (rank 0 does not count: it only serves).
    workers_here: usize,
    /// The CPUs this node's ranks are bound to, together (`None` when the OS does not say).
    node_cpus: Option<CpuMask>,
    /// Whether this is the lowest-numbered worker rank on its node (the one that speaks for it).
    first_worker_here: bool,
}

impl Mpi {
    /// Initialises MPI with funneled threading and makes a panic on the main thread abort the
    /// whole job. Every rank must call it.
    pub fn init() -> Result<Mpi, String> {
        let (universe, provided) = mpi::initialize_with_threading(Threading::Funneled)
            .ok_or("MPI was already initialised")?;
        if provided < Threading::Funneled {
            return Err(format!(
                "the MPI library offers only {provided:?} threading; distray needs Funneled"
            ));
        }
        let world = universe.world();
        let _ = MAIN_THREAD.set(std::thread::current().id());
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            previous(info);
            if Some(&std::thread::current().id()) == MAIN_THREAD.get() {
                eprintln!(
                    "distray: rank {} panicked; aborting the MPI job",
                    SimpleCommunicator::world().rank()
                );
                SimpleCommunicator::world().abort(101);
            }
        }));
        // Count the worker ranks sharing this node, for the default thread count.
        let node = world.split_shared(world.rank());
        let is_root = i32::from(world.rank() == 0);
        let mut roots = 0i32;
        node.all_reduce_into(
            &is_root,
            &mut roots,
            mpi::collective::SystemOperation::sum(),
        );
        let workers_here = (node.size() - roots).max(1) as usize;
        // The union of the node's ranks' CPU sets; empty when some rank could not read its own.
        let own = affinity::current();
        let mut union = [0u64; affinity::WORDS];
        node.all_reduce_into(
            &own.unwrap_or_default()[..],
            &mut union[..],
            mpi::collective::SystemOperation::bitwise_or(),
        );
        let mut missing = 0i32;
        node.all_reduce_into(
            &i32::from(own.is_none()),
            &mut missing,
            mpi::collective::SystemOperation::sum(),
        );
        // Node ranks follow world ranks, so rank 0 (when here) is local rank 0.
        let first_worker = if roots > 0 { 1 } else { 0 };
        Ok(Mpi {
            _universe: universe,
            world,
            workers_here,
            node_cpus: (missing == 0 && affinity::count(&union) > 0).then_some(union),
            first_worker_here: node.rank() == first_worker,
        })
    }

    pub fn rank(&self) -> i32 {
        self.world.rank()
    }

    pub fn size(&self) -> usize {
        self.world.size() as usize
    }

    pub fn workers_here(&self) -> usize {
        self.workers_here
    }

    pub fn node_cpus(&self) -> Option<CpuMask> {
        self.node_cpus
    }

    pub fn first_worker_here(&self) -> bool {
        self.first_worker_here
    }

    /// Broadcasts rank 0's `bundle` (ignored elsewhere) to every rank, which returns it.
    /// Collective: every rank must call it once, rank 0 with `Some`.
    pub fn broadcast(&self, bundle: Option<Vec<u8>>) -> Vec<u8> {
        let root = self.world.process_at_rank(0);
        let mut len = bundle.as_ref().map_or(0, |b| b.len() as u64);
        root.broadcast_into(&mut len);
        let mut buf = bundle.unwrap_or_else(|| vec![0; len as usize]);
        // MPI counts are i32: the bytes go in chunks of 1 GiB.
        for chunk in buf.chunks_mut(1 << 30) {
            root.broadcast_into(chunk);
        }
        buf
    }

    /// Ends every rank of the job now.
    pub fn abort(&self, code: i32) -> ! {
        self.world.abort(code)
    }

    /// Rank 0's transport, serving every other rank.
    pub fn server(&self) -> MpiServer<'_> {
        self.server_for((1..self.world.size() as PeerId).collect())
    }

    /// Rank 0's transport, serving `peers` (the group leaders and the workers of no group).
    pub fn server_for(&self, peers: Vec<PeerId>) -> MpiServer<'_> {
        MpiServer {
            world: &self.world,
            pending: peers.into(),
            traffic: Traffic::default(),
            dropped: HashSet::new(),
            quit: HashSet::new(),
            spin: spin_wait(),
            cpu_start: cpu_split(),
            inbox: Vec::new(),
        }
    }

    /// A worker rank's link to rank 0.
    pub fn link(&self) -> MpiLink<'_> {
        self.link_to(0)
    }

    /// A worker rank's link to its server: rank 0, or its group's leader.
    pub fn link_to(&self, server: u32) -> MpiLink<'_> {
        MpiLink {
            world: &self.world,
            server: server as i32,
            out: Vec::new(),
        }
    }

    /// A group leader's links, to rank 0 and to its ranks.
    pub fn relay(&self) -> MpiRelay<'_> {
        MpiRelay { world: &self.world }
    }
}

fn spin_wait() -> bool {
    std::env::var("DISTRAY_MPI_WAIT").is_ok_and(|v| v == "spin")
}

/// Probes until `probe` finds a message, sleeping between tries with a doubling pause;
/// gives up with `None` after `timeout`.
fn wait_for<T>(
    mut probe: impl FnMut() -> Option<T>,
    cap: Duration,
    timeout: Option<Duration>,
) -> Option<T> {
    let mut pause = Duration::from_micros(5);
    let mut tries = 0u32;
    let deadline = timeout.map(|t| Instant::now() + t);
    loop {
        if let Some(x) = probe() {
            return Some(x);
        }
        if deadline.is_some_and(|d| Instant::now() >= d) {
            return None;
        }
        tries += 1;
        if tries > SPINS {
            std::thread::sleep(pause);
            pause = (pause * 2).min(cap);
        }
    }
}

fn decode(bytes: &[u8], status: Status) -> Result<Message, String> {
    let msg = Message::decode(bytes).map_err(|e| format!("bad message: {e}"))?;
    if msg.kind() as i32 != status.tag() {
        return Err(format!(
            "a {:?} message under tag {} ({:?})",
            msg.kind(),
            status.tag(),
            Kind::from_u8(status.tag() as u8)
        ));
    }
    Ok(msg)
}

/// Rank 0's side.
pub struct MpiServer<'a> {
    world: &'a SimpleCommunicator,
    /// Ranks not yet announced as joined.
    pending: VecDeque<PeerId>,
    traffic: Traffic,
    dropped: HashSet<PeerId>,
    quit: HashSet<PeerId>,
    spin: bool,
    /// (process, main thread) CPU seconds when serving began.
    cpu_start: (f64, f64),
    /// Where messages are received, kept from one to the next ([`receive_into`]).
    inbox: Vec<u8>,
}

/// Receives a probed message into `buf`, which grows to the largest message and is kept, so
/// that a large result lands in pages already mapped (a fresh vector per message cost a page
/// fault every 4 KiB); returns the message's length.
fn receive_into(msg: mpi::point_to_point::Message, status: Status, buf: &mut Vec<u8>) -> usize {
    let n = status.count(u8::equivalent_datatype()).max(0) as usize;
    if buf.len() < n {
        buf.resize(n, 0);
    }
    msg.matched_receive_into(&mut buf[..n]);
    n
}

fn cpu_split() -> (f64, f64) {
    (host::process_seconds(), host::thread_seconds())
}

impl ServerTransport for MpiServer<'_> {
    type Peers = Self;
    fn name(&self) -> &'static str {
        "mpi"
    }
    fn ranks(&self) -> Option<usize> {
        Some(self.world.size() as usize)
    }
    fn open_membership(&self) -> bool {
        false
    }
    fn peers(&mut self) -> &mut Self {
        self
    }
    /// The rest of the process (the MPI library's own threads): rank 0 does nothing else, so
    /// with the loop's thread this is the process's CPU time, as getrusage would count it.
    fn helper_cpu_seconds(&self) -> f64 {
        let (p, t) = cpu_split();
        ((p - self.cpu_start.0) - (t - self.cpu_start.1)).max(0.0)
    }
}

/// Rank 0 receives from any rank and sends to one.
impl Peers for MpiServer<'_> {
    fn next_event(
        &mut self,
        timeout: Option<Duration>,
    ) -> Result<Option<ServerEvent>, TransportError> {
        if let Some(peer) = self.pending.pop_front() {
            return Ok(Some(ServerEvent::Joined {
                peer,
                name: format!("rank {peer}"),
            }));
        }
        loop {
            let any = self.world.any_process();
            let (msg, status) = if self.spin && timeout.is_none() {
                any.matched_probe()
            } else {
                match wait_for(|| any.immediate_matched_probe(), SERVER_CAP, timeout) {
                    Some(m) => m,
                    None => return Ok(None),
                }
            };
            let n = receive_into(msg, status, &mut self.inbox);
            let peer = status.source_rank() as PeerId;
            self.traffic.received += n as u64;
            if self.dropped.contains(&peer) {
                continue;
            }
            return Ok(Some(match decode(&self.inbox[..n], status) {
                Ok(msg) => ServerEvent::Message { peer, msg },
                Err(reason) => ServerEvent::Left { peer, reason },
            }));
        }
    }
    fn send(&mut self, peer: PeerId, msg: &Message) -> Result<(), TransportError> {
        if matches!(msg, Message::Quit) && !self.quit.insert(peer) {
            return Ok(()); // told already
        }
        let bytes = msg.encode();
        self.world
            .process_at_rank(peer as i32)
            .send_with_tag(&bytes[..], msg.kind() as i32);
        self.traffic.sent += bytes.len() as u64;
        Ok(())
    }
    fn drop_peer(&mut self, peer: PeerId) {
        // A rank cannot leave an MPI job: tell it to stop, and ignore what it still sends.
        let _ = self.send(peer, &Message::Quit);
        self.dropped.insert(peer);
    }
    fn traffic(&self) -> Traffic {
        self.traffic
    }
}

/// A worker rank's side.
pub struct MpiLink<'a> {
    world: &'a SimpleCommunicator,
    /// Its server's rank.
    server: i32,
    /// The message being sent, kept from one to the next (a result is megabytes).
    out: Vec<u8>,
}

impl MpiLink<'_> {
    fn receive(&self, msg: mpi::point_to_point::Message, status: Status) -> WorkerEvent {
        let (bytes, _) = (msg, status).matched_receive_vec::<u8>();
        match decode(&bytes, status) {
            Ok(m) => WorkerEvent::Server(m),
            Err(e) => WorkerEvent::ServerGone(format!("rank {} sent {e}", self.server)),
        }
    }
}

impl WorkerLink for MpiLink<'_> {
    fn send(&mut self, msg: &Message) -> Result<(), TransportError> {
        self.out.clear();
        msg.encode_into(&mut self.out);
        self.world
            .process_at_rank(self.server)
            .send_with_tag(&self.out[..], msg.kind() as i32);
        Ok(())
    }

    fn next_event(&mut self, inbox: &Receiver<WorkerEvent>) -> Result<WorkerEvent, TransportError> {
        let root = self.world.process_at_rank(self.server);
        let mut pause = Duration::from_micros(5);
        let mut tries = 0u32;
        loop {
            if let Ok(ev) = inbox.try_recv() {
                return Ok(ev);
            }
            if let Some((m, s)) = root.immediate_matched_probe() {
                return Ok(self.receive(m, s));
            }
            tries += 1;
            if tries > SPINS {
                // Wakes at once if a render thread finishes a task.
                match inbox.recv_timeout(pause) {
                    Ok(ev) => return Ok(ev),
                    Err(RecvTimeoutError::Timeout) => pause = (pause * 2).min(WORKER_CAP),
                    Err(RecvTimeoutError::Disconnected) => {
                        return Err(TransportError::Other("the inbox closed".into()));
                    }
                }
            }
        }
    }
}

/// A group leader's side: rank 0 above, its ranks below, all heard through one probe.
pub struct MpiRelay<'a> {
    world: &'a SimpleCommunicator,
}

impl RelayTransport for MpiRelay<'_> {
    fn next_event(
        &mut self,
        timeout: Option<Duration>,
    ) -> Result<Option<RelayEvent>, TransportError> {
        let any = self.world.any_process();
        let Some((msg, status)) = wait_for(|| any.immediate_matched_probe(), WORKER_CAP, timeout)
        else {
            return Ok(None);
        };
        let (bytes, _) = (msg, status).matched_receive_vec::<u8>();
        let peer = status.source_rank() as PeerId;
        let msg = decode(&bytes, status);
        Ok(Some(if peer == 0 {
            RelayEvent::Top(msg.map_err(|e| TransportError::Gone(format!("rank 0 sent {e}")))?)
        } else {
            RelayEvent::Member { peer, msg }
        }))
    }
    fn send_top(&mut self, msg: &Message) -> Result<(), TransportError> {
        self.send_member(0, msg)
    }
    fn send_member(&mut self, peer: PeerId, msg: &Message) -> Result<(), TransportError> {
        let bytes = msg.encode();
        self.world
            .process_at_rank(peer as i32)
            .send_with_tag(&bytes[..], msg.kind() as i32);
        Ok(())
    }
}
