//! A worker's captured output: lines appended to its log file, the newest kept in memory, and
//! copies sent to whoever follows them.

use std::collections::VecDeque;
use std::fs::File;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};

use rustix::fs::{Mode, OFlags};

/// Longer lines are split, so a child writing without newlines cannot exhaust memory.
const MAX_LINE_BYTES: usize = 16 * 1024;

/// Lines queued for one follower; one that falls this far behind is dropped, so a reader that
/// stops reading costs at most this much memory (at most 16 MiB at [`MAX_LINE_BYTES`]).
pub const FOLLOW_QUEUE_LINES: usize = 1024;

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
    followers: Vec<SyncSender<String>>,
}

impl LogSink {
    /// The log file of worker `name`.
    pub(crate) fn path(dir: &Path, name: &str) -> PathBuf {
        dir.join(format!("{name}.log"))
    }

    /// Opens `path`, creating it (mode 0600 before the umask) or appending to it. A symbolic
    /// link at `path` is refused (`O_NOFOLLOW`): a link planted in the log directory must not
    /// make the supervisor append to another file.
    pub(crate) fn open(path: PathBuf, ring_lines: usize) -> io::Result<Self> {
        let flags =
            OFlags::WRONLY | OFlags::CREATE | OFlags::APPEND | OFlags::NOFOLLOW | OFlags::CLOEXEC;
        let file = match rustix::fs::open(&path, flags, Mode::from_raw_mode(0o600)) {
            Ok(fd) => File::from(fd),
            Err(rustix::io::Errno::LOOP) => {
                return Err(io::Error::other(
                    "it is a symbolic link; log files are not opened through links",
                ))
            }
            Err(errno) => return Err(errno.into()),
        };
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
            // A follower whose queue is full has stopped reading: drop it rather than buffer.
            self.followers.retain(|follower| match follower.try_send(line.clone()) {
                Ok(()) => true,
                Err(TrySendError::Full(_)) => {
                    tracing::warn!(path = %self.path.display(), "dropped a log follower that stopped reading");
                    false
                }
                Err(TrySendError::Disconnected(_)) => false,
            });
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

    /// A receiver of the last `backlog` lines (at most [`FOLLOW_QUEUE_LINES`]) followed by
    /// every new line, until it falls [`FOLLOW_QUEUE_LINES`] behind.
    pub(crate) fn follow(&mut self, backlog: usize) -> Receiver<String> {
        let (sender, receiver) = mpsc::sync_channel(FOLLOW_QUEUE_LINES);
        for line in self.tail(backlog.min(FOLLOW_QUEUE_LINES)) {
            // Cannot fail: the receiver is still in hand and the backlog fits the queue.
            let _ = sender.try_send(line);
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

    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("flotilla-logsink-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("scratch dir");
        dir
    }

    #[test]
    fn a_symlinked_log_file_is_refused_and_its_target_untouched() {
        let dir = scratch("symlink");
        let victim = dir.join("victim");
        std::fs::write(&victim, "precious\n").expect("victim");
        let log = LogSink::path(&dir, "ticker");
        std::os::unix::fs::symlink(&victim, &log).expect("planted link");
        let error = LogSink::open(log, 10).expect_err("a link is refused");
        assert!(error.to_string().contains("symbolic link"), "{error}");
        assert_eq!(
            std::fs::read_to_string(&victim).expect("victim"),
            "precious\n"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_follower_that_stops_reading_is_dropped_not_buffered() {
        let dir = scratch("follower");
        let mut sink = LogSink::open(LogSink::path(&dir, "chatty"), 10).expect("sink");
        let stalled = sink.follow(0);
        let reading = sink.follow(0);
        for batch in 0..3 {
            sink.write(
                (0..FOLLOW_QUEUE_LINES / 2)
                    .map(|i| format!("{batch}-{i}"))
                    .collect(),
            );
            while reading.try_recv().is_ok() {}
        }
        assert_eq!(
            sink.followers.len(),
            1,
            "the stalled follower is gone, the reading one stays"
        );
        assert_eq!(
            stalled.try_iter().count(),
            FOLLOW_QUEUE_LINES,
            "at most a queue's worth was held"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn endless_line_is_cut_into_bounded_pieces() {
        let long = vec![b'x'; 2 * MAX_LINE_BYTES + 5];
        let lines = split(&[&long]);
        let lengths: Vec<_> = lines.iter().map(String::len).collect();
        assert_eq!(lengths, [MAX_LINE_BYTES, MAX_LINE_BYTES, 5]);
    }
}
