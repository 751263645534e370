//! The bottleneck assignment as it was before the fast path (kept as the benchmark's baseline
//! and the tests' reference): Jonker-Volgenant from a cold start on the thresholded squares.

use crate::assignment::{Assignment, AssignmentError, Costs};

const NONE: usize = usize::MAX;
/// Steps of augmenting row reduction per free row and pass.
const ROW_REDUCTION_STEPS: usize = 4;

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
    let assigned = lapjv(n, &square).ok_or(AssignmentError::Infeasible)?;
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

/// Jonker-Volgenant on an n x n matrix (finite or +inf). Returns the column of every row, or
/// `None` if no assignment avoids infinite costs.
fn lapjv(n: usize, c: &[f64]) -> Option<Vec<usize>> {
    if n == 0 {
        return Some(Vec::new());
    }
    let mut v = vec![0.0f64; n];
    let mut x = vec![NONE; n];
    let mut y = vec![NONE; n];
    let mut matches = vec![0u32; n];
    // Column reduction (row by row, to read the matrix in order), last column first on ties.
    let mut best = vec![f64::INFINITY; n];
    let mut best_row = vec![0usize; n];
    for i in 0..n {
        let row = &c[i * n..(i + 1) * n];
        for j in 0..n {
            if row[j] < best[j] {
                best[j] = row[j];
                best_row[j] = i;
            }
        }
    }
    for j in (0..n).rev() {
        if !best[j].is_finite() {
            return None;
        }
        v[j] = best[j];
        let i = best_row[j];
        matches[i] += 1;
        if matches[i] == 1 {
            x[i] = j;
            y[j] = i;
        }
    }
    // Reduction transfer from rows assigned once.
    let mut free = Vec::new();
    for i in 0..n {
        match matches[i] {
            0 => free.push(i),
            1 => {
                let j1 = x[i];
                let row = &c[i * n..(i + 1) * n];
                let slack = (0..n)
                    .filter(|&j| j != j1)
                    .map(|j| row[j] - v[j])
                    .fold(f64::INFINITY, f64::min);
                if slack.is_finite() {
                    v[j1] -= slack;
                }
            }
            _ => {}
        }
    }
    // Augmenting row reduction, twice. It is an auction without a minimum bid, so rows can
    // outbid each other by tiny amounts for a long time: cap its steps and leave the rest to
    // the augmentation, which is exact.
    for _ in 0..2 {
        let mut current = std::mem::take(&mut free);
        let mut k = 0;
        let mut budget = ROW_REDUCTION_STEPS * current.len();
        while k < current.len() {
            if budget == 0 {
                free.extend_from_slice(&current[k..]);
                break;
            }
            budget -= 1;
            let i = current[k];
            k += 1;
            let row = &c[i * n..(i + 1) * n];
            let (mut u1, mut j1, mut u2, mut j2) = (row[0] - v[0], 0, f64::INFINITY, NONE);
            for j in 1..n {
                let h = row[j] - v[j];
                if h < u2 {
                    if h >= u1 {
                        u2 = h;
                        j2 = j;
                    } else {
                        u2 = u1;
                        j2 = j1;
                        u1 = h;
                        j1 = j;
                    }
                }
            }
            if !u1.is_finite() {
                return None;
            }
            let mut i0 = y[j1];
            let reduced = u1 < u2 && u2.is_finite();
            if reduced {
                v[j1] -= u2 - u1;
            } else if i0 != NONE && j2 != NONE && u2.is_finite() {
                j1 = j2;
                i0 = y[j2];
            }
            x[i] = j1;
            y[j1] = i;
            if i0 != NONE {
                x[i0] = NONE;
                if reduced {
                    k -= 1;
                    current[k] = i0;
                } else {
                    free.push(i0);
                }
            }
        }
    }
    // Augmentation for the rows still free.
    let mut d = vec![0.0f64; n];
    let mut pred = vec![0usize; n];
    let mut cols: Vec<usize> = (0..n).collect();
    for &f in &free {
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
    Some(x)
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
        self.row_match.fill(NONE);
        self.col_match.fill(NONE);
        let mut size = 0;
        // Greedy start, then shortest augmenting paths in phases.
        for r in 0..rows {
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
