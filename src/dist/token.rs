//! The shared secret of a TCP render: from `--token-file FILE` or `DISTRAY_TOKEN`.
//!
//! It never crosses the wire: [`super::handshake`] proves knowledge of it with HMAC.
use std::path::Path;

/// The environment variable that holds a token when no file is given.
pub const TOKEN_ENV: &str = "DISTRAY_TOKEN";

/// Shortest token accepted, in bytes: 128 bits of hex.
pub const MIN_TOKEN_BYTES: usize = 16;

/// A shared secret (its bytes, surrounding whitespace removed).
#[derive(Clone)]
pub struct Token(Vec<u8>);

impl std::fmt::Debug for Token {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Token(..)")
    }
}

impl Token {
    /// A token from raw bytes; `origin` names where it came from, for the error.
    pub fn new(bytes: Vec<u8>, origin: &str) -> Result<Token, String> {
        let trimmed = bytes.trim_ascii();
        if trimmed.len() < MIN_TOKEN_BYTES {
            return Err(format!(
                "{origin}: the token has {} bytes; use at least {MIN_TOKEN_BYTES} \
                 (for example: head -c 32 /dev/urandom | od -An -tx1 | tr -d ' \\n')",
                trimmed.len()
            ));
        }
        Ok(Token(trimmed.to_vec()))
    }

    pub fn bytes(&self) -> &[u8] {
        &self.0
    }

    /// The token from `file` if given, else from `DISTRAY_TOKEN` if set, else none.
    pub fn from_args(file: Option<&Path>) -> Result<Option<Token>, String> {
        if let Some(f) = file {
            let bytes = std::fs::read(f)
                .map_err(|e| format!("{}: cannot read the token: {e}", f.display()))?;
            return Token::new(bytes, &f.display().to_string()).map(Some);
        }
        match std::env::var_os(TOKEN_ENV) {
            Some(v) => Token::new(v.into_encoded_bytes(), TOKEN_ENV).map(Some),
            None => Ok(None),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_tokens_are_refused_and_whitespace_trimmed() {
        assert!(
            Token::new(b"short".to_vec(), "x")
                .unwrap_err()
                .contains("5 bytes")
        );
        let t = Token::new(b"  0123456789abcdef\n".to_vec(), "x").unwrap();
        assert_eq!(t.bytes(), b"0123456789abcdef");
        assert_eq!(format!("{t:?}"), "Token(..)");
    }

    #[test]
    fn a_missing_file_is_named() {
        let e = Token::from_args(Some(Path::new("/nonexistent/tok"))).unwrap_err();
        assert!(
            e.starts_with("/nonexistent/tok: cannot read the token"),
            "{e}"
        );
    }
}
