//! Length-prefixed frames over a byte stream: a 4-byte big-endian length, then the payload.
//!
//! The length is checked against the limit before any buffer is reserved, and the payload is
//! read in bounded chunks, so a peer that announces 4 GiB and sends nothing costs nothing.
use super::protocol::{DecodeError, Message};
use std::io::{self, Read, Write};

/// Why a frame could not be read.
#[derive(Debug, thiserror::Error)]
pub enum FrameError {
    #[error("the connection closed")]
    Closed,
    #[error("the connection closed inside a frame ({got} of {len} bytes)")]
    Truncated { got: usize, len: usize },
    #[error(transparent)]
    Decode(#[from] DecodeError),
    #[error("{0}")]
    Io(#[from] io::Error),
}

/// Writes one message as a frame with a single `write_all`, so TCP_NODELAY sends it at once.
pub fn write_message(w: &mut impl Write, msg: &Message) -> io::Result<usize> {
    write_message_with(w, msg, &mut Vec::new())
}

/// [`write_message`] through `buf` (emptied first), whose memory a sender of many large
/// messages keeps.
pub fn write_message_with(
    w: &mut impl Write,
    msg: &Message,
    buf: &mut Vec<u8>,
) -> io::Result<usize> {
    let len = msg.encoded_len();
    buf.clear();
    buf.reserve_exact(4 + len);
    buf.extend_from_slice(&(len as u32).to_be_bytes());
    msg.encode_into(buf);
    w.write_all(buf)?;
    Ok(buf.len())
}

/// Writes a raw payload as one frame (the handshake's, which are not messages).
pub fn write_frame(w: &mut impl Write, payload: &[u8]) -> io::Result<usize> {
    let mut buf = Vec::with_capacity(4 + payload.len());
    buf.extend_from_slice(&(payload.len() as u32).to_be_bytes());
    buf.extend_from_slice(payload);
    w.write_all(&buf)?;
    Ok(buf.len())
}

/// Reads one frame's payload; `Closed` on a clean end of stream between frames.
pub fn read_frame(r: &mut impl Read, limit: usize) -> Result<Vec<u8>, FrameError> {
    let mut payload = Vec::new();
    read_frame_into(r, limit, &mut payload)?;
    Ok(payload)
}

/// [`read_frame`] into `payload` (emptied first), whose memory a reader of many frames keeps:
/// a large result then lands in pages already mapped.
pub fn read_frame_into(
    r: &mut impl Read,
    limit: usize,
    payload: &mut Vec<u8>,
) -> Result<(), FrameError> {
    payload.clear();
    let mut header = [0u8; 4];
    let mut got = 0;
    while got < 4 {
        match r.read(&mut header[got..]) {
            Ok(0) if got == 0 => return Err(FrameError::Closed),
            Ok(0) => return Err(FrameError::Truncated { got, len: 4 }),
            Ok(n) => got += n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e.into()),
        }
    }
    let len = u32::from_be_bytes(header) as usize;
    if len > limit {
        return Err(DecodeError::TooLarge { len, limit }.into());
    }
    // The announced length (at most the limit) is reserved at once, so that a large result is
    // read straight into place instead of being copied at every doubling: the OS commits
    // pages only as bytes arrive, so a peer that announces much and sends little costs
    // address space, not memory.
    payload.reserve_exact(len);
    let mut chunk = r.take(len as u64);
    let n = chunk.read_to_end(payload)?;
    if n < len {
        return Err(FrameError::Truncated { got: n, len });
    }
    Ok(())
}

/// Reads and decodes one message.
pub fn read_message(r: &mut impl Read, limit: usize) -> Result<(Message, usize), FrameError> {
    let payload = read_frame(r, limit)?;
    Ok((Message::decode(&payload)?, payload.len() + 4))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_round_trip_in_sequence() {
        let mut buf = Vec::new();
        write_message(&mut buf, &Message::Quit).unwrap();
        write_message(&mut buf, &Message::Failed { reason: "x".into() }).unwrap();
        assert_eq!(&buf[..4], &3u32.to_be_bytes());
        let mut r = &buf[..];
        assert_eq!(read_message(&mut r, 100).unwrap().0, Message::Quit);
        assert!(matches!(
            read_message(&mut r, 100).unwrap().0,
            Message::Failed { .. }
        ));
        assert!(matches!(read_frame(&mut r, 100), Err(FrameError::Closed)));
    }

    #[test]
    fn an_oversized_prefix_is_refused_before_allocating() {
        let bytes = u32::MAX.to_be_bytes();
        let e = read_frame(&mut &bytes[..], 64 << 20).unwrap_err();
        assert!(
            matches!(e, FrameError::Decode(DecodeError::TooLarge { len, .. }) if len == u32::MAX as usize),
            "{e}"
        );
    }

    #[test]
    fn truncated_frames_are_errors() {
        let mut buf = Vec::new();
        write_message(
            &mut buf,
            &Message::Failed {
                reason: "a reason".into(),
            },
        )
        .unwrap();
        for n in 1..buf.len() {
            let e = read_frame(&mut &buf[..n], 100).unwrap_err();
            assert!(matches!(e, FrameError::Truncated { .. }), "{n}: {e}");
        }
    }
}
