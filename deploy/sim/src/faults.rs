//! `--fault`: network faults on a schedule of pool time.
//!
//! - `partition=HOST@START+DURATION`: HOST's link drops everything, both ways, from START for
//!   DURATION pool seconds;
//! - `oneway=HOST@START+DURATION`: HOST's outgoing packets are dropped (it still hears the others,
//!   they no longer hear it);
//! - `kill-router@T`: the central host's gateway (the zenoh router) is SIGKILLed at T; its
//!   supervisor restarts it.
//!
//! HOST is `central` or `boat:N` (the host boat N runs on).

use std::str::FromStr;

use serde_json::{json, Value};

/// A host a fault names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HostRef {
    /// The central computer.
    Central,
    /// The computer of boat N.
    Boat(usize),
}

impl std::fmt::Display for HostRef {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            HostRef::Central => write!(f, "central"),
            HostRef::Boat(n) => write!(f, "boat:{n}"),
        }
    }
}

/// What a fault does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FaultKind {
    /// Both directions of the host's link cut.
    Partition(HostRef),
    /// The host's outgoing direction cut.
    OneWay(HostRef),
    /// The router's process killed.
    KillRouter,
}

/// One scheduled fault.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultSpec {
    pub kind: FaultKind,
    /// Pool time it begins (s).
    pub start_s: f64,
    /// How long it lasts (s); zero for a kill, which is an instant.
    pub duration_s: f64,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum FaultSpecError {
    #[error("--fault {0:?}: expected partition=HOST@START+DURATION, oneway=HOST@START+DURATION or kill-router@T (HOST: central or boat:N; times in pool seconds)")]
    Shape(String),
    #[error("--fault {0:?}: host {1:?} is not central or boat:N")]
    Host(String, String),
    #[error("--fault {0:?}: {1} {2:?} must be a number of seconds in [0, 100000]")]
    Time(String, &'static str, String),
    #[error("--fault {0:?}: the duration must be positive")]
    Empty(String),
}

const MAX_SECONDS: f64 = 100_000.0;

fn seconds(spec: &str, what: &'static str, text: &str) -> Result<f64, FaultSpecError> {
    text.trim()
        .parse::<f64>()
        .ok()
        .filter(|s| s.is_finite() && (0.0..=MAX_SECONDS).contains(s))
        .ok_or_else(|| FaultSpecError::Time(spec.into(), what, text.into()))
}

fn host(spec: &str, text: &str) -> Result<HostRef, FaultSpecError> {
    let bad = || FaultSpecError::Host(spec.into(), text.into());
    match text.trim() {
        "central" => Ok(HostRef::Central),
        other => {
            let n = other.strip_prefix("boat:").ok_or_else(bad)?;
            n.parse::<usize>().map(HostRef::Boat).map_err(|_| bad())
        }
    }
}

impl FromStr for FaultSpec {
    type Err = FaultSpecError;

    fn from_str(spec: &str) -> Result<Self, Self::Err> {
        let shape = || FaultSpecError::Shape(spec.into());
        if let Some(at) = spec.trim().strip_prefix("kill-router@") {
            return Ok(Self {
                kind: FaultKind::KillRouter,
                start_s: seconds(spec, "time", at)?,
                duration_s: 0.0,
            });
        }
        let (name, rest) = spec.trim().split_once('=').ok_or_else(shape)?;
        let (target, window) = rest.split_once('@').ok_or_else(shape)?;
        let (start, duration) = window.split_once('+').ok_or_else(shape)?;
        let target = host(spec, target)?;
        let kind = match name {
            "partition" => FaultKind::Partition(target),
            "oneway" => FaultKind::OneWay(target),
            _ => return Err(shape()),
        };
        let start_s = seconds(spec, "start", start)?;
        let duration_s = seconds(spec, "duration", duration)?;
        if duration_s <= 0.0 {
            return Err(FaultSpecError::Empty(spec.into()));
        }
        Ok(Self {
            kind,
            start_s,
            duration_s,
        })
    }
}

impl FaultSpec {
    /// The host whose link it cuts, if it cuts one.
    pub fn cut_host(&self) -> Option<HostRef> {
        match self.kind {
            FaultKind::Partition(h) | FaultKind::OneWay(h) => Some(h),
            FaultKind::KillRouter => None,
        }
    }

    fn name(&self) -> &'static str {
        match self.kind {
            FaultKind::Partition(_) => "partition",
            FaultKind::OneWay(_) => "oneway",
            FaultKind::KillRouter => "kill-router",
        }
    }
}

/// What a scheduled fault needs done to the run now.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Action {
    /// Cut (`true`) or restore the host's link: both ways, or only its outgoing direction.
    Cut {
        host: HostRef,
        both_ways: bool,
        cut: bool,
    },
    /// SIGKILL the central gateway.
    KillRouter,
}

struct Scheduled {
    spec: FaultSpec,
    began_s: Option<f64>,
    ended_s: Option<f64>,
    began_wall_s: Option<f64>,
    ended_wall_s: Option<f64>,
}

/// The run's faults and when each actually began and ended.
pub struct Faults {
    faults: Vec<Scheduled>,
}

impl Faults {
    pub fn new(specs: &[FaultSpec]) -> Self {
        Self {
            faults: specs
                .iter()
                .map(|&spec| Scheduled {
                    spec,
                    began_s: None,
                    ended_s: None,
                    began_wall_s: None,
                    ended_wall_s: None,
                })
                .collect(),
        }
    }

    /// What is due at pool time `now_s` (wall time `wall_s` into the run), each action once.
    pub fn due(&mut self, now_s: f64, wall_s: f64) -> Vec<Action> {
        let mut actions = Vec::new();
        for fault in &mut self.faults {
            let spec = fault.spec;
            if fault.began_s.is_none() && now_s >= spec.start_s {
                fault.began_s = Some(now_s);
                fault.began_wall_s = Some(wall_s);
                actions.push(match spec.kind {
                    FaultKind::Partition(host) => Action::Cut {
                        host,
                        both_ways: true,
                        cut: true,
                    },
                    FaultKind::OneWay(host) => Action::Cut {
                        host,
                        both_ways: false,
                        cut: true,
                    },
                    FaultKind::KillRouter => Action::KillRouter,
                });
            }
            let cut = spec.cut_host();
            if let (Some(host), Some(_), None) = (cut, fault.began_s, fault.ended_s) {
                if now_s >= spec.start_s + spec.duration_s {
                    fault.ended_s = Some(now_s);
                    fault.ended_wall_s = Some(wall_s);
                    actions.push(Action::Cut {
                        host,
                        both_ways: matches!(spec.kind, FaultKind::Partition(_)),
                        cut: false,
                    });
                }
            }
        }
        actions
    }

    /// The router came back (its gateway restarted) at pool time `now_s`: ends a kill in progress.
    pub fn router_restarted(&mut self, now_s: f64, wall_s: f64) {
        for fault in &mut self.faults {
            if fault.spec.kind == FaultKind::KillRouter
                && fault.began_s.is_some()
                && fault.ended_s.is_none()
            {
                fault.ended_s = Some(now_s);
                fault.ended_wall_s = Some(wall_s);
            }
        }
    }

    /// The faults cut at the end of the run: what must be restored before the summary.
    pub fn open_cuts(&self) -> Vec<HostRef> {
        self.faults
            .iter()
            .filter(|f| f.began_s.is_some() && f.ended_s.is_none())
            .filter_map(|f| f.spec.cut_host())
            .collect()
    }

    /// The summary's `faults`: each as given, with the pool (and wall) time it began and ended
    /// (null if it never did).
    pub fn summary(&self) -> Value {
        Value::Array(
            self.faults
                .iter()
                .map(|f| {
                    json!({
                        "kind": f.spec.name(),
                        "host": f.spec.cut_host().map(|h| h.to_string()),
                        "start_s": f.spec.start_s,
                        "duration_s": f.spec.duration_s,
                        "began_s": f.began_s,
                        "ended_s": f.ended_s,
                        "began_wall_s": f.began_wall_s,
                        "ended_wall_s": f.ended_wall_s,
                    })
                })
                .collect(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faults_parse_with_their_hosts_and_times() {
        let p: FaultSpec = "partition=boat:3@20+15".parse().unwrap();
        assert_eq!(p.kind, FaultKind::Partition(HostRef::Boat(3)));
        assert_eq!((p.start_s, p.duration_s), (20.0, 15.0));
        let o: FaultSpec = "oneway=central@5.5+2".parse().unwrap();
        assert_eq!(o.kind, FaultKind::OneWay(HostRef::Central));
        let k: FaultSpec = "kill-router@40".parse().unwrap();
        assert_eq!((k.kind, k.start_s), (FaultKind::KillRouter, 40.0));
    }

    #[test]
    fn bad_faults_are_refused_with_what_was_wrong() {
        for (text, expected) in [
            ("partition", "expected partition=HOST"),
            ("partition=boat:x@1+2", "is not central or boat:N"),
            ("partition=camera:1@1+2", "is not central or boat:N"),
            ("partition=boat:1@-1+2", "start"),
            ("partition=boat:1@1+nan", "duration"),
            ("partition=boat:1@1+0", "must be positive"),
            ("flood=boat:1@1+2", "expected partition=HOST"),
            ("kill-router@inf", "time"),
            ("kill-router", "expected"),
        ] {
            let error = text.parse::<FaultSpec>().unwrap_err().to_string();
            assert!(error.contains(expected), "{text}: {error}");
        }
    }

    #[test]
    fn a_partition_begins_and_ends_on_pool_time_once_each() {
        let spec: FaultSpec = "partition=boat:1@10+5".parse().unwrap();
        let mut faults = Faults::new(&[spec]);
        assert!(faults.due(9.9, 1.0).is_empty());
        let cut = Action::Cut {
            host: HostRef::Boat(1),
            both_ways: true,
            cut: true,
        };
        assert_eq!(faults.due(10.0, 2.0), [cut]);
        assert!(faults.due(12.0, 3.0).is_empty());
        assert_eq!(faults.open_cuts(), [HostRef::Boat(1)]);
        let restore = Action::Cut {
            host: HostRef::Boat(1),
            both_ways: true,
            cut: false,
        };
        assert_eq!(faults.due(15.1, 4.0), [restore]);
        assert!(faults.due(20.0, 5.0).is_empty());
        let summary = faults.summary();
        assert_eq!(summary[0]["began_s"], 10.0);
        assert_eq!(summary[0]["ended_s"], 15.1);
    }
}
