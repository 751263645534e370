//! Assignment of boats (rows) to goals (columns) on dense cost matrices.
//!
//! - Sum objective: column prices from an epsilon-scaling auction, then the Jonker-Volgenant
//!   shortest augmenting path (Dijkstra-like augmentation with the "all columns at the current
//!   minimum" batches) for every row, which makes it exact; O(n^3) worst case.
//! - Bottleneck objective: the least threshold at which every row can be matched (search over the
//!   distinct costs with Hopcroft-Karp feasibility checks), then, among assignments within it,
//!   the least sum of squared costs.
//!
//! Rectangular matrices work both ways: with more columns than rows every row is assigned; with
//! more rows than columns every column is.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// A row-major cost matrix.
#[derive(Clone, Copy, Debug)]
pub struct Costs<'a> {
    /// The costs, row after row.
    pub values: &'a [f64],
    /// Rows (boats).
    pub rows: usize,
    /// Columns (goals).
    pub cols: usize,
}

/// The chosen column of every row (`None` for rows left out when there are more rows than columns).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Assignment {
    /// The chosen column of each row, by row.
    pub columns: Vec<Option<usize>>,
    /// Sum of the chosen costs.
    pub total_cost: f64,
    /// The largest chosen cost.
    pub max_cost: f64,
}

/// Why an assignment could not be made.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum AssignmentError {
    /// The values do not fill a `rows` x `cols` matrix.
    #[error("a {rows} x {cols} matrix needs {} values, got {values}", rows * cols)]
    WrongSize {
        /// Rows of the matrix.
        rows: usize,
        /// Columns of the matrix.
        cols: usize,
        /// Values given.
        values: usize,
    },
    /// A cost is not a usable number.
    #[error("cost at row {row}, column {col} is {value}: costs must be finite numbers (or +inf for a forbidden pair in the bottleneck objective)")]
    BadCost {
        /// Its row.
        row: usize,
        /// Its column.
        col: usize,
        /// Its value.
        value: f64,
    },
    /// Too many forbidden (infinite) costs: no complete assignment exists.
    #[error("no complete assignment: too many forbidden (infinite) costs")]
    Infeasible,
}

const NONE: usize = usize::MAX;

/// Minimum total cost. All costs must be finite.
pub fn solve_sum(costs: Costs<'_>) -> Result<Assignment, AssignmentError> {
    validate(costs, false)?;
    let columns = solve_rectangular(costs, |value| value)?;
    Ok(summarise(costs, columns))
}

/// Minimum largest cost; among those, minimum sum of squared costs. `+inf` marks a forbidden pair.
pub fn solve_bottleneck(costs: Costs<'_>) -> Result<Assignment, AssignmentError> {
    validate(costs, true)?;
    if costs.rows == 0 || costs.cols == 0 {
        return Ok(summarise(costs, vec![None; costs.rows]));
    }
    let threshold = bottleneck_threshold(costs)?;
    let columns = solve_rectangular(costs, |value| {
        if value <= threshold {
            value * value
        } else {
            f64::INFINITY
        }
    })?;
    Ok(summarise(costs, columns))
}

fn validate(costs: Costs<'_>, allow_infinity: bool) -> Result<(), AssignmentError> {
    if costs.values.len() != costs.rows * costs.cols {
        return Err(AssignmentError::WrongSize {
            rows: costs.rows,
            cols: costs.cols,
            values: costs.values.len(),
        });
    }
    let bad = |value: f64| {
        value.is_nan() || value == f64::NEG_INFINITY || (!allow_infinity && value.is_infinite())
    };
    match costs.values.iter().position(|&value| bad(value)) {
        Some(index) => Err(AssignmentError::BadCost {
            row: index / costs.cols,
            col: index % costs.cols,
            value: costs.values[index],
        }),
        None => Ok(()),
    }
}

fn summarise(costs: Costs<'_>, columns: Vec<Option<usize>>) -> Assignment {
    let chosen = columns
        .iter()
        .enumerate()
        .filter_map(|(row, col)| col.map(|col| costs.values[row * costs.cols + col]));
    let (total_cost, max_cost) = chosen.fold((0.0, 0.0f64), |(sum, max), value| {
        (sum + value, max.max(value))
    });
    Assignment {
        columns,
        total_cost,
        max_cost,
    }
}

/// Solves a rectangular problem on `transform`ed costs by transposing to rows <= cols and
/// padding with zero-cost rows to a square.
fn solve_rectangular(
    costs: Costs<'_>,
    transform: impl Fn(f64) -> f64,
) -> Result<Vec<Option<usize>>, AssignmentError> {
    let Costs { values, rows, cols } = costs;
    let transposed = rows > cols;
    let (small, n) = if transposed {
        (cols, rows)
    } else {
        (rows, cols)
    };
    let mut square = vec![0.0; n * n];
    for r in 0..small {
        for c in 0..n {
            let (row, col) = if transposed { (c, r) } else { (r, c) };
            square[r * n + c] = transform(values[row * cols + col]);
        }
    }
    let assigned = lapjv_warm(n, &square).ok_or(AssignmentError::Infeasible)?;
    let mut columns = vec![None; rows];
    for r in 0..small {
        if transposed {
            columns[assigned[r]] = Some(r);
        } else {
            columns[r] = Some(assigned[r]);
        }
    }
    Ok(columns)
}

/// Dijkstra-like augmentation (with the "all columns at the current minimum" batches) for each
/// row of `free`, from column prices `v` and a partial assignment in which every assigned row
/// holds a column of least reduced cost. Exact whatever the prices: good ones only make the
/// paths short. `None` if some row cannot avoid infinite costs.
fn augment(
    n: usize,
    c: &[f64],
    v: &mut [f64],
    x: &mut [usize],
    y: &mut [usize],
    free: &[usize],
) -> Option<()> {
    let mut d = vec![0.0f64; n];
    let mut pred = vec![0usize; n];
    let mut cols: Vec<usize> = (0..n).collect();
    for &f in free {
        let row = &c[f * n..(f + 1) * n];
        for j in 0..n {
            d[j] = row[j] - v[j];
            pred[j] = f;
        }
        for (k, col) in cols.iter_mut().enumerate() {
            *col = k;
        }
        let (mut low, mut up, mut last) = (0usize, 0usize, 0usize);
        let mut min = 0.0;
        let end = 'search: loop {
            if up == low {
                last = low;
                min = d[cols[up]];
                up += 1;
                let unscanned = up;
                for k in unscanned..n {
                    let j = cols[k];
                    let h = d[j];
                    if h <= min {
                        if h < min {
                            up = low;
                            min = h;
                        }
                        cols.swap(k, up);
                        up += 1;
                    }
                }
                if !min.is_finite() {
                    return None;
                }
                for &j in &cols[low..up] {
                    if y[j] == NONE {
                        break 'search j;
                    }
                }
            }
            let j1 = cols[low];
            low += 1;
            let i = y[j1];
            let scan = &c[i * n..(i + 1) * n];
            let u1 = scan[j1] - v[j1] - min;
            let mut k = up;
            while k < n {
                let j = cols[k];
                let h = scan[j] - v[j] - u1;
                if h < d[j] {
                    d[j] = h;
                    pred[j] = i;
                    if h == min {
                        if y[j] == NONE {
                            break 'search j;
                        }
                        cols.swap(k, up);
                        up += 1;
                    }
                }
                k += 1;
            }
        };
        for &j in &cols[..last] {
            v[j] += d[j] - min;
        }
        let mut j = end;
        loop {
            let i = pred[j];
            y[j] = i;
            std::mem::swap(&mut x[i], &mut j);
            if i == f {
                break;
            }
        }
    }
    Some(())
}

/// Jonker-Volgenant's augmentation alone, from the column prices of an epsilon-scaling auction
/// (Bertsekas) instead of its reduction heuristics. On the near-degenerate matrices of a fleet
/// moving as a block (squared lengths are nearly a rank-two matrix, so thousands of columns tie
/// within a hair) the reductions leave most rows free and each augmentation then scans almost
/// every column; near-optimal prices make the augmenting paths a few columns long. The auction
/// only proposes prices (its work is capped); the augmentation keeps the result exact.
fn lapjv_warm(n: usize, c: &[f64]) -> Option<Vec<usize>> {
    if n == 0 {
        return Some(Vec::new());
    }
    let mut v = auction_prices(n, c);
    let mut x = vec![NONE; n];
    let mut y = vec![NONE; n];
    let free: Vec<usize> = (0..n).collect();
    augment(n, c, &mut v, &mut x, &mut y, &free)?;
    Some(x)
}

/// Phases of the auction's epsilon scaling: epsilon from a quarter of the cost range down by
/// this factor each phase, to the range over `AUCTION_FINAL_DIVISOR`.
const AUCTION_SCALE: f64 = 6.0;
const AUCTION_FINAL_DIVISOR: f64 = 1e7;
/// Bids per row and phase before the auction gives up on that phase (its prices still help).
const AUCTION_BIDS_PER_ROW: usize = 64;

/// Column prices (as `v`: higher is more attractive) from a forward auction with epsilon
/// scaling, for the minimum-cost assignment of the n x n matrix `c` (+inf: forbidden).
fn auction_prices(n: usize, c: &[f64]) -> Vec<f64> {
    let (low, high) = c
        .iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
            (l.min(v), h.max(v))
        });
    let mut v = vec![0.0f64; n];
    if high < low || high.is_nan() || low.is_nan() {
        return v;
    }
    let range = (high - low).max(f64::MIN_POSITIVE);
    // A bid where a row has one finite column: as if the second were a whole range worse.
    let lone_bid = range;
    let final_epsilon = range / AUCTION_FINAL_DIVISOR;
    let mut epsilon = range / 4.0;
    let mut owner = vec![NONE; n];
    let mut column_of = vec![NONE; n];
    let mut queue: std::collections::VecDeque<usize> = std::collections::VecDeque::new();
    loop {
        owner.fill(NONE);
        column_of.fill(NONE);
        queue.clear();
        queue.extend(0..n);
        let mut budget = AUCTION_BIDS_PER_ROW * n;
        while let Some(i) = queue.pop_front() {
            if budget == 0 {
                break;
            }
            budget -= 1;
            let row = &c[i * n..(i + 1) * n];
            let (mut h1, mut j1, mut h2) = (f64::INFINITY, NONE, f64::INFINITY);
            for (j, (&cost, &price)) in row.iter().zip(v.iter()).enumerate() {
                let h = cost - price;
                if h < h2 {
                    if h < h1 {
                        h2 = h1;
                        h1 = h;
                        j1 = j;
                    } else {
                        h2 = h;
                    }
                }
            }
            if j1 == NONE || !h1.is_finite() {
                // No finite column: the exact augmentation reports it.
                return v;
            }
            let raise = if h2.is_finite() { h2 - h1 } else { lone_bid };
            v[j1] -= raise + epsilon;
            let previous = owner[j1];
            owner[j1] = i;
            column_of[i] = j1;
            if previous != NONE {
                column_of[previous] = NONE;
                queue.push_back(previous);
            }
        }
        if epsilon <= final_epsilon {
            return v;
        }
        epsilon = (epsilon / AUCTION_SCALE).max(final_epsilon);
    }
}

/// The least cost t such that every row (or, with more rows than columns, every column) can be
/// matched using costs <= t.
fn bottleneck_threshold(costs: Costs<'_>) -> Result<f64, AssignmentError> {
    let Costs { values, rows, cols } = costs;
    // The side that must be matched completely bounds the threshold from below.
    let row_bound = (0..rows).map(|r| {
        values[r * cols..(r + 1) * cols]
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
    });
    let col_bound = (0..cols).map(|c| {
        (0..rows)
            .map(|r| values[r * cols + c])
            .fold(f64::INFINITY, f64::min)
    });
    let lower = if rows <= cols {
        row_bound.fold(0.0, f64::max)
    } else {
        col_bound.fold(0.0, f64::max)
    };
    if !lower.is_finite() {
        return Err(AssignmentError::Infeasible);
    }
    let mut candidates: Vec<f64> = values
        .iter()
        .copied()
        .filter(|&v| v >= lower && v.is_finite())
        .collect();
    let need = rows.min(cols);
    let mut matcher = Matcher::new(rows, cols);
    if matcher.maximum(values, lower) == need {
        return Ok(lower);
    }
    // Invariant: the answer is among the candidates, all > a threshold known to be too small.
    let mut best = f64::INFINITY;
    while !candidates.is_empty() {
        let middle = candidates.len() / 2;
        let (_, &mut pivot, _) = candidates.select_nth_unstable_by(middle, f64::total_cmp);
        if matcher.maximum(values, pivot) == need {
            best = pivot;
            candidates.retain(|&v| v < pivot);
        } else {
            candidates.retain(|&v| v > pivot);
        }
    }
    if best.is_finite() {
        Ok(best)
    } else {
        Err(AssignmentError::Infeasible)
    }
}

/// Hopcroft-Karp maximum matching on the pairs with cost <= a threshold.
struct Matcher {
    rows: usize,
    cols: usize,
    adjacency: Vec<u32>,
    start: Vec<usize>,
    row_match: Vec<usize>,
    col_match: Vec<usize>,
    layer: Vec<u32>,
    queue: Vec<usize>,
    cursor: Vec<usize>,
    stack: Vec<usize>,
}

impl Matcher {
    fn new(rows: usize, cols: usize) -> Matcher {
        Matcher {
            rows,
            cols,
            adjacency: Vec::new(),
            start: vec![0; rows + 1],
            row_match: vec![NONE; rows],
            col_match: vec![NONE; cols],
            layer: vec![0; rows],
            queue: Vec::with_capacity(rows),
            cursor: vec![0; rows],
            stack: Vec::new(),
        }
    }

    fn maximum(&mut self, values: &[f64], threshold: f64) -> usize {
        let (rows, cols) = (self.rows, self.cols);
        self.adjacency.clear();
        for r in 0..rows {
            self.start[r] = self.adjacency.len();
            let row = &values[r * cols..(r + 1) * cols];
            self.adjacency
                .extend((0..cols).filter(|&c| row[c] <= threshold).map(|c| c as u32));
        }
        self.start[rows] = self.adjacency.len();
        // Start from the last probe's matching without its pairs above this threshold (the
        // binary search probes thresholds up and down), then greedy, then augmenting phases.
        let mut size = 0;
        for r in 0..rows {
            let c = self.row_match[r];
            if c == NONE {
                continue;
            }
            if values[r * cols + c] <= threshold {
                size += 1;
            } else {
                self.row_match[r] = NONE;
                self.col_match[c] = NONE;
            }
        }
        for r in 0..rows {
            if self.row_match[r] != NONE {
                continue;
            }
            for &c in &self.adjacency[self.start[r]..self.start[r + 1]] {
                if self.col_match[c as usize] == NONE {
                    self.col_match[c as usize] = r;
                    self.row_match[r] = c as usize;
                    size += 1;
                    break;
                }
            }
        }
        while self.layers() {
            for r in 0..rows {
                if self.row_match[r] == NONE && self.augment(r) {
                    size += 1;
                }
            }
        }
        size
    }

    /// Breadth-first layers from the free rows; true if some free column is reachable.
    fn layers(&mut self) -> bool {
        const FAR: u32 = u32::MAX;
        self.queue.clear();
        for r in 0..self.rows {
            if self.row_match[r] == NONE {
                self.layer[r] = 0;
                self.queue.push(r);
            } else {
                self.layer[r] = FAR;
            }
        }
        let mut found = false;
        let mut head = 0;
        while head < self.queue.len() {
            let r = self.queue[head];
            head += 1;
            for &c in &self.adjacency[self.start[r]..self.start[r + 1]] {
                match self.col_match[c as usize] {
                    NONE => found = true,
                    next if self.layer[next] == FAR => {
                        self.layer[next] = self.layer[r] + 1;
                        self.queue.push(next);
                    }
                    _ => {}
                }
            }
        }
        self.cursor.copy_from_slice(&self.start[..self.rows]);
        found
    }

    /// Iterative depth-first search along the layers from free row `root`.
    fn augment(&mut self, root: usize) -> bool {
        self.stack.clear();
        self.stack.push(root);
        while let Some(&r) = self.stack.last() {
            if self.cursor[r] == self.start[r + 1] {
                self.layer[r] = u32::MAX;
                self.stack.pop();
                continue;
            }
            let c = self.adjacency[self.cursor[r]] as usize;
            self.cursor[r] += 1;
            match self.col_match[c] {
                NONE => {
                    // Flip the path: each row on the stack takes the column it was trying.
                    let mut col = c;
                    while let Some(row) = self.stack.pop() {
                        let previous = self.row_match[row];
                        self.row_match[row] = col;
                        self.col_match[col] = row;
                        col = previous;
                    }
                    return true;
                }
                next if self.layer[next] == self.layer[r] + 1 => self.stack.push(next),
                _ => {}
            }
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_known_three_by_three_has_the_known_optimum() {
        let values = [4.0, 1.0, 3.0, 2.0, 0.0, 5.0, 3.0, 2.0, 2.0];
        let result = solve_sum(Costs {
            values: &values,
            rows: 3,
            cols: 3,
        })
        .unwrap();
        assert_eq!(result.columns, vec![Some(1), Some(0), Some(2)]);
        assert_eq!(result.total_cost, 5.0);
    }

    #[test]
    fn bottleneck_prefers_the_smaller_maximum_over_the_smaller_sum() {
        // Sum optimum is 1 + 10 = 11 (max 10); the bottleneck optimum is 6 + 6 = 12 (max 6).
        let values = [1.0, 6.0, 6.0, 10.0];
        let costs = Costs {
            values: &values,
            rows: 2,
            cols: 2,
        };
        assert_eq!(solve_sum(costs).unwrap().max_cost, 10.0);
        let bottleneck = solve_bottleneck(costs).unwrap();
        assert_eq!(bottleneck.max_cost, 6.0);
        assert_eq!(bottleneck.columns, vec![Some(1), Some(0)]);
    }

    #[test]
    fn wrong_sizes_and_bad_costs_are_errors() {
        let values = [1.0, 2.0, 3.0];
        assert!(matches!(
            solve_sum(Costs {
                values: &values,
                rows: 2,
                cols: 2
            }),
            Err(AssignmentError::WrongSize { .. })
        ));
        let values = [1.0, f64::NAN, 3.0, 4.0];
        assert!(matches!(
            solve_sum(Costs {
                values: &values,
                rows: 2,
                cols: 2
            }),
            Err(AssignmentError::BadCost { row: 0, col: 1, .. })
        ));
        let values = [f64::INFINITY, f64::INFINITY, 3.0, 4.0];
        assert_eq!(
            solve_bottleneck(Costs {
                values: &values,
                rows: 2,
                cols: 2
            }),
            Err(AssignmentError::Infeasible)
        );
    }
}
