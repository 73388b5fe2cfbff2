//! The server loop, written once for every transport.
//!
//! It answers each new worker with `Load`, keeps every ready worker at least two tasks ahead
//! (two per render thread), checks each `Traced` against what that worker was given, adds it to
//! the film and sends `Quit` to everyone when the frame is done. It blocks in
//! [`ServerTransport::next_event`] between events and does nothing else, so its CPU cost is the
//! cost of the messages.
use super::checkpoint::{Checkpoint, CheckpointError};
use super::host;
use super::passes::{PassRecord, StopRule};
use super::protocol::{Load, Message, Task, Traced};
use super::report::{DistReport, TaskRecord, WorkerStats};
use super::schedule::Scheduler;
use super::transport::{PeerId, ServerEvent, ServerTransport};
use crate::integrator::IntegratorKind;
use crate::render::Film;
use crate::render::error::{REL_EPSILON, estimated_rel_mse, mean_and_variance};
use crate::render::film::SpreadMerge;
use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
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
    /// Asked to stop (SIGUSR1, SIGTERM): the checkpoint at `path` holds the progress.
    #[error("stopped by a signal; the checkpoint {} holds the render, resume it with --resume {}", .path.display(), .path.display())]
    Interrupted { path: PathBuf, share_done: f64 },
}

/// Checkpointing of a render (see [`super::checkpoint`]).
pub struct CheckpointPlan<'a> {
    pub path: PathBuf,
    /// How often; `None` only on a signal.
    pub every: Option<Duration>,
    /// The render's `Load` with every file's hash (a local render's own `Load` has none).
    pub load: &'a Load,
    /// Set by a signal handler: write a checkpoint now and stop.
    pub interrupt: &'a AtomicBool,
    /// A checkpoint to go on from, already checked against this render.
    pub resume: Option<Checkpoint>,
    /// Called with each checkpoint's write time in seconds and its size in bytes.
    pub on_write: &'a dyn Fn(f64, u64),
}

fn list(failures: &[String]) -> String {
    if failures.is_empty() {
        String::new()
    } else {
        format!(":\n  {}", failures.join("\n  "))
    }
}

struct Peer {
    name: String,
    threads: u32,
    ready_at: Option<Instant>,
    /// Tasks handed out and not yet back, with when they were sent.
    in_flight: HashMap<u64, (Task, Instant)>,
    stats: WorkerStats,
    /// When it last sent anything, or was given work while it had none.
    last_heard: Instant,
    /// It held tasks and said nothing for the task timeout: they went to others, and it gets
    /// no more until it speaks again.
    stalled: bool,
    /// Tasks taken from it when it stalled: a result for one is late, ignored and counted.
    taken: HashSet<u64>,
    /// Tasks whose results it returned: a second result for one is a protocol violation.
    returned: HashSet<u64>,
}

/// Most render threads a worker may claim; more is a lie that would hand it the frame.
pub const MAX_WORKER_THREADS: u32 = 4096;

/// The task timeout when none is given: this many median task times, and at least
/// [`MIN_TASK_TIMEOUT`].
const TIMEOUT_TASKS: f64 = 10.0;
pub const MIN_TASK_TIMEOUT: Duration = Duration::from_secs(30);

/// How often the server loop wakes, at most, when it has checkpoints to write on a signal
/// and nothing else happens: the signal handler only sets a flag.
const SIGNAL_CHECK: Duration = Duration::from_secs(1);

impl Peer {
    fn target(&self) -> usize {
        (2 * self.threads as usize).max(2)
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
    /// reassigned; `None`: [`TIMEOUT_TASKS`] median task times, at least [`MIN_TASK_TIMEOUT`].
    pub task_timeout: Option<Duration>,
    /// With no worker connected for this long, stop (with a checkpoint if there are any);
    /// `None`: wait for ever. Only where workers can join (TCP).
    pub worker_wait: Option<Duration>,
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
    /// With checkpoints: the pixels done in this pass, and when the next one is due.
    done: Vec<bool>,
    next_checkpoint: Option<Instant>,
    /// Stopping on a signal: no new tasks, waiting for those in flight.
    draining: bool,
    /// A periodic checkpoint being written in the background: (its thread, when it started).
    writing: Option<std::thread::JoinHandle<Result<(u64, f64), CheckpointError>>>,
    /// Render seconds, rays, NaN samples and tasks before a resume.
    before: (f64, u64, u64, u64),
    /// Recent task times (the worker's busy time, capped by the time since it was sent), and
    /// the task timeout they give.
    task_times: Vec<f32>,
    task_times_seen: u64,
    task_timeout: Duration,
    /// Since when no worker has been connected.
    empty_since: Option<Instant>,
}

/// Task times kept for the median.
const TASK_TIMES: usize = 1024;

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
    let resume = opts.checkpoint.as_ref().and_then(|c| c.resume.as_ref());
    let (pass, film, sched, done, before) = match resume {
        Some(ck) => {
            let pass = ck.pass as usize;
            let start = if pass == 0 { 0 } else { pass_ends[pass - 1] };
            (
                pass,
                ck.film.clone(),
                Scheduler::resume(s.width, s.height, start..pass_ends[pass], &ck.done),
                ck.done.clone(),
                (ck.seconds, ck.rays, ck.nan_samples, ck.tasks),
            )
        }
        None => (
            0,
            Film::new(s.width, s.height),
            Scheduler::new(s.width, s.height, 0..pass_ends[0]),
            if opts.checkpoint.is_some() {
                vec![false; s.width as usize * s.height as usize]
            } else {
                Vec::new()
            },
            (0.0, 0, 0, 0),
        ),
    };
    let mut server = Server {
        sched,
        pass_ends,
        pass,
        live_rel: 0.0,
        live_pixels: 0,
        film,
        report: DistReport {
            transport: transport.name().into(),
            rays: before.1,
            nan_samples: before.2,
            tasks: before.3,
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
        done,
        next_checkpoint: None,
        draining: false,
        writing: None,
        before,
        task_times: Vec::new(),
        task_times_seen: 0,
        task_timeout: opts.task_timeout.unwrap_or(MIN_TASK_TIMEOUT),
        empty_since: Some(start),
    };
    let mut result = server.run();
    // A background checkpoint must be on disk (or have failed) before the caller goes on:
    // it may remove the checkpoint once the image is written.
    if let Err(e) = server.finish_write()
        && result.is_ok()
    {
        result = Err(e);
    }
    // Everyone is told to stop, whatever the outcome.
    let ids: Vec<PeerId> = server.peers.keys().copied().collect();
    for id in ids {
        let _ = server.transport.send(id, &Message::Quit);
    }
    server.transport.finish();
    result?;
    let end = Instant::now();
    let first = server.first_ready.unwrap_or(start);
    let mut report = server.report;
    report.seconds = (end - first).as_secs_f64() + server.before.0;
    report.wait_seconds = (first - start).as_secs_f64();
    for (_, p) in std::mem::take(&mut server.peers) {
        server.departed.push(finish_stats(p, first, end));
    }
    server.departed.sort_by(|a, b| a.name.cmp(&b.name));
    report.threads = server.departed.iter().map(|w| w.threads as usize).sum();
    report.workers = server.departed;
    let took_part = report.workers.iter().filter(|w| w.tasks > 0).count();
    report.ranks = server.transport.ranks().unwrap_or(1 + took_part);
    let traffic = server.transport.traffic();
    report.bytes_sent = traffic.sent;
    report.bytes_received = traffic.received;
    report.server_cpu_seconds =
        host::thread_seconds() - cpu_start + server.transport.helper_cpu_seconds();
    report.refused_connections = server.transport.refused_connections();
    report.server_peak_rss_bytes = host::peak_rss_bytes();
    Ok((server.film, report))
}

/// A peer's figures; its idle time counts from when it was ready or the render started
/// (`--wait-workers`), whichever is later.
fn finish_stats(p: Peer, start: Instant, end: Instant) -> WorkerStats {
    let mut st = p.stats;
    st.name = p.name;
    st.threads = p.threads;
    if let Some(t) = p.ready_at {
        let span = end.saturating_duration_since(t.max(start)).as_secs_f64() * p.threads as f64;
        st.idle_seconds = (span - st.busy_seconds).max(0.0);
    }
    st
}

impl<T: ServerTransport> Server<'_, T> {
    fn in_flight(&self) -> usize {
        self.peers.values().map(|p| p.in_flight.len()).sum()
    }

    fn run(&mut self) -> Result<(), ServeError> {
        let mut waiting_said = false;
        loop {
            if self.draining && self.in_flight() == 0 {
                // Every task handed out is back: the final checkpoint, then stop.
                return Err(self.write_checkpoint()?);
            }
            if self.sched.is_empty() && self.in_flight() == 0 && self.end_pass() {
                return Ok(());
            }
            if self.peers.is_empty() && !waiting_said && self.transport.open_membership() {
                eprintln!("distray: waiting for workers");
                waiting_said = true;
            }
            let wake = self.wake_in();
            match self.transport.next_event(wake)? {
                None => {}
                Some(ServerEvent::Joined { peer, name }) => {
                    waiting_said = false;
                    self.empty_since = None;
                    self.peers.insert(
                        peer,
                        Peer {
                            name,
                            threads: 0,
                            ready_at: None,
                            in_flight: HashMap::new(),
                            stats: WorkerStats::default(),
                            last_heard: Instant::now(),
                            stalled: false,
                            taken: HashSet::new(),
                            returned: HashSet::new(),
                        },
                    );
                    if let Err(e) = self
                        .transport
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
            self.maybe_checkpoint()?;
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
                upto(p.last_heard + self.task_timeout);
            }
        }
        if let (Some(since), Some(wait)) = (self.empty_since, self.opts.worker_wait)
            && self.transport.open_membership()
        {
            upto(since + wait);
        }
        if let Some(plan) = &self.opts.checkpoint {
            upto(now + SIGNAL_CHECK);
            if let (Some(due), Some(_)) = (self.next_checkpoint, plan.every) {
                upto(due);
            }
        }
        at.map(|t| t.saturating_duration_since(now))
    }

    /// Workers that hold tasks and have said nothing for the task timeout: their tasks go
    /// back to the queue, and a result that still comes for one is late and ignored.
    fn find_stalls(&mut self) {
        let now = Instant::now();
        let timeout = self.task_timeout;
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
            for (id, (task, _)) in p.in_flight.drain() {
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
        let checkpoint = match self.opts.checkpoint {
            Some(_) => match self.write_checkpoint()? {
                ServeError::Interrupted { path, .. } => Some(path),
                _ => None,
            },
            None => None,
        };
        Err(ServeError::WorkerWait {
            seconds: wait.as_secs_f64(),
            checkpoint,
        })
    }

    /// Records a task's time, and every 64 tasks recomputes the task timeout from the
    /// median (unless one was given).
    fn observe_task_time(&mut self, seconds: f64) {
        let v = seconds as f32;
        if self.task_times.len() < TASK_TIMES {
            self.task_times.push(v);
        } else {
            self.task_times[(self.task_times_seen % TASK_TIMES as u64) as usize] = v;
        }
        self.task_times_seen += 1;
        if self.opts.task_timeout.is_none() && self.task_times_seen % 64 == 1 {
            let mut t = self.task_times.clone();
            let mid = t.len() / 2;
            let (_, median, _) = t.select_nth_unstable_by(mid, f32::total_cmp);
            let auto = Duration::from_secs_f64(TIMEOUT_TASKS * *median as f64);
            self.task_timeout = auto.max(MIN_TASK_TIMEOUT);
        }
    }

    /// Writes a checkpoint when one is due, or when a signal asked for one. On a signal it
    /// writes at once (should the rest never come), hands out nothing more, and lets the run
    /// loop wait for the tasks in flight, so that no worker is left sending a result nobody
    /// receives (an MPI send would block forever); then it writes again and stops.
    /// Checked after every event: results arrive several times a second while rendering.
    fn maybe_checkpoint(&mut self) -> Result<(), ServeError> {
        let Some(plan) = &self.opts.checkpoint else {
            return Ok(());
        };
        if self.draining {
            return Ok(());
        }
        if plan.interrupt.load(Ordering::Relaxed) {
            eprintln!(
                "distray: signal: writing a checkpoint, then stopping once the tasks in flight are back"
            );
            // Said at once: under MPI the signal may mean that a rank died, and the
            // launcher kills this process too before the drain ends.
            if let ServeError::Interrupted { path, share_done } = self.write_checkpoint()? {
                eprintln!(
                    "distray: the checkpoint {} holds {:.0}% of the render; if the job ends here, resume it with --resume {}",
                    path.display(),
                    100.0 * share_done,
                    path.display()
                );
            }
            self.draining = true;
            return Ok(());
        }
        let (Some(first), Some(every)) = (self.first_ready, plan.every) else {
            return Ok(());
        };
        let due = *self.next_checkpoint.get_or_insert(first + every);
        if Instant::now() >= due {
            self.write_checkpoint_in_background()?;
            self.next_checkpoint = Some(Instant::now() + every);
        }
        Ok(())
    }

    /// Waits for the background checkpoint, if one is being written, and reports it.
    fn finish_write(&mut self) -> Result<(), ServeError> {
        if let Some(thread) = self.writing.take() {
            let (bytes, seconds) = thread
                .join()
                .expect("the checkpoint writer does not panic")?;
            if let Some(plan) = &self.opts.checkpoint {
                (plan.on_write)(seconds, bytes);
            }
        }
        Ok(())
    }

    /// The render's state as a checkpoint (a copy of the film: the render goes on).
    fn snapshot(&self) -> Checkpoint {
        let plan = self.opts.checkpoint.as_ref().expect("checkpointing");
        let seconds = self.first_ready.map_or(0.0, |t| t.elapsed().as_secs_f64());
        Checkpoint {
            load: plan.load.clone(),
            pass_ends: self.pass_ends.clone(),
            pass: self.pass as u32,
            done: self.done.clone(),
            film: self.film.clone(),
            rays: self.report.rays,
            nan_samples: self.report.nan_samples,
            tasks: self.report.tasks,
            seconds: self.before.0 + seconds,
        }
    }

    /// A periodic checkpoint: the snapshot is taken here, and encoded, written and fsynced on
    /// a thread of its own, so the server stalls only for the copy (a 3840×2160 film is
    /// 400 MB, whose write and fsync took 2.8 s). The previous one is waited for first, so
    /// writes never overlap and land in order.
    fn write_checkpoint_in_background(&mut self) -> Result<(), ServeError> {
        self.finish_write()?;
        let started = Instant::now();
        let ck = self.snapshot();
        let path = self
            .opts
            .checkpoint
            .as_ref()
            .expect("checkpointing")
            .path
            .clone();
        self.writing = Some(std::thread::spawn(move || {
            let bytes = ck.write(&path)?;
            Ok((bytes, started.elapsed().as_secs_f64()))
        }));
        Ok(())
    }

    /// Writes the checkpoint now, after any background one; returns the error that ends the
    /// render if it stops there.
    fn write_checkpoint(&mut self) -> Result<ServeError, ServeError> {
        self.finish_write()?;
        let plan = self.opts.checkpoint.as_ref().expect("checkpointing");
        let now = Instant::now();
        let bytes = self.snapshot().write(&plan.path)?;
        (plan.on_write)(now.elapsed().as_secs_f64(), bytes);
        let n = self.done.iter().filter(|d| **d).count();
        let total = *self.pass_ends.last().expect("a pass") as f64;
        let before = if self.pass == 0 {
            0
        } else {
            self.pass_ends[self.pass - 1]
        } as f64;
        let pass_len = self.pass_ends[self.pass] as f64 - before;
        let share = (before + pass_len * n as f64 / self.done.len().max(1) as f64) / total;
        Ok(ServeError::Interrupted {
            path: plan.path.clone(),
            share_done: share,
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
            Message::Loaded(l) if p.ready_at.is_none() && l.threads > MAX_WORKER_THREADS => {
                let why = format!(
                    "it claims {} render threads (at most {MAX_WORKER_THREADS})",
                    l.threads
                );
                self.drop_peer(peer, &why);
            }
            Message::Loaded(l) if p.ready_at.is_none() => {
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
            Message::Traced(t) if p.taken.remove(&t.task) => {
                // It stalled, and this task went to another worker: not merged twice.
                eprintln!(
                    "distray: worker {}: late result for task {} ignored (it was reassigned)",
                    p.name, t.task
                );
                self.report.late_results += 1;
                p.stalled = false;
                self.fill(peer);
            }
            Message::Traced(t) => {
                let why = match p.in_flight.get(&t.task) {
                    None if p.returned.contains(&t.task) => {
                        format!("a second result for task {}", t.task)
                    }
                    None => format!("a result for task {}, which it was not given", t.task),
                    Some((task, _)) if task.rect != t.rect => format!(
                        "a result for task {} covers {}x{} pixels at ({}, {}), the task {}x{} at ({}, {})",
                        t.task,
                        t.rect.w,
                        t.rect.h,
                        t.rect.x,
                        t.rect.y,
                        task.rect.w,
                        task.rect.h,
                        task.rect.x,
                        task.rect.y
                    ),
                    Some((task, _)) if task.samples != t.samples => format!(
                        "a result for task {} has samples {}..{}, the task {}..{}",
                        t.task,
                        t.samples.start,
                        t.samples.end,
                        task.samples.start,
                        task.samples.end
                    ),
                    Some(_) => match bad_colour(&t) {
                        Some(why) => why,
                        None => {
                            let (_, sent) = p.in_flight.remove(&t.task).expect("checked");
                            p.returned.insert(t.task);
                            p.stalled = false;
                            let busy = t.stats.busy_seconds.min(sent.elapsed().as_secs_f64());
                            self.observe_task_time(busy);
                            self.accept(peer, &t);
                            self.fill(peer);
                            return;
                        }
                    },
                };
                self.drop_peer(peer, &why);
            }
            Message::Failed { reason } => {
                let _ = self.transport.send(peer, &Message::Quit);
                self.drop_peer(peer, &reason);
            }
            other => {
                let why = format!("unexpected {:?} message", other.kind());
                self.drop_peer(peer, &why);
            }
        }
    }

    fn accept(&mut self, peer: PeerId, t: &Traced) {
        self.film
            .add_traced(t.rect, &t.sum, &t.sum_sq, self.spread_merge());
        if !self.done.is_empty() {
            let w = self.film.width as usize;
            for y in t.rect.y..t.rect.y + t.rect.h {
                let row = y as usize * w;
                self.done[row + t.rect.x as usize..row + (t.rect.x + t.rect.w) as usize]
                    .iter_mut()
                    .for_each(|d| *d = true);
            }
        }
        // The live estimate, over this task's pixels as they now stand.
        let spp_done = self.pass_ends[self.pass];
        let w = self.film.width as usize;
        for y in t.rect.y..t.rect.y + t.rect.h {
            let row = y as usize * w;
            for px in
                &self.film.pixels[row + t.rect.x as usize..row + (t.rect.x + t.rect.w) as usize]
            {
                let (m, v) = mean_and_variance(px, spp_done);
                self.live_rel += (0..3)
                    .map(|c| v[c] / (m[c] * m[c] + REL_EPSILON))
                    .sum::<f64>();
            }
        }
        self.live_pixels += t.rect.pixel_count();
        let p = self.peers.get_mut(&peer).expect("the peer is known");
        let samples = t.rect.pixel_count() * t.samples.len() as u64;
        self.sched.observe(
            t.rect.pixel_count(),
            t.samples.len() as u32,
            t.stats.busy_seconds,
        );
        p.stats.tasks += 1;
        p.stats.pixels += t.rect.pixel_count();
        p.stats.rays += t.stats.rays;
        p.stats.busy_seconds += t.stats.busy_seconds;
        self.report.rays += t.stats.rays;
        self.report.nan_samples += t.stats.nan_samples;
        self.report.tasks += 1;
        let done_at = self.first_ready.map_or(0.0, |t| t.elapsed().as_secs_f64());
        self.report.task_log.push(TaskRecord {
            id: t.task,
            worker: p.name.clone(),
            x: t.rect.x,
            y: t.rect.y,
            w: t.rect.w,
            h: t.rect.h,
            samples: t.samples.len() as u32,
            busy_seconds: t.stats.busy_seconds,
            done_at,
            bytes: 3 + 56 + t.rect.pixel_count() * 24,
        });
        (self.opts.progress)(
            samples,
            self.live_rel / (3 * self.live_pixels.max(1)) as f64,
        );
    }

    /// Tops up one ready peer to its target of tasks in flight.
    fn fill(&mut self, peer: PeerId) {
        if self.first_ready.is_none() || self.draining {
            return;
        }
        let threads = self.threads;
        loop {
            let Some(p) = self.peers.get_mut(&peer) else {
                return;
            };
            if p.ready_at.is_none() || p.stalled || p.in_flight.len() >= p.target() {
                return;
            }
            let Some(task) = self.sched.next(threads) else {
                return;
            };
            let msg = Message::Trace(task.clone());
            let now = Instant::now();
            if p.in_flight.is_empty() {
                // Idle until now: its silence counts from here.
                p.last_heard = now;
            }
            p.in_flight.insert(task.id, (task, now));
            if let Err(e) = self.transport.send(peer, &msg) {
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
        self.transport.drop_peer(peer);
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
        for (_, (task, _)) in p.in_flight.drain() {
            self.report.requeued_tasks += 1;
            self.sched.requeue(task);
        }
        let now = Instant::now();
        self.departed
            .push(finish_stats(p, self.first_ready.unwrap_or(now), now));
        self.fill_all();
    }
}

/// Why a result's colours cannot be merged: NaN, infinite or negative sums (a renderer's
/// samples are finite and non-negative; the worker replaces bad ones by zero and counts them).
fn bad_colour(t: &Traced) -> Option<String> {
    let w = t.rect.w.max(1) as usize;
    let bad = |v: &[f32; 3]| v.iter().any(|c| !c.is_finite() || *c < 0.0);
    let at = t
        .sum
        .iter()
        .position(bad)
        .or_else(|| t.sum_sq.iter().position(bad))?;
    let (x, y) = (t.rect.x as usize + at % w, t.rect.y as usize + at / w);
    let v = if bad(&t.sum[at]) {
        t.sum[at]
    } else {
        t.sum_sq[at]
    };
    Some(format!(
        "a result for task {} has the colour {:?} at pixel ({x}, {y})",
        t.task, v
    ))
}
