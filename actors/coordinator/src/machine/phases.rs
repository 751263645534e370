//! Phases (paper VIII-3): when every boat is docked and sites remain, which boats are
//! recycled and which stay to hold the structure.

use flotilla_model::BoatId;
use flotilla_planning::{Point, SiteId};

use super::{distance, push, Machine};
use crate::state::{BoatState, Change, Neighbour, SiteState, State};

impl Machine {
    /// The end of a phase: when every boat is docked and sites remain, as many docked boats as
    /// there are open sites (never an island's seed boat) are replaced by passive modules and
    /// sent home, and the open sites' neighbour lists name the modules instead. Returns the
    /// recycled boats.
    pub(super) fn recycle_if_phase_is_over(
        &self,
        next: &mut State,
        changes: &mut Vec<Change>,
    ) -> Vec<BoatId> {
        let docked: Vec<(BoatId, SiteId)> = next
            .boat_ids()
            .zip(&next.boats)
            .filter_map(|(b, boat)| match boat.state {
                BoatState::Docked { site } => Some((b, site)),
                _ => None,
            })
            .collect();
        if docked.is_empty() || docked.len() < next.boats.len() || next.is_complete() {
            return Vec::new();
        }
        if next.boats.iter().any(|b| b.home.is_none()) {
            tracing::warn!(target: "flotilla::coordinator", "every boat is docked but not every boat has a home to return to; the assembly cannot go on");
            return Vec::new();
        }
        // An island floats free: the boat on its seed site stays, holding it on station.
        let island = next.fixed.is_empty();
        let mut recycled: Vec<(BoatId, SiteId)> = docked
            .into_iter()
            .filter(|&(_, site)| !(island && site == self.seed))
            .collect();
        // Only as many as the open sites need, and one boat per `sites_per_holding_boat` filled
        // sites stays docked: the boats left hold the structure on station against the pool's
        // currents, where passive modules held only by their connectors let a large island
        // drift off its sites and a pier's arm swing about the one ramp it hangs from.
        let open = next
            .sites
            .iter()
            .filter(|s| !matches!(s.state, SiteState::Filled { .. }))
            .count();
        let filled = next.sites.len() - open;
        let holders = filled.div_ceil(self.config.sites_per_holding_boat.max(1));
        // Never none while one could go: a fleet too small to hold its structure still goes on.
        let recyclable = (recycled.len() + usize::from(island))
            .saturating_sub(holders)
            .max(1);
        // Those nearest an anchor go first, and the outermost stay: a structure's anchors are
        // its fixed pieces, an island's its seed boat.
        let anchors: Vec<Point> = if island {
            vec![next.sites[self.seed].location]
        } else {
            next.fixed.clone()
        };
        let from_anchors = |site: SiteId| {
            let at = next.sites[site].location;
            anchors
                .iter()
                .map(|a| distance(*a, at))
                .fold(f64::INFINITY, f64::min)
        };
        recycled.sort_by(|a, b| {
            from_anchors(a.1)
                .total_cmp(&from_anchors(b.1))
                .then(a.0.cmp(&b.0))
        });
        recycled.truncate(open.min(recyclable));
        if recycled.is_empty() {
            tracing::warn!(target: "flotilla::coordinator", "every boat is docked and only the seed boat could be recycled; the assembly cannot go on");
            return Vec::new();
        }
        for &(boat, site) in &recycled {
            push(next, changes, Change::Recycled { boat, site });
        }
        let module_of = |n: Neighbour| match n {
            Neighbour::Boat(boat) => recycled
                .iter()
                .find(|&&(b, _)| b == boat)
                .map_or(n, |&(_, site)| Neighbour::Module(site)),
            other => other,
        };
        for site in (0..next.sites.len()).map(SiteId) {
            let SiteState::Active {
                target,
                approach,
                neighbours,
                docking,
            } = next.sites[site].state.clone()
            else {
                continue;
            };
            let renamed: Vec<Neighbour> = neighbours.iter().map(|&n| module_of(n)).collect();
            if renamed != neighbours {
                let state = SiteState::Active {
                    target,
                    approach,
                    neighbours: renamed,
                    docking,
                };
                push(next, changes, Change::Site { site, state });
            }
        }
        recycled.into_iter().map(|(boat, _)| boat).collect()
    }
}
