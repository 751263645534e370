//! Where an assembly goes in the pool: the structure and the free boats' start places.
//!
//! - A blueprint with fixed pieces `##` is a bridge or a pier: it is put against the pool wall
//!   its fixed pieces touch (north or south first: its west edge then lies at
//!   [`FIXED_WEST_EDGE_X_M`] where it fits, leaving the west of the pool to the free boats; else
//!   west or east, centred north to south), and the first module docks to the ramp at one end.
//! - A blueprint without is an island: its bounding box centred at [`ISLAND_CENTRE`] where it
//!   fits, kept clear of the free boats' rows in the south; boat 0 starts docked at its seed.
//!
//! Start places are rows of slots [`START_SPACING_M`] apart, the southern rows first, each slot
//! clear of every site and fixed piece; an island of up to a row's worth of free boats has them on
//! one row centred under it. Every boat's home (where it returns when recycled) is its start, but
//! the seed boat's, whose start is in the structure: its home is the first slot left over.
//! A structure that does not fit is refused here, before anything starts.

use flotilla_coordinator::{choose_seed, fixed_locations, site_locations, SeedChoice};
use flotilla_model::{Pose2, Rect};
use flotilla_planning::{Blueprint, ModuleSize, Place, Point, Position, SiteId};

/// The island's bounding box centre: north of the middle, clear of the free boats' rows.
pub const ISLAND_CENTRE: Point = Point::new(0.0, 0.6);
/// An island keeps this far from the north, east and west walls...
const ISLAND_WALL_MARGIN_M: f64 = 0.45;
/// ...and its south edge north of this line, so the free boats' rows stay clear.
const ISLAND_SOUTH_LIMIT_Y_M: f64 = -0.8;
/// A bridge's or pier's west edge, when it hangs from the north or south wall.
pub const FIXED_WEST_EDGE_X_M: f64 = 1.5;
/// The paper's bridge phases: up to six motile modules at a time.
pub const PHASE_BOATS: usize = 6;
/// Islands start at most this many free boats (two rows): more boat processes than that slow a
/// debug build's fleet below real time here.
const ISLAND_FREE_BOATS: usize = 2 * ROW_BOATS;
/// Start slots: rows west to east from this x, this far apart...
const START_WEST_X_M: f64 = -5.8;
pub const START_SPACING_M: f64 = 0.9;
const ROW_BOATS: usize = 12;
/// ...on these rows, in this order.
const START_ROWS_Y_M: [f64; 8] = [-1.2, -1.6, 0.4, 0.0, -0.4, 0.8, 1.2, 1.6];
/// A start slot keeps this much water between its hull's box and every module's.
const START_CLEARANCE_M: f64 = 0.3;
/// Floating-point slack when deciding which wall a fixed piece touches.
const EPS: f64 = 1e-9;

/// An assembly laid out in the pool.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    pub seed: SiteId,
    pub seed_location: Point,
    /// Every site's and fixed piece's centre in the pool frame.
    pub sites: Vec<Point>,
    pub fixed: Vec<Point>,
    /// By boat id; an island's boat 0 starts on its seed site.
    pub starts: Vec<Pose2>,
    /// Where each boat returns when it is recycled, by boat id.
    pub homes: Vec<Pose2>,
    /// Seeded from a fixed piece: no boat starts docked.
    pub seeded_from_fixed: bool,
}

/// Why a blueprint cannot be laid out in the pool.
#[derive(Debug, thiserror::Error)]
pub enum LayoutError {
    #[error(
        "the blueprint's structure is {width:.2} m x {height:.2} m, but the pool is \
         {pool_width:.2} m x {pool_height:.2} m and leaves room for at most {room_width:.2} m x \
         {room_height:.2} m of {what}"
    )]
    DoesNotFit {
        width: f64,
        height: f64,
        pool_width: f64,
        pool_height: f64,
        room_width: f64,
        room_height: f64,
        what: &'static str,
    },
    #[error(
        "this assembly runs with 1 to {most} boats (no more than its {sites} sites, and the \
         pool has {slots} start places clear of the structure), not {boats}"
    )]
    Boats {
        boats: usize,
        most: usize,
        sites: usize,
        slots: usize,
    },
    #[error("an island of {sites} sites needs at least two boats: its seed boat stays docked, holding it on station, while the others fill it in phases")]
    SeedBoatAlone { sites: usize },
    #[error("the blueprint has no sites to assemble")]
    Empty,
    #[error(transparent)]
    Seed(#[from] flotilla_planning::SeedChoiceError),
}

/// The box the structure's modules and fixed pieces cover, in the blueprint's metric frame.
fn bounds(blueprint: &Blueprint, module: ModuleSize) -> Rect {
    let centres = blueprint
        .sites()
        .iter()
        .chain(blueprint.fixed_pieces())
        .map(|&place| blueprint.position_of(place, module));
    let mut rect = Rect {
        min_x: f64::INFINITY,
        min_y: f64::INFINITY,
        max_x: f64::NEG_INFINITY,
        max_y: f64::NEG_INFINITY,
    };
    for Position { x, y } in centres {
        rect.min_x = rect.min_x.min(x - module.length / 2.0);
        rect.max_x = rect.max_x.max(x + module.length / 2.0);
        rect.min_y = rect.min_y.min(y - module.width / 2.0);
        rect.max_y = rect.max_y.max(y + module.width / 2.0);
    }
    rect
}

/// The pool walls a blueprint's fixed pieces touch (the edges of its bounding box they lie on).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
struct Walls {
    north: bool,
    south: bool,
    west: bool,
    east: bool,
}

impl Walls {
    fn any(&self) -> bool {
        self.north || self.south || self.west || self.east
    }
}

/// The edges of the bounding box that the pieces at `places` lie on.
fn edges_touched(
    blueprint: &Blueprint,
    places: &[Place],
    module: ModuleSize,
    bounds: &Rect,
) -> Walls {
    let mut walls = Walls::default();
    for &place in places {
        let p = blueprint.position_of(place, module);
        walls.north |= p.y + module.width / 2.0 >= bounds.max_y - EPS;
        walls.south |= p.y - module.width / 2.0 <= bounds.min_y + EPS;
        walls.west |= p.x - module.length / 2.0 <= bounds.min_x + EPS;
        walls.east |= p.x + module.length / 2.0 >= bounds.max_x - EPS;
    }
    walls
}

/// The walls the ramps stand against: the edges only fixed pieces touch (a pier's ramp at the
/// west end of its southern row touches the south edge too, where its modules lie, and that
/// wall would leave them no water to be docked from); failing that, every edge a fixed piece
/// touches.
fn walls(blueprint: &Blueprint, module: ModuleSize, bounds: &Rect) -> Walls {
    let fixed = edges_touched(blueprint, blueprint.fixed_pieces(), module, bounds);
    let sites = edges_touched(blueprint, blueprint.sites(), module, bounds);
    let only_fixed = Walls {
        north: fixed.north && !sites.north,
        south: fixed.south && !sites.south,
        west: fixed.west && !sites.west,
        east: fixed.east && !sites.east,
    };
    if only_fixed.any() {
        only_fixed
    } else {
        fixed
    }
}

/// `value` moved into `[low, high]`, or `None` when the range is empty.
fn clamp(value: f64, low: f64, high: f64) -> Option<f64> {
    (low <= high + EPS).then(|| value.max(low).min(high))
}

/// The shift that puts the blueprint's bounding box where it goes in `pool`.
fn placement(
    blueprint: &Blueprint,
    module: ModuleSize,
    pool: &Rect,
) -> Result<(f64, f64), LayoutError> {
    let b = bounds(blueprint, module);
    let (width, height) = (b.max_x - b.min_x, b.max_y - b.min_y);
    let refuse = |room_width: f64, room_height: f64, what| LayoutError::DoesNotFit {
        width,
        height,
        pool_width: pool.max_x - pool.min_x,
        pool_height: pool.max_y - pool.min_y,
        room_width,
        room_height,
        what,
    };
    if blueprint.fixed_pieces().is_empty() {
        let (low_x, high_x) = (
            pool.min_x + ISLAND_WALL_MARGIN_M,
            pool.max_x - ISLAND_WALL_MARGIN_M,
        );
        let (low_y, high_y) = (ISLAND_SOUTH_LIMIT_Y_M, pool.max_y - ISLAND_WALL_MARGIN_M);
        let refused = || {
            refuse(
                high_x - low_x,
                high_y - low_y,
                "island north of the boats' rows",
            )
        };
        let min_x =
            clamp(ISLAND_CENTRE.x - width / 2.0, low_x, high_x - width).ok_or_else(refused)?;
        let min_y =
            clamp(ISLAND_CENTRE.y - height / 2.0, low_y, high_y - height).ok_or_else(refused)?;
        return Ok((min_x - b.min_x, min_y - b.min_y));
    }
    let (pool_width, pool_height) = (pool.max_x - pool.min_x, pool.max_y - pool.min_y);
    if width > pool_width + EPS || height > pool_height + EPS {
        return Err(refuse(pool_width, pool_height, "structure"));
    }
    let walls = walls(blueprint, module, &b);
    let (min_x, min_y) = if walls.north || walls.south {
        let min_y = if walls.north {
            pool.max_y - height
        } else {
            pool.min_y
        };
        let min_x = FIXED_WEST_EDGE_X_M.min(pool.max_x - width).max(pool.min_x);
        (min_x, min_y)
    } else if walls.west || walls.east {
        let min_x = if walls.west {
            pool.min_x
        } else {
            pool.max_x - width
        };
        (min_x, (pool.min_y + pool.max_y - height) / 2.0)
    } else {
        // Anchored pieces off every edge: moored in open water like an island.
        (
            ISLAND_CENTRE.x - width / 2.0,
            ISLAND_CENTRE.y - height / 2.0,
        )
    };
    Ok((min_x - b.min_x, min_y - b.min_y))
}

/// Whether a boat at `slot` is inside `pool` and clear of every piece at `pieces`.
fn clear(slot: Point, pieces: &[Point], module: ModuleSize, pool: &Rect) -> bool {
    let (half_l, half_w) = (module.length / 2.0, module.width / 2.0);
    let inside = slot.x - half_l >= pool.min_x + START_CLEARANCE_M
        && slot.x + half_l <= pool.max_x - START_CLEARANCE_M
        && slot.y - half_l >= pool.min_y + EPS
        && slot.y + half_l <= pool.max_y - EPS;
    inside
        && pieces.iter().all(|p| {
            (slot.x - p.x).abs() > 2.0 * half_l + START_CLEARANCE_M
                || (slot.y - p.y).abs() > 2.0 * half_w + START_CLEARANCE_M
        })
}

/// Every start slot clear of the structure, in the order boats take them.
fn slots(pieces: &[Point], module: ModuleSize, pool: &Rect) -> Vec<Point> {
    START_ROWS_Y_M
        .iter()
        .flat_map(|&y| {
            (0..ROW_BOATS).map(move |k| Point::new(START_WEST_X_M + k as f64 * START_SPACING_M, y))
        })
        .filter(|&slot| clear(slot, pieces, module, pool))
        .collect()
}

fn pose(p: Point) -> Pose2 {
    Pose2::new(p.x, p.y, 0.0)
}

impl Layout {
    /// Lays out `blueprint` in `pool` with `boats` boats (by default: six for a blueprint with
    /// fixed pieces, the paper's phases; for an island one per site, up to the pool's two rows
    /// of free boats and the seed boat).
    pub fn new(
        blueprint: &Blueprint,
        boats: Option<usize>,
        pool: &Rect,
    ) -> Result<Self, LayoutError> {
        let module = ModuleSize::POOL;
        let site_count = blueprint.sites().len();
        if site_count == 0 {
            return Err(LayoutError::Empty);
        }
        let seeded_from_fixed = !blueprint.fixed_pieces().is_empty();
        let (dx, dy) = placement(blueprint, module, pool)?;
        let seed = choose_seed(
            blueprint,
            if seeded_from_fixed {
                SeedChoice::Fixed
            } else {
                SeedChoice::Auto
            },
        )?;
        let at = blueprint.positions(module)[seed];
        let seed_location = Point::new(at.x + dx, at.y + dy);
        let sites = site_locations(blueprint, seed, seed_location);
        let fixed = fixed_locations(blueprint, seed, seed_location);
        let pieces: Vec<Point> = sites.iter().chain(&fixed).copied().collect();
        let slots = slots(&pieces, module, pool);
        let seed_boat = usize::from(!seeded_from_fixed);
        let most = site_count.min(slots.len() + seed_boat);
        let boats = boats.unwrap_or(if seeded_from_fixed {
            PHASE_BOATS.min(most)
        } else {
            most.min(ISLAND_FREE_BOATS + 1)
        });
        if !(1..=most).contains(&boats) {
            return Err(LayoutError::Boats {
                boats,
                most,
                sites: site_count,
                slots: slots.len(),
            });
        }
        if !seeded_from_fixed && boats < 2 && site_count > 1 {
            return Err(LayoutError::SeedBoatAlone { sites: site_count });
        }
        let free = boats - seed_boat;
        let centred: Vec<Point> = (0..free)
            .map(|k| {
                let x = (k as f64 - (free as f64 - 1.0) / 2.0) * START_SPACING_M;
                Point::new(x, START_ROWS_Y_M[0])
            })
            .collect();
        let island_row = !seeded_from_fixed
            && free <= ROW_BOATS
            && centred.iter().all(|&s| clear(s, &pieces, module, pool));
        let free_starts: Vec<Point> = if island_row {
            centred
        } else {
            slots.iter().take(free).copied().collect()
        };
        let mut starts: Vec<Pose2> = Vec::with_capacity(boats);
        let mut homes: Vec<Pose2> = Vec::with_capacity(boats);
        if !seeded_from_fixed {
            starts.push(pose(seed_location));
            // The seed boat's home is a slot no other boat starts on.
            let spare = slots
                .iter()
                .find(|s| {
                    free_starts
                        .iter()
                        .all(|f| (f.x - s.x).hypot(f.y - s.y) >= START_SPACING_M - EPS)
                })
                .copied();
            homes.push(pose(spare.unwrap_or(seed_location)));
        }
        starts.extend(free_starts.iter().copied().map(pose));
        homes.extend(free_starts.iter().copied().map(pose));
        Ok(Layout {
            seed,
            seed_location,
            sites,
            fixed,
            starts,
            homes,
            seeded_from_fixed,
        })
    }
}

#[cfg(test)]
mod tests {
    use flotilla_physics::WorldConfig;

    use super::*;

    fn pool() -> Rect {
        WorldConfig::default().pool
    }

    fn layout(text: &str, boats: Option<usize>) -> Result<Layout, LayoutError> {
        Layout::new(&Blueprint::parse(text).unwrap(), boats, &pool())
    }

    fn assert_clear_and_inside(layout: &Layout) {
        let module = ModuleSize::POOL;
        let pool = pool();
        for p in layout.sites.iter().chain(&layout.fixed) {
            assert!(p.x - module.length / 2.0 >= pool.min_x - EPS);
            assert!(p.x + module.length / 2.0 <= pool.max_x + EPS);
            assert!(p.y - module.width / 2.0 >= pool.min_y - EPS);
            assert!(p.y + module.width / 2.0 <= pool.max_y + EPS);
        }
        let free = usize::from(!layout.seeded_from_fixed);
        let pieces: Vec<Point> = layout.sites.iter().chain(&layout.fixed).copied().collect();
        for s in layout.starts[free..].iter().chain(&layout.homes) {
            assert!(
                clear(Point::new(s.x, s.y), &pieces, module, &pool),
                "{s:?} in the structure"
            );
        }
        for (k, a) in layout.starts.iter().enumerate() {
            for b in &layout.starts[k + 1..] {
                assert!(
                    (a.x - b.x).hypot(a.y - b.y) > 0.4,
                    "{a:?} and {b:?} overlap"
                );
            }
        }
    }

    #[test]
    fn the_island_of_six_keeps_its_place_north_of_the_middle_with_one_row_of_boats_under_it() {
        let layout = layout(include_str!("../../blueprints/island6.txt"), None).unwrap();
        assert_eq!(layout.starts.len(), 6);
        assert!((layout.seed_location.x - ISLAND_CENTRE.x).abs() < 1e-9);
        assert!((layout.seed_location.y - ISLAND_CENTRE.y).abs() < 1e-9);
        assert!(layout.starts[1..].iter().all(|s| s.y == START_ROWS_Y_M[0]));
        assert_clear_and_inside(&layout);
    }

    #[test]
    fn an_island_larger_than_the_boats_rows_runs_in_phases_with_every_home_off_the_structure() {
        // 5 x 8 = 40 modules, in brick pattern.
        let rows: Vec<String> = (0..5)
            .map(|r| format!("{}{}", if r % 2 == 1 { " " } else { "" }, "[]".repeat(8)))
            .collect();
        let layout = layout(&rows.join("\n"), None).unwrap();
        assert_eq!(layout.starts.len(), 1 + ISLAND_FREE_BOATS);
        assert_eq!(layout.homes.len(), layout.starts.len());
        assert!(
            (layout.homes[0].x - layout.seed_location.x)
                .hypot(layout.homes[0].y - layout.seed_location.y)
                > 0.5,
            "the seed boat's home is off its site"
        );
        assert_clear_and_inside(&layout);
    }

    #[test]
    fn a_structure_larger_than_the_pool_is_refused_with_both_sizes() {
        let wide = format!("{}\n {}", "[]".repeat(40), "[]".repeat(40));
        let error = layout(&wide, None).unwrap_err().to_string();
        assert!(
            error.contains("19.48 m x 0.35 m") && error.contains("12.80 m x 3.70 m"),
            "{error}"
        );
        let tall: Vec<&str> = (0..30)
            .map(|r| if r % 2 == 0 { "[]" } else { " []" })
            .collect();
        assert!(matches!(
            layout(&tall.join("\n"), None),
            Err(LayoutError::DoesNotFit { .. })
        ));
        let tall_bridge = format!("##\n{}\n##", tall.join("\n"));
        assert!(matches!(
            layout(&tall_bridge, None),
            Err(LayoutError::DoesNotFit { .. })
        ));
    }

    #[test]
    fn a_pier_from_the_west_wall_lies_against_it_and_a_bridge_hangs_from_the_north_wall() {
        let pier = layout(" [][][]\n##[][][]\n [][][]", None).unwrap();
        let module = ModuleSize::POOL;
        assert!((pier.fixed[0].x - module.length / 2.0 - pool().min_x).abs() < 1e-9);
        assert!(pier.seeded_from_fixed && pier.starts.len() == PHASE_BOATS);
        assert_clear_and_inside(&pier);
        let bridge = layout(include_str!("../../blueprints/bridge33.txt"), None).unwrap();
        let north = bridge
            .fixed
            .iter()
            .map(|p| p.y + module.width / 2.0)
            .fold(f64::NEG_INFINITY, f64::max);
        assert!((north - pool().max_y).abs() < 1e-9);
        assert_clear_and_inside(&bridge);
        // A ramp at the west end of the southern row: the west wall, not the south one, where
        // the row's modules would have no water to be docked from.
        let pier = layout(include_str!("../../blueprints/pier.txt"), None).unwrap();
        assert!((pier.fixed[0].x - module.length / 2.0 - pool().min_x).abs() < 1e-9);
        assert_clear_and_inside(&pier);
        let south = layout("[][][]\n ######", None).unwrap();
        assert!((south.fixed[0].y - module.width / 2.0 - pool().min_y).abs() < 1e-9);
        assert_clear_and_inside(&south);
    }

    #[test]
    fn more_boats_than_sites_or_start_places_are_refused() {
        let island = include_str!("../../blueprints/island6.txt");
        assert!(matches!(
            layout(island, Some(7)),
            Err(LayoutError::Boats { most: 6, .. })
        ));
        assert!(matches!(
            layout(island, Some(0)),
            Err(LayoutError::Boats { .. })
        ));
        assert!(layout(island, Some(2)).is_ok());
        assert!(matches!(
            layout(island, Some(1)),
            Err(LayoutError::SeedBoatAlone { sites: 6 })
        ));
    }
}
