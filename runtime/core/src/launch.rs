//! From a manifest to a supervision tree of actor processes.

use std::path::Path;
use std::time::Duration;

use flotilla_supervisor::{Backoff, ChildHooks, ChildSpec, SupervisorSpec, WorkerSpec};
use flotilla_transports::Deployment;

use crate::environment::vars;
use crate::manifest::{ChildKind, Manifest, SupervisorSettings, ROOT};

/// Beats per heartbeat deadline: a deadline survives a few late beats on a loaded machine.
const BEATS_PER_DEADLINE: u64 = 4;

/// The environment variable that hands every actor its manifest (the gateway reads its bridges).
pub const MANIFEST_VAR: &str = "FLOTILLA_MANIFEST";

/// The supervision tree a manifest describes, every actor started as `program actor <kind> <args>`.
pub fn supervisor_spec(manifest: &Manifest, program: &Path) -> SupervisorSpec {
    let manifest_path =
        std::fs::canonicalize(&manifest.path).unwrap_or_else(|_| manifest.path.clone());
    build(manifest, program, &manifest_path, ROOT, &manifest.root)
}

fn build(
    manifest: &Manifest,
    program: &Path,
    manifest_path: &Path,
    name: &str,
    settings: &SupervisorSettings,
) -> SupervisorSpec {
    // The manifest validated `within_s`; one that was not (a hand-built `Manifest`) becomes a
    // zero window, which the supervisor refuses with an error rather than a panic here.
    let within = Duration::try_from_secs_f64(settings.within_s).unwrap_or(Duration::ZERO);
    let mut spec =
        SupervisorSpec::new(name, settings.strategy).intensity(settings.max_restarts, within);
    for child in manifest.children.iter().filter(|c| c.parent == name) {
        let child_spec: ChildSpec = match &child.kind {
            ChildKind::Supervisor(settings) => {
                build(manifest, program, manifest_path, &child.name, settings).into()
            }
            ChildKind::Actor(actor) => {
                let mut worker = WorkerSpec::new(&child.name, program)
                    .args(
                        ["actor".to_owned(), actor.kind.clone()]
                            .into_iter()
                            .chain(actor.args.iter().cloned()),
                    )
                    .env(vars::ACTOR_NAME, &child.name)
                    .env(vars::HOST, &manifest.host)
                    .env(vars::PREFIX, &manifest.prefix)
                    .env(MANIFEST_VAR, manifest_path)
                    .restart(actor.restart)
                    .shutdown_timeout(Duration::from_millis(actor.shutdown_ms))
                    .backoff(Backoff {
                        initial: Duration::from_millis(actor.backoff.initial_ms),
                        max: Duration::from_millis(actor.backoff.max_ms),
                        reset_after: Duration::from_millis(actor.backoff.reset_after_ms),
                    });
                if let Some(deadline_ms) = actor.heartbeat_ms {
                    let interval_ms = (deadline_ms / BEATS_PER_DEADLINE).max(1);
                    worker = worker
                        .heartbeat(Duration::from_millis(deadline_ms))
                        .env(vars::HEARTBEAT_INTERVAL_MS, interval_ms.to_string());
                }
                worker.into()
            }
        };
        spec = spec.child(child_spec);
    }
    spec
}

/// Removes a killed actor's dead iceoryx2 node before its replacement starts, so the replacement
/// never meets its predecessor's stale ports (and subscribers see one publisher, not two).
pub struct DeadNodeCleanup {
    deployment: Deployment,
}

impl DeadNodeCleanup {
    /// Cleans up the dead nodes of `deployment`.
    pub fn new(deployment: Deployment) -> Self {
        Self { deployment }
    }
}

impl ChildHooks for DeadNodeCleanup {
    fn before_start(&self, child: &str) {
        let cleaned = self.deployment.cleanup_dead_nodes();
        if cleaned > 0 {
            tracing::info!(target: "flotilla::supervisor", child, cleaned, "removed dead iceoryx2 nodes before restart");
        }
    }
}
