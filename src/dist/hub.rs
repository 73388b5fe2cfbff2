//! The server side shared by the channel-driven transports (local and TCP): connection
//! threads post events to one channel, and the server loop blocks on it.
use super::protocol::Message;
use super::transport::{PeerId, Peers, ServerEvent, Traffic, TransportError};
use std::collections::HashMap;
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender};
use std::time::{Duration, Instant};

/// How the server reaches one peer.
pub trait PeerSender: Send {
    /// Sends a message and returns the bytes it took on the wire.
    fn send(&mut self, msg: &Message) -> Result<usize, TransportError>;
    /// Closes the connection, if there is one.
    fn close(&mut self) {}
}

/// What connection threads post.
pub enum HubEvent<S> {
    Joined {
        peer: PeerId,
        name: String,
        sender: S,
    },
    Message {
        peer: PeerId,
        msg: Message,
        bytes: usize,
    },
    Left {
        peer: PeerId,
        reason: String,
    },
}

/// One event channel and the peers' senders.
pub struct Hub<S> {
    rx: Receiver<HubEvent<S>>,
    peers: HashMap<PeerId, S>,
    traffic: Traffic,
}

impl<S: PeerSender> Hub<S> {
    pub fn new() -> (Self, Sender<HubEvent<S>>) {
        let (tx, rx) = std::sync::mpsc::channel();
        (
            Hub {
                rx,
                peers: HashMap::new(),
                traffic: Traffic::default(),
            },
            tx,
        )
    }

    /// Sends `Quit` to every peer whose arrival is still queued, without blocking.
    pub fn quit_latecomers(&mut self) {
        while let Ok(ev) = self.rx.try_recv() {
            if let HubEvent::Joined { mut sender, .. } = ev {
                let _ = sender.send(&Message::Quit);
                sender.close();
            }
        }
    }
}

/// The channel's events, each peer's sender and the bytes both ways.
impl<S: PeerSender> Peers for Hub<S> {
    /// Blocks on the channel, for at most `timeout` if given; no polling.
    fn next_event(
        &mut self,
        timeout: Option<Duration>,
    ) -> Result<Option<ServerEvent>, TransportError> {
        let gone = || TransportError::Other("every connection thread has ended".into());
        let deadline = timeout.map(|t| Instant::now() + t);
        loop {
            let ev = match deadline {
                None => self.rx.recv().map_err(|_| gone())?,
                Some(d) => match self
                    .rx
                    .recv_timeout(d.saturating_duration_since(Instant::now()))
                {
                    Ok(ev) => ev,
                    Err(RecvTimeoutError::Timeout) => return Ok(None),
                    Err(RecvTimeoutError::Disconnected) => return Err(gone()),
                },
            };
            return Ok(Some(match ev {
                HubEvent::Joined { peer, name, sender } => {
                    self.peers.insert(peer, sender);
                    ServerEvent::Joined { peer, name }
                }
                HubEvent::Message { peer, msg, bytes } => {
                    if !self.peers.contains_key(&peer) {
                        continue; // a dropped peer's last words
                    }
                    self.traffic.received += bytes as u64;
                    ServerEvent::Message { peer, msg }
                }
                HubEvent::Left { peer, reason } => {
                    if self.peers.remove(&peer).is_none() {
                        continue;
                    }
                    ServerEvent::Left { peer, reason }
                }
            }));
        }
    }

    fn send(&mut self, peer: PeerId, msg: &Message) -> Result<(), TransportError> {
        let sender = self
            .peers
            .get_mut(&peer)
            .ok_or_else(|| TransportError::Gone(format!("peer {peer} was dropped")))?;
        let n = sender.send(msg)?;
        self.traffic.sent += n as u64;
        Ok(())
    }

    fn drop_peer(&mut self, peer: PeerId) {
        if let Some(mut s) = self.peers.remove(&peer) {
            s.close();
        }
    }

    fn traffic(&self) -> Traffic {
        self.traffic
    }
}
