//! The server loop, written once for every transport.
//!
//! It answers each new worker with `Load`, keeps every ready worker two tasks ahead (each task
//! its threads' worth of work, which the worker cuts up for them), checks each `Traced` against what that worker was given, adds it to
//! the film and sends `Quit` to everyone when the frame is done. It blocks in
//! [`Peers::next_event`] between events and does nothing else, so its CPU cost is the
//! cost of the messages.
pub use super::checkpoint::CheckpointPlan;
use super::checkpoint::{Checkpoint, CheckpointError, Checkpointer, Written};
use super::passes::{PassRecord, StopRule};
use super::peer::{InFlight, Peer};
use super::protocol::{Load, Message, Traced};
use super::recycle;
use super::report::{DistReport, TaskRecord, WorkerStats};
use super::schedule::{Crew, Scheduler};
use super::start::{Before, Start};
pub use super::timeout::MIN_TASK_TIMEOUT;
use super::timeout::TaskTimeout;
use super::transport::{PeerId, Peers, ServerEvent, ServerTransport};
use super::upload;
pub use super::validate::MAX_WORKER_THREADS;
use super::validate::{check_loaded, check_traced};
use crate::integrator::IntegratorKind;
use crate::os::alloc::{self, OutOfMemory};
use crate::os::host;
use crate::render::Film;
use crate::render::film::estimated_rel_mse;
use crate::render::film::{LiveScale, SpreadMerge};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Why a render could not finish.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    #[error("no worker is left to render{}", list(.0))]
    NoWorkers(Vec<String>),
    /// No worker was connected for `--worker-wait`.
    #[error("no worker for {:.0} s (--worker-wait); {}", .seconds, match .checkpoint {
        Some(p) => format!("the checkpoint {} holds the render, resume it with --resume {}", p.display(), p.display()),
        None => "the render is lost (checkpoints are off)".to_string(),
    })]
    WorkerWait {
        seconds: f64,
        checkpoint: Option<PathBuf>,
    },
    #[error("transport: {0}")]
    Transport(#[from] super::transport::TransportError),
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    /// The film (or the done flags for checkpoints) did not fit in memory.
    #[error(transparent)]
    OutOfMemory(#[from] OutOfMemory),
    /// Asked to stop (SIGUSR1, SIGTERM): the checkpoint at `path` holds the progress.
    #[error("stopped by a signal; the checkpoint {} holds the render, resume it with --resume {}", .path.display(), .path.display())]
    Interrupted { path: PathBuf, share_done: f64 },
}

fn list(failures: &[String]) -> String {
    if failures.is_empty() {
        String::new()
    } else {
        format!(":\n  {}", failures.join("\n  "))
    }
}

/// How [`serve`] runs and reports.
pub struct ServeOptions<'a> {
    /// No task is handed out before this many workers are ready (1: start with the first).
    pub start_with: usize,
    /// When to stop: after all samples in one pass, or progressively.
    pub stop: StopRule,
    /// Called with the camera samples of each result, and the estimated relMSE over the
    /// pixels finished so far in the current pass.
    pub progress: &'a dyn Fn(u64, f64),
    /// Called after each pass.
    pub on_pass: &'a dyn Fn(&PassRecord),
    /// Write checkpoints, and maybe resume from one.
    pub checkpoint: Option<CheckpointPlan<'a>>,
    /// A worker that holds tasks and sends nothing for this long is stalled and its tasks are
    /// reassigned; `None`: ten median task times, at least [`MIN_TASK_TIMEOUT`].
    pub task_timeout: Option<Duration>,
    /// With no worker connected for this long, stop (with a checkpoint if there are any);
    /// `None`: wait for ever. Only where workers can join (TCP).
    pub worker_wait: Option<Duration>,
    /// Answer a worker's `Fetch` with the files of `Load`, read under this folder (`serve
    /// --root`; see [`super::upload`]); `None`: a worker that asks is dropped.
    pub send_files: Option<crate::os::Root>,
}

impl<'a> ServeOptions<'a> {
    /// One pass of all samples, starting with the first worker, reporting nothing.
    pub fn quiet() -> Self {
        ServeOptions::plain(&|_, _| {})
    }

    /// One pass of all samples, starting with the first worker, reporting to `progress`.
    pub fn plain(progress: &'a dyn Fn(u64, f64)) -> Self {
        ServeOptions {
            start_with: 1,
            stop: StopRule::default(),
            progress,
            on_pass: &|_| {},
            checkpoint: None,
            task_timeout: None,
            worker_wait: None,
            send_files: None,
        }
    }
}

/// The server's state for one frame.
struct Server<'a, T: ServerTransport> {
    transport: &'a mut T,
    load: &'a Load,
    sched: Scheduler,
    peers: BTreeMap<PeerId, Peer>,
    film: Film,
    report: DistReport,
    first_ready: Option<Instant>,
    opts: &'a ServeOptions<'a>,
    /// Samples per pixel at the end of each pass, and the current pass.
    pass_ends: Vec<u32>,
    pass: usize,
    /// Σ over the pixels finished in this pass of Var/(mean² + ε), summed over channels, and
    /// their count: the live estimate.
    live_rel: f64,
    live_pixels: u64,
    /// Stats of peers that are gone, kept for the report.
    departed: Vec<WorkerStats>,
    /// Render threads over the ready peers.
    threads: u32,
    /// Ready peers, and how many to wait for before the first task.
    ready: usize,
    /// With checkpoints: the pixels done in this pass.
    done: Vec<bool>,
    checkpointer: Option<Checkpointer<'a>>,
    before: Before,
    task_timeout: TaskTimeout,
    /// Since when no worker has been connected.
    empty_since: Option<Instant>,
}

/// Renders the frame described by `load` on whatever workers the transport brings, in one
/// pass or progressively (`opts.stop`), reporting through `opts`.
pub fn serve<T: ServerTransport>(
    transport: &mut T,
    load: &Load,
    opts: &ServeOptions<'_>,
) -> Result<(Film, DistReport), ServeError> {
    let start = Instant::now();
    let cpu_start = host::thread_seconds();
    let s = &load.settings;
    let pass_ends = opts.stop.pass_ends(s.spp);
    let from = Start::new(s, &pass_ends, opts.checkpoint.as_ref())?;
    let mut server = Server {
        sched: from.sched,
        pass_ends,
        pass: from.pass,
        live_rel: 0.0,
        live_pixels: 0,
        film: from.film,
        report: DistReport {
            transport: transport.name().into(),
            rays: from.before.rays,
            nan_samples: from.before.nan_samples,
            tasks: from.before.tasks,
            ..DistReport::default()
        },
        transport,
        load,
        peers: BTreeMap::new(),
        first_ready: None,
        opts,
        departed: Vec::new(),
        threads: 0,
        ready: 0,
        done: from.done,
        checkpointer: opts.checkpoint.as_ref().map(Checkpointer::new),
        before: from.before,
        task_timeout: TaskTimeout::new(opts.task_timeout),
        empty_since: Some(start),
    };
    let result = server.run();
    // A background checkpoint must be on disk (or have failed) before the caller goes on:
    // it may remove the checkpoint once the image is written.
    let written = server
        .checkpointer
        .as_mut()
        .map_or(Ok(()), Checkpointer::finish);
    // Everyone is told to stop, whatever the outcome.
    let ids: Vec<PeerId> = server.peers.keys().copied().collect();
    for id in ids {
        let _ = server.transport.peers().send(id, &Message::Quit);
    }
    server.transport.finish();
    result?;
    written?;
    let end = Instant::now();
    let first = server.first_ready.unwrap_or(start);
    let mut report = server.report;
    report.seconds = (end - first).as_secs_f64() + server.before.seconds;
    report.wait_seconds = (first - start).as_secs_f64();
    for (_, p) in std::mem::take(&mut server.peers) {
        server.departed.push(p.finish_stats(first, end));
    }
    server.departed.sort_by(|a, b| a.name.cmp(&b.name));
    // As the doc says: the threads of the workers that took part (did a task).
    report.threads = (server.departed.iter())
        .filter(|w| w.tasks > 0)
        .map(|w| w.threads as usize)
        .sum();
    report.workers = server.departed;
    let took_part = report.workers.iter().filter(|w| w.tasks > 0).count();
    report.ranks = server.transport.ranks().unwrap_or(1 + took_part);
    let traffic = server.transport.peers().traffic();
    report.bytes_sent = traffic.sent;
    report.bytes_received = traffic.received;
    report.server_cpu_seconds =
        host::thread_seconds() - cpu_start + server.transport.helper_cpu_seconds();
    report.refused_connections = server.transport.refused_connections();
    report.server_peak_rss_bytes = host::peak_rss_bytes();
    Ok((server.film, report))
}

impl<T: ServerTransport> Server<'_, T> {
    fn in_flight(&self) -> usize {
        self.peers.values().map(|p| p.in_flight.len()).sum()
    }

    fn run(&mut self) -> Result<(), ServeError> {
        let mut waiting_said = false;
        loop {
            if self.draining() && self.in_flight() == 0 {
                // Every task handed out is back: the final checkpoint, then stop.
                let Written { path, share_done } = self.write_checkpoint()?.expect("draining");
                return Err(ServeError::Interrupted { path, share_done });
            }
            if self.sched.is_empty() && self.in_flight() == 0 && self.end_pass() {
                return Ok(());
            }
            if self.peers.is_empty() && !waiting_said && self.transport.open_membership() {
                eprintln!("distray: waiting for workers");
                waiting_said = true;
            }
            let wake = self.wake_in();
            match self.transport.peers().next_event(wake)? {
                None => {}
                Some(ServerEvent::Joined { peer, name }) => {
                    waiting_said = false;
                    self.empty_since = None;
                    self.peers.insert(peer, Peer::new(name));
                    if let Err(e) = self
                        .transport
                        .peers()
                        .send(peer, &Message::Load(Box::new(self.load.clone())))
                    {
                        self.drop_peer(peer, &format!("cannot send Load: {e}"));
                    }
                }
                Some(ServerEvent::Left { peer, reason }) => self.lost(peer, &reason),
                Some(ServerEvent::Message { peer, msg }) => self.on_message(peer, msg),
            }
            self.find_stalls();
            self.check_worker_wait()?;
            let first_ready = self.first_ready;
            self.with_checkpointer(|c, snapshot| c.after_event(first_ready, snapshot))?;
            if self.peers.is_empty() && !self.transport.open_membership() {
                return Err(ServeError::NoWorkers(self.report.dropped_workers.clone()));
            }
        }
    }

    /// How long the loop may block: until the first stall, the end of `--worker-wait`, a due
    /// checkpoint or the next look at the signal flag, whichever comes first; `None` if
    /// nothing is timed.
    fn wake_in(&self) -> Option<Duration> {
        let now = Instant::now();
        let mut at: Option<Instant> = None;
        let mut upto = |t: Instant| at = Some(at.map_or(t, |a| a.min(t)));
        for p in self.peers.values() {
            if !p.stalled && !p.in_flight.is_empty() {
                upto(p.last_heard + self.task_timeout.get());
            }
        }
        if let (Some(since), Some(wait)) = (self.empty_since, self.opts.worker_wait)
            && self.transport.open_membership()
        {
            upto(since + wait);
        }
        if let Some(c) = &self.checkpointer {
            upto(c.wake_at(now));
        }
        at.map(|t| t.saturating_duration_since(now))
    }

    /// Workers that hold tasks and have said nothing for the task timeout: their tasks go
    /// back to the queue, and a result that still comes for one is late and ignored.
    fn find_stalls(&mut self) {
        let now = Instant::now();
        let timeout = self.task_timeout.get();
        let mut any = false;
        for p in self.peers.values_mut() {
            if p.stalled || p.in_flight.is_empty() || now < p.last_heard + timeout {
                continue;
            }
            eprintln!(
                "distray: worker {}: no answer for {:.1} s with {} tasks in flight; they go to other workers",
                p.name,
                (now - p.last_heard).as_secs_f64(),
                p.in_flight.len()
            );
            p.stalled = true;
            self.report.stalled_workers.push(p.name.clone());
            for (id, InFlight { task, .. }) in p.in_flight.drain() {
                p.taken.insert(id);
                self.report.requeued_tasks += 1;
                self.sched.requeue(task);
            }
            any = true;
        }
        if any {
            self.fill_all();
        }
    }

    /// With no worker connected for `--worker-wait`: a checkpoint, and an error.
    fn check_worker_wait(&mut self) -> Result<(), ServeError> {
        if !self.peers.is_empty() {
            self.empty_since = None;
            return Ok(());
        }
        let since = *self.empty_since.get_or_insert_with(Instant::now);
        let Some(wait) = self.opts.worker_wait else {
            return Ok(());
        };
        if !self.transport.open_membership() || since.elapsed() < wait {
            return Ok(());
        }
        let checkpoint = self.write_checkpoint()?.map(|w| w.path);
        Err(ServeError::WorkerWait {
            seconds: wait.as_secs_f64(),
            checkpoint,
        })
    }

    /// Stopping on a signal: no new tasks, waiting for those in flight.
    fn draining(&self) -> bool {
        self.checkpointer
            .as_ref()
            .is_some_and(Checkpointer::draining)
    }

    /// Runs `f` on the checkpointer, if there is one, with the render's snapshot at hand.
    fn with_checkpointer<R>(
        &mut self,
        f: impl FnOnce(
            &mut Checkpointer<'_>,
            &dyn Fn(Option<Checkpoint>) -> Result<Checkpoint, CheckpointError>,
        ) -> Result<R, CheckpointError>,
    ) -> Result<Option<R>, ServeError> {
        let Some(mut c) = self.checkpointer.take() else {
            return Ok(None);
        };
        let (load, path) = (c.plan().load, c.plan().path.clone());
        let done = f(&mut c, &|spare| self.snapshot(load, &path, spare));
        self.checkpointer = Some(c);
        Ok(Some(done?))
    }

    /// Writes the checkpoint now, if there are checkpoints, after any background one.
    fn write_checkpoint(&mut self) -> Result<Option<Written>, ServeError> {
        self.with_checkpointer(|c, snapshot| c.write_now(snapshot))
    }

    /// The render's state as a checkpoint of `load` (a copy of the film: the render goes on),
    /// in the buffers of `spare`, an earlier snapshot, when it has them.
    fn snapshot(
        &self,
        load: &Load,
        path: &std::path::Path,
        spare: Option<Checkpoint>,
    ) -> Result<Checkpoint, CheckpointError> {
        let seconds = self.first_ready.map_or(0.0, |t| t.elapsed().as_secs_f64());
        let oom = |source| CheckpointError::OutOfMemory {
            path: path.to_path_buf(),
            source,
        };
        let (film, done) = match spare {
            Some(mut s)
                if s.film.pixels.len() == self.film.pixels.len()
                    && s.done.len() == self.done.len() =>
            {
                s.film.pixels.copy_from_slice(&self.film.pixels);
                s.film.width = self.film.width;
                s.film.height = self.film.height;
                s.done.copy_from_slice(&self.done);
                (s.film, s.done)
            }
            _ => {
                let film = self.film.try_clone().map_err(oom)?;
                let mut done = alloc::try_with_capacity(self.done.len(), || {
                    format!("a copy of {} pixels' done flags", self.done.len())
                })
                .map_err(oom)?;
                done.extend_from_slice(&self.done);
                (film, done)
            }
        };
        Ok(Checkpoint {
            load: load.clone(),
            pass_ends: self.pass_ends.clone(),
            pass: self.pass as u32,
            done,
            film,
            rays: self.report.rays,
            nan_samples: self.report.nan_samples,
            tasks: self.report.tasks,
            seconds: self.before.seconds + seconds,
        })
    }

    /// How this pass's spreads join the film's: a Whitted pass after the first is measured
    /// against the earlier passes by batch means (its stratified samples' own spread only
    /// bounds their variance from above); everything else adds.
    fn spread_merge(&self) -> SpreadMerge {
        if self.pass == 0 || self.load.settings.integrator != IntegratorKind::Whitted {
            return SpreadMerge::Add;
        }
        let earlier = self.pass_ends[self.pass - 1];
        SpreadMerge::PassAgainstEarlier {
            earlier,
            len: self.pass_ends[self.pass] - earlier,
        }
    }

    /// Records the pass just finished; true when the render stops there, else starts the
    /// next pass.
    fn end_pass(&mut self) -> bool {
        let spp_done = self.pass_ends[self.pass];
        let seconds = self.first_ready.map_or(0.0, |t| t.elapsed().as_secs_f64());
        let record = PassRecord {
            spp: spp_done,
            seconds,
            est_rel_mse: estimated_rel_mse(&self.film, spp_done),
        };
        self.report.passes.push(record);
        (self.opts.on_pass)(&record);
        let spp = *self.pass_ends.last().expect("at least one pass");
        if let Some(why) = self
            .opts
            .stop
            .stop_after(spp_done, spp, record.est_rel_mse, seconds)
        {
            self.report.spp = spp_done;
            self.report.stopped_by = why;
            self.report.est_rel_mse = record.est_rel_mse;
            return true;
        }
        self.pass += 1;
        self.done.iter_mut().for_each(|d| *d = false);
        self.live_rel = 0.0;
        self.live_pixels = 0;
        self.sched.next_pass(spp_done..self.pass_ends[self.pass]);
        self.fill_all();
        false
    }

    fn on_message(&mut self, peer: PeerId, msg: Message) {
        let Some(p) = self.peers.get_mut(&peer) else {
            return;
        };
        p.last_heard = Instant::now();
        match msg {
            Message::Loaded(l) if p.ready_at.is_none() => {
                if let Err(why) = check_loaded(&l) {
                    return self.drop_peer(peer, &why);
                }
                let now = Instant::now();
                p.ready_at = Some(now);
                p.threads = l.threads;
                p.name = format!("{} ({})", l.host, p.name);
                self.threads += l.threads;
                self.ready += 1;
                if self.ready >= self.opts.start_with.max(1) && self.first_ready.is_none() {
                    self.first_ready = Some(now);
                    self.fill_all();
                } else {
                    self.fill(peer);
                }
            }
            Message::Traced(t) if p.taken.remove(&t.task.id) => {
                // It stalled, and this task went to another worker: not merged twice.
                eprintln!(
                    "distray: worker {}: late result for task {} ignored (it was reassigned)",
                    p.name, t.task.id
                );
                self.report.late_results += 1;
                p.stalled = false;
                self.fill(peer);
            }
            Message::Traced(t) => {
                if let Err(why) = check_traced(p, &t) {
                    return self.drop_peer(peer, &why);
                }
                let sent = p.in_flight.remove(&t.task.id).expect("checked").sent;
                p.returned.insert(t.task.id);
                p.stalled = false;
                let busy = t.stats.busy_seconds.min(sent.elapsed().as_secs_f64());
                self.task_timeout.observe(busy);
                self.accept(peer, &t);
                recycle::give_traced(*t);
                self.fill(peer);
            }
            Message::Failed { reason } => {
                let _ = self.transport.peers().send(peer, &Message::Quit);
                self.drop_peer(peer, &reason);
            }
            msg @ Message::Fetch(_) if p.ready_at.is_none() => self.upload(peer, msg),
            msg @ Message::ChunkAck { .. } => self.upload(peer, msg),
            other => {
                let why = format!("unexpected {:?} message", other.kind());
                self.drop_peer(peer, &why);
            }
        }
    }

    /// A worker's `Fetch` or `ChunkAck`: the next chunks of the files it lacks.
    fn upload(&mut self, peer: PeerId, msg: Message) {
        let Some(p) = self.peers.get_mut(&peer) else {
            return;
        };
        let peers = self.transport.peers();
        let mut send = |m: &Message| peers.send(peer, m).map_err(|e| e.to_string());
        let root = self.opts.send_files.as_ref();
        match upload::on_message(&mut p.upload, root, self.load, &p.name, msg, &mut send) {
            Ok(sent) => {
                self.report.files_sent += sent.files;
                self.report.file_bytes_sent += sent.bytes;
            }
            Err(why) => {
                let reason = format!("dropped by the server: {why}");
                let _ = self
                    .transport
                    .peers()
                    .send(peer, &Message::Failed { reason });
                self.drop_peer(peer, &why);
            }
        }
    }

    fn accept(&mut self, peer: PeerId, t: &Traced) {
        let (rect, spp) = (t.task.rect, t.task.samples.len() as u32);
        // The live estimate over this pass's pixels as they now stand, a progress figure.
        let live = LiveScale::new(self.pass_ends[self.pass]);
        let merge = self.spread_merge();
        self.live_rel += self.film.add_traced(rect, &t.sum, &t.sum_sq, merge, live);
        if !self.done.is_empty() {
            let w = self.film.width as usize;
            for y in rect.y as usize..(rect.y + rect.h) as usize {
                self.done[y * w + rect.x as usize..y * w + (rect.x + rect.w) as usize].fill(true);
            }
        }
        self.live_pixels += rect.pixel_count();
        let p = self.peers.get_mut(&peer).expect("the peer is known");
        self.sched
            .observe(rect.pixel_count(), spp, t.stats.busy_seconds, p.threads);
        p.stats.tasks += 1;
        p.stats.pixels += rect.pixel_count();
        p.stats.rays += t.stats.rays;
        p.stats.busy_seconds += t.stats.busy_seconds;
        self.report.rays += t.stats.rays;
        self.report.nan_samples += t.stats.nan_samples;
        self.report.tasks += 1;
        let done_at = self.first_ready.map_or(0.0, |t| t.elapsed().as_secs_f64());
        self.report.task_log.push(TaskRecord {
            id: t.task.id,
            worker: p.name.clone(),
            x: rect.x,
            y: rect.y,
            w: rect.w,
            h: rect.h,
            samples: spp,
            busy_seconds: t.stats.busy_seconds,
            done_at,
            bytes: t.encoded_len() as u64,
        });
        (self.opts.progress)(
            rect.pixel_count() * spp as u64,
            self.live_rel / (3 * self.live_pixels.max(1)) as f64,
        );
    }

    /// Tops up one ready peer to its target of tasks in flight.
    fn fill(&mut self, peer: PeerId) {
        if self.first_ready.is_none() || self.draining() {
            return;
        }
        let crew = Crew {
            workers: self.ready as u32,
            threads: self.threads,
        };
        loop {
            let Some(p) = self.peers.get_mut(&peer) else {
                return;
            };
            if p.ready_at.is_none() || p.stalled || p.in_flight.len() >= p.target() {
                return;
            }
            let Some(task) = self.sched.next(crew, p.threads) else {
                return;
            };
            let msg = Message::Trace(task.clone());
            let now = Instant::now();
            if p.in_flight.is_empty() {
                // Idle until now: its silence counts from here.
                p.last_heard = now;
            }
            p.in_flight.insert(task.id, InFlight { task, sent: now });
            if let Err(e) = self.transport.peers().send(peer, &msg) {
                self.drop_peer(peer, &format!("cannot send a task: {e}"));
                return;
            }
        }
    }

    /// Tops up every peer: after tasks came back to the queue.
    fn fill_all(&mut self) {
        let ids: Vec<PeerId> = self.peers.keys().copied().collect();
        for id in ids {
            if self.sched.is_empty() {
                return;
            }
            self.fill(id);
        }
    }

    /// A peer that broke the protocol or failed: dropped, with its tasks back in the queue.
    fn drop_peer(&mut self, peer: PeerId, why: &str) {
        self.transport.peers().drop_peer(peer);
        self.lost(peer, why);
    }

    fn lost(&mut self, peer: PeerId, why: &str) {
        let Some(mut p) = self.peers.remove(&peer) else {
            return;
        };
        if p.ready_at.is_some() {
            self.threads -= p.threads;
            self.ready -= 1;
        }
        eprintln!("distray: worker {} dropped: {why}", p.name);
        self.report
            .dropped_workers
            .push(format!("worker {}: {why}", p.name));
        for (_, InFlight { task, .. }) in p.in_flight.drain() {
            self.report.requeued_tasks += 1;
            self.sched.requeue(task);
        }
        let now = Instant::now();
        self.departed
            .push(p.finish_stats(self.first_ready.unwrap_or(now), now));
        self.fill_all();
    }
}

#[cfg(test)]
mod tests;
