//! Splitting a byte stream into numbered lines, sans I/O.
//!
//! Lines end at `\n`; one trailing `\r` is removed. A line that grows past
//! [`MAX_LINE_BYTES`] without a newline is reported once as
//! [`LineContent::Overlong`] and its remaining bytes are skipped up to the
//! next newline, where framing resynchronises.

/// Longest line kept, in bytes, without its line ending.
pub const MAX_LINE_BYTES: usize = 1024;

/// One framed line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Line<'a> {
    /// 1-based line number within the current stream.
    pub number: u64,
    /// The line itself, or the fact that it was too long.
    pub content: LineContent<'a>,
}

/// What a framed line holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LineContent<'a> {
    /// A complete line without its `\n` / `\r\n`.
    Bytes(&'a [u8]),
    /// A line longer than [`MAX_LINE_BYTES`]; its bytes were discarded.
    Overlong,
}

/// An unterminated line dropped by [`LineFramer::reset`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PartialLine {
    /// Its line number.
    pub number: u64,
    /// How many bytes of it were buffered (0 when it was being skipped as overlong).
    pub bytes: usize,
}

/// Accumulates bytes and hands out complete lines.
#[derive(Debug)]
pub struct LineFramer {
    buffer: Vec<u8>,
    /// Number of the line being assembled.
    number: u64,
    /// Skipping the rest of an overlong line.
    skipping: bool,
    /// A line was handed out and its buffer must be cleared first.
    handed_out: bool,
}

impl Default for LineFramer {
    fn default() -> Self {
        Self::new()
    }
}

impl LineFramer {
    /// A framer at line 1.
    pub fn new() -> Self {
        Self {
            buffer: Vec::with_capacity(MAX_LINE_BYTES),
            number: 1,
            skipping: false,
            handed_out: false,
        }
    }

    /// Consumes bytes from `input` until a line is complete and returns it;
    /// returns `None` once `input` is exhausted (keeping any partial line).
    pub fn next_line<'a>(&'a mut self, input: &mut &[u8]) -> Option<Line<'a>> {
        self.release_handed_out();
        while !input.is_empty() {
            let data: &[u8] = input;
            let (head, rest, newline) = match data.iter().position(|&b| b == b'\n') {
                Some(at) => (&data[..at], &data[at + 1..], true),
                None => (data, &data[data.len()..], false),
            };
            *input = rest;
            if self.append(head) {
                return Some(self.overlong_line(newline));
            }
            if newline {
                if let Some(number) = self.end_line() {
                    return Some(self.completed_line(number));
                }
            }
        }
        None
    }

    /// Drops any unterminated line and restarts numbering at 1 (a new
    /// stream, e.g. after a reconnect).
    pub fn reset(&mut self) -> Option<PartialLine> {
        self.release_handed_out();
        let partial = (self.skipping || !self.buffer.is_empty()).then_some(PartialLine {
            number: self.number,
            bytes: self.buffer.len(),
        });
        self.buffer.clear();
        self.number = 1;
        self.skipping = false;
        partial
    }

    /// Buffers `bytes`; returns `true` when that makes the line overlong.
    fn append(&mut self, bytes: &[u8]) -> bool {
        if self.skipping {
            return false;
        }
        if self.buffer.len() + bytes.len() > MAX_LINE_BYTES {
            self.buffer.clear();
            self.skipping = true;
            return true;
        }
        self.buffer.extend_from_slice(bytes);
        false
    }

    /// The overlong report; when its newline was already seen the next
    /// line starts right away.
    fn overlong_line(&mut self, newline_seen: bool) -> Line<'_> {
        let number = self.number;
        if newline_seen {
            self.skipping = false;
            self.number += 1;
        }
        Line {
            number,
            content: LineContent::Overlong,
        }
    }

    /// Ends the current line at a newline; returns its number when it is
    /// to be handed out (not the tail of an overlong line).
    fn end_line(&mut self) -> Option<u64> {
        let number = self.number;
        self.number += 1;
        if self.skipping {
            // The tail of an overlong line, already reported.
            self.skipping = false;
            return None;
        }
        self.handed_out = true;
        Some(number)
    }

    /// The buffered line, without a trailing `\r`.
    fn completed_line(&self, number: u64) -> Line<'_> {
        let text = self.buffer.strip_suffix(b"\r").unwrap_or(&self.buffer);
        Line {
            number,
            content: LineContent::Bytes(text),
        }
    }

    fn release_handed_out(&mut self) {
        if self.handed_out {
            self.buffer.clear();
            self.handed_out = false;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Frames all of `chunks`, returning (number, Some(text) | None=overlong).
    fn frame(framer: &mut LineFramer, chunks: &[&[u8]]) -> Vec<(u64, Option<Vec<u8>>)> {
        let mut lines = Vec::new();
        for chunk in chunks {
            let mut input = *chunk;
            while let Some(line) = framer.next_line(&mut input) {
                let text = match line.content {
                    LineContent::Bytes(bytes) => Some(bytes.to_vec()),
                    LineContent::Overlong => None,
                };
                lines.push((line.number, text));
            }
        }
        lines
    }

    #[test]
    fn lines_split_across_chunks_are_joined_and_crlf_stripped() {
        let mut framer = LineFramer::new();
        let lines = frame(&mut framer, &[b"ab", b"c\r", b"\nde\n", b"f"]);
        assert_eq!(
            lines,
            [(1, Some(b"abc".to_vec())), (2, Some(b"de".to_vec()))]
        );
        assert_eq!(
            framer.reset(),
            Some(PartialLine {
                number: 3,
                bytes: 1
            })
        );
        assert_eq!(frame(&mut framer, &[b"x\n"]), [(1, Some(b"x".to_vec()))]);
    }

    #[test]
    fn overlong_line_is_reported_once_and_framing_resyncs_at_next_newline() {
        let mut framer = LineFramer::new();
        let long = vec![b'x'; MAX_LINE_BYTES + 1];
        let lines = frame(
            &mut framer,
            &[b"ok\n", &long[..600], &long[600..], b"yyy", b"\nnext\n"],
        );
        assert_eq!(
            lines,
            [
                (1, Some(b"ok".to_vec())),
                (2, None),
                (3, Some(b"next".to_vec()))
            ]
        );
    }

    #[test]
    fn line_of_exactly_max_bytes_is_kept() {
        let mut framer = LineFramer::new();
        let mut exact = vec![b'x'; MAX_LINE_BYTES];
        exact.push(b'\n');
        let lines = frame(&mut framer, &[&exact]);
        assert_eq!(lines, [(1, Some(vec![b'x'; MAX_LINE_BYTES]))]);
    }

    #[test]
    fn overlong_line_ending_in_the_same_chunk_numbers_the_next_line() {
        let mut framer = LineFramer::new();
        let mut chunk = vec![b'x'; MAX_LINE_BYTES + 5];
        chunk.extend_from_slice(b"\nafter\n");
        assert_eq!(
            frame(&mut framer, &[&chunk]),
            [(1, None), (2, Some(b"after".to_vec()))]
        );
    }

    #[test]
    fn reset_reports_an_overlong_line_in_progress() {
        let mut framer = LineFramer::new();
        let long = vec![b'x'; MAX_LINE_BYTES + 1];
        assert_eq!(frame(&mut framer, &[&long]), [(1, None)]);
        assert_eq!(
            framer.reset(),
            Some(PartialLine {
                number: 1,
                bytes: 0
            })
        );
        assert_eq!(framer.reset(), None);
    }
}
