//! The MCAP files of one recording: zstd chunks closed at least every second or megabyte (so a
//! killed recorder leaves a file readable to its last chunk), split by size or duration, never
//! overwriting a file.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions, Writer};

use crate::output::Output;

/// Largest uncompressed chunk before it is closed.
pub const CHUNK_BYTES: u64 = 1024 * 1024;
/// Longest a chunk stays open.
pub const CHUNK_PERIOD: Duration = Duration::from_secs(1);
/// Split files beyond this many are refused (the name's index has four digits).
const MAX_FILES: u32 = 9999;

/// When a recording moves on to its next file.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SplitPolicy {
    /// After this many bytes in a file.
    pub max_bytes: Option<u64>,
    /// After this much wall time in a file.
    pub max_duration: Option<Duration>,
}

/// Why a recording could not be written.
#[derive(Debug, thiserror::Error)]
pub enum SinkError {
    /// A file could not be created or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The MCAP writer refused.
    #[error("{path}: {source}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// What the writer said.
        source: mcap::McapError,
    },
    /// Every split name is taken.
    #[error("no free file name after {0} for the recording")]
    NoFreeName(PathBuf),
}

/// A channel as the recording declares it in every file it is used in.
#[derive(Debug, Clone)]
pub struct ChannelSpec {
    /// The channel's topic.
    pub topic: String,
    /// The schema's name.
    pub schema_name: String,
    /// The schema (JSON Schema text).
    pub schema: Vec<u8>,
    /// Channel metadata.
    pub metadata: BTreeMap<String, String>,
}

struct OpenFile {
    path: PathBuf,
    writer: Writer<BufWriter<File>>,
    /// A second handle to read the file's size.
    probe: File,
    /// Channel ids in this file, by the recording's channel index.
    channels: BTreeMap<usize, u16>,
    opened: Instant,
}

/// Writes one recording, possibly across several files.
pub struct RecordingSink {
    base: PathBuf,
    split: SplitPolicy,
    metadata: Vec<Metadata>,
    specs: Vec<ChannelSpec>,
    sequences: Vec<u32>,
    file: Option<OpenFile>,
    next_index: u32,
    last_flush: Instant,
    files: Vec<PathBuf>,
    messages: u64,
}

impl RecordingSink {
    /// A recording at `base` (`run.mcap`; later files `run.1.mcap`, `run.2.mcap`, ...; a name
    /// that exists is skipped, so a restarted recorder never overwrites), every file starting
    /// with `metadata`.
    pub fn create(
        base: &Path,
        split: SplitPolicy,
        metadata: Vec<Metadata>,
    ) -> Result<Self, SinkError> {
        let mut sink = Self {
            base: base.to_owned(),
            split,
            metadata,
            specs: Vec::new(),
            sequences: Vec::new(),
            file: None,
            next_index: 0,
            last_flush: Instant::now(),
            files: Vec::new(),
            messages: 0,
        };
        sink.open_next()?;
        Ok(sink)
    }

    /// Closes the open chunk and hands everything to the OS.
    pub fn flush(&mut self) -> Result<(), SinkError> {
        self.last_flush = Instant::now();
        if let Some(file) = self.file.as_mut() {
            file.writer.flush().map_err(|source| SinkError::Mcap {
                path: file.path.clone(),
                source,
            })?;
        }
        Ok(())
    }

    /// Writes the summary and closes the file; the recording's files, in order.
    pub fn finish(mut self) -> Result<Vec<PathBuf>, SinkError> {
        self.close()?;
        Ok(std::mem::take(&mut self.files))
    }

    /// The files written so far, the open one last.
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }

    fn maybe_split(&mut self) -> Result<(), SinkError> {
        let Some(file) = &self.file else {
            return Ok(());
        };
        let too_long = self
            .split
            .max_duration
            .is_some_and(|d| file.opened.elapsed() >= d);
        let too_big = self
            .split
            .max_bytes
            .is_some_and(|max| file.probe.metadata().map_or(0, |m| m.len()) >= max);
        if too_long || too_big {
            self.close()?;
            self.open_next()?;
        }
        Ok(())
    }

    fn close(&mut self) -> Result<(), SinkError> {
        if let Some(mut file) = self.file.take() {
            let path = file.path.clone();
            file.writer.finish().map_err(|source| SinkError::Mcap {
                path: path.clone(),
                source,
            })?;
            let mut inner = file.writer.into_inner();
            std::io::Write::flush(&mut inner).map_err(|source| SinkError::Io { path, source })?;
        }
        Ok(())
    }

    fn open_next(&mut self) -> Result<(), SinkError> {
        let (path, handle) = loop {
            if self.next_index > MAX_FILES {
                return Err(SinkError::NoFreeName(self.base.clone()));
            }
            let path = split_name(&self.base, self.next_index);
            self.next_index += 1;
            match File::options().write(true).create_new(true).open(&path) {
                Ok(handle) => break (path, handle),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(source) => return Err(SinkError::Io { path, source }),
            }
        };
        let io = |source| SinkError::Io {
            path: path.clone(),
            source,
        };
        let probe = handle.try_clone().map_err(io)?;
        let options = WriteOptions::new()
            .compression(Some(Compression::Zstd))
            .chunk_size(Some(CHUNK_BYTES))
            .profile("")
            .library(concat!("flotilla-recorder ", env!("CARGO_PKG_VERSION")));
        let mcap = |source| SinkError::Mcap {
            path: path.clone(),
            source,
        };
        let mut writer = options.create(BufWriter::new(handle)).map_err(mcap)?;
        for metadata in &self.metadata {
            writer.write_metadata(metadata).map_err(mcap)?;
        }
        writer.flush().map_err(mcap)?;
        tracing::info!(target: "flotilla::recorder", file = %path.display(), "recording");
        self.files.push(path.clone());
        self.file = Some(OpenFile {
            path,
            writer,
            probe,
            channels: BTreeMap::new(),
            opened: Instant::now(),
        });
        self.last_flush = Instant::now();
        Ok(())
    }
}

impl Output for RecordingSink {
    fn add_channel(&mut self, spec: ChannelSpec) -> usize {
        self.specs.push(spec);
        self.sequences.push(0);
        self.specs.len() - 1
    }

    fn write(
        &mut self,
        channel: usize,
        log_time: u64,
        publish_time: u64,
        data: &[u8],
    ) -> Result<(), SinkError> {
        self.maybe_split()?;
        let Some(spec) = self.specs.get(channel) else {
            return Ok(());
        };
        let Some(file) = self.file.as_mut() else {
            return Ok(());
        };
        let mcap_error = |path: &Path| {
            let path = path.to_owned();
            move |source| SinkError::Mcap { path, source }
        };
        let id = match file.channels.get(&channel) {
            Some(&id) => id,
            None => {
                let schema = file
                    .writer
                    .add_schema(&spec.schema_name, "jsonschema", &spec.schema)
                    .map_err(mcap_error(&file.path))?;
                let id = file
                    .writer
                    .add_channel(schema, &spec.topic, "json", &spec.metadata)
                    .map_err(mcap_error(&file.path))?;
                file.channels.insert(channel, id);
                id
            }
        };
        let sequence = &mut self.sequences[channel];
        *sequence = sequence.wrapping_add(1);
        file.writer
            .write_to_known_channel(
                &MessageHeader {
                    channel_id: id,
                    sequence: *sequence,
                    log_time,
                    publish_time,
                },
                data,
            )
            .map_err(mcap_error(&file.path))?;
        self.messages += 1;
        Ok(())
    }

    /// Closes the open chunk and hands it to the OS if it has been open for [`CHUNK_PERIOD`].
    fn tick(&mut self) -> Result<(), SinkError> {
        if self.last_flush.elapsed() >= CHUNK_PERIOD {
            self.flush()?;
        }
        self.maybe_split()
    }

    fn messages(&self) -> u64 {
        self.messages
    }
}

impl Drop for RecordingSink {
    fn drop(&mut self) {
        if let Err(e) = self.close() {
            tracing::warn!(target: "flotilla::recorder", error = %e, "recording not closed cleanly");
        }
    }
}

/// The `index`th file of a recording at `base`: `base` itself, then `stem.index.ext`.
pub fn split_name(base: &Path, index: u32) -> PathBuf {
    if index == 0 {
        return base.to_owned();
    }
    let stem = base
        .file_stem()
        .map_or_else(|| "recording".into(), |s| s.to_string_lossy().into_owned());
    let ext = base
        .extension()
        .map_or_else(|| "mcap".into(), |s| s.to_string_lossy().into_owned());
    base.with_file_name(format!("{stem}.{index}.{ext}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_files_are_numbered_beside_the_first() {
        let base = Path::new("/tmp/run.mcap");
        assert_eq!(split_name(base, 0), base);
        assert_eq!(split_name(base, 2), Path::new("/tmp/run.2.mcap"));
    }

    #[test]
    fn an_existing_file_is_never_overwritten() {
        let dir = std::env::temp_dir().join(format!("sink-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let base = dir.join("r.mcap");
        std::fs::write(&base, b"keep").unwrap();
        let sink = RecordingSink::create(&base, SplitPolicy::default(), Vec::new()).unwrap();
        assert_eq!(sink.finish().unwrap(), vec![dir.join("r.1.mcap")]);
        assert_eq!(std::fs::read(&base).unwrap(), b"keep");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
