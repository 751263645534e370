//! One module per CLI command.

pub mod assign;
pub mod certs;
pub mod clock;
pub mod cost_file;
pub mod journal;
pub mod plan;
pub mod record;
pub mod replay;
pub mod stats_watch;
pub mod stiffness;
pub mod top;
pub mod topic;
pub mod tree;
pub mod up;
pub mod waves;
