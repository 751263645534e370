//! A worker's captured output: lines appended to its log file, the newest kept in memory, and
//! copies sent to whoever follows them.

use std::collections::VecDeque;
use std::fs::{File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver, Sender};

/// Longer lines are split, so a child writing without newlines cannot exhaust memory.
const MAX_LINE_BYTES: usize = 16 * 1024;

/// Cuts a byte stream into lines (without their `\n` or `\r\n`).
#[derive(Debug, Default)]
pub(crate) struct LineSplitter {
    partial: Vec<u8>,
}

impl LineSplitter {
    pub(crate) fn feed(&mut self, mut bytes: &[u8], lines: &mut Vec<String>) {
        while let Some(end) = bytes.iter().position(|&byte| byte == b'\n') {
            self.partial.extend_from_slice(&bytes[..end]);
            if self.partial.last() == Some(&b'\r') {
                self.partial.pop();
            }
            lines.push(self.take());
            bytes = &bytes[end + 1..];
        }
        self.partial.extend_from_slice(bytes);
        while self.partial.len() >= MAX_LINE_BYTES {
            let rest = self.partial.split_off(MAX_LINE_BYTES);
            lines.push(self.take());
            self.partial = rest;
        }
    }

    /// Flushes an unterminated last line at end of stream.
    pub(crate) fn finish(&mut self, lines: &mut Vec<String>) {
        if !self.partial.is_empty() {
            lines.push(self.take());
        }
    }

    fn take(&mut self) -> String {
        let line = String::from_utf8_lossy(&self.partial).into_owned();
        self.partial.clear();
        line
    }
}

#[derive(Debug)]
pub(crate) struct LogSink {
    path: PathBuf,
    file: File,
    /// A failing disk is reported once, not once per line.
    write_failed: bool,
    ring: VecDeque<String>,
    ring_lines: usize,
    followers: Vec<Sender<String>>,
}

impl LogSink {
    /// The log file of worker `name`.
    pub(crate) fn path(dir: &Path, name: &str) -> PathBuf {
        dir.join(format!("{name}.log"))
    }

    /// Opens `path`, creating it or appending to it.
    pub(crate) fn open(path: PathBuf, ring_lines: usize) -> io::Result<Self> {
        let file = OpenOptions::new().create(true).append(true).open(&path)?;
        Ok(LogSink {
            path,
            file,
            write_failed: false,
            ring: VecDeque::with_capacity(ring_lines.min(1024)),
            ring_lines,
            followers: Vec::new(),
        })
    }

    pub(crate) fn write(&mut self, lines: Vec<String>) {
        if lines.is_empty() {
            return;
        }
        let mut bytes = Vec::with_capacity(lines.iter().map(|line| line.len() + 1).sum());
        for line in &lines {
            bytes.extend_from_slice(line.as_bytes());
            bytes.push(b'\n');
        }
        if let Err(error) = self.file.write_all(&bytes) {
            if !self.write_failed {
                let path = self.path.display();
                tracing::warn!(%path, %error, "cannot write child output to its log file");
                self.write_failed = true;
            }
        }
        for line in lines {
            self.followers
                .retain(|follower| follower.send(line.clone()).is_ok());
            if self.ring_lines > 0 {
                if self.ring.len() == self.ring_lines {
                    self.ring.pop_front();
                }
                self.ring.push_back(line);
            }
        }
    }

    /// The last `lines` lines, oldest first.
    pub(crate) fn tail(&self, lines: usize) -> Vec<String> {
        let skip = self.ring.len().saturating_sub(lines);
        self.ring.iter().skip(skip).cloned().collect()
    }

    /// A receiver of the last `backlog` lines followed by every new line.
    pub(crate) fn follow(&mut self, backlog: usize) -> Receiver<String> {
        let (sender, receiver) = mpsc::channel();
        for line in self.tail(backlog) {
            // Cannot fail: the receiver is still in hand.
            let _ = sender.send(line);
        }
        self.followers.push(sender);
        receiver
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn split(chunks: &[&[u8]]) -> Vec<String> {
        let mut splitter = LineSplitter::default();
        let mut lines = Vec::new();
        for chunk in chunks {
            splitter.feed(chunk, &mut lines);
        }
        splitter.finish(&mut lines);
        lines
    }

    #[test]
    fn lines_split_across_reads_are_joined() {
        assert_eq!(
            split(&[b"al", b"pha\nbe", b"ta\r\n\ngam", b"ma"]),
            ["alpha", "beta", "", "gamma"]
        );
    }

    #[test]
    fn invalid_utf8_is_replaced_not_dropped() {
        assert_eq!(split(&[b"a\xffb\n"]), ["a\u{fffd}b"]);
    }

    #[test]
    fn endless_line_is_cut_into_bounded_pieces() {
        let long = vec![b'x'; 2 * MAX_LINE_BYTES + 5];
        let lines = split(&[&long]);
        let lengths: Vec<_> = lines.iter().map(String::len).collect();
        assert_eq!(lengths, [MAX_LINE_BYTES, MAX_LINE_BYTES, 5]);
    }
}
