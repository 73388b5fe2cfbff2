//! Checkpoints: a render's progress on disk, so that a render killed or stopped by a time
//! limit goes on where it was, and ends in the same bytes as one that never stopped.
//!
//! What a checkpoint holds:
//! - the `Load` message of the render, as the protocol encodes it: the protocol version, the
//!   scene and camera paths, the settings and the SHA-256 of every file;
//! - the pass schedule (the spp at the end of each pass) and the current pass;
//! - which pixels have finished the current pass: a pixel's samples of one pass always come
//!   from one task, so a pixel is either wholly in the film for this pass or not at all;
//! - the film, per pixel sums and sums of squares in f64, exactly as accumulated;
//! - the work counted so far (rays, NaN samples, tasks, render seconds), so the statistics
//!   of the resumed render cover the whole of it.
//!
//! Tasks in flight when the checkpoint is taken are not in it; the resumed render traces them
//! again. A pixel's value depends only on (seed, pixel, sample) and its film sums add one f32
//! per pass into f64 exactly, so the result does not depend on where the render stopped.
//!
//! The file: `DISTRAYCKPT\n` (12 bytes), a u16 format version, the body's length (u64) and
//! its CRC-32 (u32; a checksum against damage, not an adversary, and fast on 400 MB), then
//! the body. It is written with [`crate::os::write_atomically`] (a temporary file beside
//! `FILE`, fsynced, renamed over it, the directory fsynced), so a crash while writing leaves
//! the previous checkpoint whole. Reading checks every length and the checksum before it trusts a byte.
use super::protocol::{self, Load, Message};
use super::wire::Reader;
use crate::os::alloc::{self, OutOfMemory};
use crate::os::host;
use crate::render::Film;
use crate::render::film::PixelSum;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

const MAGIC: &[u8; 12] = b"DISTRAYCKPT\n";
/// The checkpoint format's own version. 2: the film's `sum_sq` holds spread estimates
/// ([`crate::render::film::PixelSum`]), no longer sums of squared samples.
pub const FORMAT: u16 = 2;
const HEADER: usize = 12 + 2 + 8 + 4;

/// A render's progress (see the module doc).
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    pub load: Load,
    pub pass_ends: Vec<u32>,
    pub pass: u32,
    /// Per pixel, row-major: finished the current pass.
    pub done: Vec<bool>,
    pub film: Film,
    pub rays: u64,
    pub nan_samples: u64,
    pub tasks: u64,
    pub seconds: f64,
}

/// Why a checkpoint cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("{}: cannot read the checkpoint: {source}", path.display())]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: cannot write the checkpoint: {source}", path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: not a distray checkpoint, or damaged: {why}", path.display())]
    Damaged { path: PathBuf, why: String },
    #[error("{}: the checkpoint is for a different render: {why}", path.display())]
    Mismatch { path: PathBuf, why: String },
    /// A copy of the film, or the file's bytes, did not fit in memory.
    #[error("{}: cannot checkpoint: {source}", path.display())]
    OutOfMemory { path: PathBuf, source: OutOfMemory },
}

/// Checkpointing of a render: where, how often, and what it resumes from.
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
    /// Called with what each checkpoint cost.
    pub on_write: &'a dyn Fn(&WriteCost),
}

/// How often the server loop wakes, at most, when it has checkpoints to write on a signal
/// and nothing else happens: the signal handler only sets a flag.
const SIGNAL_CHECK: Duration = Duration::from_secs(1);

/// Drives a render's checkpoints for the server loop: when the next is due, the background
/// writer, and the stop on a signal. Every write is handed a snapshot function, called only
/// once any earlier write is done, so at most one copy of the film waits to be written.
pub struct Checkpointer<'a> {
    plan: &'a CheckpointPlan<'a>,
    /// When the next periodic checkpoint is due (from the first ready worker on).
    next: Option<Instant>,
    /// Stopping on a signal: no new tasks, waiting for those in flight.
    draining: bool,
    /// A periodic checkpoint being written in the background.
    writing: Option<JoinHandle<Result<Wrote, CheckpointError>>>,
    /// The last checkpoint written in the background, whose buffers the next snapshot
    /// reuses: copying into memory already touched costs no page faults.
    spare: Option<Checkpoint>,
}

/// What a checkpoint cost: its size, the wall time of its copy, encoding, write and fsync,
/// and the CPU time it took from the render: the server thread's copy of the film plus the
/// writer thread's encoding and write (waiting for the disk costs no CPU).
#[derive(Clone, Copy, Debug)]
pub struct WriteCost {
    pub bytes: u64,
    pub seconds: f64,
    pub copy_cpu_seconds: f64,
    pub cpu_seconds: f64,
}

/// A checkpoint written in the background: its cost, and its buffers for the next one.
struct Wrote {
    cost: WriteCost,
    spare: Checkpoint,
}

/// A checkpoint written at once, that the render may stop on: where it is, and the share of
/// the render's samples it holds.
#[derive(Debug)]
pub struct Written {
    pub path: PathBuf,
    pub share_done: f64,
}

impl<'a> Checkpointer<'a> {
    pub fn new(plan: &'a CheckpointPlan<'a>) -> Self {
        Checkpointer {
            plan,
            next: None,
            draining: false,
            writing: None,
            spare: None,
        }
    }

    pub fn plan(&self) -> &'a CheckpointPlan<'a> {
        self.plan
    }

    /// Stopping on a signal: hand out nothing more, and stop once the tasks in flight are
    /// back (with [`Checkpointer::write_now`]).
    pub fn draining(&self) -> bool {
        self.draining
    }

    /// When the server loop must look again at the latest: the next due checkpoint, or the
    /// next look at the signal flag.
    pub fn wake_at(&self, now: Instant) -> Instant {
        let signal = now + SIGNAL_CHECK;
        self.next.map_or(signal, |due| due.min(signal))
    }

    /// Writes a checkpoint when one is due, or when a signal asked for one; `first_ready` is
    /// when the render started, if it has. On a signal it writes at once (should the rest
    /// never come) and starts draining, so that no worker is left sending a result nobody
    /// receives (an MPI send would block forever). Called after every event: results arrive
    /// several times a second while rendering.
    pub fn after_event(
        &mut self,
        first_ready: Option<Instant>,
        snapshot: impl FnOnce(Option<Checkpoint>) -> Result<Checkpoint, CheckpointError>,
    ) -> Result<(), CheckpointError> {
        if self.draining {
            return Ok(());
        }
        if self.plan.interrupt.load(Ordering::Relaxed) {
            eprintln!(
                "distray: signal: writing a checkpoint, then stopping once the tasks in flight are back"
            );
            // Said at once: under MPI the signal may mean that a rank died, and the
            // launcher kills this process too before the drain ends.
            let w = self.write_now(snapshot)?;
            eprintln!(
                "distray: the checkpoint {} holds {:.0}% of the render; if the job ends here, resume it with --resume {}",
                w.path.display(),
                100.0 * w.share_done,
                w.path.display()
            );
            self.draining = true;
            return Ok(());
        }
        let (Some(first), Some(every)) = (first_ready, self.plan.every) else {
            return Ok(());
        };
        let due = *self.next.get_or_insert(first + every);
        if Instant::now() >= due {
            self.write_in_background(snapshot)?;
            self.next = Some(Instant::now() + every);
        }
        Ok(())
    }

    /// A periodic checkpoint: the snapshot is taken here, and encoded, written and fsynced on
    /// a thread of its own, so the server stalls only for the copy (a 3840×2160 film is
    /// 400 MB). The previous one is waited for first, so writes never overlap and land in
    /// order.
    fn write_in_background(
        &mut self,
        snapshot: impl FnOnce(Option<Checkpoint>) -> Result<Checkpoint, CheckpointError>,
    ) -> Result<(), CheckpointError> {
        self.finish()?;
        let started = Instant::now();
        let cpu = host::thread_seconds();
        let ck = snapshot(self.spare.take())?;
        let copy_cpu_seconds = host::thread_seconds() - cpu;
        let path = self.plan.path.clone();
        self.writing = Some(std::thread::spawn(move || {
            let cpu = host::thread_seconds();
            let bytes = ck.write(&path)?;
            Ok(Wrote {
                cost: WriteCost {
                    bytes,
                    seconds: started.elapsed().as_secs_f64(),
                    copy_cpu_seconds,
                    cpu_seconds: copy_cpu_seconds + host::thread_seconds() - cpu,
                },
                spare: ck,
            })
        }));
        Ok(())
    }

    /// Writes a checkpoint now, after any background one.
    pub fn write_now(
        &mut self,
        snapshot: impl FnOnce(Option<Checkpoint>) -> Result<Checkpoint, CheckpointError>,
    ) -> Result<Written, CheckpointError> {
        self.finish()?;
        let started = Instant::now();
        let cpu = host::thread_seconds();
        let ck = snapshot(self.spare.take())?;
        let copy_cpu_seconds = host::thread_seconds() - cpu;
        let bytes = ck.write(&self.plan.path)?;
        (self.plan.on_write)(&WriteCost {
            bytes,
            seconds: started.elapsed().as_secs_f64(),
            copy_cpu_seconds,
            cpu_seconds: host::thread_seconds() - cpu,
        });
        Ok(Written {
            path: self.plan.path.clone(),
            share_done: ck.share_done(),
        })
    }

    /// Waits for the background checkpoint, if one is being written, and reports it.
    pub fn finish(&mut self) -> Result<(), CheckpointError> {
        if let Some(thread) = self.writing.take() {
            let w = thread
                .join()
                .expect("the checkpoint writer does not panic")?;
            (self.plan.on_write)(&w.cost);
            self.spare = Some(w.spare);
        }
        Ok(())
    }
}

impl Checkpoint {
    /// The file's bytes (what [`Checkpoint::write_to`] streams), for tests and tools.
    pub fn encode(&self) -> Result<Vec<u8>, OutOfMemory> {
        let mut out = std::io::Cursor::new(alloc::try_with_capacity(
            HEADER + self.film.pixels.len() * 48 + self.done.len() / 8 + 4096,
            || {
                format!(
                    "the checkpoint of a {}×{} film",
                    self.film.width, self.film.height
                )
            },
        )?);
        self.write_to(&mut out)
            .expect("writing to memory that is already reserved does not fail");
        Ok(out.into_inner())
    }

    /// Streams the file to `out`, which must start empty, and returns its size. The body is
    /// encoded in small chunks, checksummed as it goes, and the header's length and checksum
    /// are written last (by seeking back), so no copy of the film is made on the way.
    pub fn write_to<W: std::io::Write + std::io::Seek>(&self, out: &mut W) -> std::io::Result<u64> {
        use std::io::{SeekFrom, Write};
        let start = out.stream_position()?;
        let mut w = std::io::BufWriter::with_capacity(1 << 20, &mut *out);
        w.write_all(MAGIC)?;
        w.write_all(&FORMAT.to_le_bytes())?;
        w.write_all(&[0; 12])?; // the body's length and CRC-32, filled in below
        let mut body = Body {
            out: w,
            crc: crc32fast::Hasher::new(),
            len: 0,
            chunk: Vec::with_capacity(1 << 16),
        };
        let load = Message::Load(Box::new(self.load.clone())).encode();
        body.put(&(load.len() as u64).to_le_bytes())?;
        body.put(&load)?;
        body.put(&(self.pass_ends.len() as u32).to_le_bytes())?;
        for &e in &self.pass_ends {
            body.put(&e.to_le_bytes())?;
        }
        for v in [self.pass, self.film.width, self.film.height] {
            body.put(&v.to_le_bytes())?;
        }
        for bits in self.done.chunks(8) {
            let byte = (bits.iter().enumerate()).fold(0u8, |b, (i, d)| b | (u8::from(*d) << i));
            body.put(&[byte])?;
        }
        for p in &self.film.pixels {
            for v in p.sum.iter().chain(&p.sum_sq) {
                body.put(&v.to_le_bytes())?;
            }
        }
        for v in [self.rays, self.nan_samples, self.tasks] {
            body.put(&v.to_le_bytes())?;
        }
        body.put(&self.seconds.to_le_bytes())?;
        let (len, crc, mut w) = body.finish()?;
        w.flush()?;
        drop(w);
        let end = out.stream_position()?;
        out.seek(SeekFrom::Start(start + 14))?;
        out.write_all(&len.to_le_bytes())?;
        out.write_all(&crc.to_le_bytes())?;
        out.seek(SeekFrom::Start(end))?;
        Ok(end - start)
    }

    /// Parses a checkpoint file's bytes; `path` is for messages.
    ///
    /// # Errors
    /// [`CheckpointError::Damaged`] naming what is wrong: a short or foreign header, a
    /// length that disagrees with the file, a checksum mismatch, a malformed body.
    pub fn decode(path: &Path, bytes: &[u8]) -> Result<Checkpoint, CheckpointError> {
        let damaged = |why: String| CheckpointError::Damaged {
            path: path.to_path_buf(),
            why,
        };
        if bytes.len() < HEADER {
            return Err(damaged(format!(
                "{} bytes, shorter than the {HEADER}-byte header (truncated?)",
                bytes.len()
            )));
        }
        if &bytes[..12] != MAGIC {
            return Err(damaged("it does not start with DISTRAYCKPT".into()));
        }
        let format = u16::from_le_bytes([bytes[12], bytes[13]]);
        if format != FORMAT {
            return Err(damaged(format!(
                "checkpoint format {format}; this distray reads format {FORMAT}"
            )));
        }
        let len = u64::from_le_bytes(bytes[14..22].try_into().expect("8 bytes"));
        let body = &bytes[HEADER..];
        if len != body.len() as u64 {
            return Err(damaged(format!(
                "the header announces {len} bytes of body but {} follow (truncated?)",
                body.len()
            )));
        }
        if crc32fast::hash(body).to_le_bytes() != bytes[22..26] {
            return Err(damaged("the checksum does not match the contents".into()));
        }
        let bad = |e: protocol::DecodeError| damaged(e.to_string());
        let mut r = Reader::new(body);
        let n = r.u64("load length").map_err(bad)?;
        let load_bytes = r
            .take(usize::try_from(n).unwrap_or(usize::MAX), "load")
            .map_err(bad)?;
        let load = match Message::decode(load_bytes) {
            Ok(Message::Load(l)) => *l,
            Ok(_) => return Err(damaged("it holds no Load".into())),
            Err(protocol::DecodeError::Version { got, want }) => {
                return Err(CheckpointError::Mismatch {
                    path: path.to_path_buf(),
                    why: format!("written by protocol version {got}; this distray speaks {want}"),
                });
            }
            Err(e) => return Err(bad(e)),
        };
        let passes = r.u32("pass count").map_err(bad)? as usize;
        if passes == 0 || passes > r.remaining() / 4 {
            return Err(damaged(format!("{passes} passes")));
        }
        let pass_ends = (0..passes)
            .map(|_| r.u32("pass end"))
            .collect::<Result<Vec<_>, _>>()
            .map_err(bad)?;
        let pass = r.u32("pass").map_err(bad)?;
        let width = r.u32("width").map_err(bad)?;
        let height = r.u32("height").map_err(bad)?;
        if pass as usize >= passes || (width, height) != (load.settings.width, load.settings.height)
        {
            return Err(damaged("its pass or size is inconsistent".into()));
        }
        let pixels = width as usize * height as usize;
        let bits = r.take(pixels.div_ceil(8), "done pixels").map_err(bad)?;
        let oom = |source| CheckpointError::OutOfMemory {
            path: path.to_path_buf(),
            source,
        };
        let mut done = alloc::try_with_capacity(pixels, || format!("{pixels} pixels' done flags"))
            .map_err(oom)?;
        done.extend((0..pixels).map(|i| bits[i / 8] & (1 << (i % 8)) != 0));
        let film_bytes = r.take(pixels * 48, "film").map_err(bad)?;
        let f = |i: usize| f64::from_le_bytes(film_bytes[i * 8..i * 8 + 8].try_into().expect("8"));
        let mut film_pixels =
            alloc::try_with_capacity(pixels, || format!("the film of {width}×{height} pixels"))
                .map_err(oom)?;
        film_pixels.extend((0..pixels).map(|p| PixelSum {
            sum: [f(6 * p), f(6 * p + 1), f(6 * p + 2)],
            sum_sq: [f(6 * p + 3), f(6 * p + 4), f(6 * p + 5)],
        }));
        let film = Film {
            width,
            height,
            pixels: film_pixels,
        };
        let ck = Checkpoint {
            load,
            pass_ends,
            pass,
            done,
            film,
            rays: r.u64("rays").map_err(bad)?,
            nan_samples: r.u64("nan samples").map_err(bad)?,
            tasks: r.u64("tasks").map_err(bad)?,
            seconds: r.f64("seconds").map_err(bad)?,
        };
        r.finish().map_err(bad)?;
        Ok(ck)
    }

    /// The share of the render's samples it holds: the passes before this one, and this
    /// pass's share of its pixels.
    pub fn share_done(&self) -> f64 {
        let pass = self.pass as usize;
        let n = self.done.iter().filter(|d| **d).count();
        let total = *self.pass_ends.last().expect("a pass") as f64;
        let before = if pass == 0 {
            0
        } else {
            self.pass_ends[pass - 1]
        } as f64;
        let pass_len = self.pass_ends[pass] as f64 - before;
        (before + pass_len * n as f64 / self.done.len().max(1) as f64) / total
    }

    /// Reads and checks `path`.
    pub fn read(path: &Path) -> Result<Checkpoint, CheckpointError> {
        let bytes = std::fs::read(path).map_err(|source| CheckpointError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Checkpoint::decode(path, &bytes)
    }

    /// Writes atomically (see the module doc); returns the file's size.
    pub fn write(&self, path: &Path) -> Result<u64, CheckpointError> {
        let mut size = 0;
        crate::os::atomic::write_atomically_with(path, |f| {
            size = self.write_to(f)?;
            Ok(())
        })
        .map_err(|source| CheckpointError::Write {
            path: path.to_path_buf(),
            source,
        })?;
        Ok(size)
    }

    /// Refuses a checkpoint taken from another render than `load` with `pass_ends`, naming
    /// what differs: a file's contents, a setting, the pass schedule.
    pub fn check_matches(
        &self,
        path: &Path,
        load: &Load,
        pass_ends: &[u32],
    ) -> Result<(), CheckpointError> {
        let mismatch = |why: String| {
            Err(CheckpointError::Mismatch {
                path: path.to_path_buf(),
                why,
            })
        };
        let (a, b) = (&self.load.settings, &load.settings);
        for (name, was, now) in [
            (
                "size",
                format!("{}x{}", a.width, a.height),
                format!("{}x{}", b.width, b.height),
            ),
            ("spp", a.spp.to_string(), b.spp.to_string()),
            (
                "integrator",
                a.integrator.name().into(),
                b.integrator.name().into(),
            ),
            (
                "max_depth",
                a.max_depth.to_string(),
                b.max_depth.to_string(),
            ),
            ("seed", a.seed.to_string(), b.seed.to_string()),
        ] {
            if was != now {
                return mismatch(format!(
                    "the settings differ: {name} {was} in the checkpoint, {now} now"
                ));
            }
        }
        if self.load.files.len() != load.files.len() {
            return mismatch(format!(
                "the scene hash differs: the checkpoint's render used {} files, this one {}",
                self.load.files.len(),
                load.files.len()
            ));
        }
        for (was, now) in self.load.files.iter().zip(&load.files) {
            if was.sha256 != now.sha256 || was.path != now.path {
                return mismatch(format!(
                    "the scene hash differs: {} changed since the checkpoint",
                    now.path
                ));
            }
        }
        if self.pass_ends != pass_ends {
            return mismatch(format!(
                "the passes differ: {:?} in the checkpoint, {pass_ends:?} now (--target-error or --time-limit changed)",
                self.pass_ends
            ));
        }
        Ok(())
    }
}

/// A checkpoint body on its way out: gathered in chunks of 64 KiB, each checksummed and
/// written whole.
struct Body<W: std::io::Write> {
    out: W,
    crc: crc32fast::Hasher,
    len: u64,
    chunk: Vec<u8>,
}

impl<W: std::io::Write> Body<W> {
    #[inline]
    fn put(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        if self.chunk.len() + bytes.len() > self.chunk.capacity() {
            self.flush_chunk()?;
        }
        if bytes.len() > self.chunk.capacity() {
            self.crc.update(bytes);
            self.len += bytes.len() as u64;
            return self.out.write_all(bytes);
        }
        self.chunk.extend_from_slice(bytes);
        Ok(())
    }

    fn flush_chunk(&mut self) -> std::io::Result<()> {
        self.crc.update(&self.chunk);
        self.len += self.chunk.len() as u64;
        self.out.write_all(&self.chunk)?;
        self.chunk.clear();
        Ok(())
    }

    /// The body's length and CRC-32, and the writer.
    fn finish(mut self) -> std::io::Result<(u64, u32, W)> {
        self.flush_chunk()?;
        Ok((self.len, self.crc.finalize(), self.out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dist::protocol::FileHash;
    use crate::render::Settings;
    use crate::scene::desc::IntegratorKind;

    fn sample() -> Checkpoint {
        let settings = Settings {
            width: 5,
            height: 3,
            spp: 16,
            integrator: IntegratorKind::Path,
            max_depth: 8,
            seed: 7,
        };
        let mut film = Film::new(5, 3).unwrap();
        for (i, p) in film.pixels.iter_mut().enumerate() {
            p.sum = [i as f64, 0.5, 1e-30];
            p.sum_sq = [i as f64 * 2.0, 0.25, 1e300];
        }
        Checkpoint {
            load: Load {
                scene: "scenes/a.toml".into(),
                camera: "cameras/a.toml".into(),
                camera_node: String::new(),
                settings,
                files: vec![FileHash {
                    path: "scenes/a.toml".into(),
                    sha256: [9; 32],
                }],
            },
            pass_ends: vec![4, 8, 16],
            pass: 1,
            done: (0..15).map(|i| i % 3 == 0).collect(),
            film,
            rays: 1234,
            nan_samples: 2,
            tasks: 9,
            seconds: 1.5,
        }
    }

    #[test]
    fn round_trips_exactly() {
        let c = sample();
        let bytes = c.encode().unwrap();
        assert_eq!(Checkpoint::decode(Path::new("c"), &bytes).unwrap(), c);
    }

    /// The streamed file is the encoded bytes, and holds its body's length and CRC-32: a film
    /// larger than the encoder's chunks, written to disk, reads back equal.
    #[test]
    fn the_streamed_file_is_the_encoded_bytes() {
        let mut c = sample();
        c.film = Film::new(301, 77).unwrap();
        (c.load.settings.width, c.load.settings.height) = (301, 77);
        for (i, p) in c.film.pixels.iter_mut().enumerate() {
            p.sum = [i as f64, 0.5, -1.0 / (i + 1) as f64];
            p.sum_sq = [f64::MIN_POSITIVE, i as f64 * 1e300, 3.0];
        }
        c.done = (0..301 * 77).map(|i| i % 3 == 0).collect();
        let dir = crate::os::temp_dir("ckptstream");
        let path = dir.join("c.ckpt");
        let size = c.write(&path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(size, bytes.len() as u64);
        assert!(
            bytes == c.encode().unwrap(),
            "the file differs from encode()"
        );
        let body = &bytes[HEADER..];
        assert_eq!(bytes[14..22], (body.len() as u64).to_le_bytes());
        assert_eq!(bytes[22..26], crc32fast::hash(body).to_le_bytes());
        assert_eq!(Checkpoint::read(&path).unwrap(), c);
    }

    /// Truncated at every byte, and any byte flipped: refused with a message, never a panic.
    #[test]
    fn truncation_and_corruption_are_refused() {
        let bytes = sample().encode().unwrap();
        for n in 0..bytes.len() {
            let e = Checkpoint::decode(Path::new("c.ckpt"), &bytes[..n]).unwrap_err();
            assert!(matches!(e, CheckpointError::Damaged { .. }), "{n}: {e}");
            assert!(e.to_string().starts_with("c.ckpt: "), "{e}");
        }
        for i in 0..bytes.len() {
            let mut b = bytes.clone();
            b[i] ^= 0x10;
            let e = Checkpoint::decode(Path::new("c.ckpt"), &b).unwrap_err();
            if i >= HEADER {
                assert!(e.to_string().contains("checksum"), "{i}: {e}");
            }
        }
    }

    /// A checkpoint written by another protocol version (well formed, checksum right) is
    /// refused as such.
    #[test]
    fn another_protocol_version_is_refused() {
        let mut bytes = sample().encode().unwrap();
        // The body starts with the Load's length (u64), then the Load: its u16 version first.
        let at = HEADER + 8;
        assert_eq!(
            u16::from_le_bytes([bytes[at], bytes[at + 1]]),
            protocol::VERSION
        );
        bytes[at..at + 2].copy_from_slice(&(protocol::VERSION + 1).to_le_bytes());
        let sum = crc32fast::hash(&bytes[HEADER..]).to_le_bytes();
        bytes[22..26].copy_from_slice(&sum);
        let e = Checkpoint::decode(Path::new("c.ckpt"), &bytes).unwrap_err();
        assert!(matches!(e, CheckpointError::Mismatch { .. }), "{e}");
        assert!(
            e.to_string().contains(&format!(
                "written by protocol version {}; this distray speaks {}",
                protocol::VERSION + 1,
                protocol::VERSION
            )),
            "{e}"
        );
    }

    #[test]
    fn another_render_is_refused_naming_the_difference() {
        let c = sample();
        let p = Path::new("c.ckpt");
        assert!(c.check_matches(p, &c.load, &c.pass_ends).is_ok());
        let mut l = c.load.clone();
        l.settings.spp = 32;
        let e = c
            .check_matches(p, &l, &c.pass_ends)
            .unwrap_err()
            .to_string();
        assert!(e.contains("spp 16 in the checkpoint, 32 now"), "{e}");
        let mut l = c.load.clone();
        l.files[0].sha256[0] = 0;
        let e = c
            .check_matches(p, &l, &c.pass_ends)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("the scene hash differs: scenes/a.toml changed"),
            "{e}"
        );
        let e = c.check_matches(p, &c.load, &[16]).unwrap_err().to_string();
        assert!(e.contains("the passes differ"), "{e}");
    }

    #[test]
    fn writes_atomically_over_the_previous_one() {
        let dir = std::env::temp_dir().join(format!("distray-ckpt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("out.ckpt");
        let mut c = sample();
        c.write(&path).unwrap();
        c.pass = 2;
        c.write(&path).unwrap();
        assert_eq!(Checkpoint::read(&path).unwrap().pass, 2);
        let names: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
        assert_eq!(names.len(), 1, "no temporary file is left");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
