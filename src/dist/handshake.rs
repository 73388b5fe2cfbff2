//! The TCP handshake: protocol versions and mutual HMAC-SHA256 challenge–response.
//!
//! Before any [`Message`](super::protocol::Message) crosses a TCP connection, each side proves
//! that it holds the shared secret, without sending it:
//!
//! 1. server → worker, `Hello`: magic, protocol version, whether a token is required, and a
//!    fresh 32-byte nonce `Ns`;
//! 2. worker → server, `Reply`: magic, its version, its own fresh nonce `Nw`, and
//!    `HMAC(secret, "distray worker" ‖ Ns ‖ Nw)`;
//! 3. server → worker, `Accept` with `HMAC(secret, "distray server" ‖ Nw ‖ Ns)`, or `Refuse`
//!    with a reason.
//!
//! A recorded `Reply` is useless on another connection, whose `Ns` differs; a recorded
//! `Accept` is useless to a fake server, since `Nw` differs. MACs are checked with `hmac`'s
//! constant-time comparison. Without a token (loopback only) the key is empty: the exchange
//! still checks versions and that neither side expects a token the other lacks.
//!
//! The module is sans-IO: it turns payloads into payloads. [`super::tcp`] carries them in
//! ordinary length-prefixed frames, which lets the fuzzer drive it with bytes.
use super::protocol::VERSION;
use super::token::Token;
use hmac::{Hmac, Mac};
use sha2::Sha256;

type HmacSha256 = Hmac<Sha256>;

/// Largest handshake frame: they are all a few dozen bytes, plus a refusal's reason.
pub const MAX_HANDSHAKE_FRAME: usize = 1024;

const HELLO: &[u8; 4] = b"DRS1";
const REPLY: &[u8; 4] = b"DRW1";
const ACCEPT: &[u8; 4] = b"DRA1";
const REFUSE: &[u8; 4] = b"DRX1";
const NONCE: usize = 32;
const MAC: usize = 32;

/// Why a handshake failed. Each says what the user can do about it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum HandshakeError {
    #[error("it does not speak the distray protocol (bad handshake: {0})")]
    Malformed(String),
    #[error(
        "protocol version mismatch: the server speaks version {server}, the worker version {worker}; run the same distray build on both"
    )]
    Version { server: u16, worker: u16 },
    #[error(
        "authentication failed: the worker's token does not match the server's (check --token-file or DISTRAY_TOKEN on both sides)"
    )]
    BadToken,
    #[error(
        "the server requires a token and this worker has none: pass --token-file FILE or set DISTRAY_TOKEN"
    )]
    TokenMissing,
    #[error(
        "this worker has a token but the server runs without one; drop the worker's token or give the server the same one"
    )]
    TokenUnexpected,
    #[error("the server could not prove it knows the token: it is not the server you meant")]
    ServerNotAuthentic,
    #[error("the server refused the handshake: {0}")]
    Refused(String),
    #[error("no random numbers for a nonce: {0}")]
    Random(String),
}

fn nonce() -> Result<[u8; NONCE], HandshakeError> {
    let mut n = [0u8; NONCE];
    getrandom::fill(&mut n).map_err(|e| HandshakeError::Random(e.to_string()))?;
    Ok(n)
}

fn mac(token: Option<&Token>, label: &[u8], a: &[u8; NONCE], b: &[u8; NONCE]) -> HmacSha256 {
    let key = token.map_or(&[][..], Token::bytes);
    let mut m = HmacSha256::new_from_slice(key).expect("HMAC takes keys of any length");
    m.update(label);
    m.update(&[VERSION as u8, (VERSION >> 8) as u8]);
    m.update(a);
    m.update(b);
    m
}

/// Splits a payload into magic and fields, checking its exact length.
fn fields<'a>(payload: &'a [u8], magic: &[u8; 4], len: usize) -> Result<&'a [u8], HandshakeError> {
    if payload.len() < 4 || &payload[..4] != magic {
        let start = &payload[..payload.len().min(4)];
        return Err(HandshakeError::Malformed(format!(
            "expected {:?}, got {:?}",
            String::from_utf8_lossy(magic),
            String::from_utf8_lossy(start)
        )));
    }
    // Every version starts with its version number, so a mismatch is reported as one even
    // when the rest of the layout differs.
    if payload.len() >= 6 {
        let v = u16::from_le_bytes([payload[4], payload[5]]);
        if v != VERSION {
            return Err(HandshakeError::Version {
                server: if magic == REPLY { VERSION } else { v },
                worker: if magic == REPLY { v } else { VERSION },
            });
        }
    }
    if payload.len() != len {
        return Err(HandshakeError::Malformed(format!(
            "{} bytes where {len} were expected",
            payload.len()
        )));
    }
    Ok(&payload[6..])
}

fn array<const N: usize>(b: &[u8]) -> [u8; N] {
    let mut a = [0u8; N];
    a.copy_from_slice(&b[..N]);
    a
}

/// The server's side of one connection's handshake.
pub struct ServerHandshake<'a> {
    token: Option<&'a Token>,
    nonce: [u8; NONCE],
}

impl<'a> ServerHandshake<'a> {
    /// A handshake with a fresh nonce, and the `Hello` payload to send.
    pub fn start(token: Option<&'a Token>) -> Result<(Self, Vec<u8>), HandshakeError> {
        Ok(Self::with_nonce(token, nonce()?))
    }

    /// As [`start`](Self::start) with a given nonce (tests and fuzzing).
    pub fn with_nonce(token: Option<&'a Token>, nonce: [u8; NONCE]) -> (Self, Vec<u8>) {
        let mut hello = Vec::with_capacity(4 + 2 + 1 + NONCE);
        hello.extend_from_slice(HELLO);
        hello.extend_from_slice(&VERSION.to_le_bytes());
        hello.push(token.is_some() as u8);
        hello.extend_from_slice(&nonce);
        (ServerHandshake { token, nonce }, hello)
    }

    /// Checks the worker's `Reply`. On success, the `Accept` payload to send; on failure, the
    /// error and the `Refuse` payload that tells the worker why.
    pub fn on_reply(&self, payload: &[u8]) -> Result<Vec<u8>, (HandshakeError, Vec<u8>)> {
        let refuse = |e: HandshakeError| {
            let mut out = REFUSE.to_vec();
            out.extend_from_slice(&VERSION.to_le_bytes());
            out.extend_from_slice(e.to_string().as_bytes());
            (e, out)
        };
        let f = fields(payload, REPLY, 6 + 1 + NONCE + MAC).map_err(refuse)?;
        let has_token = f[0];
        let theirs: [u8; NONCE] = array(&f[1..]);
        let tag = &f[1 + NONCE..];
        let m = mac(self.token, b"distray worker", &self.nonce, &theirs);
        if m.verify_slice(tag).is_err() {
            return Err(refuse(match (self.token.is_some(), has_token) {
                (true, 0) => HandshakeError::TokenMissing,
                (false, 1) => HandshakeError::TokenUnexpected,
                _ => HandshakeError::BadToken,
            }));
        }
        let proof = mac(self.token, b"distray server", &theirs, &self.nonce).finalize();
        let mut out = ACCEPT.to_vec();
        out.extend_from_slice(&VERSION.to_le_bytes());
        out.extend_from_slice(&proof.into_bytes());
        Ok(out)
    }
}

/// The worker's side of the handshake.
pub struct WorkerHandshake<'a> {
    token: Option<&'a Token>,
    server_nonce: [u8; NONCE],
    nonce: [u8; NONCE],
}

impl<'a> WorkerHandshake<'a> {
    /// Reads the server's `Hello`; returns the handshake and the `Reply` payload to send.
    /// A version mismatch is an error here too, but the caller should still send the
    /// reply (see [`reply_anyway`](Self::reply_anyway)) so the server can log it.
    pub fn on_hello(
        token: Option<&'a Token>,
        payload: &[u8],
    ) -> Result<(Self, Vec<u8>), HandshakeError> {
        Self::on_hello_with_nonce(token, payload, nonce()?)
    }

    /// As [`on_hello`](Self::on_hello) with a given nonce (tests and fuzzing).
    pub fn on_hello_with_nonce(
        token: Option<&'a Token>,
        payload: &[u8],
        nonce: [u8; NONCE],
    ) -> Result<(Self, Vec<u8>), HandshakeError> {
        // Whether the server wants a token (`f[0]`) is for the server to judge: a reply
        // without one gets a refusal that says so, logged on both sides.
        let f = fields(payload, HELLO, 6 + 1 + NONCE)?;
        let hs = WorkerHandshake {
            token,
            server_nonce: array(&f[1..]),
            nonce,
        };
        let tag = mac(token, b"distray worker", &hs.server_nonce, &nonce).finalize();
        let mut out = REPLY.to_vec();
        out.extend_from_slice(&VERSION.to_le_bytes());
        out.push(token.is_some() as u8);
        out.extend_from_slice(&nonce);
        out.extend_from_slice(&tag.into_bytes());
        Ok((hs, out))
    }

    /// A `Reply` that carries only this build's version, for a server whose `Hello` could
    /// not be accepted: the server then logs the mismatch too.
    pub fn reply_anyway() -> Vec<u8> {
        let mut out = REPLY.to_vec();
        out.extend_from_slice(&VERSION.to_le_bytes());
        out
    }

    /// Checks the server's answer: its proof, or its reason for refusing.
    pub fn on_answer(&self, payload: &[u8]) -> Result<(), HandshakeError> {
        if payload.starts_with(REFUSE) {
            let reason = payload.get(6..).unwrap_or_default();
            return Err(HandshakeError::Refused(
                String::from_utf8_lossy(reason).into_owned(),
            ));
        }
        let f = fields(payload, ACCEPT, 6 + MAC)?;
        mac(
            self.token,
            b"distray server",
            &self.nonce,
            &self.server_nonce,
        )
        .verify_slice(f)
        .map_err(|_| HandshakeError::ServerNotAuthentic)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn token(s: &str) -> Token {
        Token::new(s.as_bytes().to_vec(), "test").unwrap()
    }

    fn run(server: Option<&Token>, worker: Option<&Token>) -> Result<(), HandshakeError> {
        let (s, hello) = ServerHandshake::start(server)?;
        let (w, reply) = WorkerHandshake::on_hello(worker, &hello)?;
        match s.on_reply(&reply) {
            Ok(accept) => w.on_answer(&accept),
            Err((e, refuse)) => {
                // The worker learns the same reason.
                let seen = w.on_answer(&refuse).unwrap_err();
                assert_eq!(seen, HandshakeError::Refused(e.to_string()));
                Err(e)
            }
        }
    }

    #[test]
    fn matching_tokens_or_none_succeed() {
        let t = token("0123456789abcdef0123");
        run(Some(&t), Some(&t)).unwrap();
        run(None, None).unwrap();
    }

    #[test]
    fn mismatches_name_their_cause() {
        let (a, b) = (token("0123456789abcdef0123"), token("0123456789abcdef0124"));
        assert_eq!(run(Some(&a), Some(&b)), Err(HandshakeError::BadToken));
        assert_eq!(run(Some(&a), None), Err(HandshakeError::TokenMissing));
        assert_eq!(run(None, Some(&a)), Err(HandshakeError::TokenUnexpected));
    }

    #[test]
    fn a_replayed_reply_fails_on_a_new_connection() {
        let t = token("0123456789abcdef0123");
        let (s1, hello1) = ServerHandshake::start(Some(&t)).unwrap();
        let (_, reply1) = WorkerHandshake::on_hello(Some(&t), &hello1).unwrap();
        assert!(s1.on_reply(&reply1).is_ok());
        let (s2, _) = ServerHandshake::start(Some(&t)).unwrap();
        assert_eq!(
            s2.on_reply(&reply1).unwrap_err().0,
            HandshakeError::BadToken
        );
    }

    #[test]
    fn a_replayed_accept_does_not_authenticate_a_fake_server() {
        let t = token("0123456789abcdef0123");
        let (s, hello) = ServerHandshake::start(Some(&t)).unwrap();
        let (w1, reply) = WorkerHandshake::on_hello(Some(&t), &hello).unwrap();
        let accept = s.on_reply(&reply).unwrap();
        w1.on_answer(&accept).unwrap();
        // Same hello replayed by a fake server, a new worker nonce: the old proof fails.
        let (w2, _) = WorkerHandshake::on_hello(Some(&t), &hello).unwrap();
        assert_eq!(
            w2.on_answer(&accept),
            Err(HandshakeError::ServerNotAuthentic)
        );
    }

    #[test]
    fn versions_are_checked_both_ways() {
        let (_, mut hello) = ServerHandshake::start(None).unwrap();
        hello[4..6].copy_from_slice(&(VERSION + 1).to_le_bytes());
        let e = WorkerHandshake::on_hello(None, &hello).err().unwrap();
        assert_eq!(
            e,
            HandshakeError::Version {
                server: VERSION + 1,
                worker: VERSION
            }
        );
        let (s, _) = ServerHandshake::start(None).unwrap();
        let mut old = REPLY.to_vec();
        old.extend_from_slice(&0u16.to_le_bytes());
        let (e, refuse) = s.on_reply(&old).unwrap_err();
        assert_eq!(
            e,
            HandshakeError::Version {
                server: VERSION,
                worker: 0
            }
        );
        assert!(String::from_utf8_lossy(&refuse).contains("version 0"));
        // A current worker's minimal reply still carries its version.
        assert!(s.on_reply(&WorkerHandshake::reply_anyway()).is_err());
    }

    #[test]
    fn garbage_is_malformed_never_a_panic() {
        let t = token("0123456789abcdef0123");
        let (s, hello) = ServerHandshake::with_nonce(Some(&t), [7; 32]);
        for n in 0..=hello.len() + 40 {
            let junk: Vec<u8> = (0..n).map(|i| (i * 37 % 251) as u8).collect();
            assert!(s.on_reply(&junk).is_err());
            let _ = WorkerHandshake::on_hello(Some(&t), &junk);
            let _ = WorkerHandshake::on_hello(Some(&t), &hello[..n.min(hello.len())]);
        }
    }
}
