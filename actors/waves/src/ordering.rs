//! A numbering of the modules that keeps joined modules close (reverse Cuthill-McKee), so that
//! the structure's matrix is a narrow band: a brick raft of R rows numbered along its longer side
//! has neighbours about R modules apart.

use std::collections::VecDeque;

/// A permutation: `order[new] = old` and `position[old] = new`, with the band half-width it
/// gives (the largest `|position[a] - position[b]|` over edges).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Ordering {
    /// Old index of each new position.
    pub order: Vec<usize>,
    /// New position of each old index.
    pub position: Vec<usize>,
    /// Largest distance between joined nodes in the new numbering.
    pub bandwidth: usize,
}

/// The better of the given numbering and reverse Cuthill-McKee, for `n` nodes and `edges`.
pub fn band_ordering(n: usize, edges: &[(usize, usize)]) -> Ordering {
    let natural = with_order(n, edges, (0..n).collect());
    let rcm = with_order(n, edges, reverse_cuthill_mckee(n, edges));
    if rcm.bandwidth < natural.bandwidth {
        rcm
    } else {
        natural
    }
}

fn with_order(n: usize, edges: &[(usize, usize)], order: Vec<usize>) -> Ordering {
    let mut position = vec![0; n];
    for (new, &old) in order.iter().enumerate() {
        position[old] = new;
    }
    let bandwidth = edges
        .iter()
        .map(|&(a, b)| position[a].abs_diff(position[b]))
        .max()
        .unwrap_or(0);
    Ordering {
        order,
        position,
        bandwidth,
    }
}

fn reverse_cuthill_mckee(n: usize, edges: &[(usize, usize)]) -> Vec<usize> {
    let mut adjacency = vec![Vec::new(); n];
    for &(a, b) in edges {
        if a != b {
            adjacency[a].push(b);
            adjacency[b].push(a);
        }
    }
    for list in &mut adjacency {
        list.sort_unstable();
        list.dedup();
    }
    let degree: Vec<usize> = adjacency.iter().map(Vec::len).collect();
    let mut seen = vec![false; n];
    let mut order = Vec::with_capacity(n);
    // Each connected component from a pseudo-peripheral start: the far end of a BFS from its
    // lowest-degree node.
    while order.len() < n {
        let Some(first) = (0..n).filter(|&i| !seen[i]).min_by_key(|&i| degree[i]) else {
            break;
        };
        let start = farthest(first, &adjacency, &degree);
        let mut queue = VecDeque::from([start]);
        seen[start] = true;
        while let Some(node) = queue.pop_front() {
            order.push(node);
            let mut next: Vec<usize> = adjacency[node]
                .iter()
                .copied()
                .filter(|&m| !seen[m])
                .collect();
            next.sort_by_key(|&m| degree[m]);
            for m in next {
                seen[m] = true;
                queue.push_back(m);
            }
        }
    }
    order.reverse();
    order
}

/// The last node reached (lowest degree among the farthest) by a BFS from `start`.
fn farthest(start: usize, adjacency: &[Vec<usize>], degree: &[usize]) -> usize {
    let mut distance = vec![usize::MAX; adjacency.len()];
    distance[start] = 0;
    let mut queue = VecDeque::from([start]);
    let mut best = start;
    while let Some(node) = queue.pop_front() {
        let d = distance[node];
        if d > distance[best] || (d == distance[best] && degree[node] < degree[best]) {
            best = node;
        }
        for &m in &adjacency[node] {
            if distance[m] == usize::MAX {
                distance[m] = d + 1;
                queue.push_back(m);
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_long_chain_numbered_out_of_order_becomes_a_tridiagonal_band() {
        // Chain 0-5-1-4-2-3: bandwidth 5 in the natural numbering.
        let edges = [(0, 5), (5, 1), (1, 4), (4, 2), (2, 3)];
        let ordering = band_ordering(6, &edges);
        assert_eq!(ordering.bandwidth, 1);
        for (new, &old) in ordering.order.iter().enumerate() {
            assert_eq!(ordering.position[old], new);
        }
    }

    #[test]
    fn a_wide_grid_is_numbered_across_its_short_side() {
        // 3 rows x 50 columns numbered row by row: bandwidth 50; across the short side: 3.
        let (rows, cols) = (3, 50);
        let mut edges = Vec::new();
        for r in 0..rows {
            for c in 0..cols {
                let id = r * cols + c;
                if c + 1 < cols {
                    edges.push((id, id + 1));
                }
                if r + 1 < rows {
                    edges.push((id, id + cols));
                }
            }
        }
        let ordering = band_ordering(rows * cols, &edges);
        assert!(ordering.bandwidth <= 4, "{}", ordering.bandwidth);
    }
}
