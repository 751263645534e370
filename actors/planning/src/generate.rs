//! Generated brick-pattern blueprints for tests and benchmarks: rectangles, rectangles with
//! rectangular basins (enclosed water), random shapes with small enclosed basins, and fixed
//! pieces attached to a shape. Deterministic for a given seed (own splitmix64 generator).
//!
//! A brick cell `(row, k)` is the `k`-th module slot of its row, at column `2k + row % 2`: odd
//! rows are shifted east by half a module, so a cell docks with up to two cells in each
//! neighbouring row.

use crate::blueprint::Blueprint;
use flotilla_model::{ConvexPolygon, Point, PolygonError};

/// A rectangular basin in a rectangle: `rows` rows from `row`, `modules` cells from cell `module`
/// of each of those rows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Basin {
    /// The basin's first row.
    pub row: usize,
    /// Its first cell in each of its rows.
    pub module: usize,
    /// Rows it spans.
    pub rows: usize,
    /// Cells it spans in each row.
    pub modules: usize,
}

/// `rows` rows of `width` modules, odd rows shifted east by half a module.
pub fn rectangle(rows: usize, width: usize) -> String {
    rectangle_with_basins(rows, width, &[])
}

/// A `rows` x `width` brick rectangle with the cells of every basin left as water.
pub fn rectangle_with_basins(rows: usize, width: usize, basins: &[Basin]) -> String {
    let mut grid = Grid::new(rows, width);
    for row in 0..rows {
        for k in 0..width {
            let inside = basins.iter().any(|b| {
                (b.row..b.row + b.rows).contains(&row)
                    && (b.module..b.module + b.modules).contains(&k)
            });
            grid.set(row, k, if inside { Piece::Water } else { Piece::Module });
        }
    }
    grid.render()
}

/// `count` basins of `rows` x `modules` cells spread evenly over a `rows_total` x `width`
/// rectangle (in a grid of up to three basins per row of basins), each with at least two rows of
/// modules above and below it and two modules either side.
pub fn spread_basins(
    rows_total: usize,
    width: usize,
    count: usize,
    rows: usize,
    modules: usize,
) -> Vec<Basin> {
    if count == 0 {
        return Vec::new();
    }
    let across = count.min(3);
    let down = count.div_ceil(across);
    let mut basins = Vec::with_capacity(count);
    for index in 0..count {
        let (i, j) = (index / across, index % across);
        // Centres at (i + 1/2) / down of the height and (j + 1/2) / across of the width.
        let centre_row = (2 * i + 1) * rows_total / (2 * down);
        let centre_module = (2 * j + 1) * width / (2 * across);
        let row = centre_row
            .saturating_sub(rows / 2)
            .clamp(2, rows_total.saturating_sub(rows + 2).max(2));
        let module = centre_module
            .saturating_sub(modules / 2)
            .clamp(2, width.saturating_sub(modules + 2).max(2));
        basins.push(Basin {
            row,
            module,
            rows,
            modules,
        });
    }
    basins
}

/// The benchmark's large blueprint with holes: a 60 x 36 rectangle (36 rows of 60 modules) with
/// six 4 x 6 basins, 2,016 sites.
pub fn six_basins() -> String {
    rectangle_with_basins(36, 60, &spread_basins(36, 60, 6, 4, 6))
}

/// A random connected brick shape of exactly `sites` modules with up to `basins` small enclosed
/// basins (one to three cells of water each, apart from each other). Shapes are compact blobs
/// grown cell by cell from the middle; basins are carved where every cell around is a module.
/// Asks for fewer basins than requested only if the blob has no room for them (tiny shapes):
/// count them with [`enclosed_basins`].
pub fn random_shape(seed: u64, sites: usize, basins: usize) -> String {
    let mut random = SplitMix(seed ^ 0x005e_ed0f_b10b);
    let sites = sites.max(1);
    let mut best: Option<(usize, String)> = None;
    for _ in 0..64 {
        let (text, carved) = attempt_shape(&mut random, sites, basins);
        if carved == basins {
            return text;
        }
        if best.as_ref().is_none_or(|(most, _)| carved > *most) {
            best = Some((carved, text));
        }
    }
    best.map(|(_, text)| text).unwrap_or_default()
}

fn attempt_shape(random: &mut SplitMix, sites: usize, basins: usize) -> (String, usize) {
    let extra: usize = (0..basins).map(|_| 1 + random.below(3)).sum();
    let total = sites + extra;
    // Room for a compact blob: about twice as many cells as needed.
    let rows = ((total as f64).sqrt() * 1.2).ceil() as usize + 2;
    let width = (2 * total).div_ceil(rows) + 2;
    let mut grid = Grid::new(rows, width);
    grid.set(rows / 2, width / 2, Piece::Module);
    let mut frontier = grid.free_neighbours(rows / 2, width / 2);
    let mut count = 1;
    while count < total && !frontier.is_empty() {
        let (r, k) = frontier.swap_remove(random.below(frontier.len()));
        if grid.get(r, k) != Piece::Water {
            continue;
        }
        grid.set(r, k, Piece::Module);
        count += 1;
        frontier.extend(grid.free_neighbours(r, k));
    }
    // Carve basins: a cell whose six surrounding cells (and theirs) are modules, grown to up to
    // three cells along its row, away from earlier basins.
    let mut carved = 0;
    let mut removed = 0;
    let mut tries = 0;
    while carved < basins && tries < 20 * total {
        tries += 1;
        let (r, k) = (random.below(rows), random.below(width));
        let size = 1 + random.below(3);
        let cells: Vec<(usize, usize)> = (k..k + size).map(|k| (r, k)).collect();
        let interior = cells.iter().all(|&(r, k)| grid.surrounded(r, k, 2));
        if !interior || removed + size > extra + (count - total) {
            continue;
        }
        for &(r, k) in &cells {
            grid.set(r, k, Piece::Water);
        }
        removed += size;
        carved += 1;
    }
    // Trim or pad to exactly `sites` modules, at the outline (never next to a basin).
    let mut modules = count - removed;
    while modules > sites {
        let Some((r, k)) = grid.outline_cell(random) else {
            break;
        };
        grid.set(r, k, Piece::Water);
        if Blueprint::parse(&grid.render()).is_ok() {
            modules -= 1;
        } else {
            grid.set(r, k, Piece::Module);
        }
    }
    let text = grid.render();
    let basins_found = Blueprint::parse(&text).map_or(0, |b| enclosed_basins(&b));
    if modules != sites {
        return (text, 0);
    }
    (text, basins_found)
}

/// `text` with `count` fixed pieces `##` added in free brick cells next to its modules (ramps
/// and piers the structure touches), chosen at random.
pub fn with_fixed_pieces(text: &str, seed: u64, count: usize) -> String {
    let mut random = SplitMix(seed ^ 0xf1ed);
    let Ok(blueprint) = Blueprint::parse(text) else {
        return text.to_string();
    };
    let rows = blueprint.rows() + 2;
    let width = blueprint
        .sites()
        .iter()
        .chain(blueprint.fixed_pieces())
        .map(|p| p.col / 2 + 2)
        .max()
        .unwrap_or(0)
        + 1;
    // One row and one cell of margin on every side, keeping each row's parity.
    let mut grid = Grid::new(rows + 2, width + 1);
    let place = |row: usize, col: usize| (row + 2, (col + 2 - (row + 2) % 2) / 2);
    for p in blueprint.sites() {
        let (r, k) = place(p.row, p.col);
        if 2 * k + r % 2 != p.col + 2 {
            return text.to_string();
        }
        grid.set(r, k, Piece::Module);
    }
    for p in blueprint.fixed_pieces() {
        let (r, k) = place(p.row, p.col);
        grid.set(r, k, Piece::Fixed);
    }
    let mut added = 0;
    let mut tries = 0;
    while added < count && tries < 200 {
        tries += 1;
        let (r, k) = (random.below(grid.rows), random.below(grid.width));
        if grid.get(r, k) != Piece::Water {
            continue;
        }
        let touches = grid
            .docking(r, k)
            .into_iter()
            .any(|(r, k)| grid.get(r, k) == Piece::Module);
        if touches {
            grid.set(r, k, Piece::Fixed);
            added += 1;
        }
    }
    grid.render()
}

/// Enclosed water regions of a blueprint: water (not module, not fixed) that cannot reach the
/// outside of its bounding box through water, counted as separate regions.
pub fn enclosed_basins(blueprint: &Blueprint) -> usize {
    let rows = blueprint.rows() + 2;
    let cols = blueprint
        .sites()
        .iter()
        .chain(blueprint.fixed_pieces())
        .map(|p| p.col + 2)
        .max()
        .unwrap_or(0)
        + 2;
    let mut solid = vec![false; rows * cols];
    for p in blueprint.sites().iter().chain(blueprint.fixed_pieces()) {
        solid[(p.row + 1) * cols + p.col + 1] = true;
        solid[(p.row + 1) * cols + p.col + 2] = true;
    }
    let mut region = vec![usize::MAX; rows * cols];
    let mut regions = 0;
    for start in 0..rows * cols {
        if solid[start] || region[start] != usize::MAX {
            continue;
        }
        region[start] = regions;
        let mut stack = vec![start];
        while let Some(cell) = stack.pop() {
            let (r, c) = (cell / cols, cell % cols);
            let mut next = Vec::with_capacity(4);
            if r > 0 {
                next.push(cell - cols);
            }
            if r + 1 < rows {
                next.push(cell + cols);
            }
            if c > 0 {
                next.push(cell - 1);
            }
            if c + 1 < cols {
                next.push(cell + 1);
            }
            for other in next {
                if !solid[other] && region[other] == usize::MAX {
                    region[other] = regions;
                    stack.push(other);
                }
            }
        }
        regions += 1;
    }
    // Region of the corner cell is the outside.
    regions.saturating_sub(1)
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Piece {
    Water,
    Module,
    Fixed,
}

/// Brick cells of a rectangle of rows and module slots.
struct Grid {
    rows: usize,
    width: usize,
    cells: Vec<Piece>,
}

impl Grid {
    fn new(rows: usize, width: usize) -> Grid {
        Grid {
            rows,
            width,
            cells: vec![Piece::Water; rows * width],
        }
    }

    fn get(&self, r: usize, k: usize) -> Piece {
        self.cells[r * self.width + k]
    }

    fn set(&mut self, r: usize, k: usize, piece: Piece) {
        self.cells[r * self.width + k] = piece;
    }

    /// Cells docking with `(r, k)`: the overlapping cells of the rows above and below.
    fn docking(&self, r: usize, k: usize) -> Vec<(usize, usize)> {
        let col = 2 * k + r % 2;
        let mut found = Vec::with_capacity(4);
        for other in [r.wrapping_sub(1), r + 1] {
            if other >= self.rows {
                continue;
            }
            for j in k.saturating_sub(1)..(k + 2).min(self.width) {
                if (2 * j + other % 2).abs_diff(col) <= 1 {
                    found.push((other, j));
                }
            }
        }
        found
    }

    /// Docking and end-to-end cells of `(r, k)`.
    fn around(&self, r: usize, k: usize) -> Vec<(usize, usize)> {
        let mut found = self.docking(r, k);
        if k > 0 {
            found.push((r, k - 1));
        }
        if k + 1 < self.width {
            found.push((r, k + 1));
        }
        found
    }

    fn free_neighbours(&self, r: usize, k: usize) -> Vec<(usize, usize)> {
        self.docking(r, k)
            .into_iter()
            .filter(|&(r, k)| self.get(r, k) == Piece::Water)
            .collect()
    }

    /// Whether every cell within `depth` steps of `(r, k)` is a module (and none is at the edge).
    fn surrounded(&self, r: usize, k: usize, depth: usize) -> bool {
        if r < depth || k < depth || r + depth >= self.rows || k + depth >= self.width {
            return false;
        }
        let mut layer = vec![(r, k)];
        for _ in 0..depth {
            let mut next = Vec::new();
            for &(r, k) in &layer {
                for cell in self.around(r, k) {
                    if self.get(cell.0, cell.1) != Piece::Module {
                        return false;
                    }
                    next.push(cell);
                }
            }
            layer = next;
        }
        true
    }

    /// A module cell with water around it and no basin nearby, at random.
    fn outline_cell(&self, random: &mut SplitMix) -> Option<(usize, usize)> {
        let outline: Vec<(usize, usize)> = (0..self.rows)
            .flat_map(|r| (0..self.width).map(move |k| (r, k)))
            .filter(|&(r, k)| {
                self.get(r, k) == Piece::Module && self.around(r, k).len() < 6
                    || self.get(r, k) == Piece::Module
                        && self
                            .around(r, k)
                            .iter()
                            .any(|&(r, k)| self.get(r, k) == Piece::Water && self.open(r, k))
            })
            .collect();
        (!outline.is_empty()).then(|| outline[random.below(outline.len())])
    }

    /// Whether a water cell is at the edge or next to other outside water (not in a basin).
    fn open(&self, r: usize, k: usize) -> bool {
        r == 0 || k == 0 || r + 1 == self.rows || k + 1 == self.width || {
            let water = self
                .around(r, k)
                .iter()
                .filter(|&&(r, k)| self.get(r, k) == Piece::Water)
                .count();
            water >= 3
        }
    }

    fn render(&self) -> String {
        let mut text = String::new();
        let mut lines: Vec<String> = (0..self.rows)
            .map(|r| {
                let mut line = String::new();
                if r % 2 == 1 {
                    line.push(' ');
                }
                for k in 0..self.width {
                    line.push_str(match self.get(r, k) {
                        Piece::Water => "  ",
                        Piece::Module => "[]",
                        Piece::Fixed => "##",
                    });
                }
                line.trim_end().to_string()
            })
            .collect();
        while lines.first().is_some_and(String::is_empty) && lines.len() > 1 {
            // Drop leading water rows in pairs so the brick parity stays the same.
            if lines.get(1).is_some_and(String::is_empty) {
                lines.drain(..2);
            } else {
                break;
            }
        }
        while lines.last().is_some_and(String::is_empty) {
            lines.pop();
        }
        for line in lines {
            text.push_str(&line);
            text.push('\n');
        }
        text
    }
}

/// A trajectory-planning instance: boats, goals and convex obstacles.
#[derive(Clone, Debug)]
pub struct Fleet {
    /// Where the boats are.
    pub boats: Vec<Point>,
    /// Where they should go.
    pub goals: Vec<Point>,
    /// Walls and pillars (not inflated).
    pub obstacles: Vec<ConvexPolygon>,
}

/// `count` boats in the west of a 120 m x 60 m pool and as many goals in the east, four pillars
/// between (so many paths bend round them), the pool walls around; boats and goals on jittered
/// grids (1.4 m and 1.3 m apart, 40 columns), so none start or end within the default safety
/// distance of another. `seed` varies the jitter. The benchmarks use seed `0x7a11` and 1,000.
pub fn crossing_fleet(count: usize, seed: u64) -> Result<Fleet, PolygonError> {
    let mut random = SplitMix(seed);
    let mut obstacles = vec![
        ConvexPolygon::spanning(Point::new(-1.0, -1.0), Point::new(121.0, 0.0))?,
        ConvexPolygon::spanning(Point::new(-1.0, 60.0), Point::new(121.0, 61.0))?,
        ConvexPolygon::spanning(Point::new(-1.0, 0.0), Point::new(0.0, 60.0))?,
        ConvexPolygon::spanning(Point::new(120.0, 0.0), Point::new(121.0, 60.0))?,
    ];
    for k in 0..4 {
        let y = 5.0 + 15.0 * k as f64;
        obstacles.push(ConvexPolygon::spanning(
            Point::new(60.0, y),
            Point::new(62.0, y + 7.0),
        )?);
    }
    let mut jittered = |x0: f64, y0: f64, spacing: f64| -> Vec<Point> {
        (0..count)
            .map(|k| {
                let (col, row) = ((k % 40) as f64, (k / 40) as f64);
                let jitter = spacing * 0.3;
                let (jx, jy) = (random.unit() * jitter, random.unit() * jitter);
                Point::new(x0 + col * spacing + jx, y0 + row * spacing + jy)
            })
            .collect()
    };
    let boats = jittered(2.0, 2.0, 1.4);
    let goals = jittered(66.0, 4.0, 1.3);
    Ok(Fleet {
        boats,
        goals,
        obstacles,
    })
}

/// splitmix64: small, fast, deterministic.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`.
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in `0..n` (n > 0).
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::blueprint::{Cell, SiteId};

    #[test]
    fn six_basins_has_six_enclosed_basins_and_about_two_thousand_sites() {
        let blueprint = Blueprint::parse(&six_basins()).unwrap();
        assert_eq!(enclosed_basins(&blueprint), 6);
        assert_eq!(blueprint.sites().len(), 36 * 60 - 6 * 24);
    }

    #[test]
    fn random_shapes_have_the_sites_and_basins_asked_for() {
        for seed in 0..20 {
            let text = random_shape(seed, 120, 2);
            let blueprint = Blueprint::parse(&text).unwrap();
            assert_eq!(blueprint.sites().len(), 120, "{text}");
            assert_eq!(enclosed_basins(&blueprint), 2, "{text}");
            assert_eq!(text, random_shape(seed, 120, 2));
        }
    }

    #[test]
    fn fixed_pieces_are_added_next_to_the_shape() {
        let text = with_fixed_pieces(&rectangle(3, 3), 7, 2);
        let blueprint = Blueprint::parse(&text).unwrap();
        assert_eq!(blueprint.sites().len(), 9);
        assert_eq!(blueprint.fixed_pieces().len(), 2, "{text}");
        let touching = (0..9).map(SiteId).any(|s| {
            blueprint
                .north(s)
                .chain(blueprint.south(s))
                .any(|c| matches!(c, Cell::Fixed(_)))
        });
        assert!(touching, "{text}");
    }
}
