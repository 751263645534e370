//! Candidate pairs for contact and docking: the bodies whose bounding boxes overlap, found on a
//! uniform grid over both axes.
//!
//! Why a grid rather than the sweep on x it replaced: the sweep tests a box against every box in
//! the strip of the pool its x interval spans, whatever the pool's width; on cells as large as the
//! largest box, two boxes that overlap have their lower-left corners in the same or neighbouring
//! cells, so the grid tests a box only against the boxes of its 3 x 3 cells (about 2.2 m square
//! for hulls with their connectors). In the paper's pool, 3.7 m wide, the two test about as many
//! boxes; as the pool widens the strip grows and the neighbourhood does not. The cells are filled
//! by a counting sort (no hashing), bodies within a cell stay in index order, and the pairs come
//! out sorted, so every run lists the same pairs in the same order.

use flotilla_model::geometry::Rect;

/// Reused scratch, so a warm broad phase does not allocate.
#[derive(Debug, Clone, Default)]
pub(crate) struct BroadPhase {
    cell_of_body: Vec<usize>,
    /// Bodies sorted by cell: cell `c` holds `members[cell_start[c]..cell_start[c + 1]]`.
    cell_start: Vec<usize>,
    members: Vec<usize>,
    near: Vec<usize>,
    pairs: Vec<(usize, usize)>,
}

/// The grid laid over the boxes' lower-left corners.
struct Grid {
    min_x: f64,
    min_y: f64,
    cell_m: f64,
    columns: usize,
    rows: usize,
}

impl Grid {
    /// Cells at least as large as every box and no more than about four per box; one cell when
    /// the boxes are not finite (each box then meets every other, as in an exhaustive test).
    fn over(boxes: &[Rect]) -> Self {
        let (mut min_x, mut min_y) = (f64::INFINITY, f64::INFINITY);
        let (mut max_x, mut max_y) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
        let mut extent: f64 = 0.0;
        for b in boxes {
            min_x = min_x.min(b.min_x);
            min_y = min_y.min(b.min_y);
            max_x = max_x.max(b.min_x);
            max_y = max_y.max(b.min_y);
            extent = extent.max(b.max_x - b.min_x).max(b.max_y - b.min_y);
        }
        let (spread_x, spread_y) = (max_x - min_x, max_y - min_y);
        let per_side = (4.0 * boxes.len() as f64).sqrt();
        // The small excess keeps a box no wider than a cell after rounding in `cell`.
        let cell_m = (extent * (1.0 + 1e-6))
            .max(spread_x / per_side)
            .max(spread_y / per_side);
        let finite = [min_x, min_y, spread_x, spread_y, extent]
            .iter()
            .all(|v| v.is_finite());
        if !(finite && cell_m > 0.0) {
            return Self {
                min_x: 0.0,
                min_y: 0.0,
                cell_m: 1.0,
                columns: 1,
                rows: 1,
            };
        }
        Self {
            min_x,
            min_y,
            cell_m,
            columns: (spread_x / cell_m) as usize + 1,
            rows: (spread_y / cell_m) as usize + 1,
        }
    }

    /// Column and row of the cell holding a box's lower-left corner.
    fn cell(&self, b: &Rect) -> (usize, usize) {
        // Float-to-int casts saturate (NaN to 0), and the clamp absorbs rounding at the far edge.
        let column = ((b.min_x - self.min_x) / self.cell_m) as usize;
        let row = ((b.min_y - self.min_y) / self.cell_m) as usize;
        (column.min(self.columns - 1), row.min(self.rows - 1))
    }
}

impl BroadPhase {
    /// Every pair `(i, j)`, `i < j`, of boxes that overlap (touching counts), in ascending order.
    pub(crate) fn overlapping_pairs(&mut self, boxes: &[Rect]) -> &[(usize, usize)] {
        self.pairs.clear();
        if boxes.len() < 2 {
            return &self.pairs;
        }
        let grid = Grid::over(boxes);
        let cells = grid.columns * grid.rows;
        self.cell_of_body.clear();
        self.cell_start.clear();
        self.cell_start.resize(cells + 1, 0);
        for b in boxes {
            let (column, row) = grid.cell(b);
            let cell = row * grid.columns + column;
            self.cell_of_body.push(cell);
            self.cell_start[cell + 1] += 1;
        }
        for c in 0..cells {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.members.clear();
        self.members.resize(boxes.len(), 0);
        // Each cell's start serves as its next free slot, bodies in index order; afterwards it
        // holds the next cell's start, so shift the starts back by one.
        for (body, &cell) in self.cell_of_body.iter().enumerate() {
            self.members[self.cell_start[cell]] = body;
            self.cell_start[cell] += 1;
        }
        self.cell_start.copy_within(0..cells, 1);
        self.cell_start[0] = 0;

        for (i, a) in boxes.iter().enumerate() {
            let cell = self.cell_of_body[i];
            let (column, row) = (cell % grid.columns, cell / grid.columns);
            self.near.clear();
            for r in row.saturating_sub(1)..=(row + 1).min(grid.rows - 1) {
                let first = r * grid.columns + column.saturating_sub(1);
                let last = r * grid.columns + (column + 1).min(grid.columns - 1);
                let members = &self.members[self.cell_start[first]..self.cell_start[last + 1]];
                self.near.extend(
                    members
                        .iter()
                        .copied()
                        .filter(|&j| j > i && a.overlaps(&boxes[j])),
                );
            }
            self.near.sort_unstable();
            self.pairs.extend(self.near.iter().map(|&j| (i, j)));
        }
        &self.pairs
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use flotilla_model::geometry::Pose2;
    use flotilla_model::hull::HullParams;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn exhaustive(boxes: &[Rect]) -> Vec<(usize, usize)> {
        let mut pairs = Vec::new();
        for i in 0..boxes.len() {
            for j in i + 1..boxes.len() {
                if boxes[i].overlaps(&boxes[j]) {
                    pairs.push((i, j));
                }
            }
        }
        pairs
    }

    /// Hull boxes with the connector margin at random poses in `pool`, `dense` of them piled
    /// onto others so some overlap deeply.
    fn hulls(rng: &mut ChaCha8Rng, count: usize, pool: Rect, dense: usize) -> Vec<Rect> {
        let hull = HullParams::default();
        let mut centres: Vec<(f64, f64)> = Vec::new();
        for k in 0..count {
            let centre = if k < dense && !centres.is_empty() {
                let (x, y) = centres[rng.gen_range(0..centres.len())];
                (x + rng.gen_range(-0.2..0.2), y + rng.gen_range(-0.1..0.1))
            } else {
                (
                    rng.gen_range(pool.min_x..pool.max_x),
                    rng.gen_range(pool.min_y..pool.max_y),
                )
            };
            centres.push(centre);
        }
        centres
            .iter()
            .map(|&(x, y)| {
                let pose = Pose2::new(x, y, rng.gen_range(-3.2..3.2));
                Rect::bounding(&hull.corners(&pose), 0.11)
            })
            .collect()
    }

    #[test]
    fn grid_pairs_equal_the_exhaustive_pairs_on_random_pools() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut broad = BroadPhase::default();
        let paper_pool = Rect::centred(0.0, 0.0, 12.8, 3.7);
        for (count, pool, dense) in [
            (100, paper_pool, 0),
            (300, paper_pool, 60),
            (600, paper_pool, 200),
            (400, Rect::centred(0.0, 0.0, 40.0, 15.0), 100),
            (200, Rect::centred(0.0, 0.0, 500.0, 1.0), 50),
        ] {
            for _ in 0..5 {
                let boxes = hulls(&mut rng, count, pool, dense);
                let expected = exhaustive(&boxes);
                assert!(!expected.is_empty());
                assert_eq!(broad.overlapping_pairs(&boxes), expected.as_slice());
            }
        }
    }

    #[test]
    fn boxes_of_mixed_sizes_that_only_touch_are_still_paired() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut boxes = Vec::new();
        // Edge-to-edge rows of unit cells, a few large boxes over them, random small ones.
        for k in 0..50 {
            let x = f64::from(k);
            boxes.push(Rect::centred(x, 0.0, 1.0, 1.0));
            boxes.push(Rect::centred(x + 0.5, 1.0, 1.0, 1.0));
        }
        for _ in 0..5 {
            let x = rng.gen_range(0.0..50.0);
            boxes.push(Rect::centred(x, 0.5, 6.0, 3.0));
        }
        for _ in 0..200 {
            let (x, y) = (rng.gen_range(-2.0..52.0), rng.gen_range(-1.0..2.0));
            boxes.push(Rect::centred(x, y, 0.05, 0.05));
        }
        assert_eq!(
            BroadPhase::default().overlapping_pairs(&boxes),
            exhaustive(&boxes).as_slice()
        );
    }

    #[test]
    fn identical_far_apart_and_non_finite_boxes_give_the_exhaustive_pairs() {
        let same = vec![Rect::centred(1.0, 1.0, 0.5, 0.2); 20];
        let far = vec![
            Rect::centred(0.0, 0.0, 0.5, 0.2),
            Rect::centred(0.3, 0.1, 0.5, 0.2),
            Rect::centred(1e9, -1e9, 0.5, 0.2),
        ];
        let mut broken = far.clone();
        broken.push(Rect::centred(f64::NAN, 0.0, 0.5, 0.2));
        broken.push(Rect::centred(f64::INFINITY, 0.0, 0.5, 0.2));
        let mut broad = BroadPhase::default();
        for boxes in [same, far, broken, Vec::new()] {
            assert_eq!(
                broad.overlapping_pairs(&boxes),
                exhaustive(&boxes).as_slice()
            );
        }
    }
}
