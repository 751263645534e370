//! The clock model in shared memory: one small file per deployment prefix under `/dev/shm`,
//! mapped by the client (one writer) and by every actor on the host (readers), guarded by a
//! seqlock so a read is two clock-free atomic loads of a sequence number around the model and a
//! `CLOCK_MONOTONIC` read, with no system call beyond the vDSO clock.
//!
//! The file outlives its publisher on purpose: when the client restarts, actors keep reading the
//! last model, whose bound keeps widening as in any holdover, and the restarted client continues
//! that model's line instead of stepping. [`ClockPublisher::remove`] deletes it (tests, cleanup).
//! The publisher holds an exclusive `flock` on the file, so a second client for the same prefix is
//! refused and `flotilla clock status` can tell whether a client is running.

use std::fs::{File, OpenOptions};
use std::io;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};
use std::sync::atomic::{fence, AtomicU64, Ordering};
use std::sync::OnceLock;
use std::thread;
use std::time::Duration;

use rustix::fs::{flock, FlockOperation};
use rustix::mm::{self, MapFlags, ProtFlags};
use serde::Serialize;

use crate::local_clock::{monotonic_ns, LocalClock};
use crate::model::{ClockModel, FleetTime};

const SHM_DIR: &str = "/dev/shm";
const MAGIC: u64 = u64::from_le_bytes(*b"FLCLOCK\0");
const VERSION: u64 = 1;
const WORDS: usize = 14;
/// A reader spins this many times on a write in progress before yielding to a preempted writer.
const SPINS_BEFORE_YIELD: usize = 64;
/// A reader gives up after retrying for this long (a publisher killed mid-write).
const MAX_READ_RETRY_NS: i64 = 100_000_000;

/// The shared file's layout. Every field is atomic: readers and the writer touch it concurrently.
#[repr(C)]
struct Shared {
    magic: AtomicU64,
    version: AtomicU64,
    sequence: AtomicU64,
    words: [AtomicU64; WORDS],
}

const FILE_LEN: usize = std::mem::size_of::<Shared>();

/// Why the shared clock model could not be opened or published.
#[derive(Debug, thiserror::Error)]
pub enum ShmError {
    /// The prefix is not 1 to 64 ASCII letters, digits, '-' or '_'.
    #[error("invalid clock prefix {0:?}: use 1 to 64 ASCII letters, digits, '-' or '_'")]
    InvalidPrefix(String),
    /// The model file could not be opened.
    #[error("opening the clock model {path}: {source}")]
    Open {
        /// The model file.
        path: PathBuf,
        /// Why it could not be opened.
        source: io::Error,
    },
    /// Another clock client already publishes this model file.
    #[error("another clock client already publishes {0}")]
    AlreadyPublished(PathBuf),
    /// The model file could not be mapped.
    #[error("mapping the clock model {path}: {source}")]
    Map {
        /// The model file.
        path: PathBuf,
        /// Why it could not be mapped.
        source: io::Error,
    },
}

/// Why there is no fleet time to read.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum NotSynced {
    /// No clock client has published this model file yet.
    #[error("no clock client has published {0} yet")]
    NoModel(PathBuf),
    /// The client has published a model, but has not synchronised yet.
    #[error("the clock client has not synchronised with the clock server yet")]
    AwaitingFirstSync,
    /// The model file cannot be read as a clock model of this build.
    #[error("{path} is not a fleet clock model this build can read: {reason}")]
    Incompatible {
        /// The model file.
        path: PathBuf,
        /// Why it cannot be read.
        reason: String,
    },
    /// The model stayed mid-update longer than a reader waits.
    #[error("the clock model stayed mid-update (its publisher died while writing?)")]
    Torn,
}

/// The figures `flotilla clock status` prints for one host.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClockStatus {
    /// The model file.
    pub path: PathBuf,
    /// Whether the model is synced.
    pub synced: bool,
    /// Whether a clock client holds the model file now.
    pub publisher_running: bool,
    /// Local time minus fleet time now (positive: the local clock is ahead).
    pub offset_ns: i64,
    /// How fast the local clock runs against fleet time.
    pub drift_ppm: f64,
    /// The error bound now (ns); `u64::MAX` when not synced.
    pub bound_ns: u64,
    /// Samples the estimate behind the model used.
    pub samples_used: u32,
    /// The smallest round trip delay in the estimator's window (ns).
    pub min_delay_ns: i64,
    /// Time since the newest sample behind the model (s); infinite when not synced.
    pub since_last_sync_s: f64,
    /// The local clock readers apply.
    pub local_clock: LocalClock,
}

/// The file that holds `prefix`'s clock model.
pub fn model_path(prefix: &str) -> Result<PathBuf, ShmError> {
    let valid = !prefix.is_empty()
        && prefix.len() <= 64
        && prefix
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_');
    if !valid {
        return Err(ShmError::InvalidPrefix(prefix.to_string()));
    }
    Ok(Path::new(SHM_DIR).join(format!("flotilla_{prefix}_clock")))
}

/// The prefixes whose clock models exist on this host, sorted.
pub fn published_prefixes() -> io::Result<Vec<String>> {
    let mut prefixes: Vec<String> = std::fs::read_dir(SHM_DIR)?
        .filter_map(|entry| entry.ok()?.file_name().into_string().ok())
        .filter_map(|name| {
            Some(
                name.strip_prefix("flotilla_")?
                    .strip_suffix("_clock")?
                    .to_string(),
            )
        })
        .filter(|prefix| model_path(prefix).is_ok())
        .collect();
    prefixes.sort();
    Ok(prefixes)
}

struct Mapping {
    file: File,
    shared: *const Shared,
}

// SAFETY: the mapping is only accessed through atomics, and it lives until drop.
unsafe impl Send for Mapping {}
// SAFETY: as above.
unsafe impl Sync for Mapping {}

impl Mapping {
    fn new(file: File, writable: bool, path: &Path) -> Result<Self, ShmError> {
        let protection = if writable {
            ProtFlags::READ | ProtFlags::WRITE
        } else {
            ProtFlags::READ
        };
        // Mapping shared memory cannot be made safe by a wrapper: what it aliases is up to us.
        // SAFETY: a fresh mapping of FILE_LEN bytes of a file at least that long, placed by the
        // kernel (no address hint), so it overlaps nothing else; it is only accessed through
        // `Shared`'s atomics and unmapped in drop.
        let address = unsafe {
            mm::mmap(
                std::ptr::null_mut(),
                FILE_LEN,
                protection,
                MapFlags::SHARED,
                &file,
                0,
            )
        }
        .map_err(|errno| ShmError::Map {
            path: path.to_path_buf(),
            source: errno.into(),
        })?;
        Ok(Self {
            file,
            shared: address.cast(),
        })
    }

    fn shared(&self) -> &Shared {
        // SAFETY: `shared` points at a live, page-aligned mapping of FILE_LEN bytes.
        unsafe { &*self.shared }
    }

    /// One consistent model and the monotonic time read inside the same seqlock window.
    fn read(&self) -> Result<(ClockModel, i64), NotSynced> {
        let shared = self.shared();
        let mut first_try = None;
        for attempt in 0.. {
            let before = shared.sequence.load(Ordering::Acquire);
            // Read inside the window, so that the time is never older than the model it is used with.
            let monotonic = monotonic_ns();
            if before.is_multiple_of(2) {
                let words: [u64; WORDS] =
                    std::array::from_fn(|i| shared.words[i].load(Ordering::Relaxed));
                fence(Ordering::Acquire);
                if shared.sequence.load(Ordering::Relaxed) == before {
                    return Ok((decode(&words), monotonic));
                }
            }
            if monotonic - *first_try.get_or_insert(monotonic) > MAX_READ_RETRY_NS {
                break;
            }
            if attempt < SPINS_BEFORE_YIELD {
                std::hint::spin_loop();
            } else {
                thread::yield_now();
            }
        }
        Err(NotSynced::Torn)
    }

    /// Writes `next(previous model, local now)` under the seqlock; returns what was written.
    fn write(
        &self,
        local_clock: &LocalClock,
        next: impl FnOnce(&ClockModel, i64) -> ClockModel,
    ) -> ClockModel {
        let shared = self.shared();
        let words: [u64; WORDS] = std::array::from_fn(|i| shared.words[i].load(Ordering::Relaxed));
        let previous = decode(&words);
        // A sequence left odd by a publisher that died mid-write is resumed as if that write ended.
        let odd = shared.sequence.load(Ordering::Relaxed) | 1;
        shared.sequence.store(odd, Ordering::Relaxed);
        fence(Ordering::Release);
        // Taken after the sequence went odd: no reader can pair an older time with the new model.
        let model = next(&previous, local_clock.from_monotonic(monotonic_ns()));
        for (word, value) in shared.words.iter().zip(encode(&model)) {
            word.store(value, Ordering::Relaxed);
        }
        shared
            .sequence
            .store(odd.wrapping_add(1), Ordering::Release);
        model
    }
}

impl Drop for Mapping {
    fn drop(&mut self) {
        // SAFETY: unmapping exactly the region mapped in `new`, which nothing uses after drop.
        let _ = unsafe { mm::munmap(self.shared.cast_mut().cast(), FILE_LEN) };
    }
}

fn encode(model: &ClockModel) -> [u64; WORDS] {
    [
        model.local_ref_ns as u64,
        model.fleet_ref_ns as u64,
        model.rate.to_bits(),
        model.slew_rate.to_bits(),
        model.slew_until_ns as u64,
        model.bound_ns.to_bits(),
        model.bound_growth_ns_per_s.to_bits(),
        model.bound_wander_ns_per_s2.to_bits(),
        u64::from(model.samples_used),
        model.min_delay_ns as u64,
        model.last_sync_ns as u64,
        u64::from(model.synced),
        model.local_clock.offset_ns() as u64,
        model.local_clock.drift_ppm().to_bits(),
    ]
}

fn decode(words: &[u64; WORDS]) -> ClockModel {
    ClockModel {
        local_ref_ns: words[0] as i64,
        fleet_ref_ns: words[1] as i64,
        rate: f64::from_bits(words[2]),
        slew_rate: f64::from_bits(words[3]),
        slew_until_ns: words[4] as i64,
        bound_ns: f64::from_bits(words[5]),
        bound_growth_ns_per_s: f64::from_bits(words[6]),
        bound_wander_ns_per_s2: f64::from_bits(words[7]),
        samples_used: words[8] as u32,
        min_delay_ns: words[9] as i64,
        last_sync_ns: words[10] as i64,
        synced: words[11] != 0,
        local_clock: LocalClock::synthetic(words[12] as i64, f64::from_bits(words[13])),
    }
}

/// The single writer of a host's clock model.
pub struct ClockPublisher {
    path: PathBuf,
    mapping: Mapping,
    local_clock: LocalClock,
    inherited: bool,
}

impl ClockPublisher {
    /// Opens (or creates) `prefix`'s model for writing. A model left by an earlier client with
    /// the same local clock is kept, so readers see no gap; anything else is reset to unsynced.
    pub fn create(prefix: &str, local_clock: LocalClock) -> Result<Self, ShmError> {
        let path = model_path(prefix)?;
        let open_error = |source| ShmError::Open {
            path: path.clone(),
            source,
        };
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .mode(0o644)
            .open(&path)
            .map_err(open_error)?;
        lock_exclusive(&file).map_err(|_| ShmError::AlreadyPublished(path.clone()))?;
        file.set_len(FILE_LEN as u64).map_err(open_error)?;
        let mapping = Mapping::new(file, true, &path)?;
        let shared = mapping.shared();
        let valid = shared.magic.load(Ordering::Acquire) == MAGIC
            && shared.version.load(Ordering::Relaxed) == VERSION;
        let inherited = valid && {
            let words: [u64; WORDS] =
                std::array::from_fn(|i| shared.words[i].load(Ordering::Relaxed));
            let model = decode(&words);
            model.synced && model.local_clock == local_clock
        };
        let publisher = Self {
            path,
            mapping,
            local_clock,
            inherited,
        };
        if !inherited {
            let mapping = &publisher.mapping;
            mapping.write(&local_clock, |_, _| ClockModel::unsynced(local_clock));
            // The magic goes last: a reader that sees it sees an initialised model.
            mapping.shared().version.store(VERSION, Ordering::Relaxed);
            mapping.shared().magic.store(MAGIC, Ordering::Release);
        }
        Ok(publisher)
    }

    /// Deletes `prefix`'s model file; readers that mapped it keep their (now frozen) copy.
    pub fn remove(prefix: &str) -> Result<(), ShmError> {
        let path = model_path(prefix)?;
        match std::fs::remove_file(&path) {
            Err(error) if error.kind() != io::ErrorKind::NotFound => Err(ShmError::Open {
                path,
                source: error,
            }),
            _ => Ok(()),
        }
    }

    /// The model file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// True when the model was left by an earlier client and is still synced.
    pub fn inherited(&self) -> bool {
        self.inherited
    }

    /// Publishes `model`.
    pub fn publish(&self, model: &ClockModel) {
        self.mapping.write(&self.local_clock, |_, _| ClockModel {
            local_clock: self.local_clock,
            ..*model
        });
    }

    /// Publishes `next(current model, local now)`, with "now" taken inside the write so that the
    /// new line starts exactly where readers' clocks are. Returns the published model.
    pub fn publish_with(&self, next: impl FnOnce(&ClockModel, i64) -> ClockModel) -> ClockModel {
        let local_clock = self.local_clock;
        self.mapping
            .write(&local_clock, |previous, now| ClockModel {
                local_clock,
                ..next(previous, now)
            })
    }
}

fn lock_exclusive(file: &File) -> io::Result<()> {
    // A status reader briefly holds a shared lock to test for us; retry past it.
    let mut last = Ok(());
    for _ in 0..20 {
        last = flock(file, FlockOperation::NonBlockingLockExclusive);
        if last.is_ok() {
            return Ok(());
        }
        thread::sleep(Duration::from_millis(5));
    }
    Ok(last?)
}

/// Fleet time for an actor: reads the host's clock model from shared memory.
pub struct FleetClock {
    path: PathBuf,
    mapping: OnceLock<Mapping>,
}

impl FleetClock {
    /// A reader of `prefix`'s model. The model need not exist yet: until the client creates it,
    /// [`FleetClock::now`] says [`NotSynced::NoModel`], so actors may start in any order.
    pub fn open(prefix: &str) -> Result<Self, ShmError> {
        let clock = Self {
            path: model_path(prefix)?,
            mapping: OnceLock::new(),
        };
        let _ = clock.mapping();
        Ok(clock)
    }

    /// Fleet time now and its bound.
    pub fn now(&self) -> Result<FleetTime, NotSynced> {
        let (model, monotonic) = self.mapping()?.read()?;
        if !model.synced {
            return Err(NotSynced::AwaitingFirstSync);
        }
        Ok(model.fleet_time(model.local_clock.from_monotonic(monotonic)))
    }

    /// The published model as it is now.
    pub fn model(&self) -> Result<ClockModel, NotSynced> {
        Ok(self.mapping()?.read()?.0)
    }

    /// The figures for `flotilla clock status`.
    pub fn status(&self) -> Result<ClockStatus, NotSynced> {
        let mapping = self.mapping()?;
        let (model, monotonic) = mapping.read()?;
        let local_now = model.local_clock.from_monotonic(monotonic);
        let synced = model.synced;
        Ok(ClockStatus {
            path: self.path.clone(),
            synced,
            publisher_running: publisher_running(&mapping.file),
            offset_ns: if synced {
                model.offset_ns(local_now)
            } else {
                0
            },
            drift_ppm: if synced { model.drift_ppm() } else { 0.0 },
            bound_ns: if synced {
                model.fleet_time(local_now).bound_ns
            } else {
                u64::MAX
            },
            samples_used: model.samples_used,
            min_delay_ns: model.min_delay_ns,
            since_last_sync_s: if synced {
                (local_now - model.last_sync_ns) as f64 * 1e-9
            } else {
                f64::INFINITY
            },
            local_clock: model.local_clock,
        })
    }

    fn mapping(&self) -> Result<&Mapping, NotSynced> {
        if let Some(mapping) = self.mapping.get() {
            return Ok(mapping);
        }
        let incompatible = |reason: String| NotSynced::Incompatible {
            path: self.path.clone(),
            reason,
        };
        let file = match File::open(&self.path) {
            Ok(file) => file,
            Err(error) if error.kind() == io::ErrorKind::NotFound => {
                return Err(NotSynced::NoModel(self.path.clone()))
            }
            Err(error) => return Err(incompatible(error.to_string())),
        };
        let len = file
            .metadata()
            .map_err(|e| incompatible(e.to_string()))?
            .len();
        if len < FILE_LEN as u64 {
            // Created but not yet sized by its publisher, or not ours.
            return Err(NotSynced::NoModel(self.path.clone()));
        }
        let mapping =
            Mapping::new(file, false, &self.path).map_err(|e| incompatible(e.to_string()))?;
        match mapping.shared().magic.load(Ordering::Acquire) {
            0 => return Err(NotSynced::NoModel(self.path.clone())),
            MAGIC => {}
            _ => return Err(incompatible("wrong magic".into())),
        }
        let version = mapping.shared().version.load(Ordering::Relaxed);
        if version != VERSION {
            return Err(incompatible(format!(
                "version {version}, this build reads {VERSION}"
            )));
        }
        Ok(self.mapping.get_or_init(|| mapping))
    }
}

/// Whether some process holds the publisher's exclusive lock on the model file.
fn publisher_running(file: &File) -> bool {
    if flock(file, FlockOperation::NonBlockingLockShared).is_ok() {
        // A lock we get is released at once.
        let _ = flock(file, FlockOperation::Unlock);
        false
    } else {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prefixes_that_could_escape_the_directory_are_rejected() {
        for bad in ["", "../etc", "a/b", "with space", &"x".repeat(65)] {
            assert!(
                matches!(model_path(bad), Err(ShmError::InvalidPrefix(_))),
                "{bad:?}"
            );
        }
        assert_eq!(
            model_path("boat-7_a").expect("valid"),
            Path::new("/dev/shm/flotilla_boat-7_a_clock")
        );
    }

    #[test]
    fn every_model_field_survives_encoding() {
        let model = ClockModel {
            local_ref_ns: -5,
            fleet_ref_ns: i64::MAX,
            rate: 1.0 - 4e-5,
            slew_rate: -1e-4,
            slew_until_ns: 77,
            bound_ns: 3.5,
            bound_growth_ns_per_s: 12.0,
            bound_wander_ns_per_s2: 10.0,
            samples_used: 1200,
            min_delay_ns: 6_000_000,
            last_sync_ns: 42,
            synced: true,
            local_clock: LocalClock::synthetic(-37_000_000, 40.0),
        };
        assert_eq!(decode(&encode(&model)), model);
    }
}
