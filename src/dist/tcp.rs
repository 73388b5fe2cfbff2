//! The TCP transport: length-prefixed frames over blocking sockets with TCP_NODELAY.
//!
//! The server has an accept thread and one thread per connection. A connection's thread
//! first runs the [`handshake`](super::handshake) (version check and HMAC challenge–response)
//! under a deadline, and only then announces the worker to the server loop and posts its
//! frames to the loop's channel; the loop writes answers straight to the sockets. Nothing
//! polls and nothing sleeps: every thread blocks in `accept`, `read` or `recv`.
//!
//! Hostile peers are bounded: at most [`MAX_PENDING`] connections may be in their
//! handshake at once, a handshake must finish within the peer timeout, and so must every
//! frame once its first byte has arrived (a slowloris peer is dropped, and in any case blocks
//! only its own thread). Writes time out too, so a peer that stops reading cannot block the
//! server loop. A frame's length is checked against the limit before anything is allocated.
//! A worker's reader queues at most [`MAX_QUEUED_CHUNKS`] bytes of file chunks for its main
//! thread, so a server cannot fill the worker's memory with them either.
use super::frame::{
    FrameError, read_frame, read_frame_into, read_message, write_frame, write_message,
    write_message_with,
};
use super::handshake::{MAX_HANDSHAKE_FRAME, ServerHandshake, WorkerHandshake};
use super::hub::{Hub, HubEvent, PeerSender};
use super::protocol::{DEFAULT_MAX_FRAME, Message};
use super::token::Token;
use super::transport::{PeerId, ServerTransport, TransportError, WorkerEvent, WorkerLink};
use crate::os::host;
use std::io::{self, BufRead, BufReader, Read};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream, ToSocketAddrs};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, Sender};
use std::time::{Duration, Instant};

/// Most connections allowed in their handshake at once; more are closed on arrival.
pub const MAX_PENDING: usize = 512;

/// The default peer timeout: for a handshake, and for a frame once it has started.
pub const DEFAULT_PEER_TIMEOUT: Duration = Duration::from_secs(30);

/// How a TCP server or worker treats its peers.
#[derive(Clone, Debug)]
pub struct TcpConfig {
    /// Largest frame accepted, in bytes.
    pub max_frame: usize,
    /// The shared secret; required to listen beyond loopback.
    pub token: Option<Token>,
    /// A handshake, and a frame once started, must complete within this.
    pub peer_timeout: Duration,
}

impl Default for TcpConfig {
    fn default() -> Self {
        TcpConfig {
            max_frame: DEFAULT_MAX_FRAME,
            token: None,
            peer_timeout: DEFAULT_PEER_TIMEOUT,
        }
    }
}

/// A socket read with an optional deadline, applied as the socket's read timeout.
struct Timed {
    stream: TcpStream,
    deadline: Option<Instant>,
    applied: bool,
    /// For the error message.
    timeout: Duration,
}

impl Timed {
    fn new(stream: TcpStream, timeout: Duration) -> Self {
        Timed {
            stream,
            deadline: None,
            applied: false,
            timeout,
        }
    }

    fn expire_in(&mut self, d: Option<Duration>) {
        self.deadline = d.map(|d| Instant::now() + d);
    }
}

impl Read for Timed {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let too_slow = || {
            io::Error::new(
                io::ErrorKind::TimedOut,
                format!(
                    "no complete frame within {:.1} s (a slow or stalled peer)",
                    self.timeout.as_secs_f64()
                ),
            )
        };
        match self.deadline {
            Some(d) => {
                let left = d.saturating_duration_since(Instant::now());
                if left.is_zero() {
                    return Err(too_slow());
                }
                self.stream.set_read_timeout(Some(left))?;
                self.applied = true;
            }
            None if self.applied => {
                self.stream.set_read_timeout(None)?;
                self.applied = false;
            }
            None => {}
        }
        match self.stream.read(buf) {
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                ) =>
            {
                Err(too_slow())
            }
            r => r,
        }
    }
}

/// The write half of a worker's connection.
pub struct TcpPeer {
    stream: TcpStream,
}

impl PeerSender for TcpPeer {
    fn send(&mut self, msg: &Message) -> Result<usize, TransportError> {
        Ok(write_message(&mut self.stream, msg)?)
    }
    fn close(&mut self) {
        let _ = self.stream.shutdown(Shutdown::Both);
    }
}

/// What the connection threads share with the server.
struct Shared {
    stop: AtomicBool,
    helper_cpu_ns: AtomicU64,
    pending: AtomicUsize,
    refused: AtomicU64,
    config: TcpConfig,
}

/// The server's end: a listening socket.
pub struct TcpServer {
    hub: Hub<TcpPeer>,
    addr: SocketAddr,
    shared: Arc<Shared>,
    acceptor: Option<std::thread::JoinHandle<()>>,
}

impl TcpServer {
    /// Listens on `addr` (`HOST:PORT`; port 0 picks a free one). Beyond loopback a token is
    /// required: without one anyone who reaches the port could join the render.
    pub fn bind(addr: &str, config: TcpConfig) -> Result<Self, String> {
        let listener =
            TcpListener::bind(addr).map_err(|e| format!("cannot listen on {addr}: {e}"))?;
        let local = listener
            .local_addr()
            .map_err(|e| format!("cannot listen on {addr}: {e}"))?;
        if !local.ip().is_loopback() && config.token.is_none() {
            return Err(format!(
                "refusing to listen on {local} without a shared secret: any machine that \
                 reaches the port could join the render. Pass --token-file FILE or set \
                 DISTRAY_TOKEN (and give the workers the same), or listen on 127.0.0.1"
            ));
        }
        let (hub, tx) = Hub::new();
        let shared = Arc::new(Shared {
            stop: AtomicBool::new(false),
            helper_cpu_ns: AtomicU64::new(0),
            pending: AtomicUsize::new(0),
            refused: AtomicU64::new(0),
            config,
        });
        let acceptor = {
            let shared = shared.clone();
            std::thread::Builder::new()
                .name("distray-accept".into())
                .spawn(move || accept_loop(listener, tx, shared))
                .map_err(|e| format!("cannot start the accept thread: {e}"))?
        };
        Ok(TcpServer {
            hub,
            addr: local,
            shared,
            acceptor: Some(acceptor),
        })
    }

    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }
}

fn accept_loop(listener: TcpListener, tx: Sender<HubEvent<TcpPeer>>, shared: Arc<Shared>) {
    let mut next: PeerId = 1;
    for conn in listener.incoming() {
        if shared.stop.load(Ordering::SeqCst) {
            return;
        }
        let stream = match conn {
            Ok(s) => s,
            Err(e) => {
                eprintln!("distray: accept failed: {e}");
                continue;
            }
        };
        let name = stream
            .peer_addr()
            .map_or_else(|_| format!("connection {next}"), |a| a.to_string());
        if shared.pending.fetch_add(1, Ordering::SeqCst) >= MAX_PENDING {
            shared.pending.fetch_sub(1, Ordering::SeqCst);
            shared.refused.fetch_add(1, Ordering::Relaxed);
            eprintln!(
                "distray: {name}: closed at once: {MAX_PENDING} connections are already in their handshake"
            );
            continue;
        }
        let peer = next;
        next += 1;
        let (tx, shared) = (tx.clone(), shared.clone());
        let spawned = std::thread::Builder::new()
            .name(format!("distray-peer-{peer}"))
            .stack_size(256 << 10)
            .spawn(move || connection(peer, name, stream, tx, shared));
        if let Err(e) = spawned {
            eprintln!("distray: cannot start a connection thread: {e}");
        }
    }
}

/// One connection: the handshake, then its frames to the server loop.
fn connection(
    peer: PeerId,
    name: String,
    stream: TcpStream,
    tx: Sender<HubEvent<TcpPeer>>,
    shared: Arc<Shared>,
) {
    let cfg = &shared.config;
    let start = host::thread_seconds();
    let setup = stream
        .set_nodelay(true)
        .and_then(|_| stream.set_write_timeout(Some(cfg.peer_timeout)))
        .and_then(|_| stream.try_clone());
    let shaken = setup.map_err(|e| e.to_string()).and_then(|reader| {
        let mut reader = Timed::new(reader, cfg.peer_timeout);
        reader.expire_in(Some(cfg.peer_timeout));
        let mut writer = &stream;
        server_handshake(&mut reader, &mut writer, cfg.token.as_ref())?;
        reader.expire_in(None);
        Ok(reader)
    });
    shared.pending.fetch_sub(1, Ordering::SeqCst);
    let cpu = &shared.helper_cpu_ns;
    cpu.fetch_add(
        ((host::thread_seconds() - start) * 1e9) as u64,
        Ordering::Relaxed,
    );
    let reader = match shaken {
        Ok(r) => r,
        Err(why) => {
            shared.refused.fetch_add(1, Ordering::Relaxed);
            eprintln!("distray: connection from {name} refused: {why}");
            let _ = stream.shutdown(Shutdown::Both);
            return;
        }
    };
    let sender = TcpPeer { stream };
    if tx.send(HubEvent::Joined { peer, name, sender }).is_err() {
        return;
    }
    read_loop(peer, reader, &tx, &shared);
}

/// The server's side of the handshake, over frames.
fn server_handshake(
    r: &mut Timed,
    w: &mut impl io::Write,
    token: Option<&Token>,
) -> Result<(), String> {
    let (hs, hello) = ServerHandshake::start(token).map_err(|e| e.to_string())?;
    write_frame(w, &hello).map_err(|e| format!("cannot send the handshake: {e}"))?;
    let reply = read_frame(r, MAX_HANDSHAKE_FRAME).map_err(|e| match e {
        FrameError::Closed => "it closed the connection during the handshake".to_string(),
        e => format!("bad handshake: {e}"),
    })?;
    match hs.on_reply(&reply) {
        Ok(accept) => write_frame(w, &accept)
            .map(|_| ())
            .map_err(|e| format!("cannot send the handshake: {e}")),
        Err((e, refuse)) => {
            let _ = write_frame(w, &refuse);
            Err(e.to_string())
        }
    }
}

/// Reads one connection's frames and posts them to the server loop. Between frames it may
/// wait as long as the worker computes; once a frame has started, it must end in time.
fn read_loop(peer: PeerId, reader: Timed, tx: &Sender<HubEvent<TcpPeer>>, shared: &Shared) {
    let cfg = &shared.config;
    let mut r = BufReader::with_capacity(1 << 16, reader);
    let mut last = host::thread_seconds();
    // The frame buffer, kept from frame to frame (at most the largest frame this peer sent).
    let mut frame = Vec::new();
    loop {
        r.get_mut().expire_in(None);
        let started = loop {
            match r.fill_buf() {
                Ok([]) => break Err(FrameError::Closed),
                Ok(_) => break Ok(()),
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => break Err(FrameError::Io(e)),
            }
        };
        r.get_mut().expire_in(Some(cfg.peer_timeout));
        let result = started
            .and_then(|_| read_frame_into(&mut r, cfg.max_frame, &mut frame))
            .and_then(|_| Ok((Message::decode(&frame)?, frame.len() + 4)));
        let now = host::thread_seconds();
        shared
            .helper_cpu_ns
            .fetch_add(((now - last) * 1e9) as u64, Ordering::Relaxed);
        last = now;
        let ev = match result {
            Ok((msg, bytes)) => HubEvent::Message { peer, msg, bytes },
            Err(FrameError::Closed) => HubEvent::Left {
                peer,
                reason: "it closed the connection".into(),
            },
            Err(e) => HubEvent::Left {
                peer,
                reason: format!("bad frame: {e}"),
            },
        };
        let end = matches!(ev, HubEvent::Left { .. });
        if tx.send(ev).is_err() || end {
            return;
        }
    }
}

impl ServerTransport for TcpServer {
    type Peers = Hub<TcpPeer>;
    fn name(&self) -> &'static str {
        "tcp"
    }
    fn ranks(&self) -> Option<usize> {
        None
    }
    fn open_membership(&self) -> bool {
        true
    }
    fn peers(&mut self) -> &mut Self::Peers {
        &mut self.hub
    }
    fn finish(&mut self) {
        self.stop_accepting();
        self.hub.quit_latecomers();
    }
    fn helper_cpu_seconds(&self) -> f64 {
        self.shared.helper_cpu_ns.load(Ordering::Relaxed) as f64 * 1e-9
    }
    fn refused_connections(&self) -> u64 {
        self.shared.refused.load(Ordering::Relaxed)
    }
}

impl TcpServer {
    /// Ends the accept thread: sets the flag and wakes it with a connection of our own.
    fn stop_accepting(&mut self) {
        if !self.shared.stop.swap(true, Ordering::SeqCst) {
            let woke = TcpStream::connect_timeout(&self.addr, Duration::from_secs(1)).is_ok();
            // Once it has ended, every connection it accepted is in the hub's queue.
            if let (true, Some(t)) = (woke, self.acceptor.take()) {
                let _ = t.join();
            }
        }
    }
}

impl Drop for TcpServer {
    fn drop(&mut self) {
        self.stop_accepting();
    }
}

/// A worker's connection to the server.
pub struct TcpLink {
    stream: TcpStream,
    chunks: Arc<ChunkGate>,
    /// The frame being sent, kept from message to message so that a large result is encoded
    /// into pages already mapped.
    out: Vec<u8>,
}

/// Most bytes of file chunks that the reader thread queues for the worker's main thread.
pub const MAX_QUEUED_CHUNKS: usize = 16 << 20;

/// Bytes of file chunks read from the server and not yet taken by the worker's main thread.
/// The reader thread stops reading while they exceed [`MAX_QUEUED_CHUNKS`] (one chunk is
/// always let through), so a server that sends chunks faster than the worker stores them is
/// held back by TCP instead of filling the worker's memory.
#[derive(Default)]
struct ChunkGate {
    /// Bytes queued, and whether the link is closed.
    state: std::sync::Mutex<(usize, bool)>,
    freed: std::sync::Condvar,
}

impl ChunkGate {
    fn lock(&self) -> std::sync::MutexGuard<'_, (usize, bool)> {
        self.state
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// Waits for room for `n` bytes and takes it; false once the link is closed.
    fn admit(&self, n: usize) -> bool {
        let mut s = self.lock();
        while !s.1 && s.0 > 0 && s.0 + n > MAX_QUEUED_CHUNKS {
            s = self
                .freed
                .wait(s)
                .unwrap_or_else(std::sync::PoisonError::into_inner);
        }
        s.0 += n;
        !s.1
    }

    fn release(&self, n: usize) {
        let mut s = self.lock();
        s.0 = s.0.saturating_sub(n);
        self.freed.notify_all();
    }

    fn close(&self) {
        self.lock().1 = true;
        self.freed.notify_all();
    }
}

/// The bytes a message holds for the [`ChunkGate`].
fn chunk_bytes(ev: &WorkerEvent) -> usize {
    match ev {
        WorkerEvent::Server(Message::FileChunk(c)) => c.bytes.len(),
        _ => 0,
    }
}

impl TcpLink {
    /// Connects to `addr`, retrying for up to `retry` (a server that is still starting), and
    /// runs the handshake; then a reader thread posts the server's messages to `inbox`.
    pub fn connect(
        addr: &str,
        inbox: Sender<WorkerEvent>,
        config: &TcpConfig,
        retry: Duration,
    ) -> Result<Self, String> {
        let deadline = Instant::now() + retry;
        let stream = loop {
            let attempt = addr
                .to_socket_addrs()
                .map_err(|e| format!("cannot resolve {addr}: {e}"))?
                .next()
                .ok_or_else(|| format!("{addr} resolves to no address"))
                .and_then(|a| {
                    TcpStream::connect(a).map_err(|e| format!("cannot connect to {addr}: {e}"))
                });
            match attempt {
                Ok(s) => break s,
                Err(e) if Instant::now() >= deadline => return Err(e),
                // Only while connecting, never while rendering: wait for the server to start.
                Err(_) => std::thread::sleep(Duration::from_millis(200)),
            }
        };
        // No write timeout here: a server that stops reading for a while (suspended, or
        // writing a checkpoint) must not make its workers give up.
        let reader = stream
            .set_nodelay(true)
            .and_then(|_| stream.try_clone())
            .map_err(|e| format!("{addr}: {e}"))?;
        let mut reader = Timed::new(reader, config.peer_timeout);
        reader.expire_in(Some(config.peer_timeout));
        worker_handshake(&mut reader, &mut &stream, config.token.as_ref())
            .map_err(|e| format!("{addr}: {e}"))?;
        reader.expire_in(None);
        let max_frame = config.max_frame;
        let chunks = Arc::new(ChunkGate::default());
        let gate = chunks.clone();
        std::thread::Builder::new()
            .name("distray-server-reader".into())
            .spawn(move || {
                let mut r = BufReader::with_capacity(1 << 16, reader);
                loop {
                    let ev = match read_message(&mut r, max_frame) {
                        Ok((m, _)) => WorkerEvent::Server(m),
                        Err(FrameError::Closed) => {
                            WorkerEvent::ServerGone("the server closed the connection".into())
                        }
                        Err(e) => {
                            WorkerEvent::ServerGone(format!("bad frame from the server: {e}"))
                        }
                    };
                    let end = matches!(ev, WorkerEvent::ServerGone(_));
                    if !gate.admit(chunk_bytes(&ev)) || inbox.send(ev).is_err() || end {
                        return;
                    }
                }
            })
            .map_err(|e| format!("cannot start the reader thread: {e}"))?;
        Ok(TcpLink {
            stream,
            chunks,
            out: Vec::new(),
        })
    }
}

/// The worker's side of the handshake, over frames.
fn worker_handshake(
    r: &mut Timed,
    w: &mut impl io::Write,
    token: Option<&Token>,
) -> Result<(), String> {
    let frame = |r: &mut Timed| {
        read_frame(r, MAX_HANDSHAKE_FRAME).map_err(|e| match e {
            FrameError::Closed => {
                "the server closed the connection during the handshake".to_string()
            }
            e => format!("bad handshake from the server: {e}"),
        })
    };
    let hello = frame(r)?;
    let (hs, reply) = match WorkerHandshake::on_hello(token, &hello) {
        Ok(x) => x,
        Err(e) => {
            // Tell the server our version, so that it logs the mismatch too.
            let _ = write_frame(w, &WorkerHandshake::reply_anyway());
            return Err(e.to_string());
        }
    };
    write_frame(w, &reply).map_err(|e| format!("cannot send the handshake: {e}"))?;
    hs.on_answer(&frame(r)?).map_err(|e| e.to_string())
}

impl WorkerLink for TcpLink {
    fn send(&mut self, msg: &Message) -> Result<(), TransportError> {
        write_message_with(&mut self.stream, msg, &mut self.out)?;
        Ok(())
    }

    /// The inbox's next event, freeing its room in the [`ChunkGate`] if it is a chunk.
    fn next_event(&mut self, inbox: &Receiver<WorkerEvent>) -> Result<WorkerEvent, TransportError> {
        let ev = inbox
            .recv()
            .map_err(|_| TransportError::Gone("the inbox closed".into()))?;
        self.chunks.release(chunk_bytes(&ev));
        Ok(ev)
    }
}

impl Drop for TcpLink {
    fn drop(&mut self) {
        self.chunks.close();
        let _ = self.stream.shutdown(Shutdown::Both);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_chunk_gate_holds_the_reader_back_until_chunks_are_taken() {
        let gate = Arc::new(ChunkGate::default());
        // One chunk larger than the limit is let through alone.
        assert!(gate.admit(MAX_QUEUED_CHUNKS + 1));
        gate.release(MAX_QUEUED_CHUNKS + 1);
        assert!(gate.admit(MAX_QUEUED_CHUNKS - 10));
        let (tx, rx) = std::sync::mpsc::channel();
        let g = gate.clone();
        let reader = std::thread::spawn(move || {
            let admitted = g.admit(11);
            tx.send(admitted).unwrap();
            g.admit(MAX_QUEUED_CHUNKS)
        });
        assert!(
            rx.recv_timeout(Duration::from_millis(200)).is_err(),
            "admitted past the limit"
        );
        gate.release(MAX_QUEUED_CHUNKS - 10);
        assert!(rx.recv_timeout(Duration::from_secs(10)).unwrap());
        // Waiting again; closing the link wakes it with `false`.
        std::thread::sleep(Duration::from_millis(50));
        gate.close();
        assert!(!reader.join().unwrap());
    }
}
