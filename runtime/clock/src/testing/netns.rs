//! A network namespace made with `ip netns add` and deleted (with its veth ends) on drop, and
//! threads that run inside it: `setns(2)` moves only the calling thread, and a socket stays in the
//! namespace it was opened in, wherever it is used afterwards.

use std::fs::File;
use std::io;
use std::os::fd::AsFd;
use std::process::Command;
use std::thread::{self, JoinHandle};

use rustix::thread::{move_into_link_name_space, LinkNameSpaceType};

/// Why a network namespace could not be made or used.
#[derive(Debug, thiserror::Error)]
pub enum NetNsError {
    /// A command could not be run.
    #[error("running `{command}`: {source}")]
    Spawn {
        /// The command line.
        command: String,
        /// Why it could not be run.
        source: io::Error,
    },
    /// A command exited with an error.
    #[error("`{command}` failed: {stderr}")]
    Failed {
        /// The command line.
        command: String,
        /// What it printed on stderr.
        stderr: String,
    },
    /// A thread could not enter a namespace.
    #[error("entering network namespace {name}: {source}")]
    Enter {
        /// The namespace.
        name: String,
        /// Why it could not enter.
        source: io::Error,
    },
    /// A thread in the namespace of this name panicked.
    #[error("a thread in network namespace {0} panicked")]
    Panicked(String),
    /// A socket could not be opened in a namespace.
    #[error("opening a socket in a network namespace: {0}")]
    Socket(#[from] io::Error),
}

/// True when this process may create namespaces and links.
pub fn is_root() -> bool {
    rustix::process::geteuid().is_root()
}

/// Runs `ip ARGS...`, turning a non-zero exit into an error carrying its stderr.
pub(crate) fn ip(args: &[&str]) -> Result<(), NetNsError> {
    let command = format!("ip {}", args.join(" "));
    let output = Command::new("ip")
        .args(args)
        .output()
        .map_err(|source| NetNsError::Spawn {
            command: command.clone(),
            source,
        })?;
    if output.status.success() {
        Ok(())
    } else {
        Err(NetNsError::Failed {
            command,
            stderr: String::from_utf8_lossy(&output.stderr).trim().to_string(),
        })
    }
}

/// A network namespace, deleted with its veth ends on drop.
pub struct NetNs {
    name: String,
}

impl NetNs {
    /// Creates the namespace and brings its loopback up.
    pub fn create(name: &str) -> Result<Self, NetNsError> {
        ip(&["netns", "add", name])?;
        let namespace = Self {
            name: name.to_string(),
        };
        namespace.ip(&["link", "set", "lo", "up"])?;
        Ok(namespace)
    }

    /// The namespace's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Runs `ip -n NAME ARGS...`.
    pub fn ip(&self, args: &[&str]) -> Result<(), NetNsError> {
        let mut full = vec!["-n", self.name.as_str()];
        full.extend_from_slice(args);
        ip(&full)
    }

    /// A command that runs `program` inside the namespace.
    pub fn command(&self, program: &str) -> Command {
        let mut command = Command::new("ip");
        command.args(["netns", "exec", &self.name, program]);
        command
    }

    /// Runs `work` on a thread inside the namespace and waits for it.
    pub fn run<T: Send>(&self, work: impl FnOnce() -> T + Send) -> Result<T, NetNsError> {
        let path = self.path();
        let name = self.name.clone();
        thread::scope(|scope| {
            scope
                .spawn(move || enter(&path, &name).map(|()| work()))
                .join()
                .map_err(|_| NetNsError::Panicked(self.name.clone()))?
        })
    }

    /// Starts `work` on a thread inside the namespace.
    pub fn spawn<T: Send + 'static>(
        &self,
        thread_name: &str,
        work: impl FnOnce() -> T + Send + 'static,
    ) -> io::Result<JoinHandle<Result<T, NetNsError>>> {
        let path = self.path();
        let name = self.name.clone();
        thread::Builder::new()
            .name(thread_name.to_string())
            .spawn(move || enter(&path, &name).map(|()| work()))
    }

    fn path(&self) -> String {
        format!("/run/netns/{}", self.name)
    }
}

impl Drop for NetNs {
    fn drop(&mut self) {
        if let Err(error) = ip(&["netns", "del", &self.name]) {
            tracing::warn!(%error, "could not delete network namespace {}", self.name);
        }
    }
}

fn enter(path: &str, name: &str) -> Result<(), NetNsError> {
    let enter_error = |source| NetNsError::Enter {
        name: name.to_string(),
        source,
    };
    let namespace = File::open(path).map_err(enter_error)?;
    // Only the network namespace may be entered, and only this thread moves.
    move_into_link_name_space(namespace.as_fd(), Some(LinkNameSpaceType::Network))
        .map_err(|errno| enter_error(errno.into()))
}
