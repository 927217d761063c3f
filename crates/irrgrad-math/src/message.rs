//! Pieces of one-line error messages shared by the loaders.

/// Longest token or value echoed back in a message, in characters.
pub const ECHO_MAX_CHARS: usize = 80;

/// A token for a message: lossy UTF-8, cut at [`ECHO_MAX_CHARS`] with "..." so a 10 MB token
/// does not end up in stderr.
pub fn clip(bytes: &[u8]) -> String {
    let s = String::from_utf8_lossy(&bytes[..bytes.len().min(ECHO_MAX_CHARS * 4)]);
    let mut out: String = s.chars().take(ECHO_MAX_CHARS).collect();
    if out.len() < bytes.len() {
        out.push_str("...");
    }
    out
}
