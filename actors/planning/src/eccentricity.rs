//! Distances in the growth graph: sites are one step apart when they dock (long sides), and a
//! land component (fixed pieces) joined by one site lets every site touching it grow one step
//! later. A plan's height is at least the seed's eccentricity in this graph, since every site has
//! an ancestor it grew from.

use std::collections::VecDeque;

use crate::blueprint::{Blueprint, Cell, SiteId};
use crate::rules::Topology;

/// Growth-graph distance from `from` to every site (`u32::MAX` if unreachable).
pub(crate) fn distances(blueprint: &Blueprint, topology: &Topology, from: SiteId) -> Vec<u32> {
    let sites = blueprint.sites().len();
    let mut site_distance = vec![u32::MAX; sites];
    let mut land_distance = vec![u32::MAX; topology.land_sites.len()];
    // 0-1 breadth-first search: entering land is free, leaving it costs one step.
    let mut queue = VecDeque::new();
    site_distance[from] = 0;
    queue.push_back((Node::Site(from), 0));
    while let Some((node, distance)) = queue.pop_front() {
        match node {
            Node::Site(site) => {
                if site_distance[site] < distance {
                    continue;
                }
                for cell in blueprint.north(site).chain(blueprint.south(site)) {
                    if let Cell::Site(next) = cell {
                        if distance + 1 < site_distance[next] {
                            site_distance[next] = distance + 1;
                            queue.push_back((Node::Site(next), distance + 1));
                        }
                    }
                }
                for &land in &topology.site_lands[site] {
                    if distance < land_distance[land] {
                        land_distance[land] = distance;
                        queue.push_front((Node::Land(land), distance));
                    }
                }
            }
            Node::Land(land) => {
                if land_distance[land] < distance {
                    continue;
                }
                for &next in &topology.land_sites[land] {
                    if distance + 1 < site_distance[next] {
                        site_distance[next] = distance + 1;
                        queue.push_back((Node::Site(next), distance + 1));
                    }
                }
            }
        }
    }
    site_distance
}

#[derive(Clone, Copy)]
enum Node {
    Site(SiteId),
    Land(usize),
}

/// The largest distance from `from` (the blueprint is connected, so every site is reached).
pub(crate) fn eccentricity(blueprint: &Blueprint, topology: &Topology, from: SiteId) -> u32 {
    distances(blueprint, topology, from)
        .into_iter()
        .max()
        .unwrap_or(0)
}
