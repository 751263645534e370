//! The machine's account of why open sites wait: what a stalled run reports.

use flotilla_messages::fleet::{AssemblyDiagnosis, OpenSite, SiteWait};
use flotilla_planning::{Point, SiteId};

use super::{distance, reachable, Machine};
use crate::state::{BoatState, SiteState, State};

impl Machine {
    /// The filled sites whose module is sensed farther than `in_place_m` from them, with how
    /// far: the structure differs from the blueprint there (drifted, or not yet sensed).
    pub fn displaced(&self, state: &State) -> Vec<(u32, f64)> {
        state
            .site_ids()
            .filter(|&site| !state.holder_in_place(site, self.config.in_place_m))
            .map(|site| {
                (
                    on_wire(site),
                    state.holder_offset(site).unwrap_or(f64::INFINITY),
                )
            })
            .collect()
    }

    /// Every open site of `state` with why it has no module yet, the sites held filled, and
    /// the sites that could open but for a crossing lane.
    pub fn diagnose(&self, state: &State, time_s: f64) -> AssemblyDiagnosis {
        let obstacles = state.obstacles();
        let structure =
            flotilla_planning::VisibilityGraph::new(&obstacles, self.config.trajectory.boat_radius);
        let count = |f: &dyn Fn(&BoatState) -> bool| {
            state.boats.iter().filter(|b| f(&b.state)).count() as u32
        };
        let free_seen = state
            .boats
            .iter()
            .filter(|b| matches!(b.state, BoatState::Free { .. }) && b.pose.is_some())
            .count() as u32;
        let mut open = Vec::new();
        let mut earlier_targets: Vec<(SiteId, Point)> = Vec::new();
        for (site, s) in state.site_ids().zip(&state.sites) {
            let SiteState::Active {
                target, docking, ..
            } = s.state
            else {
                continue;
            };
            let wait = if let Some(boat) = docking {
                match state.boat(boat).map(|b| &b.state) {
                    Some(&BoatState::Docking {
                        attempt,
                        stage,
                        since_s,
                        ..
                    }) => SiteWait::Docking {
                        boat: boat.0,
                        attempt,
                        stage: format!("{stage:?}"),
                        for_s: time_s - since_s,
                    },
                    _ => SiteWait::NotPlanned { free: free_seen },
                }
            } else if let Some((boat, pose)) =
                state.boat_ids().zip(&state.boats).find_map(|(b, boat)| {
                    (boat.state == BoatState::Free { site: Some(site) }).then_some((b.0, boat.pose))
                })
            {
                SiteWait::OnItsWay {
                    boat,
                    distance_m: pose.map_or(f64::NAN, |p| distance(p.position(), target)),
                }
            } else if free_seen == 0 {
                SiteWait::NoFreeBoat {
                    docked: count(&|b| {
                        matches!(b, BoatState::Docked { .. } | BoatState::Docking { .. })
                    }),
                    returning: count(&|b| matches!(b, BoatState::Returning { .. })),
                    unseen: state
                        .boats
                        .iter()
                        .filter(|b| matches!(b.state, BoatState::Free { .. }) && b.pose.is_none())
                        .count() as u32,
                }
            } else if !reachable(&structure, &obstacles, target) {
                SiteWait::TargetBlocked {
                    x: target.x,
                    y: target.y,
                }
            } else if let Some(&(other, _)) = earlier_targets
                .iter()
                .find(|(_, t)| distance(*t, target) < self.config.trajectory.safety_distance)
            {
                SiteWait::TargetCrowded {
                    site: on_wire(other),
                }
            } else {
                SiteWait::NotPlanned { free: free_seen }
            };
            if docking.is_none() {
                earlier_targets.push((site, target));
            }
            open.push(OpenSite {
                site: on_wire(site),
                wait,
            });
        }
        let mut lanes_crossed = Vec::new();
        for site in state.site_ids() {
            let could_open = state.sites[site].state == SiteState::Inactive
                && self.parents[site].iter().all(|&p| state.is_filled(p));
            if !could_open {
                continue;
            }
            let (approach, _) = self.approach_and_target(state, site, &structure, &obstacles);
            let lane = self.lane(state, site, approach);
            let crossed = state
                .sites
                .iter()
                .enumerate()
                .map(|(other, s)| (SiteId(other), s))
                .find(|(other, s)| match s.state {
                    SiteState::Active { approach, .. } => {
                        lane.contains(other) || self.lane(state, *other, approach).contains(&site)
                    }
                    _ => false,
                });
            if let Some((other, _)) = crossed {
                lanes_crossed.push((on_wire(site), on_wire(other)));
            }
        }
        AssemblyDiagnosis {
            time_s,
            filled: state
                .site_ids()
                .filter(|&site| state.is_filled(site))
                .map(on_wire)
                .collect(),
            open,
            lanes_crossed,
            displaced: self.displaced(state),
        }
    }
}

/// A site id as the diagnosis messages carry it (a blueprint has far fewer than `u32::MAX`
/// sites).
fn on_wire(site: SiteId) -> u32 {
    site.index() as u32
}
