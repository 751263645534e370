//! The durable journal: every step's changes (boat and site states, dock judgements, issued
//! plans) are committed to a redb file, fsynced, before the coordinator acts on them. Reopening
//! replays them in order, so a coordinator killed at any moment resumes where its last commit
//! left it.
//!
//! Key 0 holds the [`Genesis`] (what is being assembled); keys 1, 2, ... hold one step each
//! (a postcard-encoded `Vec<Change>`), committed in one transaction.

use std::path::{Path, PathBuf};

use flotilla_model::Pose2;
use flotilla_planning::{Plan, Point, SiteId};
use redb::{Database, ReadableTable, TableDefinition};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::state::Change;

const STEPS: TableDefinition<u64, &[u8]> = TableDefinition::new("steps");
const GENESIS_KEY: u64 = 0;

/// How the structure is begun.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Seeding {
    /// Boat [`crate::SEED_BOAT`] is registered docked at the seed site.
    SeedBoat,
    /// No boat is pre-docked: the first boat docks to the fixed pieces beside the seed site.
    FixedEnd,
}

/// What the journal assembles: a restarted coordinator must be given the same (or asks for no
/// plan and takes the journal's).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Genesis {
    /// The blueprint's text.
    pub blueprint: String,
    /// The assembly plan (from the assembly planner), its seed site first.
    pub plan: Plan,
    /// Where the seed site lies in the pool frame (m).
    pub seed_location: Point,
    /// Boats in the fleet.
    pub boats: u32,
    /// How the structure is begun.
    pub seeding: Seeding,
    /// Where each boat (by id) returns when it is recycled; empty if there is nothing to
    /// recycle (at least as many boats as sites).
    pub homes: Vec<Pose2>,
}

impl Genesis {
    /// The seed site: the plan's, filled first.
    pub fn seed(&self) -> SiteId {
        self.plan.seed
    }
}

/// Why the journal cannot be opened, read or written.
#[derive(Debug, Error)]
pub enum JournalError {
    /// The file is not a redb database.
    #[error("journal {path}: cannot open it as a redb database (torn or not a journal): {source}")]
    Open {
        /// The journal file.
        path: PathBuf,
        /// What redb said.
        source: Box<redb::Error>,
    },
    /// The file's header describes more pages than the file holds.
    #[error("journal {path} is torn: its header describes more pages than the file holds")]
    Torn {
        /// The journal file.
        path: PathBuf,
    },
    /// redb failed while reading or writing.
    #[error("journal {path}: {source}")]
    Store {
        /// The journal file.
        path: PathBuf,
        /// What redb said.
        source: Box<redb::Error>,
    },
    /// A record does not decode.
    #[error("journal {path}: record {key} is not a valid record ({reason})")]
    Corrupt {
        /// The journal file.
        path: PathBuf,
        /// The record's key.
        key: u64,
        /// Why it does not decode.
        reason: String,
    },
    /// A record is missing: the keys are not consecutive.
    #[error(
        "journal {path}: found record {key} where record {expected} belongs; records are missing"
    )]
    Gap {
        /// The journal file.
        path: PathBuf,
        /// The key found.
        key: u64,
        /// The key that belongs there.
        expected: u64,
    },
    /// The journal has steps but no genesis record.
    #[error("journal {path} has steps but no genesis record")]
    NoGenesis {
        /// The journal file.
        path: PathBuf,
    },
    /// The journal was begun for another assembly.
    #[error("journal {path} was written for another assembly ({what} differs); use another journal file")]
    Mismatch {
        /// The journal file.
        path: PathBuf,
        /// What differs from the genesis given.
        what: &'static str,
    },
}

/// What a journal held when it was opened.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Replay {
    /// The genesis record, if the journal has one.
    pub genesis: Option<Genesis>,
    /// Every step's changes, in commit order.
    pub steps: Vec<Vec<Change>>,
}

/// The durable journal: a redb file of the genesis and every committed step.
pub struct Journal {
    db: Database,
    path: PathBuf,
    next_key: u64,
}

impl Journal {
    /// Opens (or creates) the journal at `path` and reads everything it holds.
    pub fn open(path: &Path) -> Result<(Journal, Replay), JournalError> {
        // redb asserts on some torn files instead of returning an error; such a file is refused
        // like any other unreadable one.
        let opened = std::panic::catch_unwind(|| Database::create(path));
        let db = match opened {
            Ok(result) => result.map_err(|e| JournalError::Open {
                path: path.to_owned(),
                source: Box::new(e.into()),
            })?,
            Err(_) => {
                return Err(JournalError::Torn {
                    path: path.to_owned(),
                })
            }
        };
        let mut journal = Journal {
            db,
            path: path.to_owned(),
            next_key: GENESIS_KEY,
        };
        let replay = journal.read()?;
        Ok((journal, replay))
    }

    fn read(&mut self) -> Result<Replay, JournalError> {
        let store = |e: redb::Error| JournalError::Store {
            path: self.path.clone(),
            source: Box::new(e),
        };
        let read = self.db.begin_read().map_err(|e| store(e.into()))?;
        let table = match read.open_table(STEPS) {
            Ok(table) => table,
            Err(redb::TableError::TableDoesNotExist(_)) => return Ok(Replay::default()),
            Err(e) => return Err(store(e.into())),
        };
        let mut replay = Replay::default();
        for entry in table.iter().map_err(|e| store(e.into()))? {
            let (key, value) = entry.map_err(|e| store(e.into()))?;
            let (key, bytes) = (key.value(), value.value());
            if key != self.next_key {
                return Err(JournalError::Gap {
                    path: self.path.clone(),
                    key,
                    expected: self.next_key,
                });
            }
            let corrupt = |e: postcard::Error| JournalError::Corrupt {
                path: self.path.clone(),
                key,
                reason: e.to_string(),
            };
            if key == GENESIS_KEY {
                replay.genesis = Some(postcard::from_bytes(bytes).map_err(corrupt)?);
            } else {
                replay
                    .steps
                    .push(postcard::from_bytes(bytes).map_err(corrupt)?);
            }
            self.next_key = key + 1;
        }
        if replay.genesis.is_none() && !replay.steps.is_empty() {
            return Err(JournalError::NoGenesis {
                path: self.path.clone(),
            });
        }
        Ok(replay)
    }

    /// Records what is assembled; the first record of a new journal.
    pub fn begin(&mut self, genesis: &Genesis) -> Result<(), JournalError> {
        self.put(genesis)
    }

    /// Commits one step durably; returns once it is on disk.
    pub fn commit(&mut self, changes: &[Change]) -> Result<(), JournalError> {
        self.put(&changes)
    }

    fn put<T: Serialize>(&mut self, record: &T) -> Result<(), JournalError> {
        let corrupt = |e: postcard::Error| JournalError::Corrupt {
            path: self.path.clone(),
            key: self.next_key,
            reason: e.to_string(),
        };
        let bytes = postcard::to_allocvec(record).map_err(corrupt)?;
        let store = |e: redb::Error| JournalError::Store {
            path: self.path.clone(),
            source: Box::new(e),
        };
        let write = self.db.begin_write().map_err(|e| store(e.into()))?;
        {
            let mut table = write.open_table(STEPS).map_err(|e| store(e.into()))?;
            table
                .insert(self.next_key, bytes.as_slice())
                .map_err(|e| store(e.into()))?;
        }
        write.commit().map_err(|e| store(e.into()))?;
        self.next_key += 1;
        Ok(())
    }

    /// The journal file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}
