//! Splitting a byte stream into newline-terminated ASCII lines, with a length limit so that a
//! stream with no newline cannot grow without bound.

/// What a line splitter yields.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LineEvent {
    /// A complete line, without its terminator (`\n`, optional `\r`).
    Line(String),
    /// Bytes dropped: a line longer than the limit, or bytes that are not ASCII text.
    Dropped {
        /// How many bytes.
        bytes: usize,
        /// Why.
        reason: &'static str,
    },
}

/// Incremental newline splitter.
#[derive(Debug, Clone)]
pub struct LineSplitter {
    buf: Vec<u8>,
    max_len: usize,
    overflowed: usize,
}

impl LineSplitter {
    /// A splitter that drops lines longer than `max_len` bytes.
    pub fn new(max_len: usize) -> Self {
        Self { buf: Vec::new(), max_len: max_len.max(1), overflowed: 0 }
    }

    /// Feeds bytes; returns the events they complete.
    pub fn push(&mut self, bytes: &[u8]) -> Vec<LineEvent> {
        let mut out = Vec::new();
        for &b in bytes {
            if b == b'\n' {
                if self.overflowed > 0 {
                    out.push(LineEvent::Dropped { bytes: self.overflowed + self.buf.len(), reason: "line too long" });
                    self.overflowed = 0;
                } else if self.buf.is_ascii() {
                    // ASCII is valid UTF-8, so the lossy conversion never replaces anything.
                    out.push(LineEvent::Line(String::from_utf8_lossy(&self.buf).trim_end_matches('\r').to_string()));
                } else {
                    out.push(LineEvent::Dropped { bytes: self.buf.len(), reason: "not ASCII" });
                }
                self.buf.clear();
            } else if self.buf.len() >= self.max_len {
                self.overflowed += self.buf.len() + 1;
                self.buf.clear();
            } else {
                self.buf.push(b);
            }
        }
        out
    }
}
