//! Callbacks into the embedding runtime around each child process.

use crate::exit::ExitReason;

/// Called on the supervisor thread; keep them short, they delay every other child.
///
/// A panicking hook is caught and logged; the supervisor carries on.
pub trait ChildHooks: Send + Sync {
    /// Before every spawn of the worker `child`, first start and restarts alike (e.g. to remove
    /// the shared-memory leftovers of its dead predecessor).
    fn before_start(&self, child: &str) {
        let _ = child;
    }

    /// After the worker `child`'s process was reaped, or its spawn failed.
    fn after_exit(&self, child: &str, exit: &ExitReason) {
        let _ = (child, exit);
    }
}

/// Hooks that do nothing.
#[derive(Debug, Default, Clone, Copy)]
pub struct NoHooks;

impl ChildHooks for NoHooks {}
