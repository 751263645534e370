//! Blueprints: the text format of DESIGN.md, the neighbour structure of its modules and their
//! metric positions.
//!
//! A module `[]` occupies two half-length columns; a fixed, land-anchored piece `##` occupies two
//! columns too and is in the structure from the start. Sites (the `[]` dock sites) get ids row by
//! row, top to bottom, left to right, from 0; fixed pieces are numbered the same way in their own
//! list and are never sites.

use std::ops::{Index, IndexMut};

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Index of a dock site in [`Blueprint::sites`].
///
/// A newtype so that a site cannot be mistaken for a boat, a fixed piece or a count; serialized
/// as the bare `usize` it wraps, so journals and plans written before it existed still load.
/// Vectors and slices by site id index with it directly (`sites[site]`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(transparent)]
pub struct SiteId(pub usize);

impl SiteId {
    /// The position of this site in a vector by site id.
    pub const fn index(self) -> usize {
        self.0
    }
}

impl std::fmt::Display for SiteId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

impl std::str::FromStr for SiteId {
    type Err = std::num::ParseIntError;
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        text.parse().map(SiteId)
    }
}

impl From<SiteId> for usize {
    fn from(site: SiteId) -> usize {
        site.0
    }
}

impl<T> Index<SiteId> for [T] {
    type Output = T;
    fn index(&self, site: SiteId) -> &T {
        &self[site.0]
    }
}

impl<T> IndexMut<SiteId> for [T] {
    fn index_mut(&mut self, site: SiteId) -> &mut T {
        &mut self[site.0]
    }
}

impl<T> Index<SiteId> for Vec<T> {
    type Output = T;
    fn index(&self, site: SiteId) -> &T {
        &self[site.0]
    }
}

impl<T> IndexMut<SiteId> for Vec<T> {
    fn index_mut(&mut self, site: SiteId) -> &mut T {
        &mut self[site.0]
    }
}

/// Where a module or fixed piece sits: its row (0 = first row line) and its first column
/// (0 = first character of the line; a piece spans `col` and `col + 1`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Place {
    /// Row of the piece (0 = the first row line).
    pub row: usize,
    /// First of the two text columns it spans (0 = the line's first character).
    pub col: usize,
}

/// A neighbour of a site: another site or a fixed piece (index into [`Blueprint::fixed_pieces`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Cell {
    /// A dock site.
    Site(SiteId),
    /// A fixed piece, by index into [`Blueprint::fixed_pieces`].
    Fixed(usize),
}

/// Module footprint in metres: `length` along a row (east-west), `width` across rows.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModuleSize {
    /// Along a row, east-west (m).
    pub length: f64,
    /// Across rows, north-south (m).
    pub width: f64,
}

impl ModuleSize {
    /// The paper's 1:12 scale boat.
    pub const POOL: ModuleSize = ModuleSize {
        length: 0.481,
        width: 0.173,
    };
    /// A full-scale module: a 20 ft ISO container.
    pub const CONTAINER: ModuleSize = ModuleSize {
        length: 6.1,
        width: 2.44,
    };
}

impl Default for ModuleSize {
    fn default() -> Self {
        ModuleSize::POOL
    }
}

/// A point in metres: x east, y north, origin at the south-west corner of the blueprint (the
/// western edge of column 0 and the southern edge of the last row).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Position {
    /// East of the blueprint's western edge (m).
    pub x: f64,
    /// North of the blueprint's southern edge (m).
    pub y: f64,
}

/// Why a blueprint was rejected. Lines and columns are 1-based positions in the text.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum ParseError {
    /// A byte that is not printable UTF-8 text.
    #[error(
        "line {line}, column {column}: not a text file (byte that is not printable UTF-8 text)"
    )]
    NotText {
        /// Its line.
        line: usize,
        /// Its column.
        column: usize,
    },
    /// A character that has no place in a row.
    #[error(
        "line {line}, column {column}: unexpected character {found:?} (a row holds only `[]`, `##`, space and `.`)"
    )]
    UnexpectedCharacter {
        /// Its line.
        line: usize,
        /// Its column.
        column: usize,
        /// The character.
        found: char,
    },
    /// A `[` or `]` that is not half of a module `[]`.
    #[error("line {line}, column {column}: `{found}` is not part of a whole module `[]`")]
    BrokenModule {
        /// Its line.
        line: usize,
        /// Its column.
        column: usize,
        /// The character.
        found: char,
    },
    /// A `#` that is not half of a fixed piece `##`.
    #[error("line {line}, column {column}: `#` is not part of a whole fixed piece `##`")]
    BrokenFixed {
        /// Its line.
        line: usize,
        /// Its column.
        column: usize,
    },
    /// The blueprint has no modules.
    #[error("the blueprint has no modules `[]`")]
    NoModules,
    /// A module not connected to the first module: the structure is not one piece.
    #[error(
        "line {line}, column {column}: this module is not connected to the module at line {first_line}, column {first_column} (the structure must be one piece)"
    )]
    Disconnected {
        /// The module's line.
        line: usize,
        /// The module's column.
        column: usize,
        /// The first module's line.
        first_line: usize,
        /// The first module's column.
        first_column: usize,
    },
}

/// The links of one piece: up to two neighbours on each long side, one end neighbour each way.
#[derive(Clone, Copy, Debug, Default)]
struct Links {
    north: [Option<Cell>; 2],
    south: [Option<Cell>; 2],
    west: Option<Cell>,
    east: Option<Cell>,
}

/// A parsed, connected blueprint.
#[derive(Clone, Debug)]
pub struct Blueprint {
    sites: Vec<Place>,
    fixed: Vec<Place>,
    site_links: Vec<Links>,
    fixed_links: Vec<Links>,
    row_lines: Vec<usize>,
}

impl Blueprint {
    /// Parses the bytes of a blueprint file, rejecting files that are not text.
    pub fn from_bytes(bytes: &[u8]) -> Result<Blueprint, ParseError> {
        match std::str::from_utf8(bytes) {
            Ok(text) => Blueprint::parse(text),
            Err(error) => {
                let (line, column) = line_and_column(&bytes[..error.valid_up_to()]);
                Err(ParseError::NotText { line, column })
            }
        }
    }

    /// Parses blueprint text (DESIGN.md format).
    pub fn parse(text: &str) -> Result<Blueprint, ParseError> {
        let mut rows: Vec<Vec<(usize, bool)>> = Vec::new();
        let mut row_lines = Vec::new();
        for (index, raw) in text.split('\n').enumerate() {
            let line = index + 1;
            let content = raw.strip_suffix('\r').unwrap_or(raw);
            if content.starts_with("# ") {
                continue;
            }
            rows.push(parse_row(content, line)?);
            row_lines.push(line);
        }
        while rows.last().is_some_and(|row| row.is_empty()) {
            rows.pop();
            row_lines.pop();
        }
        let mut sites = Vec::new();
        let mut fixed = Vec::new();
        for (row, pieces) in rows.iter().enumerate() {
            for &(col, is_fixed) in pieces {
                let place = Place { row, col };
                if is_fixed {
                    fixed.push(place);
                } else {
                    sites.push(place);
                }
            }
        }
        if sites.is_empty() {
            return Err(ParseError::NoModules);
        }
        let mut blueprint = Blueprint {
            sites,
            fixed,
            site_links: Vec::new(),
            fixed_links: Vec::new(),
            row_lines,
        };
        blueprint.link();
        blueprint.check_connected()?;
        Ok(blueprint)
    }

    /// The dock sites, by id.
    pub fn sites(&self) -> &[Place] {
        &self.sites
    }

    /// The fixed pieces `##`; they are not sites and are in the structure from the start.
    pub fn fixed_pieces(&self) -> &[Place] {
        &self.fixed
    }

    /// Neighbours across the north (male) long side, west to east.
    pub fn north(&self, site: SiteId) -> impl Iterator<Item = Cell> + '_ {
        self.site_links[site].north.into_iter().flatten()
    }

    /// Neighbours across the south (female) long side, west to east.
    pub fn south(&self, site: SiteId) -> impl Iterator<Item = Cell> + '_ {
        self.site_links[site].south.into_iter().flatten()
    }

    /// The end neighbours (same row, two columns away): west, east.
    pub fn ends(&self, site: SiteId) -> (Option<Cell>, Option<Cell>) {
        (self.site_links[site].west, self.site_links[site].east)
    }

    pub(crate) fn fixed_north(&self, piece: usize) -> impl Iterator<Item = Cell> + '_ {
        self.fixed_links[piece].north.into_iter().flatten()
    }

    pub(crate) fn fixed_south(&self, piece: usize) -> impl Iterator<Item = Cell> + '_ {
        self.fixed_links[piece].south.into_iter().flatten()
    }

    pub(crate) fn fixed_ends(&self, piece: usize) -> (Option<Cell>, Option<Cell>) {
        (self.fixed_links[piece].west, self.fixed_links[piece].east)
    }

    /// The 1-based line and column of a site in the text.
    pub fn source_of(&self, site: SiteId) -> (usize, usize) {
        let place = self.sites[site];
        (self.row_lines[place.row], place.col + 1)
    }

    /// Number of row lines (trailing empty lines excluded).
    pub fn rows(&self) -> usize {
        self.row_lines.len()
    }

    /// Metric centre of every site, by id (see [`Position`] for the frame).
    pub fn positions(&self, size: ModuleSize) -> Vec<Position> {
        self.sites
            .iter()
            .map(|&place| self.position_of(place, size))
            .collect()
    }

    /// Metric centre of a place (site or fixed piece).
    pub fn position_of(&self, place: Place, size: ModuleSize) -> Position {
        Position {
            x: (place.col as f64 + 1.0) * size.length / 2.0,
            y: (self.rows() as f64 - place.row as f64 - 0.5) * size.width,
        }
    }

    fn link(&mut self) {
        let width = self
            .sites
            .iter()
            .chain(&self.fixed)
            .map(|p| p.col + 2)
            .max()
            .unwrap_or(0);
        let mut grid: Vec<Vec<Option<Cell>>> = vec![vec![None; width + 2]; self.rows()];
        for (id, place) in self.sites.iter().enumerate() {
            grid[place.row][place.col] = Some(Cell::Site(SiteId(id)));
            grid[place.row][place.col + 1] = Some(Cell::Site(SiteId(id)));
        }
        for (id, place) in self.fixed.iter().enumerate() {
            grid[place.row][place.col] = Some(Cell::Fixed(id));
            grid[place.row][place.col + 1] = Some(Cell::Fixed(id));
        }
        let links_of = |place: Place| {
            let overlapping = |row: Option<usize>| {
                let mut found = [None; 2];
                if let Some(row) = row.filter(|&row| row < grid.len()) {
                    let left = grid[row][place.col];
                    let right = grid[row][place.col + 1];
                    found[0] = left;
                    if right != left {
                        if left.is_some() {
                            found[1] = right;
                        } else {
                            found[0] = right;
                        }
                    }
                }
                found
            };
            Links {
                north: overlapping(place.row.checked_sub(1)),
                south: overlapping(Some(place.row + 1)),
                west: place
                    .col
                    .checked_sub(1)
                    .and_then(|col| grid[place.row][col]),
                east: grid[place.row][place.col + 2],
            }
        };
        self.site_links = self.sites.iter().map(|&p| links_of(p)).collect();
        self.fixed_links = self.fixed.iter().map(|&p| links_of(p)).collect();
    }

    /// Every site must be reachable from site 0 through docking neighbours and fixed pieces
    /// (fixed pieces touching each other, also end to end, are one piece of land).
    fn check_connected(&self) -> Result<(), ParseError> {
        let node = |cell: Cell| match cell {
            Cell::Site(id) => id.index(),
            Cell::Fixed(id) => self.sites.len() + id,
        };
        let mut seen = vec![false; self.sites.len() + self.fixed.len()];
        let mut stack = vec![0];
        seen[0] = true;
        while let Some(current) = stack.pop() {
            let next: Vec<Cell> = if current < self.sites.len() {
                let site = SiteId(current);
                self.north(site).chain(self.south(site)).collect()
            } else {
                let piece = current - self.sites.len();
                let (west, east) = self.fixed_ends(piece);
                let land = [west, east]
                    .into_iter()
                    .flatten()
                    .filter(|c| matches!(c, Cell::Fixed(_)));
                self.fixed_north(piece)
                    .chain(self.fixed_south(piece))
                    .chain(land)
                    .collect()
            };
            for cell in next {
                let index = node(cell);
                if !seen[index] {
                    seen[index] = true;
                    stack.push(index);
                }
            }
        }
        match (0..self.sites.len()).find(|&id| !seen[id]) {
            None => Ok(()),
            Some(stray) => {
                let (line, column) = self.source_of(SiteId(stray));
                let (first_line, first_column) = self.source_of(SiteId(0));
                Err(ParseError::Disconnected {
                    line,
                    column,
                    first_line,
                    first_column,
                })
            }
        }
    }
}

/// One row line: its pieces as (first column, is fixed).
fn parse_row(content: &str, line: usize) -> Result<Vec<(usize, bool)>, ParseError> {
    let chars: Vec<char> = content.chars().collect();
    let mut pieces = Vec::new();
    let mut col = 0;
    while col < chars.len() {
        let column = col + 1;
        match chars[col] {
            ' ' | '.' => col += 1,
            '[' if chars.get(col + 1) == Some(&']') => {
                pieces.push((col, false));
                col += 2;
            }
            '#' if chars.get(col + 1) == Some(&'#') => {
                pieces.push((col, true));
                col += 2;
            }
            found @ ('[' | ']') => {
                return Err(ParseError::BrokenModule {
                    line,
                    column,
                    found,
                })
            }
            '#' => return Err(ParseError::BrokenFixed { line, column }),
            found if found.is_control() => return Err(ParseError::NotText { line, column }),
            found => {
                return Err(ParseError::UnexpectedCharacter {
                    line,
                    column,
                    found,
                })
            }
        }
    }
    Ok(pieces)
}

fn line_and_column(valid: &[u8]) -> (usize, usize) {
    let text = String::from_utf8_lossy(valid);
    let line = text.matches('\n').count() + 1;
    let column = text
        .rsplit('\n')
        .next()
        .map_or(0, |last| last.chars().count())
        + 1;
    (line, column)
}

#[cfg(test)]
mod tests {
    use super::*;

    const ISLAND: &str = "# island of six\n [][]\n[][][]\n []\n";

    #[test]
    fn a_site_id_is_serialized_as_its_bare_integer() {
        for id in [0usize, 1, 127, 128, 300, u32::MAX as usize] {
            assert_eq!(
                postcard::to_allocvec(&SiteId(id)).unwrap(),
                postcard::to_allocvec(&id).unwrap()
            );
            let back: SiteId = postcard::from_bytes(&postcard::to_allocvec(&id).unwrap()).unwrap();
            assert_eq!(back, SiteId(id));
        }
        assert_eq!(serde_json::to_string(&SiteId(7)).unwrap(), "7");
    }

    #[test]
    fn vectors_by_site_index_with_a_site_id() {
        let mut sites = vec!['a', 'b', 'c'];
        sites[SiteId(1)] = 'x';
        assert_eq!(sites[SiteId(1)], 'x');
        assert_eq!(sites.as_slice()[SiteId(2)], 'c');
        assert_eq!(SiteId(2).to_string(), "2");
        assert_eq!("12".parse::<SiteId>(), Ok(SiteId(12)));
    }

    #[test]
    fn sites_are_numbered_row_by_row_left_to_right() {
        let blueprint = Blueprint::parse(ISLAND).unwrap();
        let places: Vec<(usize, usize)> =
            blueprint.sites().iter().map(|p| (p.row, p.col)).collect();
        assert_eq!(places, vec![(0, 1), (0, 3), (1, 0), (1, 2), (1, 4), (2, 1)]);
    }

    #[test]
    fn neighbours_overlap_in_adjacent_rows_and_ends_are_two_columns_away() {
        let blueprint = Blueprint::parse(ISLAND).unwrap();
        let sites = |cells: Vec<Cell>| cells;
        assert_eq!(
            sites(blueprint.south(SiteId(0)).collect()),
            vec![Cell::Site(SiteId(2)), Cell::Site(SiteId(3))]
        );
        assert_eq!(
            sites(blueprint.north(SiteId(3)).collect()),
            vec![Cell::Site(SiteId(0)), Cell::Site(SiteId(1))]
        );
        assert_eq!(
            sites(blueprint.south(SiteId(3)).collect()),
            vec![Cell::Site(SiteId(5))]
        );
        assert_eq!(blueprint.north(SiteId(0)).count(), 0);
        assert_eq!(
            blueprint.ends(SiteId(3)),
            (Some(Cell::Site(SiteId(2))), Some(Cell::Site(SiteId(4))))
        );
        assert_eq!(
            blueprint.ends(SiteId(0)),
            (None, Some(Cell::Site(SiteId(1))))
        );
    }

    #[test]
    fn fixed_pieces_are_not_sites_but_neighbours() {
        let blueprint = Blueprint::parse("##\n []\n").unwrap();
        assert_eq!(blueprint.sites().len(), 1);
        assert_eq!(blueprint.fixed_pieces(), &[Place { row: 0, col: 0 }]);
        assert_eq!(
            blueprint.north(SiteId(0)).collect::<Vec<_>>(),
            vec![Cell::Fixed(0)]
        );
    }

    #[test]
    fn positions_use_the_module_size_from_the_south_west_corner() {
        let blueprint = Blueprint::parse(ISLAND).unwrap();
        let positions = blueprint.positions(ModuleSize::POOL);
        assert!((positions[2].x - 0.481 / 2.0).abs() < 1e-12);
        assert!((positions[5].y - 0.173 / 2.0).abs() < 1e-12);
        assert!((positions[0].y - 2.5 * 0.173).abs() < 1e-12);
        let big = blueprint.positions(ModuleSize::CONTAINER);
        assert!((big[4].x - 2.5 * 6.1).abs() < 1e-12);
    }

    #[test]
    fn dots_and_spaces_are_water_and_trailing_empty_lines_are_ignored() {
        let blueprint = Blueprint::parse("..[]\n\n..\r\n  []\n\n\n").unwrap_err();
        assert!(matches!(
            blueprint,
            ParseError::Disconnected {
                line: 4,
                column: 3,
                first_line: 1,
                first_column: 3
            }
        ));
        let ok = Blueprint::parse("[]..\r\n.[]\n\n").unwrap();
        assert_eq!(ok.rows(), 2);
    }

    #[test]
    fn a_lone_bracket_is_rejected_with_line_and_column() {
        let error = Blueprint::parse("# c\n[][]\n [ ]\n").unwrap_err();
        assert_eq!(
            error,
            ParseError::BrokenModule {
                line: 3,
                column: 2,
                found: '['
            }
        );
        let error = Blueprint::parse("[]]\n").unwrap_err();
        assert_eq!(
            error,
            ParseError::BrokenModule {
                line: 1,
                column: 3,
                found: ']'
            }
        );
    }

    #[test]
    fn a_lone_hash_is_rejected_with_line_and_column() {
        let error = Blueprint::parse("[]\n###\n").unwrap_err();
        assert_eq!(error, ParseError::BrokenFixed { line: 2, column: 3 });
        assert_eq!(
            Blueprint::parse("#comment\n[]").unwrap_err(),
            ParseError::BrokenFixed { line: 1, column: 1 }
        );
    }

    #[test]
    fn other_characters_are_rejected_with_line_and_column() {
        let error = Blueprint::parse("[]\n [x]\n").unwrap_err();
        assert_eq!(
            error,
            ParseError::BrokenModule {
                line: 2,
                column: 2,
                found: '['
            }
        );
        let error = Blueprint::parse("[]\n[]x\n").unwrap_err();
        assert_eq!(
            error,
            ParseError::UnexpectedCharacter {
                line: 2,
                column: 3,
                found: 'x'
            }
        );
    }

    #[test]
    fn binary_files_are_rejected_as_not_text() {
        assert_eq!(
            Blueprint::from_bytes(b"[]\n [\xff\xfe").unwrap_err(),
            ParseError::NotText { line: 2, column: 3 }
        );
        assert_eq!(
            Blueprint::from_bytes(b"[]\0").unwrap_err(),
            ParseError::NotText { line: 1, column: 3 }
        );
    }

    #[test]
    fn blueprints_without_modules_are_rejected() {
        assert_eq!(
            Blueprint::parse("# only water\n  \n##\n").unwrap_err(),
            ParseError::NoModules
        );
        assert_eq!(Blueprint::parse("").unwrap_err(), ParseError::NoModules);
    }

    #[test]
    fn disconnected_structures_are_rejected_naming_the_stray_module() {
        let error = Blueprint::parse("[]\n\n[]\n").unwrap_err();
        assert_eq!(
            error,
            ParseError::Disconnected {
                line: 3,
                column: 1,
                first_line: 1,
                first_column: 1
            }
        );
        // Modules in one row never dock, so a row alone is disconnected too.
        assert!(matches!(
            Blueprint::parse("[][]").unwrap_err(),
            ParseError::Disconnected { .. }
        ));
    }

    #[test]
    fn modules_joined_through_fixed_land_are_connected() {
        assert!(Blueprint::parse("[]  []\n######\n").is_ok());
    }
}
