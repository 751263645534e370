//! `flotilla up MANIFEST`: runs a host's supervision tree in the foreground until Ctrl-C,
//! SIGTERM or `flotilla down`.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

use anyhow::Context as _;
use flotilla_runtime::launch::{supervisor_spec, DeadNodeCleanup};
use flotilla_runtime::manifest::Manifest;
use flotilla_runtime::tree_telemetry::TreeTelemetry;
use flotilla_supervisor::{Supervisor, SupervisorOptions};
use flotilla_transports::remote::{LinkConfig, LinkRole, RemoteSession};
use flotilla_transports::Deployment;
use signal_hook::consts::{SIGINT, SIGTERM};

use flotilla_control_plane::{self as control, server::HostIdentity, server::LocalControl};

#[derive(clap::Args)]
pub struct Args {
    /// The host's launch manifest (TOML), e.g. deploy/demo.toml.
    pub manifest: PathBuf,
    /// Where each actor's log file goes (default: the run directory's `<host>/logs`).
    #[arg(long)]
    pub log_dir: Option<PathBuf>,
    /// Only check the manifest and exit.
    #[arg(long)]
    pub check: bool,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let mut manifest = Manifest::load(&args.manifest)?;
    manifest.check_kinds(crate::actors::kinds())?;
    manifest.resolve_bridges(flotilla_messages::topics::DECLARATIONS)?;
    // The fleet's manifests are read here too, so a bad one stops `up` instead of the gateway.
    let access = flotilla_gateway::access::FleetAccess::load(&manifest)?;
    if let Some(tls) = manifest.link.as_ref().and_then(|link| link.tls.as_ref()) {
        for path in [&tls.ca, &tls.cert, &tls.key] {
            anyhow::ensure!(
                path.is_file(),
                "{}: [link] tls names {}, which is not a readable file",
                args.manifest.display(),
                path.display()
            );
        }
    }
    if args.check {
        println!(
            "{}: host {}, {} children, {} bridges",
            args.manifest.display(),
            manifest.host,
            manifest.children.len(),
            manifest.bridges.len()
        );
        if let Some(access) = access {
            match manifest.link.as_ref().map(|link| link.role) {
                Some(LinkRole::Router) => println!(
                    "access control: {} hosts from the fleet's manifests",
                    access.hosts()
                ),
                _ => println!(
                    "frames accepted only from what {} hosts' manifests bridge out",
                    access.hosts()
                ),
            }
        }
        return Ok(ExitCode::SUCCESS);
    }
    // Before anything starts: the run directory is ours, and no tree of this host or prefix runs.
    let run_dir = control::run_dir();
    control::run_dir::ensure(&run_dir)?;
    let _lock = control::lock::TreeLock::acquire(&run_dir, &manifest.host, &manifest.prefix)?;
    let program = std::env::current_exe().context("cannot find the flotilla executable")?;
    let deployment = Deployment::new(&manifest.prefix)?;
    let log_dir = args
        .log_dir
        .unwrap_or_else(|| run_dir.join(&manifest.host).join("logs"));
    let options =
        SupervisorOptions::new(&log_dir).hooks(Arc::new(DeadNodeCleanup::new(deployment.clone())));
    let tree = Supervisor::start(supervisor_spec(&manifest, &program), options)?;
    let telemetry = TreeTelemetry::spawn(&tree, &deployment, &manifest.host);

    let identity = HostIdentity {
        host: manifest.host.clone(),
        prefix: manifest.prefix.clone(),
        stiffness: Some(flotilla_stiffness::send::send_command),
    };
    let local = LocalControl::serve(
        control::socket_path(&manifest.host),
        tree.clone(),
        identity.clone(),
    );
    let local = match local {
        Ok(local) => local,
        Err(e) => {
            tree.shutdown();
            return Err(e).context("cannot serve the control socket");
        }
    };
    // The control plane's own zenoh session dials the host's gateway (central) or the central
    // computer (boats), so `--host` works from any computer on the link.
    let remote = manifest.link.as_ref().and_then(|link| {
        let endpoints = if link.role == LinkRole::Router {
            &link.listen
        } else {
            &link.connect
        };
        let session = RemoteSession::open(&LinkConfig::client(endpoints.clone(), link.tls.clone()));
        match session {
            Ok(session) => {
                match control::server::serve_remote(&session, tree.clone(), identity.clone()) {
                    Ok(queryable) => Some((session, queryable)),
                    Err(e) => {
                        tracing::warn!(error = %e, "remote control unavailable");
                        None
                    }
                }
            }
            Err(e) => {
                tracing::warn!(error = %e, "remote control unavailable");
                None
            }
        }
    });

    let mut signals =
        signal_hook::iterator::Signals::new([SIGINT, SIGTERM]).context("cannot handle signals")?;
    let on_signal = tree.clone();
    std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || {
            if signals.forever().next().is_some() {
                on_signal.shutdown();
            }
        })?;

    let workers = tree.status().workers().count();
    println!(
        "tree {} up: {workers} actors, logs in {} (Ctrl-C or `flotilla down` stops it)",
        manifest.host,
        log_dir.display()
    );
    let outcome = tree.wait();
    telemetry.join();
    drop(remote);
    drop(local);
    if let Err(e) = deployment.remove_files() {
        tracing::warn!(error = %e, "could not remove the deployment's iceoryx2 files");
    }
    match outcome {
        Ok(()) => {
            println!("tree {} stopped", manifest.host);
            Ok(ExitCode::SUCCESS)
        }
        Err(failure) => {
            eprintln!("tree {} failed: {failure}", manifest.host);
            Ok(ExitCode::FAILURE)
        }
    }
}
