//! The TCP transport: length-prefixed frames over blocking sockets with TCP_NODELAY.
//!
//! The server has an accept thread and one reader thread per connection; they post to the
//! server loop's channel, and the loop writes answers straight to the sockets. Nothing polls
//! and nothing sleeps: every thread blocks in `accept`, `read` or `recv`.
use super::frame::{FrameError, read_message, write_message};
use super::host;
use super::hub::{Hub, HubEvent, PeerSender};
use super::protocol::Message;
use super::transport::{
    PeerId, ServerEvent, ServerTransport, Traffic, TransportError, WorkerEvent, WorkerLink,
};
use std::io::BufReader;
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream, ToSocketAddrs};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender};
use std::time::{Duration, Instant};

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

/// The server's end: a listening socket.
pub struct TcpServer {
    hub: Hub<TcpPeer>,
    addr: SocketAddr,
    stop: Arc<AtomicBool>,
    helper_cpu_ns: Arc<AtomicU64>,
    acceptor: Option<std::thread::JoinHandle<()>>,
}

impl TcpServer {
    /// Listens on `addr` (`HOST:PORT`; port 0 picks a free one). Frames longer than
    /// `max_frame` bytes drop their peer before anything is allocated.
    pub fn bind(addr: &str, max_frame: usize) -> Result<Self, String> {
        let listener =
            TcpListener::bind(addr).map_err(|e| format!("cannot listen on {addr}: {e}"))?;
        let addr = listener
            .local_addr()
            .map_err(|e| format!("cannot listen on {addr}: {e}"))?;
        let (hub, tx) = Hub::new();
        let stop = Arc::new(AtomicBool::new(false));
        let helper_cpu_ns = Arc::new(AtomicU64::new(0));
        let acceptor = {
            let (stop, cpu) = (stop.clone(), helper_cpu_ns.clone());
            std::thread::Builder::new()
                .name("distray-accept".into())
                .spawn(move || accept_loop(listener, tx, max_frame, stop, cpu))
                .map_err(|e| format!("cannot start the accept thread: {e}"))?
        };
        Ok(TcpServer {
            hub,
            addr,
            stop,
            helper_cpu_ns,
            acceptor: Some(acceptor),
        })
    }

    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }
}

fn accept_loop(
    listener: TcpListener,
    tx: Sender<HubEvent<TcpPeer>>,
    max_frame: usize,
    stop: Arc<AtomicBool>,
    cpu: Arc<AtomicU64>,
) {
    let mut next: PeerId = 1;
    for conn in listener.incoming() {
        if stop.load(Ordering::SeqCst) {
            return;
        }
        let stream = match conn {
            Ok(s) => s,
            Err(e) => {
                eprintln!("distray: accept failed: {e}");
                continue;
            }
        };
        let peer = next;
        next += 1;
        let name = stream
            .peer_addr()
            .map_or_else(|_| format!("connection {peer}"), |a| a.to_string());
        let reader = match stream.set_nodelay(true).and_then(|_| stream.try_clone()) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("distray: {name}: {e}");
                continue;
            }
        };
        if tx
            .send(HubEvent::Joined {
                peer,
                name,
                sender: TcpPeer { stream },
            })
            .is_err()
        {
            return;
        }
        let (tx, cpu) = (tx.clone(), cpu.clone());
        let _ = std::thread::Builder::new()
            .name(format!("distray-peer-{peer}"))
            .spawn(move || read_loop(peer, reader, tx, max_frame, cpu));
    }
}

/// Reads one connection's frames and posts them to the server loop.
fn read_loop(
    peer: PeerId,
    stream: TcpStream,
    tx: Sender<HubEvent<TcpPeer>>,
    max_frame: usize,
    cpu: Arc<AtomicU64>,
) {
    let mut r = BufReader::with_capacity(1 << 16, stream);
    let mut last = host::thread_seconds();
    loop {
        let result = read_message(&mut r, max_frame);
        let now = host::thread_seconds();
        cpu.fetch_add(((now - last) * 1e9) as u64, Ordering::Relaxed);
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
    fn name(&self) -> &'static str {
        "tcp"
    }
    fn ranks(&self) -> Option<usize> {
        None
    }
    fn open_membership(&self) -> bool {
        true
    }
    fn next_event(&mut self) -> Result<ServerEvent, TransportError> {
        self.hub.next_event()
    }
    fn send(&mut self, peer: PeerId, msg: &Message) -> Result<(), TransportError> {
        self.hub.send(peer, msg)
    }
    fn drop_peer(&mut self, peer: PeerId) {
        self.hub.drop_peer(peer)
    }
    fn traffic(&self) -> Traffic {
        self.hub.traffic()
    }
    fn finish(&mut self) {
        self.stop_accepting();
        self.hub.quit_latecomers();
    }
    fn helper_cpu_seconds(&self) -> f64 {
        self.helper_cpu_ns.load(Ordering::Relaxed) as f64 * 1e-9
    }
}

impl TcpServer {
    /// Ends the accept thread: sets the flag and wakes it with a connection of our own.
    fn stop_accepting(&mut self) {
        if !self.stop.swap(true, Ordering::SeqCst) {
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
}

impl TcpLink {
    /// Connects to `addr`, retrying for up to `retry` (a server that is still starting); a
    /// reader thread posts the server's messages to `inbox`.
    pub fn connect(
        addr: &str,
        inbox: Sender<WorkerEvent>,
        max_frame: usize,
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
        stream
            .set_nodelay(true)
            .map_err(|e| format!("{addr}: {e}"))?;
        let reader = stream.try_clone().map_err(|e| format!("{addr}: {e}"))?;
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
                    if inbox.send(ev).is_err() || end {
                        return;
                    }
                }
            })
            .map_err(|e| format!("cannot start the reader thread: {e}"))?;
        Ok(TcpLink { stream })
    }
}

impl WorkerLink for TcpLink {
    fn send(&mut self, msg: &Message) -> Result<(), TransportError> {
        write_message(&mut self.stream, msg)?;
        Ok(())
    }
    fn next_event(&mut self, inbox: &Receiver<WorkerEvent>) -> Result<WorkerEvent, TransportError> {
        inbox
            .recv()
            .map_err(|_| TransportError::Gone("the inbox closed".into()))
    }
}

impl Drop for TcpLink {
    fn drop(&mut self) {
        let _ = self.stream.shutdown(Shutdown::Both);
    }
}
