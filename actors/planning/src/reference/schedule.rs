//! The schedule as it was before the fast path (kept as the benchmark's baseline and the tests'
//! reference): every delay re-times the whole path and re-checks every interacting boat with
//! the allocating [`min_separation`].

use crate::schedule::{min_separation, ScheduleError, ScheduleParams, TimedPoint, Trajectory};
use flotilla_model::{distance, Point};

/// Trajectories for `paths` (one per boat; a one-point path is a boat that stays).
pub fn schedule(
    paths: &[Vec<Point>],
    params: ScheduleParams,
) -> Result<Vec<Trajectory>, ScheduleError> {
    let ScheduleParams {
        speed,
        safety_distance: d,
        delay_step,
    } = params;
    if ![speed, d, delay_step]
        .iter()
        .all(|v| v.is_finite() && *v > 0.0)
    {
        return Err(ScheduleError::BadParams);
    }
    if let Some(empty) = paths.iter().position(|p| p.is_empty()) {
        return Err(ScheduleError::EmptyPath(empty));
    }
    let n = paths.len();
    let boxes: Vec<(Point, Point)> = paths.iter().map(|p| bounds(p, d)).collect();
    let mut later: Vec<Vec<usize>> = vec![Vec::new(); n];
    let mut earlier_count = vec![0usize; n];
    let mut interacting: Vec<Vec<usize>> = vec![Vec::new(); n];
    for a in 0..n {
        for b in a + 1..n {
            // Boats whose paths never come within the safety distance cannot meet.
            if !overlap(&boxes[a], &boxes[b]) || paths_apart(&paths[a], &paths[b], d) {
                continue;
            }
            interacting[a].push(b);
            interacting[b].push(a);
            let (sa, ga) = (paths[a][0], paths[a][paths[a].len() - 1]);
            let (sb, gb) = (paths[b][0], paths[b][paths[b].len() - 1]);
            if distance(sa, sb) < d {
                return Err(ScheduleError::StartsTooClose(a, b));
            }
            if distance(ga, gb) < d {
                return Err(ScheduleError::GoalsTooClose(a, b));
            }
            // (first, second) pairs forced by the geometry.
            let mut forced = Vec::new();
            if near(&paths[a], sb, d) {
                forced.push((b, a));
            }
            if near(&paths[a], gb, d) {
                forced.push((a, b));
            }
            if near(&paths[b], sa, d) {
                forced.push((a, b));
            }
            if near(&paths[b], ga, d) {
                forced.push((b, a));
            }
            forced.dedup();
            if forced.contains(&(a, b)) && forced.contains(&(b, a)) {
                return Err(ScheduleError::Deadlock(a, b));
            }
            if let Some(&(first, second)) = forced.first() {
                later[first].push(second);
                earlier_count[second] += 1;
            }
        }
    }
    let order = precedence_order(&later, &mut earlier_count)
        .map_err(|(a, b)| ScheduleError::Deadlock(a, b))?;
    let mut trajectories: Vec<Option<Trajectory>> = vec![None; n];
    for &boat in &order {
        let horizon = interacting[boat]
            .iter()
            .filter_map(|&other| trajectories[other].as_ref().map(Trajectory::arrival))
            .fold(0.0, f64::max);
        let mut delay = 0.0;
        let trajectory = loop {
            let candidate = timed(&paths[boat], delay, speed);
            let conflict = interacting[boat].iter().copied().find(|&other| {
                trajectories[other]
                    .as_ref()
                    .is_some_and(|t| min_separation(&candidate, t) < d)
            });
            match conflict {
                None => break candidate,
                // Past the horizon everyone scheduled is parked clear of this path.
                Some(other) if delay > horizon + delay_step => {
                    return Err(ScheduleError::Deadlock(other, boat))
                }
                Some(_) => delay += delay_step,
            }
        };
        trajectories[boat] = Some(trajectory);
    }
    Ok(trajectories
        .into_iter()
        .map(|t| {
            t.unwrap_or(Trajectory {
                waypoints: Vec::new(),
            })
        })
        .collect())
}

/// Kahn's order, smallest index first among the ready; on a cycle, two boats on it.
fn precedence_order(
    later: &[Vec<usize>],
    earlier_count: &mut [usize],
) -> Result<Vec<usize>, (usize, usize)> {
    let mut ready: std::collections::BinaryHeap<std::cmp::Reverse<usize>> = (0..later.len())
        .filter(|&b| earlier_count[b] == 0)
        .map(std::cmp::Reverse)
        .collect();
    let mut order = Vec::with_capacity(later.len());
    while let Some(std::cmp::Reverse(boat)) = ready.pop() {
        order.push(boat);
        for &next in &later[boat] {
            earlier_count[next] -= 1;
            if earlier_count[next] == 0 {
                ready.push(std::cmp::Reverse(next));
            }
        }
    }
    if order.len() == later.len() {
        return Ok(order);
    }
    let stuck = (0..later.len())
        .find(|&b| earlier_count[b] > 0)
        .unwrap_or(0);
    let partner = (0..later.len())
        .find(|&b| earlier_count[b] > 0 && later[b].contains(&stuck))
        .unwrap_or(stuck);
    Err((partner, stuck))
}

/// Waits at the start until `delay`, then follows `path` at `speed`.
fn timed(path: &[Point], delay: f64, speed: f64) -> Trajectory {
    let mut waypoints = vec![TimedPoint {
        t: 0.0,
        point: path[0],
    }];
    let mut t = delay;
    waypoints.push(TimedPoint { t, point: path[0] });
    for pair in path.windows(2) {
        t += distance(pair[0], pair[1]) / speed;
        waypoints.push(TimedPoint { t, point: pair[1] });
    }
    Trajectory { waypoints }
}

fn point_segment_distance(p: Point, a: Point, b: Point) -> f64 {
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    let length_squared = dx * dx + dy * dy;
    let s = if length_squared == 0.0 {
        0.0
    } else {
        (((p.x - a.x) * dx + (p.y - a.y) * dy) / length_squared).clamp(0.0, 1.0)
    };
    distance(p, Point::new(a.x + s * dx, a.y + s * dy))
}

/// Whether every point of one path is at least `d` from every point of the other.
fn paths_apart(a: &[Point], b: &[Point], d: f64) -> bool {
    let segments = |path: &[Point]| -> Vec<(Point, Point)> {
        if path.len() == 1 {
            vec![(path[0], path[0])]
        } else {
            path.windows(2).map(|w| (w[0], w[1])).collect()
        }
    };
    let (sa, sb) = (segments(a), segments(b));
    sa.iter()
        .all(|&(p, q)| sb.iter().all(|&(r, s)| segment_distance(p, q, r, s) >= d))
}

/// Distance between segments `p`-`q` and `r`-`s`.
fn segment_distance(p: Point, q: Point, r: Point, s: Point) -> f64 {
    let orientation =
        |a: Point, b: Point, c: Point| (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
    let straddles = |u: f64, v: f64| (u > 0.0 && v < 0.0) || (u < 0.0 && v > 0.0);
    if straddles(orientation(p, q, r), orientation(p, q, s))
        && straddles(orientation(r, s, p), orientation(r, s, q))
    {
        return 0.0;
    }
    point_segment_distance(p, r, s)
        .min(point_segment_distance(q, r, s))
        .min(point_segment_distance(r, p, q))
        .min(point_segment_distance(s, p, q))
}

/// Whether `path` passes within `d` of `point`, not counting a path that is just that point.
fn near(path: &[Point], point: Point, d: f64) -> bool {
    if path.len() == 1 {
        return distance(path[0], point) < d;
    }
    path.windows(2)
        .any(|w| point_segment_distance(point, w[0], w[1]) < d)
}

fn bounds(path: &[Point], margin: f64) -> (Point, Point) {
    let min = path
        .iter()
        .fold(Point::new(f64::INFINITY, f64::INFINITY), |a, p| {
            Point::new(a.x.min(p.x), a.y.min(p.y))
        });
    let max = path
        .iter()
        .fold(Point::new(f64::NEG_INFINITY, f64::NEG_INFINITY), |a, p| {
            Point::new(a.x.max(p.x), a.y.max(p.y))
        });
    (
        Point::new(min.x - margin, min.y - margin),
        Point::new(max.x + margin, max.y + margin),
    )
}

fn overlap(a: &(Point, Point), b: &(Point, Point)) -> bool {
    a.0.x <= b.1.x && b.0.x <= a.1.x && a.0.y <= b.1.y && b.0.y <= a.1.y
}
