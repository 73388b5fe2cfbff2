//! A group leader ([`super::groups`]): to rank 0 it is one worker with its group's threads; to
//! its group it is a server.
//!
//! It forwards `Load` to its ranks and answers `Loaded` with the sum of their threads. Each
//! task from rank 0 is cut into pieces ([`super::pieces`], four per rank), which go out as
//! tasks of the leader's own numbering, every rank kept two pieces ahead; the ranks' results
//! are checked as the server checks them and put together ([`super::assembly`]) into one
//! result for rank 0's task. So rank 0 handles one message per group task and each pixel once
//! per task, whatever the group's size. A pixel's value depends only on (seed, pixel, sample),
//! so the image is the same bytes with or without groups.
//!
//! A rank whose load fails is left out, as rank 0 does; one that sends what it should not
//! is dropped and its pieces go to the others. The leader knows nothing of its transport.
use super::assembly::Assembly;
use super::pieces;
use super::protocol::{Loaded, Message, Task, Traced};
use super::recycle;
use super::transport::{PeerId, TransportError};
use super::validate::check_answer;
use crate::render::Rect;
use std::collections::{BTreeMap, HashMap, VecDeque};
use std::time::Duration;

/// Pieces each rank is kept ahead.
const AHEAD: usize = 2;
/// After `Quit`, how long a leader waits for a result still on its way.
const DRAIN: Duration = Duration::from_secs(2);

/// What a leader hears.
pub enum RelayEvent {
    /// From rank 0.
    Top(Message),
    /// From a rank of its group: a message, or why it could not be read.
    Member {
        peer: PeerId,
        msg: Result<Message, String>,
    },
}

/// A leader's links: to rank 0 and to its ranks.
pub trait RelayTransport {
    /// Blocks until something arrives, or for at most `timeout`: `None` then.
    fn next_event(
        &mut self,
        timeout: Option<Duration>,
    ) -> Result<Option<RelayEvent>, TransportError>;
    fn send_top(&mut self, msg: &Message) -> Result<(), TransportError>;
    fn send_member(&mut self, peer: PeerId, msg: &Message) -> Result<(), TransportError>;
}

/// Why a leader stopped before `Quit`.
#[derive(Debug, thiserror::Error)]
pub enum RelayError {
    /// No rank of the group could load the scene; rank 0 was told why.
    #[error("no rank of the group can render: {0}")]
    Refused(String),
    #[error("every rank of the group is gone: {0}")]
    NoMembers(String),
    #[error("protocol error from rank 0: {0}")]
    Protocol(String),
    #[error("transport: {0}")]
    Transport(#[from] TransportError),
}

/// A piece handed to a rank.
struct Given {
    peer: PeerId,
    /// Rank 0's task it belongs to.
    top: u64,
    task: Task,
}

/// Leads `members` for rank 0 until `Quit`; `name` is how rank 0 will call the group.
pub fn run_relay<R: RelayTransport>(
    t: &mut R,
    members: &[PeerId],
    name: &str,
) -> Result<(), RelayError> {
    let load = loop {
        match next(t)? {
            RelayEvent::Top(Message::Load(l)) => break l,
            RelayEvent::Top(Message::Quit) => return quit(t, members),
            RelayEvent::Top(m) => return Err(unexpected(&m)),
            RelayEvent::Member { .. } => {}
        }
    };
    for &m in members {
        t.send_member(m, &Message::Load(load.clone()))?;
    }
    let mut ready: BTreeMap<PeerId, u32> = BTreeMap::new();
    let mut failed: Vec<String> = Vec::new();
    while ready.len() + failed.len() < members.len() {
        match next(t)? {
            RelayEvent::Member { peer, msg } => match msg {
                Ok(Message::Loaded(l)) if !ready.contains_key(&peer) => {
                    ready.insert(peer, l.threads.max(1));
                }
                Ok(Message::Failed { reason }) => {
                    let _ = t.send_member(peer, &Message::Quit);
                    eprintln!("distray: rank {peer} takes no part: {reason}");
                    failed.push(format!("rank {peer}: {reason}"));
                }
                other => {
                    let why = describe(other);
                    let _ = t.send_member(peer, &Message::Quit);
                    failed.push(format!("rank {peer}: {why}"));
                }
            },
            RelayEvent::Top(Message::Quit) => return quit(t, members),
            RelayEvent::Top(m) => return Err(unexpected(&m)),
        }
    }
    if ready.is_empty() {
        let reason = failed.join("; ");
        t.send_top(&Message::Failed {
            reason: reason.clone(),
        })?;
        while !matches!(next(t)?, RelayEvent::Top(Message::Quit)) {}
        return Err(RelayError::Refused(reason));
    }
    t.send_top(&Message::Loaded(Loaded {
        threads: ready.values().sum(),
        host: format!("{name} ({} ranks)", ready.len()),
    }))?;
    Group {
        ready,
        queue: VecDeque::new(),
        assemblies: HashMap::new(),
        given: HashMap::new(),
        next_id: 1,
    }
    .run(t)
}

/// The group at work.
struct Group {
    /// Ranks that loaded, with their threads.
    ready: BTreeMap<PeerId, u32>,
    /// Pieces not yet handed out: rank 0's task and the rectangle.
    queue: VecDeque<(u64, Rect)>,
    /// Rank 0's tasks being put together, by id.
    assemblies: HashMap<u64, Assembly>,
    /// Pieces handed out, by the leader's own task id.
    given: HashMap<u64, Given>,
    next_id: u64,
}

impl Group {
    fn run<R: RelayTransport>(&mut self, t: &mut R) -> Result<(), RelayError> {
        loop {
            match next(t)? {
                RelayEvent::Top(Message::Trace(task)) => {
                    let n = pieces::count(task.rect, self.ready.len());
                    let rects = pieces::split(task.rect, n);
                    self.queue.extend(rects.iter().map(|&r| (task.id, r)));
                    self.assemblies
                        .insert(task.id, Assembly::new(task, rects.len()));
                    self.fill_all(t)?;
                }
                RelayEvent::Top(Message::Quit) => {
                    let members: Vec<PeerId> = self.ready.keys().copied().collect();
                    quit(t, &members)?;
                    return self.drain(t);
                }
                RelayEvent::Top(m) => return Err(unexpected(&m)),
                RelayEvent::Member { peer, msg } if self.ready.contains_key(&peer) => match msg {
                    Ok(Message::Traced(r)) => match self.accept(&r, peer) {
                        Ok(Some(done)) => {
                            recycle::give_traced(*r);
                            let msg = Message::Traced(Box::new(done));
                            let sent = t.send_top(&msg);
                            if let Message::Traced(done) = msg {
                                recycle::give_traced(*done);
                            }
                            sent?;
                            self.fill(t, peer)?;
                        }
                        Ok(None) => {
                            recycle::give_traced(*r);
                            self.fill(t, peer)?
                        }
                        Err(why) => self.drop_member(t, peer, &why)?,
                    },
                    other => {
                        let why = describe(other);
                        self.drop_member(t, peer, &why)?;
                    }
                },
                // A rank that was left out or dropped: ignored.
                RelayEvent::Member { .. } => {}
            }
        }
    }

    /// After `Quit`: results still on their way (pieces of a task rank 0 gave to another
    /// worker after this group stalled) are received and dropped, so that no rank is left
    /// blocked sending one; a rank silent for [`DRAIN`] is not waited for further.
    fn drain<R: RelayTransport>(&mut self, t: &mut R) -> Result<(), RelayError> {
        while !self.given.is_empty() {
            match t.next_event(Some(DRAIN))? {
                None => return Ok(()),
                Some(RelayEvent::Member {
                    peer,
                    msg: Ok(Message::Traced(r)),
                }) => {
                    self.given.remove(&r.task.id).filter(|g| g.peer == peer);
                }
                Some(_) => {}
            }
        }
        Ok(())
    }

    /// Checks a rank's result and puts it in its task; that task's result once complete.
    fn accept(&mut self, r: &Traced, peer: PeerId) -> Result<Option<Traced>, String> {
        let id = r.task.id;
        let Some(given) = self.given.get(&id).filter(|g| g.peer == peer) else {
            return Err(format!("a result for task {id}, which it was not given"));
        };
        check_answer(&given.task, r)?;
        let given = self.given.remove(&id).expect("checked");
        let asm = self
            .assemblies
            .get_mut(&given.top)
            .expect("a piece's task is being put together");
        let done = asm.put_traced(r);
        if done.is_some() {
            self.assemblies.remove(&given.top);
        }
        Ok(done)
    }

    fn in_flight(&self, peer: PeerId) -> usize {
        self.given.values().filter(|g| g.peer == peer).count()
    }

    /// Tops up one rank to [`AHEAD`] pieces.
    fn fill<R: RelayTransport>(&mut self, t: &mut R, peer: PeerId) -> Result<(), RelayError> {
        while self.in_flight(peer) < AHEAD {
            let Some((top, rect)) = self.queue.pop_front() else {
                return Ok(());
            };
            let samples = self.assemblies[&top].task().samples.clone();
            let task = Task {
                id: self.next_id,
                rect,
                samples,
            };
            self.next_id += 1;
            if let Err(e) = t.send_member(peer, &Message::Trace(task.clone())) {
                self.queue.push_front((top, rect));
                let why = format!("cannot send a task: {e}");
                return self.drop_member(t, peer, &why);
            }
            self.given.insert(task.id, Given { peer, top, task });
        }
        Ok(())
    }

    fn fill_all<R: RelayTransport>(&mut self, t: &mut R) -> Result<(), RelayError> {
        let peers: Vec<PeerId> = self.ready.keys().copied().collect();
        for p in peers {
            if self.ready.contains_key(&p) {
                self.fill(t, p)?;
            }
        }
        Ok(())
    }

    /// A rank that broke the protocol: told to stop, its pieces back at the queue's front.
    fn drop_member<R: RelayTransport>(
        &mut self,
        t: &mut R,
        peer: PeerId,
        why: &str,
    ) -> Result<(), RelayError> {
        eprintln!("distray: rank {peer} dropped: {why}");
        self.ready.remove(&peer);
        let _ = t.send_member(peer, &Message::Quit);
        let mut back: Vec<(u64, Given)> = self.given.extract_if(|_, g| g.peer == peer).collect();
        back.sort_by_key(|(id, _)| std::cmp::Reverse(*id));
        for (_, g) in back {
            self.queue.push_front((g.top, g.task.rect));
        }
        if self.ready.is_empty() {
            return Err(RelayError::NoMembers(format!("rank {peer}: {why}")));
        }
        self.fill_all(t)
    }
}

/// The next event, waiting as long as it takes.
fn next<R: RelayTransport>(t: &mut R) -> Result<RelayEvent, TransportError> {
    loop {
        if let Some(ev) = t.next_event(None)? {
            return Ok(ev);
        }
    }
}

/// Tells every rank to stop.
fn quit<R: RelayTransport>(t: &mut R, members: &[PeerId]) -> Result<(), RelayError> {
    for &m in members {
        let _ = t.send_member(m, &Message::Quit);
    }
    Ok(())
}

fn unexpected(m: &Message) -> RelayError {
    RelayError::Protocol(format!("unexpected {:?} message", m.kind()))
}

fn describe(m: Result<Message, String>) -> String {
    match m {
        Ok(m) => format!("unexpected {:?} message", m.kind()),
        Err(e) => e,
    }
}
