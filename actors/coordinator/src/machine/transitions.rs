//! Boat and site transitions: losses the world shows, boats reaching targets, docking
//! advancing, docked boats filling their sites.

use flotilla_model::BoatId;
use flotilla_planning::SiteId;

use super::{distance, push, Machine, HOME_TOLERANCE_M};
use crate::docking::{self, Next, Stage};
use crate::state::{BoatState, Change, Holder, SiteState, State};

/// A returning boat this far from its site has been swapped for a module by the pool.
const SWAPPED_M: f64 = 0.5;

impl Machine {
    /// The world over the journal: every filled site whose module has been missing from it for
    /// `lost_after_s` is lost. Returns the boats that held one, now free.
    pub(super) fn lose_missing_sites(
        &self,
        next: &mut State,
        changes: &mut Vec<Change>,
        now: f64,
    ) -> Vec<BoatId> {
        let mut freed = Vec::new();
        let mut lost_any = false;
        for site in (0..next.sites.len()).map(SiteId) {
            let SiteState::Filled { by: holder } = next.sites[site].state else {
                continue;
            };
            let missing = next.missing_since.get(site.index()).copied().flatten();
            if !missing.is_some_and(|since| now - since >= self.config.lost_after_s) {
                continue;
            }
            tracing::warn!(target: "flotilla::coordinator", site = site.index(), ?holder, time_s = now, "site lost: its module is no longer sensed in place");
            push(next, changes, Change::Lost { site, holder });
            lost_any = true;
            if let Holder::Boat(boat) = holder {
                freed.push(boat);
            }
        }
        if lost_any {
            freed.extend(self.close_orphaned_sites(next, changes));
        }
        freed
    }

    /// Active sites that a loss left with a parent open close again, and a boat docking at one
    /// is free: its neighbour may be the piece that is gone, and it would wait on it for good.
    /// Returns the boats freed.
    pub(super) fn close_orphaned_sites(
        &self,
        next: &mut State,
        changes: &mut Vec<Change>,
    ) -> Vec<BoatId> {
        let mut freed = Vec::new();
        for site in (0..next.sites.len()).map(SiteId) {
            let SiteState::Active { docking, .. } = next.sites[site].state else {
                continue;
            };
            if self.parents[site].iter().all(|&p| next.is_filled(p)) {
                continue;
            }
            tracing::info!(target: "flotilla::coordinator", site = site.index(), docking = ?docking.map(|b| b.0), "site closed again: a site it depends on was lost");
            let state = SiteState::Inactive;
            push(next, changes, Change::Site { site, state });
            if let Some(boat) = docking {
                let state = BoatState::Free { site: None };
                push(next, changes, Change::Boat { boat, state });
                freed.push(boat);
            }
        }
        freed
    }

    /// The active `site` no longer has a boat docking there.
    pub(super) fn release_docking(
        &self,
        next: &mut State,
        changes: &mut Vec<Change>,
        site: SiteId,
    ) {
        if let SiteState::Active {
            target,
            approach,
            neighbours,
            docking: Some(_),
        } = next.sites[site].state.clone()
        {
            let state = SiteState::Active {
                target,
                approach,
                neighbours,
                docking: None,
            };
            push(next, changes, Change::Site { site, state });
        }
    }

    /// Advances one boat's state; true if it changed.
    pub(super) fn advance(
        &self,
        next: &mut State,
        changes: &mut Vec<Change>,
        boat: BoatId,
        now: f64,
    ) -> bool {
        let Some(b) = next.boat(boat) else {
            return false;
        };
        let Some(pose) = b.pose else { return false };
        match b.state.clone() {
            BoatState::Free { site: Some(site) } => {
                let SiteState::Active {
                    target,
                    approach,
                    neighbours,
                    docking: None,
                } = next.sites[site].state.clone()
                else {
                    return false;
                };
                if distance(pose.position(), target) > self.config.docking.arrival_tolerance_m {
                    return false;
                }
                let docking = BoatState::Docking {
                    site,
                    attempt: 0,
                    stage: Stage::Standoff,
                    since_s: now,
                };
                push(
                    next,
                    changes,
                    Change::Boat {
                        boat,
                        state: docking,
                    },
                );
                let active = SiteState::Active {
                    target,
                    approach,
                    neighbours,
                    docking: Some(boat),
                };
                push(
                    next,
                    changes,
                    Change::Site {
                        site,
                        state: active,
                    },
                );
                true
            }
            BoatState::Docking {
                site,
                attempt,
                stage,
                since_s,
            } => {
                let Some(view) = self.dock_view(next, site, attempt, pose) else {
                    return false;
                };
                let decision = docking::decide(stage, now - since_s, &view, &self.config.docking);
                if let Some(success) = decision.judged {
                    push(
                        next,
                        changes,
                        Change::Judged {
                            boat,
                            site,
                            success,
                        },
                    );
                }
                let state = match decision.next {
                    Next::Stay => return decision.judged.is_some(),
                    Next::Enter(stage) => BoatState::Docking {
                        site,
                        attempt,
                        stage,
                        since_s: now,
                    },
                    // A boat that never reached its standoff point lies where a straight line
                    // does not lead there (behind the structure, pressed against it): the
                    // trajectory planner takes it round to the site's target again.
                    Next::Retry if stage == Stage::Standoff => {
                        self.release_docking(next, changes, site);
                        BoatState::Free { site: Some(site) }
                    }
                    Next::Retry => BoatState::Docking {
                        site,
                        attempt: attempt + 1,
                        stage: Stage::Standoff,
                        since_s: now,
                    },
                    Next::Docked => {
                        push(
                            next,
                            changes,
                            Change::Site {
                                site,
                                state: SiteState::Filled {
                                    by: Holder::Boat(boat),
                                },
                            },
                        );
                        BoatState::Docked { site }
                    }
                };
                push(next, changes, Change::Boat { boat, state });
                if decision.next == Next::Docked {
                    self.activate_open_sites(next, changes);
                }
                true
            }
            BoatState::Returning { site, home } => {
                // Seen home, or seen far from its site: the pool has put it back (its plan then
                // pulls it towards the site until this REPLAN frees it).
                let home_reached = (pose.x - home.x).hypot(pose.y - home.y) <= HOME_TOLERANCE_M;
                if !home_reached && distance(pose.position(), next.sites[site].location) < SWAPPED_M
                {
                    return false;
                }
                let free = BoatState::Free { site: None };
                push(next, changes, Change::Boat { boat, state: free });
                true
            }
            BoatState::Free { site: None } | BoatState::Docked { .. } => false,
        }
    }
}
