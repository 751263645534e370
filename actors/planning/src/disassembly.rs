//! Planning by disassembly: from the complete structure, repeatedly take out a site that could
//! have been filled last, until only the seed is left; the fill order is the reverse.
//!
//! A site `s` of the structure `S` could have been filled last when it is not the seed, rules 2
//! and 3 hold for it in `S` without it (its neighbours then in place), and `S` without it is still
//! one piece grown from the seed: its sites connected through long sides and through land (fixed
//! pieces) that one of them touches. Rule 1 for `s` then holds too (a connected `S` gives `s` a
//! neighbour or shared land). Taking sites out only relaxes rules 2 and 3 for the rest, so the
//! one thing that can go wrong is connectivity: an opened ring is a path of cut vertices.
//!
//! The search is depth first and exact: candidates are tried farthest from the seed first (the
//! far side of a ring is opened first, and the order peels layers, which keeps plans low), a
//! cut test decides whether the rest stays connected (a bounded local search settles most
//! sites, interleaved searches from every neighbour the rest), and structures from which no
//! disassembly reaches the seed are remembered so no structure is explored twice. It backs up
//! only when stuck; exhausting it proves that no fill order exists.

use std::cmp::Reverse;
use std::collections::{BTreeSet, HashSet};
use std::ops::Bound;

use crate::blueprint::{Blueprint, Cell, SiteId};
use crate::eccentricity;
use crate::rules::Topology;

/// How much work the exact disassembly search may do; unlimited by default, so "no plan" is
/// always proven.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SearchLimits {
    /// Distinct structures to visit at most (`usize::MAX`: no limit).
    pub max_states: usize,
}

impl Default for SearchLimits {
    fn default() -> Self {
        SearchLimits {
            max_states: usize::MAX,
        }
    }
}

/// Why a site could not have been the last one filled into the smallest structure reached.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Blocked {
    /// Neighbours north and south still in place (rule 2).
    Corridor,
    /// Both end neighbours still in place (rule 3).
    Slot,
    /// Without it, this site of the rest would be cut off from the seed.
    Cut(SiteId),
}

/// What the disassembly search found.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) enum Disassembled {
    /// A fill order: the seed first, then every other site once.
    Order(Vec<SiteId>),
    /// Fill steps by site (the seed 0): sites of one step do not interact and may be filled in
    /// any order, after every site of a lower step.
    Steps(Vec<u32>),
    /// No order exists; the smallest structure reached and why none of its sites comes out.
    Stuck {
        remaining: usize,
        blocked: Vec<(SiteId, Blocked)>,
    },
    /// The limit stopped the search.
    GaveUp { states: usize },
}

/// Seed-independent links for the disassembly: the connectivity graph of sites and land.
#[derive(Clone, Debug)]
pub(crate) struct Links {
    /// Graph nodes `0..sites` are sites, `sites..` land components; compressed adjacency.
    start: Vec<u32>,
    targets: Vec<u32>,
    sites: usize,
    /// Random keys per site, so a removed set hashes to the xor of its keys.
    keys: Vec<u128>,
}

impl Links {
    pub fn new(blueprint: &Blueprint, topology: &Topology) -> Links {
        let sites = blueprint.sites().len();
        let lands = topology.land_sites.len();
        let mut start = Vec::with_capacity(sites + lands + 1);
        let mut targets = Vec::with_capacity(sites * 5);
        for site in (0..sites).map(SiteId) {
            start.push(targets.len() as u32);
            for cell in blueprint.north(site).chain(blueprint.south(site)) {
                if let Cell::Site(other) = cell {
                    targets.push(other.index() as u32);
                }
            }
            for &land in &topology.site_lands[site] {
                targets.push((sites + land) as u32);
            }
        }
        for land in 0..lands {
            start.push(targets.len() as u32);
            targets.extend(
                topology.land_sites[land]
                    .iter()
                    .map(|&site| site.index() as u32),
            );
        }
        start.push(targets.len() as u32);
        Links {
            start,
            targets,
            sites,
            keys: zobrist_keys(sites),
        }
    }

    fn neighbours(&self, node: usize) -> &[u32] {
        &self.targets[self.start[node] as usize..self.start[node + 1] as usize]
    }
}

/// The structure being taken apart, with the counters the rules read.
struct State<'a> {
    blueprint: &'a Blueprint,
    topology: &'a Topology,
    links: &'a Links,
    seed: SiteId,
    present: Vec<bool>,
    /// Present sites touching each land component.
    land_count: Vec<u32>,
    /// Present or fixed neighbours of every site, north, south and end to end.
    north_in: Vec<u8>,
    south_in: Vec<u8>,
    ends_in: Vec<u8>,
    /// Growth-graph distance from the seed: farthest comes out first.
    distance: Vec<u32>,
    /// Sites that rules 2 and 3 would let out now (connectivity not checked), best first.
    candidates: BTreeSet<(Reverse<u32>, u32)>,
    remaining: usize,
    cut: CutTest,
}

impl<'a> State<'a> {
    fn new(
        blueprint: &'a Blueprint,
        topology: &'a Topology,
        links: &'a Links,
        seed: SiteId,
        distance: Vec<u32>,
    ) -> State<'a> {
        let sites = blueprint.sites().len();
        let count = |cells: &mut dyn Iterator<Item = Cell>| cells.count() as u8;
        let north_in = (0..sites)
            .map(|s| count(&mut blueprint.north(SiteId(s))))
            .collect();
        let south_in = (0..sites)
            .map(|s| count(&mut blueprint.south(SiteId(s))))
            .collect();
        let ends_in = (0..sites)
            .map(SiteId)
            .map(|s| {
                let (west, east) = blueprint.ends(s);
                u8::from(west.is_some()) + u8::from(east.is_some())
            })
            .collect();
        let land_count = topology
            .land_sites
            .iter()
            .map(|sites| sites.len() as u32)
            .collect();
        let mut state = State {
            blueprint,
            topology,
            links,
            seed,
            present: vec![true; sites],
            land_count,
            north_in,
            south_in,
            ends_in,
            distance,
            candidates: BTreeSet::new(),
            remaining: sites,
            cut: CutTest::new(links.start.len() - 1),
        };
        for site in (0..sites).map(SiteId) {
            state.refresh(site);
        }
        state
    }

    fn key(&self, site: SiteId) -> (Reverse<u32>, u32) {
        (Reverse(self.distance[site]), site.index() as u32)
    }

    fn sides_ok(&self, site: SiteId) -> bool {
        self.topology.closing_candidate[site]
            || self.north_in[site] == 0
            || self.south_in[site] == 0
    }

    fn rules_ok(&self, site: SiteId) -> bool {
        site != self.seed && self.present[site] && self.sides_ok(site) && self.ends_in[site] < 2
    }

    fn refresh(&mut self, site: SiteId) {
        let key = self.key(site);
        if self.rules_ok(site) {
            self.candidates.insert(key);
        } else {
            self.candidates.remove(&key);
        }
    }

    /// Takes `site` out (`out`) or puts it back, updating its neighbours' counters.
    fn toggle(&mut self, site: SiteId, out: bool) {
        self.present[site] = !out;
        let step = |value: &mut u8| {
            if out {
                *value -= 1;
            } else {
                *value += 1;
            }
        };
        let blueprint = self.blueprint;
        // `site` is on the south side of its north neighbours, and vice versa.
        for cell in blueprint.north(site) {
            if let Cell::Site(other) = cell {
                step(&mut self.south_in[other]);
                self.refresh(other);
            }
        }
        for cell in blueprint.south(site) {
            if let Cell::Site(other) = cell {
                step(&mut self.north_in[other]);
                self.refresh(other);
            }
        }
        let (west, east) = blueprint.ends(site);
        for cell in [west, east].into_iter().flatten() {
            if let Cell::Site(other) = cell {
                step(&mut self.ends_in[other]);
                self.refresh(other);
            }
        }
        for &land in &self.topology.site_lands[site] {
            if out {
                self.land_count[land] -= 1;
            } else {
                self.land_count[land] += 1;
            }
        }
        if out {
            self.remaining -= 1;
        } else {
            self.remaining += 1;
        }
        self.refresh(site);
    }

    fn node_present(&self, node: usize) -> bool {
        if node < self.links.sites {
            self.present[node]
        } else {
            self.land_count[node - self.links.sites] > 0
        }
    }

    /// Whether taking `site` out would cut some other site off from the seed; with the site cut
    /// off if so. `site` is present.
    fn cuts_off(&mut self, site: SiteId) -> Option<SiteId> {
        self.toggle_presence(site, false);
        let anchors: Vec<usize> = self
            .links
            .neighbours(site.index())
            .iter()
            .map(|&node| node as usize)
            .filter(|&node| self.node_present(node))
            .collect();
        let links = self.links;
        let present = &self.present;
        let land_count = &self.land_count;
        let sites = links.sites;
        let is_present = |node: usize| {
            if node < sites {
                present[node]
            } else {
                land_count[node - sites] > 0
            }
        };
        let result = self
            .cut
            .separated(links, &anchors, self.seed.index(), is_present);
        self.toggle_presence(site, true);
        result.map(|node| self.some_site_near(node))
    }

    /// Presence of `site` and its land counts only (for the cut test).
    fn toggle_presence(&mut self, site: SiteId, present: bool) {
        self.present[site] = present;
        for &land in &self.topology.site_lands[site] {
            if present {
                self.land_count[land] += 1;
            } else {
                self.land_count[land] -= 1;
            }
        }
    }

    /// A present site at or next to a graph node (a land node names one of its sites).
    fn some_site_near(&self, node: usize) -> SiteId {
        if node < self.links.sites {
            return SiteId(node);
        }
        self.links
            .neighbours(node)
            .iter()
            .map(|&site| SiteId(site as usize))
            .find(|&site| self.present[site])
            .unwrap_or(SiteId(node - self.links.sites))
    }
}

/// Connectivity of the rest around a removed site: the anchors (its present neighbours) must
/// all lie in one component. Interleaved breadth-first searches from every anchor stop as soon
/// as they have all met, or as soon as a group of them has run out of nodes (then it is cut off),
/// so the cost is about the smaller side.
struct CutTest {
    owner: Vec<u8>,
    stamp: Vec<u32>,
    epoch: u32,
}

impl CutTest {
    fn new(nodes: usize) -> CutTest {
        CutTest {
            owner: vec![0; nodes],
            stamp: vec![0; nodes],
            epoch: 0,
        }
    }

    /// `None` if every anchor reaches every other one; otherwise a node of a group that is cut
    /// off from the seed's group (or from the first anchor's, if the seed is not reached).
    fn separated(
        &mut self,
        links: &Links,
        anchors: &[usize],
        seed: usize,
        is_present: impl Fn(usize) -> bool,
    ) -> Option<usize> {
        if anchors.len() <= 1 {
            return None;
        }
        self.epoch = self.epoch.wrapping_add(1);
        if self.epoch == 0 {
            self.stamp.iter_mut().for_each(|s| *s = 0);
            self.epoch = 1;
        }
        let epoch = self.epoch;
        let count = anchors.len();
        let mut group: Vec<usize> = (0..count).collect();
        fn find(group: &mut [usize], mut x: usize) -> usize {
            while group[x] != x {
                group[x] = group[group[x]];
                x = group[x];
            }
            x
        }
        let mut frontiers: Vec<std::collections::VecDeque<usize>> =
            vec![std::collections::VecDeque::new(); count];
        for (index, &anchor) in anchors.iter().enumerate() {
            if self.stamp[anchor] == epoch {
                let other = self.owner[anchor] as usize;
                let (a, b) = (find(&mut group, index), find(&mut group, other));
                group[a] = b;
                continue;
            }
            self.stamp[anchor] = epoch;
            self.owner[anchor] = index as u8;
            frontiers[index].push_back(anchor);
        }
        let mut groups = (0..count).filter(|&i| find(&mut group, i) == i).count();
        loop {
            if groups == 1 {
                return None;
            }
            // A group whose frontiers are all empty is a whole component without the others.
            for index in 0..count {
                let root = find(&mut group, index);
                let alive =
                    (0..count).any(|i| find(&mut group, i) == root && !frontiers[i].is_empty());
                if !alive {
                    let holds_seed = self.stamp[seed] == epoch
                        && find(&mut group, self.owner[seed] as usize) == root;
                    if !holds_seed {
                        return Some(anchors[index]);
                    }
                    let other = (0..count).find(|&i| find(&mut group, i) != root);
                    return other.map(|i| anchors[i]);
                }
            }
            for (index, frontier) in frontiers.iter_mut().enumerate() {
                let Some(node) = frontier.pop_front() else {
                    continue;
                };
                for &next in links.neighbours(node) {
                    let next = next as usize;
                    if !is_present(next) {
                        continue;
                    }
                    if self.stamp[next] == epoch {
                        let (a, b) = (
                            find(&mut group, index),
                            find(&mut group, self.owner[next] as usize),
                        );
                        if a != b {
                            group[a] = b;
                            groups -= 1;
                            if groups == 1 {
                                return None;
                            }
                        }
                        continue;
                    }
                    self.stamp[next] = epoch;
                    self.owner[next] = index as u8;
                    frontier.push_back(next);
                }
            }
        }
    }
}

/// Finds a fill order from `seed` by disassembly (see the module documentation): in rounds by
/// the level estimate first, and if that gets stuck by the exact search. The seed must keep rules 2 and 3 alone (the caller
/// checks).
pub(crate) fn disassemble(
    blueprint: &Blueprint,
    topology: &Topology,
    links: &Links,
    seed: SiteId,
    limits: SearchLimits,
) -> Disassembled {
    let estimate = plan_distance(blueprint, topology, seed);
    let mut state = State::new(blueprint, topology, links, seed, estimate);
    if let Some(steps) = peel_in_rounds(&mut state) {
        return Disassembled::Steps(steps);
    }
    // Farthest first in the growth graph opens rings on their far side, which is what makes the
    // search rarely back up (the level estimate is a worse guide there).
    let distance = eccentricity::distances(blueprint, topology, seed);
    let state = State::new(blueprint, topology, links, seed, distance);
    search(state, seed, limits)
}

/// Greedy disassembly in rounds: each round takes out, farthest first, every site that can come
/// out and does not interact with one taken out earlier in the round (no long-side or end
/// neighbour, no land in common). Sites of one round are then filled in the same step, in any
/// order, which keeps the plan low: every round is one level. `None` if it gets stuck.
fn peel_in_rounds(state: &mut State<'_>) -> Option<Vec<u32>> {
    let sites = state.present.len();
    let mut round_of = vec![0u32; sites];
    let mut blocked_in = vec![u32::MAX; sites];
    let mut round = 0u32;
    let mut keys = Vec::new();
    // Round k takes out only sites estimated at level `top - k` or higher, so each site comes
    // out about when a level-by-level plan would have filled it (backwards), and the last
    // sites out are those next to the seed (not a thin strand wherever the fronts met).
    let top = state.distance.iter().copied().max().unwrap_or(0);
    while state.remaining > 1 {
        let floor = top.saturating_sub(round);
        keys.clear();
        keys.extend(
            state
                .candidates
                .iter()
                .take_while(|&&(Reverse(g), _)| g >= floor)
                .copied(),
        );
        let window_is_everything = keys.len() == state.candidates.len();
        let mut taken = 0;
        for &(_, site) in &keys {
            let site = SiteId(site as usize);
            if blocked_in[site] == round || !state.rules_ok(site) || state.cuts_off(site).is_some()
            {
                continue;
            }
            state.toggle(site, true);
            round_of[site] = round;
            taken += 1;
            let blueprint = state.blueprint;
            let (west, east) = blueprint.ends(site);
            let interacting = blueprint
                .north(site)
                .chain(blueprint.south(site))
                .chain(west)
                .chain(east);
            for cell in interacting {
                if let Cell::Site(other) = cell {
                    blocked_in[other] = round;
                }
            }
            for &land in &state.topology.site_lands[site] {
                for &other in &state.topology.land_sites[land] {
                    blocked_in[other] = round;
                }
            }
        }
        if taken == 0 && window_is_everything {
            return None;
        }
        round += 1;
    }
    // Forward steps: the last round taken out is filled first, right after the seed.
    Some(
        (0..sites)
            .map(SiteId)
            .map(|site| {
                if site == state.seed {
                    0
                } else {
                    round - round_of[site]
                }
            })
            .collect(),
    )
}

/// The exact depth-first disassembly (see the module documentation).
fn search(mut state: State<'_>, seed: SiteId, limits: SearchLimits) -> Disassembled {
    let links = state.links;
    let mut failed: HashSet<u128> = HashSet::new();
    let mut hash = 0u128;
    // Sites taken out, in order; the key after which the current structure's candidates resume.
    let mut removed: Vec<SiteId> = Vec::with_capacity(state.remaining);
    let mut resume: Option<(Reverse<u32>, u32)> = None;
    let mut deepest: Vec<SiteId> = Vec::new();
    let mut states = 1usize;
    loop {
        if state.remaining == 1 {
            removed.push(seed);
            removed.reverse();
            return Disassembled::Order(removed);
        }
        let mut chosen = None;
        let mut cursor = resume.take();
        loop {
            let next = match cursor {
                None => state.candidates.iter().next().copied(),
                Some(after) => state
                    .candidates
                    .range((Bound::Excluded(after), Bound::Unbounded))
                    .next()
                    .copied(),
            };
            let Some(key) = next else { break };
            cursor = Some(key);
            let site = SiteId(key.1 as usize);
            if failed.contains(&(hash ^ links.keys[site])) {
                continue;
            }
            if state.cuts_off(site).is_none() {
                chosen = Some(site);
                break;
            }
        }
        match chosen {
            Some(site) => {
                states += 1;
                if states > limits.max_states {
                    return Disassembled::GaveUp {
                        states: limits.max_states,
                    };
                }
                state.toggle(site, true);
                hash ^= links.keys[site];
                removed.push(site);
            }
            None => {
                failed.insert(hash);
                if removed.len() >= deepest.len() {
                    deepest.clone_from(&removed);
                }
                let Some(site) = removed.pop() else {
                    break;
                };
                state.toggle(site, false);
                hash ^= links.keys[site];
                resume = Some(state.key(site));
            }
        }
    }
    // Exhausted: explain the smallest structure reached.
    for &site in &deepest {
        state.toggle(site, true);
    }
    let mut blocked = Vec::new();
    for site in (0..state.present.len()).map(SiteId) {
        if site == seed || !state.present[site] {
            continue;
        }
        let why = if !state.sides_ok(site) {
            Blocked::Corridor
        } else if state.ends_in[site] >= 2 {
            Blocked::Slot
        } else {
            match state.cuts_off(site) {
                Some(victim) => Blocked::Cut(victim),
                // Only structures already explored follow (cannot happen at the deepest).
                None => continue,
            }
        };
        blocked.push((site, why));
    }
    Disassembled::Stuck {
        remaining: state.remaining,
        blocked,
    }
}

/// An estimate of every site's level in a low plan from `seed`: a shortest-path search in which
/// the first site of a row run reached becomes the run's root and the rest of the run follows
/// from it one site per level outward (rule 3: a run grows as one interval), and a site docks one
/// level after a long-side neighbour (or the land's joiner). Taking sites out in decreasing
/// estimate peels the structure in the order a level-by-level plan would fill it, backwards.
pub(crate) fn plan_distance(blueprint: &Blueprint, topology: &Topology, seed: SiteId) -> Vec<u32> {
    let sites = blueprint.sites().len();
    let runs = topology.run_fixed.len();
    let mut run_sites: Vec<Vec<(usize, SiteId)>> = vec![Vec::new(); runs];
    for site in (0..sites).map(SiteId) {
        let (run, index) = topology.run_of[site];
        run_sites[run].push((index, site));
    }
    let mut rooted = vec![false; runs];
    let mut joined = vec![false; topology.land_sites.len()];
    let mut value = vec![u32::MAX; sites];
    let mut done = vec![false; sites];
    let mut queue = std::collections::BinaryHeap::new();
    queue.push(Reverse((0u32, seed)));
    while let Some(Reverse((g, site))) = queue.pop() {
        if done[site] || g != value[site] {
            continue;
        }
        let (run, index) = topology.run_of[site];
        if !rooted[run] {
            // The run's first site: the others follow from it, whatever else reaches them.
            rooted[run] = true;
            for &(other_index, other) in &run_sites[run] {
                let along = g + other_index.abs_diff(index) as u32;
                value[other] = along;
                if other != site {
                    queue.push(Reverse((along, other)));
                }
            }
        }
        done[site] = true;
        for cell in blueprint.north(site).chain(blueprint.south(site)) {
            if let Cell::Site(next) = cell {
                let (next_run, _) = topology.run_of[next];
                if !rooted[next_run] && g + 1 < value[next] {
                    value[next] = g + 1;
                    queue.push(Reverse((g + 1, next)));
                }
            }
        }
        for &land in &topology.site_lands[site] {
            if joined[land] {
                continue;
            }
            joined[land] = true;
            for &next in &topology.land_sites[land] {
                let (next_run, _) = topology.run_of[next];
                if !rooted[next_run] && g + 1 < value[next] {
                    value[next] = g + 1;
                    queue.push(Reverse((g + 1, next)));
                }
            }
        }
    }
    value
}

/// Random 128-bit keys (splitmix64), one per site.
fn zobrist_keys(count: usize) -> Vec<u128> {
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    (0..count)
        .map(|_| (u128::from(next()) << 64) | u128::from(next()))
        .collect()
}
