//! The messages between server and workers, and their binary encoding.
//!
//! The protocol knows nothing of its transports: a message encodes to one byte payload and
//! decodes from one. Framing (TCP's length prefix) and routing (MPI's ranks and tags) belong to
//! the transports.
//!
//! Every payload starts with the protocol version (u16) and the message kind (u8); all fields
//! are little-endian. A decoder fed any bytes returns a message or a [`DecodeError`], never
//! panics, and never allocates more than the payload it was given.
//!
//! Work is handed out as **tile rectangles** with a sample range, not as pixel spans: a
//! rectangle is 16 bytes whatever its size, keeps the rays of one task coherent, and maps
//! straight onto the film. Guided scheduling varies the rectangles' size, which spans would
//! buy only for irregular pixel sets that distray never needs.
pub use super::wire::DecodeError;
use super::wire::{Reader, Writer};
use crate::render::{Rect, Settings};
use crate::scene::desc::IntegratorKind;
use std::ops::Range;

/// Bumped whenever an encoding or its meaning changes. 2: `Traced::sum_sq` carries each
/// pixel's spread estimate ([`crate::render::film::task_spread`]), no longer its
/// sum of squared samples. 3: `Load::camera_node`. 4: the spread travels in bfloat16.
/// 5: `Fetch`, `FileChunk` and `ChunkAck` (a worker without the scene's files receives them
/// from the server), and `Failed` from the server (it cannot send a file).
pub const VERSION: u16 = 5;

/// The default limit on one frame, checked before anything is allocated.
pub const DEFAULT_MAX_FRAME: usize = 64 << 20;

/// A file the render depends on and the SHA-256 of its contents.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FileHash {
    /// As the server names it: relative to the working directory when it lies inside it.
    pub path: String,
    pub sha256: [u8; 32],
}

/// Server → worker: load this scene and camera, to render with these settings.
#[derive(Clone, Debug, PartialEq)]
pub struct Load {
    pub scene: String,
    pub camera: String,
    /// A glTF scene's camera by its node's name (`--camera-node`); empty for the default.
    pub camera_node: String,
    pub settings: Settings,
    /// The scene file, the camera file and every asset, in that order.
    pub files: Vec<FileHash>,
}

/// Server → worker: render samples `samples` of every pixel of `rect`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Task {
    pub id: u64,
    pub rect: Rect,
    pub samples: Range<u32>,
}

/// What a task cost the worker.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TaskStats {
    pub rays: u64,
    /// Thread time spent rendering the task.
    pub busy_seconds: f64,
    /// Samples whose radiance was NaN or infinite, replaced by zero.
    pub nan_samples: u64,
}

/// Worker → server: the sums of a finished task.
#[derive(Clone, Debug, PartialEq)]
pub struct Traced {
    /// The task it answers, as it was given (on the wire, the same fields as `Trace`).
    pub task: Task,
    /// Per pixel, row-major in `rect`: the sum of the samples' RGB.
    pub sum: Vec<[f32; 3]>,
    /// Per pixel: the RGB spread of the task's samples ([`crate::render::film::task_spread`]),
    /// for error estimates, rounded by [`wire_spread`]; the wire carries it in bfloat16.
    pub sum_sq: Vec<[f32; 3]>,
    pub stats: TaskStats,
}

/// Worker → server: ready, with this many render threads.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Loaded {
    pub threads: u32,
    /// The worker's host name, for messages and statistics.
    pub host: String,
}

/// Worker → server, after `Load`: send these files, which this worker lacks or holds in
/// another version, in chunks of at most `max_chunk` bytes (what fits in the worker's frame
/// limit).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Fetch {
    pub max_chunk: u32,
    /// Indices into `Load::files`, strictly ascending; the server sends the files in this
    /// order.
    pub files: Vec<u32>,
}

impl Fetch {
    /// The smallest `max_chunk` a server accepts: smaller chunks would only cost messages.
    pub const MIN_CHUNK: u32 = 4096;
}

/// Server → worker: bytes `offset..offset + bytes.len()` of file `index` of `Load::files`,
/// which is `total` bytes long. A file's chunks come in order, one file after the other; an
/// empty file is one empty chunk.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FileChunk {
    pub index: u32,
    pub offset: u64,
    pub total: u64,
    pub bytes: Vec<u8>,
}

impl FileChunk {
    /// A chunk's payload beyond its bytes: the header, index, offset, total and length.
    pub const OVERHEAD: usize = HEADER_LEN + 4 + 8 + 8 + 4;

    /// The largest chunk of file bytes whose frame stays within `max_frame`.
    pub fn max_bytes_within(max_frame: usize) -> u32 {
        max_frame
            .saturating_sub(Self::OVERHEAD)
            .min(u32::MAX as usize) as u32
    }
}

/// Every message of the protocol.
#[derive(Clone, Debug, PartialEq)]
pub enum Message {
    Load(Box<Load>),
    Trace(Task),
    Quit,
    Loaded(Loaded),
    Traced(Box<Traced>),
    /// The worker cannot go on (it cannot load the scene, or its files differ); or, from the
    /// server to a worker it drops, the server cannot go on with it (it cannot send a file).
    Failed {
        reason: String,
    },
    Fetch(Fetch),
    FileChunk(FileChunk),
    /// Worker → server: the chunk at `offset` of file `index` is written; the server may send
    /// another.
    ChunkAck {
        index: u32,
        offset: u64,
    },
}

/// The message kinds; their numbers are the wire's kind byte and the MPI tags.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Kind {
    Load = 1,
    Trace = 2,
    Quit = 3,
    Loaded = 4,
    Traced = 5,
    Failed = 6,
    Fetch = 7,
    FileChunk = 8,
    ChunkAck = 9,
}

impl Kind {
    pub fn from_u8(v: u8) -> Option<Kind> {
        Some(match v {
            1 => Kind::Load,
            2 => Kind::Trace,
            3 => Kind::Quit,
            4 => Kind::Loaded,
            5 => Kind::Traced,
            6 => Kind::Failed,
            7 => Kind::Fetch,
            8 => Kind::FileChunk,
            9 => Kind::ChunkAck,
            _ => return None,
        })
    }
}

impl Message {
    pub fn kind(&self) -> Kind {
        match self {
            Message::Load(_) => Kind::Load,
            Message::Trace(_) => Kind::Trace,
            Message::Quit => Kind::Quit,
            Message::Loaded(_) => Kind::Loaded,
            Message::Traced(_) => Kind::Traced,
            Message::Failed { .. } => Kind::Failed,
            Message::Fetch(_) => Kind::Fetch,
            Message::FileChunk(_) => Kind::FileChunk,
            Message::ChunkAck { .. } => Kind::ChunkAck,
        }
    }

    /// The payload's size in bytes, without encoding it.
    pub fn encoded_len(&self) -> usize {
        HEADER_LEN
            + match self {
                Message::Load(l) => {
                    4 + l.scene.len()
                        + 4
                        + l.camera.len()
                        + 4
                        + l.camera_node.len()
                        + SETTINGS_LEN
                        + 4
                        + l.files.iter().map(|f| 4 + f.path.len() + 32).sum::<usize>()
                }
                Message::Trace(_) => TASK_LEN,
                Message::Quit => 0,
                Message::Loaded(l) => 4 + 4 + l.host.len(),
                Message::Traced(t) => t.body_len(),
                Message::Failed { reason } => 4 + reason.len(),
                Message::Fetch(f) => 4 + 4 + 4 * f.files.len(),
                Message::FileChunk(c) => FileChunk::OVERHEAD - HEADER_LEN + c.bytes.len(),
                Message::ChunkAck { .. } => 4 + 8,
            }
    }

    /// The binary payload.
    pub fn encode(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.encoded_len());
        self.encode_into(&mut out);
        out
    }

    /// Appends the payload to `out` (a transport may have put its own header there first).
    pub fn encode_into(&self, out: &mut Vec<u8>) {
        let start = out.len();
        let mut w = Writer {
            bytes: std::mem::take(out),
        };
        w.bytes.reserve(self.encoded_len());
        w.u16(VERSION);
        w.u8(self.kind() as u8);
        match self {
            Message::Load(l) => {
                w.str(&l.scene);
                w.str(&l.camera);
                w.str(&l.camera_node);
                write_settings(&mut w, &l.settings);
                w.u32(l.files.len() as u32);
                for f in &l.files {
                    w.str(&f.path);
                    w.raw(&f.sha256);
                }
            }
            Message::Trace(t) => write_task(&mut w, t),
            Message::Quit => {}
            Message::Loaded(l) => {
                w.u32(l.threads);
                w.str(&l.host);
            }
            Message::Traced(t) => {
                write_task(&mut w, &t.task);
                w.u64(t.stats.rays);
                w.f64(t.stats.busy_seconds);
                w.u64(t.stats.nan_samples);
                w.f32s(&t.sum);
                w.bf16s(&t.sum_sq);
            }
            Message::Failed { reason } => w.str(reason),
            Message::Fetch(f) => {
                w.u32(f.max_chunk);
                w.u32(f.files.len() as u32);
                for &i in &f.files {
                    w.u32(i);
                }
            }
            Message::FileChunk(c) => {
                w.u32(c.index);
                w.u64(c.offset);
                w.u64(c.total);
                w.u32(c.bytes.len() as u32);
                w.raw(&c.bytes);
            }
            Message::ChunkAck { index, offset } => {
                w.u32(*index);
                w.u64(*offset);
            }
        }
        debug_assert_eq!(w.bytes.len() - start, self.encoded_len());
        *out = w.bytes;
    }

    /// Decodes one payload. Checks the version, the kind, every length and that nothing
    /// trails; a `Traced` must carry exactly one value per pixel of its rectangle.
    pub fn decode(bytes: &[u8]) -> Result<Message, DecodeError> {
        if bytes.is_empty() {
            return Err(DecodeError::Empty);
        }
        let mut r = Reader::new(bytes);
        let version = r.u16("version")?;
        if version != VERSION {
            return Err(DecodeError::Version {
                got: version,
                want: VERSION,
            });
        }
        let kind_byte = r.u8("kind")?;
        let kind = Kind::from_u8(kind_byte).ok_or(DecodeError::UnknownKind(kind_byte))?;
        let msg = match kind {
            Kind::Load => {
                let scene = r.str("scene path")?;
                let camera = r.str("camera path")?;
                let camera_node = r.str("camera node")?;
                let settings = read_settings(&mut r)?;
                let n = r.u32("file count")? as usize;
                // Each entry takes at least 36 bytes: refuse counts the payload cannot hold.
                if n > r.remaining() / 36 {
                    return Err(DecodeError::Invalid(format!(
                        "{n} files cannot fit in {} bytes",
                        r.remaining()
                    )));
                }
                let mut files = Vec::with_capacity(n);
                for _ in 0..n {
                    let path = r.str("file path")?;
                    let sha256 = r.digest("file hash")?;
                    files.push(FileHash { path, sha256 });
                }
                Message::Load(Box::new(Load {
                    scene,
                    camera,
                    camera_node,
                    settings,
                    files,
                }))
            }
            Kind::Trace => Message::Trace(read_task(&mut r)?),
            Kind::Quit => Message::Quit,
            Kind::Loaded => {
                let threads = r.u32("threads")?;
                if threads == 0 {
                    return Err(DecodeError::Invalid("a worker with 0 threads".into()));
                }
                Message::Loaded(Loaded {
                    threads,
                    host: r.str("host")?,
                })
            }
            Kind::Traced => {
                let task = read_task(&mut r)?;
                let stats = TaskStats {
                    rays: r.u64("rays")?,
                    busy_seconds: r.f64("busy seconds")?,
                    nan_samples: r.u64("NaN samples")?,
                };
                if !stats.busy_seconds.is_finite() || stats.busy_seconds < 0.0 {
                    return Err(DecodeError::Invalid(format!(
                        "busy seconds {}",
                        stats.busy_seconds
                    )));
                }
                let rect = task.rect;
                let n = rect.pixel_count();
                if n.saturating_mul(PIXEL_BYTES) != r.remaining() as u64 {
                    return Err(DecodeError::Invalid(format!(
                        "a {}x{} rectangle needs {} bytes of pixels, the frame has {}",
                        rect.w,
                        rect.h,
                        n.saturating_mul(PIXEL_BYTES),
                        r.remaining()
                    )));
                }
                let sum = r.f32s(n as usize, "pixel sums")?;
                let sum_sq = r.bf16s(n as usize, "pixel spreads")?;
                Message::Traced(Box::new(Traced {
                    task,
                    sum,
                    sum_sq,
                    stats,
                }))
            }
            Kind::Failed => Message::Failed {
                reason: r.str("reason")?,
            },
            Kind::Fetch => Message::Fetch(read_fetch(&mut r)?),
            Kind::FileChunk => Message::FileChunk(read_chunk(&mut r)?),
            Kind::ChunkAck => Message::ChunkAck {
                index: r.u32("file index")?,
                offset: r.u64("offset")?,
            },
        };
        r.finish()?;
        Ok(msg)
    }
}

impl Traced {
    /// Its payload's size in bytes as a `Traced` message, without encoding it.
    pub fn encoded_len(&self) -> usize {
        HEADER_LEN + self.body_len()
    }

    /// The bytes after the header: the task, the stats, one sum and one spread per pixel.
    fn body_len(&self) -> usize {
        TASK_LEN + 24 + self.sum.len() * PIXEL_BYTES as usize
    }
}

/// Bytes per pixel of a `Traced`: the RGB sum in `f32` and the RGB spread in bfloat16.
pub const PIXEL_BYTES: u64 = 12 + 6;

/// A pixel's spread as it goes on the wire: rounded to bfloat16 (8 significant bits, ample for
/// an error estimate whose own statistical error is larger), at the source, so that every
/// transport (the in-process one sends no bytes) hands the server the same values.
pub fn wire_spread(v: f64) -> f32 {
    super::wire::round_bf16(v as f32)
}

/// Every payload starts with the version (u16) and the kind (u8).
const HEADER_LEN: usize = 2 + 1;
const SETTINGS_LEN: usize = 4 + 4 + 4 + 1 + 4 + 8;
const TASK_LEN: usize = 8 + 16 + 8;

fn write_settings(w: &mut Writer, s: &Settings) {
    w.u32(s.width);
    w.u32(s.height);
    w.u32(s.spp);
    w.u8(match s.integrator {
        IntegratorKind::Whitted => 0,
        IntegratorKind::Path => 1,
        IntegratorKind::Constant => 2,
    });
    w.u32(s.max_depth);
    w.u64(s.seed);
}

fn read_settings(r: &mut Reader) -> Result<Settings, DecodeError> {
    let width = r.u32("width")?;
    let height = r.u32("height")?;
    let spp = r.u32("spp")?;
    let integrator = match r.u8("integrator")? {
        0 => IntegratorKind::Whitted,
        1 => IntegratorKind::Path,
        2 => IntegratorKind::Constant,
        k => return Err(DecodeError::Invalid(format!("integrator {k}"))),
    };
    let s = Settings {
        width,
        height,
        spp,
        integrator,
        max_depth: r.u32("max depth")?,
        seed: r.u64("seed")?,
    };
    s.validate().map_err(DecodeError::Invalid)?;
    Ok(s)
}

fn read_fetch(r: &mut Reader) -> Result<Fetch, DecodeError> {
    let max_chunk = r.u32("largest chunk")?;
    let n = r.u32("file count")? as usize;
    // Four bytes each: refuse counts the payload cannot hold before reserving anything.
    if n > r.remaining() / 4 {
        return Err(DecodeError::Invalid(format!(
            "{n} file indices cannot fit in {} bytes",
            r.remaining()
        )));
    }
    let mut files = Vec::with_capacity(n);
    for _ in 0..n {
        let i = r.u32("file index")?;
        if files.last().is_some_and(|&last| i <= last) {
            return Err(DecodeError::Invalid(format!(
                "file indices not strictly ascending ({} then {i})",
                files.last().expect("checked")
            )));
        }
        files.push(i);
    }
    Ok(Fetch { max_chunk, files })
}

fn read_chunk(r: &mut Reader) -> Result<FileChunk, DecodeError> {
    let index = r.u32("file index")?;
    let offset = r.u64("offset")?;
    let total = r.u64("file size")?;
    let len = r.u32("chunk length")?;
    if offset.checked_add(len as u64).is_none_or(|end| end > total) {
        return Err(DecodeError::Invalid(format!(
            "a chunk of {len} bytes at {offset} of a file of {total}"
        )));
    }
    let bytes = r.take(len as usize, "chunk bytes")?.to_vec();
    Ok(FileChunk {
        index,
        offset,
        total,
        bytes,
    })
}

fn write_task(w: &mut Writer, t: &Task) {
    w.u64(t.id);
    w.u32(t.rect.x);
    w.u32(t.rect.y);
    w.u32(t.rect.w);
    w.u32(t.rect.h);
    w.u32(t.samples.start);
    w.u32(t.samples.end);
}

fn read_task(r: &mut Reader) -> Result<Task, DecodeError> {
    let id = r.u64("task id")?;
    let rect = Rect {
        x: r.u32("x")?,
        y: r.u32("y")?,
        w: r.u32("width")?,
        h: r.u32("height")?,
    };
    let samples = r.u32("first sample")?..r.u32("end sample")?;
    if rect.w == 0 || rect.h == 0 || samples.is_empty() {
        return Err(DecodeError::Invalid(format!(
            "empty task: {}x{} pixels, samples {}..{}",
            rect.w, rect.h, samples.start, samples.end
        )));
    }
    if rect.x.checked_add(rect.w).is_none() || rect.y.checked_add(rect.h).is_none() {
        return Err(DecodeError::Invalid("rectangle overflows u32".into()));
    }
    Ok(Task { id, rect, samples })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings() -> Settings {
        Settings {
            width: 64,
            height: 48,
            spp: 9,
            integrator: IntegratorKind::Whitted,
            max_depth: 6,
            seed: 0xdead_beef_1234,
        }
    }

    fn traced() -> Message {
        let rect = Rect {
            x: 8,
            y: 16,
            w: 3,
            h: 2,
        };
        Message::Traced(Box::new(Traced {
            task: Task {
                id: 77,
                rect,
                samples: 4..9,
            },
            sum: (0..6).map(|i| [i as f32, 0.5, -0.0]).collect(),
            sum_sq: (0..6)
                .map(|i| [1e-30, i as f32 * 3.0, f32::MAX].map(super::super::wire::round_bf16))
                .collect(),
            stats: TaskStats {
                rays: 123456789012,
                busy_seconds: 0.25,
                nan_samples: 3,
            },
        }))
    }

    fn all() -> Vec<Message> {
        vec![
            Message::Load(Box::new(Load {
                scene: "scenes/cornell.toml".into(),
                camera: "cameras/a camera é.toml".into(),
                camera_node: "Camera".into(),
                settings: settings(),
                files: vec![
                    FileHash {
                        path: "scenes/cornell.toml".into(),
                        sha256: [7; 32],
                    },
                    FileHash {
                        path: "x".into(),
                        sha256: [0; 32],
                    },
                ],
            })),
            Message::Trace(Task {
                id: u64::MAX,
                rect: Rect {
                    x: 0,
                    y: 0,
                    w: 16,
                    h: 16,
                },
                samples: 0..u32::MAX,
            }),
            Message::Quit,
            Message::Loaded(Loaded {
                threads: 8,
                host: "node17".into(),
            }),
            traced(),
            Message::Failed {
                reason: "scenes/cornell.toml: content differs".into(),
            },
            Message::Fetch(Fetch {
                max_chunk: 1 << 20,
                files: vec![0, 2, 7],
            }),
            Message::Fetch(Fetch {
                max_chunk: Fetch::MIN_CHUNK,
                files: vec![],
            }),
            Message::FileChunk(FileChunk {
                index: 2,
                offset: 4096,
                total: 4101,
                bytes: b"tail\n".to_vec(),
            }),
            Message::FileChunk(FileChunk {
                index: 0,
                offset: 0,
                total: 0,
                bytes: vec![],
            }),
            Message::ChunkAck {
                index: 2,
                offset: u64::MAX,
            },
        ]
    }

    #[test]
    fn every_message_round_trips_bit_for_bit() {
        for m in all() {
            let bytes = m.encode();
            assert_eq!(bytes.len(), m.encoded_len(), "{m:?}");
            if let Message::Traced(t) = &m {
                assert_eq!(bytes.len(), t.encoded_len());
            }
            assert_eq!(&bytes[..2], &VERSION.to_le_bytes());
            assert_eq!(bytes[2], m.kind() as u8);
            let back = Message::decode(&bytes).unwrap();
            assert_eq!(back, m);
            assert_eq!(back.encode(), bytes);
        }
    }

    /// The spread is rounded once, at the source, to within 2⁻⁸ of its value (half an ulp of
    /// 8 significant bits), and the wire keeps the rounded value exactly; a pixel costs 18 bytes.
    #[test]
    fn spreads_travel_in_bfloat16_rounded_at_the_source() {
        let mut s = 12345u32;
        for _ in 0..100_000 {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            let v = f32::from_bits(s & 0x7fff_ffff);
            if !v.is_finite() {
                continue;
            }
            let r = wire_spread(v as f64);
            assert!(r.is_finite(), "{v} saturates, not {r}");
            if v.is_normal() && v < 3.3e38 {
                assert!(((r - v) / v).abs() <= 1.0 / 256.0, "{v} -> {r}");
            }
            assert_eq!(
                super::super::wire::round_bf16(r),
                r,
                "rounding twice changes {v}"
            );
        }
        assert_eq!(wire_spread(f32::MAX as f64), half::bf16::MAX.to_f32());
        assert_eq!(wire_spread(0.0), 0.0);
        let Message::Traced(t) = traced() else {
            unreachable!()
        };
        assert_eq!(t.encoded_len(), HEADER_LEN + TASK_LEN + 24 + 6 * 18);
        // A spread not rounded at the source is rounded on the wire the same way.
        let mut raw = (*t).clone();
        raw.sum_sq[0] = [1.0 + 1.0 / 1024.0, 3.0e38, 7.0];
        let Message::Traced(back) =
            Message::decode(&Message::Traced(Box::new(raw)).encode()).unwrap()
        else {
            unreachable!()
        };
        let want = [1.0 + 1.0 / 1024.0, 3.0e38, 7.0].map(|v: f64| wire_spread(v));
        assert_eq!(back.sum_sq[0], want);
    }

    #[test]
    fn every_truncation_is_an_error_not_a_panic() {
        for m in all() {
            let bytes = m.encode();
            for n in 0..bytes.len() {
                assert!(Message::decode(&bytes[..n]).is_err(), "{m:?} cut at {n}");
            }
        }
    }

    #[test]
    fn trailing_bytes_are_refused() {
        let mut bytes = Message::Quit.encode();
        bytes.push(0);
        assert_eq!(Message::decode(&bytes), Err(DecodeError::Trailing(1)));
    }

    #[test]
    fn unknown_kind_and_version_are_named() {
        let mut bytes = Message::Quit.encode();
        bytes[2] = 42;
        assert_eq!(Message::decode(&bytes), Err(DecodeError::UnknownKind(42)));
        let mut bytes = Message::Quit.encode();
        bytes[0] = 99;
        let e = Message::decode(&bytes).unwrap_err();
        assert!(e.to_string().contains("version 99"), "{e}");
    }

    #[test]
    fn hostile_lengths_allocate_nothing() {
        // A string length of 4 GiB in a tiny frame.
        let mut w = Writer::default();
        w.u16(VERSION);
        w.u8(Kind::Failed as u8);
        w.u32(u32::MAX);
        assert!(matches!(
            Message::decode(&w.bytes),
            Err(DecodeError::Truncated { .. })
        ));
        // A Traced whose rectangle claims 2^64 pixels.
        let mut w = Writer::default();
        w.u16(VERSION);
        w.u8(Kind::Traced as u8);
        write_task(
            &mut w,
            &Task {
                id: 1,
                rect: Rect {
                    x: 0,
                    y: 0,
                    w: u32::MAX,
                    h: u32::MAX,
                },
                samples: 0..1,
            },
        );
        w.u64(0);
        w.f64(0.0);
        w.u64(0);
        assert!(matches!(
            Message::decode(&w.bytes),
            Err(DecodeError::Invalid(_))
        ));
        // A Load claiming 2^32-1 files.
        let mut w = Writer::default();
        w.u16(VERSION);
        w.u8(Kind::Load as u8);
        w.str("a");
        w.str("b");
        w.str("");
        write_settings(&mut w, &settings());
        w.u32(u32::MAX);
        assert!(matches!(
            Message::decode(&w.bytes),
            Err(DecodeError::Invalid(_))
        ));
    }

    #[test]
    fn hostile_fetches_and_chunks_are_refused_before_allocating() {
        let invalid = |w: &Writer| {
            let e = Message::decode(&w.bytes).unwrap_err();
            assert!(matches!(e, DecodeError::Invalid(_)), "{e}");
            e.to_string()
        };
        // A Fetch claiming 2^32-1 files in a tiny frame.
        let mut w = Writer::default();
        w.u16(VERSION);
        w.u8(Kind::Fetch as u8);
        w.u32(1 << 20);
        w.u32(u32::MAX);
        w.u32(0);
        assert!(invalid(&w).contains("cannot fit"));
        // Indices out of order, or twice.
        for pair in [[3, 1], [2, 2]] {
            let mut w = Writer::default();
            w.u16(VERSION);
            w.u8(Kind::Fetch as u8);
            w.u32(1 << 20);
            w.u32(2);
            pair.iter().for_each(|&i| w.u32(i));
            assert!(invalid(&w).contains("ascending"));
        }
        // A chunk of 4 GiB in a tiny frame: truncated, nothing reserved.
        let chunk = |offset: u64, total: u64, len: u32| {
            let mut w = Writer::default();
            w.u16(VERSION);
            w.u8(Kind::FileChunk as u8);
            w.u32(0);
            w.u64(offset);
            w.u64(total);
            w.u32(len);
            w.raw(b"abcd");
            w
        };
        assert!(matches!(
            Message::decode(&chunk(0, u64::MAX, u32::MAX).bytes),
            Err(DecodeError::Truncated { .. })
        ));
        // Bytes past the size the chunk announces, and an offset that overflows.
        assert!(invalid(&chunk(2, 5, 4)).contains("of a file of 5"));
        assert!(invalid(&chunk(u64::MAX - 1, u64::MAX, 4)).contains("at 18446744073709551614"));
        assert_eq!(
            Message::decode(&chunk(1, 5, 4).bytes).unwrap(),
            Message::FileChunk(FileChunk {
                index: 0,
                offset: 1,
                total: 5,
                bytes: b"abcd".to_vec()
            })
        );
        assert_eq!(FileChunk::max_bytes_within(1 << 20), (1 << 20) - 27);
        assert_eq!(FileChunk::max_bytes_within(10), 0);
        let c = Message::FileChunk(FileChunk {
            index: 1,
            offset: 0,
            total: 3,
            bytes: vec![1, 2, 3],
        });
        assert_eq!(c.encoded_len(), FileChunk::OVERHEAD + 3);
    }

    #[test]
    fn a_pixel_count_that_does_not_match_the_rectangle_is_refused() {
        let mut bytes = traced().encode();
        bytes.truncate(bytes.len() - PIXEL_BYTES as usize);
        assert!(matches!(
            Message::decode(&bytes),
            Err(DecodeError::Invalid(_))
        ));
    }

    #[test]
    fn invalid_settings_and_empty_tasks_are_refused() {
        let mut m = all().remove(0);
        if let Message::Load(l) = &mut m {
            l.settings.spp = 0;
        }
        assert!(matches!(
            Message::decode(&m.encode()),
            Err(DecodeError::Invalid(_))
        ));
        let t = Message::Trace(Task {
            id: 1,
            rect: Rect {
                x: 0,
                y: 0,
                w: 0,
                h: 4,
            },
            samples: 0..1,
        });
        assert!(Message::decode(&t.encode()).is_err());
    }

    #[test]
    fn random_bytes_never_panic() {
        let mut state = 0x1234_5678_u64;
        for len in 0..400 {
            let mut bytes: Vec<u8> = (0..len)
                .map(|_| {
                    state = state.wrapping_mul(6364136223846793005).wrapping_add(1);
                    (state >> 56) as u8
                })
                .collect();
            if len >= 3 {
                bytes[..2].copy_from_slice(&VERSION.to_le_bytes());
                bytes[2] = 1 + (len % 9) as u8;
            }
            let _ = Message::decode(&bytes);
        }
    }
}
