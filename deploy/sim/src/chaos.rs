//! `--chaos kill-every=SECONDS[,actors=KIND,...]`: SIGKILLs a random running actor of the named
//! kinds at that period while the scenario runs, as a fault-injection test of the whole fleet.
//!
//! The period runs on the run's own clock: wall time, or pool time in lock step. A lock-step
//! pool waits for a killed actor's replacement, so kills on wall time would come faster, in pool
//! time, the slower the machine restarts actors, and a loaded one could kill again before the
//! last victim answers; on pool time every run of a seed sees about the same kills.

use std::collections::BTreeMap;
use std::str::FromStr;
use std::time::Duration;

use flotilla_runtime::manifest::{ChildKind, Manifest};
use flotilla_supervisor::{NodeState, SupervisorHandle};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Every kind the fleet can lose and recover from. The pool is the physical world, not a fault.
const DEFAULT_KINDS: &[&str] = &[
    "coordinator",
    "assembly-planner",
    "trajectory-planner",
    "free10-planner",
    "localizer",
    "distributor",
    "camera",
    "gateway",
    "boat",
];

#[derive(Debug, Clone, PartialEq)]
pub struct ChaosSpec {
    pub every: Duration,
    pub kinds: Vec<String>,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ChaosSpecError {
    #[error("--chaos needs kill-every=SECONDS (e.g. kill-every=2,actors=boat,camera)")]
    MissingPeriod,
    #[error("--chaos: kill-every={0:?} {1}")]
    BadPeriod(String, String),
    #[error("--chaos: unknown setting {0:?} (known: kill-every, actors)")]
    Unknown(String),
    #[error("--chaos: actor kind {0:?} cannot be killed (known: {known})", known = DEFAULT_KINDS.join(", "))]
    BadKind(String),
}

impl FromStr for ChaosSpec {
    type Err = ChaosSpecError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let mut every = None;
        let mut kinds = Vec::new();
        let mut in_actors = false;
        for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            if let Some(value) = part.strip_prefix("kill-every=") {
                let seconds = value
                    .parse::<f64>()
                    .map_err(|_| "is not a number".to_owned())
                    .and_then(|s| {
                        crate::numbers::check(s, &crate::numbers::CHAOS_PERIOD_SECONDS, "seconds")
                    })
                    .map_err(|why| ChaosSpecError::BadPeriod(value.into(), why))?;
                every = Some(Duration::from_secs_f64(seconds));
                in_actors = false;
            } else if let Some(kind) = part.strip_prefix("actors=") {
                kinds.push(kind.to_owned());
                in_actors = true;
            } else if in_actors && !part.contains('=') {
                kinds.push(part.to_owned());
            } else {
                return Err(ChaosSpecError::Unknown(part.into()));
            }
        }
        if let Some(bad) = kinds.iter().find(|k| !DEFAULT_KINDS.contains(&k.as_str())) {
            return Err(ChaosSpecError::BadKind(bad.clone()));
        }
        if kinds.is_empty() {
            kinds = DEFAULT_KINDS.iter().map(|k| (*k).to_owned()).collect();
        }
        Ok(Self {
            every: every.ok_or(ChaosSpecError::MissingPeriod)?,
            kinds,
        })
    }
}

/// One actor chaos may kill: which tree it is in, its name and kind.
struct Target {
    host: usize,
    name: String,
    kind: String,
}

pub struct Chaos {
    spec: ChaosSpec,
    targets: Vec<Target>,
    rng: ChaCha8Rng,
    /// The run's clock (seconds since its start, or pool seconds) at which the next kill is due.
    next_s: f64,
    /// Kinds take turns, so a run of n periods kills every kind it can about n / kinds times.
    turn: usize,
    kills: BTreeMap<String, u64>,
}

impl Chaos {
    /// `manifests[i]` is the manifest of the tree the caller passes as `trees[i]` to [`Chaos::tick`].
    pub fn new(spec: ChaosSpec, manifests: &[Manifest], seed: u64) -> Self {
        let targets = manifests
            .iter()
            .enumerate()
            .flat_map(|(host, manifest)| {
                manifest
                    .children
                    .iter()
                    .filter_map(move |child| match &child.kind {
                        ChildKind::Actor(actor) => Some(Target {
                            host,
                            name: child.name.clone(),
                            kind: actor.kind.clone(),
                        }),
                        ChildKind::Supervisor(_) => None,
                    })
            })
            .filter(|t| spec.kinds.contains(&t.kind))
            .collect();
        Self {
            next_s: spec.every.as_secs_f64(),
            spec,
            targets,
            rng: ChaCha8Rng::seed_from_u64(seed),
            turn: 0,
            kills: BTreeMap::new(),
        }
    }

    /// When the period is due at `now_s` on the run's clock (seconds since its start, or pool
    /// seconds in lock step), kills a random running actor of the next kind in turn that has one.
    pub fn tick(&mut self, now_s: f64, trees: &[&SupervisorHandle]) {
        if !self.due(now_s) {
            return;
        }
        let is_running = |t: &Target| {
            trees
                .get(t.host)
                .and_then(|tree| {
                    tree.status()
                        .node(&t.name)
                        .map(|n| n.state == NodeState::Running)
                })
                .unwrap_or(false)
        };
        let kinds = self.spec.kinds.len();
        let mut running: Vec<&Target> = Vec::new();
        for _ in 0..kinds {
            let kind = &self.spec.kinds[self.turn % kinds];
            self.turn += 1;
            running = self
                .targets
                .iter()
                .filter(|t| &t.kind == kind && is_running(t))
                .collect();
            if !running.is_empty() {
                break;
            }
        }
        if running.is_empty() {
            return;
        }
        let target = running[self.rng.gen_range(0..running.len())];
        match trees[target.host].kill(&target.name) {
            Ok(pid) => {
                tracing::info!(actor = %target.name, kind = %target.kind, pid, "chaos: killed");
                *self.kills.entry(target.kind.clone()).or_default() += 1;
            }
            Err(e) => tracing::warn!(actor = %target.name, error = %e, "chaos: kill failed"),
        }
    }

    /// Whether a kill is due at `now_s`; when it is, the next one is a period later. A clock
    /// that jumped several periods (a lock-step pool catching up) owes one kill, not a burst.
    fn due(&mut self, now_s: f64) -> bool {
        if now_s < self.next_s {
            return false;
        }
        let every = self.spec.every.as_secs_f64();
        while self.next_s <= now_s {
            self.next_s += every;
        }
        true
    }

    /// Kills so far, by actor kind.
    pub fn kills(&self) -> &BTreeMap<String, u64> {
        &self.kills
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chaos_spec_reads_period_and_kinds() {
        let spec: ChaosSpec = "kill-every=2,actors=boat,camera".parse().unwrap();
        assert_eq!(spec.every, Duration::from_secs(2));
        assert_eq!(spec.kinds, ["boat", "camera"]);
        let all: ChaosSpec = "kill-every=0.5".parse().unwrap();
        assert_eq!(all.kinds.len(), DEFAULT_KINDS.len());
    }

    #[test]
    fn kills_fall_due_on_the_clock_given_once_per_period_without_bursts() {
        let spec: ChaosSpec = "kill-every=8".parse().unwrap();
        let mut chaos = Chaos::new(spec, &[], 1);
        assert!(!chaos.due(0.0));
        assert!(!chaos.due(7.9));
        assert!(chaos.due(8.0));
        assert!(!chaos.due(8.1), "one kill per period");
        assert!(chaos.due(40.0), "a clock that jumped owes a kill");
        assert!(!chaos.due(47.9), "and not the periods it jumped over");
        assert!(chaos.due(48.0));
    }

    #[test]
    fn bad_chaos_specs_are_clear_errors() {
        assert_eq!(
            "actors=boat".parse::<ChaosSpec>(),
            Err(ChaosSpecError::MissingPeriod)
        );
        for period in ["-1", "0", "1e300", "1e-300", "inf", "nan", "soon"] {
            let error = format!("kill-every={period}")
                .parse::<ChaosSpec>()
                .expect_err(period);
            assert!(
                matches!(&error, ChaosSpecError::BadPeriod(p, _) if p == period),
                "{error}"
            );
            if period != "soon" {
                assert!(error.to_string().contains("[0.01, 86400]"), "{error}");
            }
        }
        assert_eq!(
            "kill-every=1,actors=pool".parse::<ChaosSpec>(),
            Err(ChaosSpecError::BadKind("pool".into()))
        );
        assert_eq!(
            "kill-every=1,often".parse::<ChaosSpec>(),
            Err(ChaosSpecError::Unknown("often".into()))
        );
    }
}
