//! The in-process transport: channels between a server loop and worker loops in threads.
//! `distray render` runs on it, so a local render takes the very code path of a distributed
//! one, and tests use it to run several workers in one process.
use super::hub::{Hub, HubEvent, PeerSender};
use super::protocol::Message;
use super::transport::{PeerId, ServerTransport, TransportError, WorkerEvent, WorkerLink};
use std::sync::mpsc::{Receiver, Sender};

impl PeerSender for Sender<WorkerEvent> {
    fn send(&mut self, msg: &Message) -> Result<usize, TransportError> {
        Sender::send(self, WorkerEvent::Server(msg.clone()))
            .map_err(|_| TransportError::Gone("the worker thread has ended".into()))?;
        Ok(msg.encoded_len())
    }
}

/// The server's end.
pub struct LocalServer {
    hub: Hub<Sender<WorkerEvent>>,
    to_hub: Sender<HubEvent<Sender<WorkerEvent>>>,
    next_peer: PeerId,
}

/// A worker's end: its link, and its inbox with a sender for its render threads.
pub struct LocalWorker {
    pub link: LocalLink,
    pub inbox_tx: Sender<WorkerEvent>,
    pub inbox: Receiver<WorkerEvent>,
}

impl LocalServer {
    pub fn new() -> Self {
        let (hub, to_hub) = Hub::new();
        LocalServer {
            hub,
            to_hub,
            next_peer: 1,
        }
    }

    /// Adds a worker; it joins the server when the server next waits for an event, which
    /// may be in the middle of a render.
    pub fn add_worker(&mut self) -> LocalWorker {
        let peer = self.next_peer;
        self.next_peer += 1;
        let (inbox_tx, inbox) = std::sync::mpsc::channel();
        let _ = self.to_hub.send(HubEvent::Joined {
            peer,
            name: format!("thread {peer}"),
            sender: inbox_tx.clone(),
        });
        LocalWorker {
            link: LocalLink {
                peer,
                to_server: self.to_hub.clone(),
            },
            inbox_tx,
            inbox,
        }
    }
}

impl Default for LocalServer {
    fn default() -> Self {
        Self::new()
    }
}

impl ServerTransport for LocalServer {
    type Peers = Hub<Sender<WorkerEvent>>;
    fn name(&self) -> &'static str {
        "local"
    }
    fn ranks(&self) -> Option<usize> {
        Some(1)
    }
    fn open_membership(&self) -> bool {
        false
    }
    fn peers(&mut self) -> &mut Self::Peers {
        &mut self.hub
    }
}

/// A worker's link to the in-process server.
pub struct LocalLink {
    peer: PeerId,
    to_server: Sender<HubEvent<Sender<WorkerEvent>>>,
}

impl WorkerLink for LocalLink {
    fn send(&mut self, msg: &Message) -> Result<(), TransportError> {
        self.to_server
            .send(HubEvent::Message {
                peer: self.peer,
                msg: msg.clone(),
                bytes: msg.encoded_len(),
            })
            .map_err(|_| TransportError::Gone("the server has ended".into()))
    }
}

impl Drop for LocalLink {
    fn drop(&mut self) {
        let _ = self.to_server.send(HubEvent::Left {
            peer: self.peer,
            reason: "the worker thread ended".into(),
        });
    }
}
