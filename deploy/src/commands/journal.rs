//! `flotilla journal FILE [--site N] [--boat N]`: what a coordinator decided, one JSON line per
//! journaled step, to read why an assembly went the way it did.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Context as _};
use flotilla_coordinator::{Change, Journal};
use flotilla_model::BoatId;
use flotilla_planning::SiteId;
use serde_json::json;

#[derive(clap::Args)]
pub struct Args {
    /// The coordinator's journal (`journal/journal.redb` in a sim's results); not one a running
    /// coordinator holds open.
    journal: PathBuf,
    /// Only the changes that name this site.
    #[arg(long)]
    site: Option<usize>,
    /// Only the changes that name this boat.
    #[arg(long)]
    boat: Option<u32>,
}

/// Whether `change` names `site` (when asked for) and `boat` (when asked for).
fn wanted(change: &Change, site: Option<SiteId>, boat: Option<BoatId>) -> bool {
    if let Change::TrajectoriesAsked(query) = change {
        return site.is_none_or(|s| query.goals.iter().any(|g| g.0 == s))
            && boat.is_none_or(|b| query.free.iter().any(|f| f.0 == b));
    }
    let (its_site, its_boat) = match change {
        Change::Boat { boat, state } => (state.site(), Some(*boat)),
        Change::Site { site, .. } | Change::Lost { site, .. } => (Some(*site), None),
        Change::Judged { boat, site, .. } | Change::Recycled { boat, site } => {
            (Some(*site), Some(*boat))
        }
        Change::Planned(plan) => (None, Some(BoatId(plan.boat))),
        Change::TrajectoriesAsked(_) | Change::TrajectoriesAnswered { .. } => (None, None),
    };
    site.is_none_or(|s| its_site == Some(s)) && boat.is_none_or(|b| its_boat == Some(b))
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    // Opening creates a missing file: a path that names nothing is an error, not a new journal.
    if !args.journal.is_file() {
        bail!("no journal at {}", args.journal.display());
    }
    let (_, replay) = Journal::open(&args.journal)
        .with_context(|| format!("cannot read {}", args.journal.display()))?;
    if let Some(genesis) = &replay.genesis {
        println!(
            "{}",
            json!({"genesis": {"seed": genesis.seed(), "height": genesis.plan.height, "boats": genesis.boats}})
        );
    }
    for (step, changes) in replay.steps.iter().enumerate() {
        let changes: Vec<&Change> = changes
            .iter()
            .filter(|c| wanted(c, args.site.map(SiteId), args.boat.map(BoatId)))
            .collect();
        if !changes.is_empty() {
            println!("{}", json!({"step": step, "changes": changes}));
        }
    }
    Ok(ExitCode::SUCCESS)
}
