//! Timed trajectories along given paths at a speed limit, keeping every pair of boats at least a
//! safety distance apart at every instant by delaying departures.
//!
//! Each boat waits at its start, travels its path at full speed, then stays at its goal. Which
//! boat must go first follows from the geometry: if boat a's path passes near boat b's start, b
//! must leave first; if it passes near b's goal, a must pass before b arrives. Boats are
//! scheduled in an order that respects these precedences, each with the least delay (on a grid
//! of `delay_step`) that keeps it clear of all boats scheduled before it. Such a delay always
//! exists: once everyone scheduled has arrived, the boat's path is clear of their goals and of
//! the starts of those still to come.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use flotilla_model::{distance, Point};

/// A position at a time (seconds).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TimedPoint {
    /// The time (s).
    pub t: f64,
    /// The position.
    pub point: Point,
}

/// Piecewise-linear motion through `waypoints` (times increasing); the boat is at the first
/// point before the first time and at the last point after the last time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    /// The waypoints, times increasing.
    pub waypoints: Vec<TimedPoint>,
}

impl Trajectory {
    /// Position at time `t`.
    pub fn at(&self, t: f64) -> Point {
        let w = &self.waypoints;
        match w.iter().position(|p| p.t > t) {
            None => w.last().map_or(Point::new(0.0, 0.0), |p| p.point),
            Some(0) => w[0].point,
            Some(k) => interpolate(w[k - 1], w[k], t),
        }
    }

    /// When the boat leaves its start (the second waypoint: the first two are the wait).
    pub fn departure(&self) -> f64 {
        self.waypoints.get(1).map_or(0.0, |p| p.t)
    }

    /// When the boat reaches its goal (the last waypoint's time, s).
    pub fn arrival(&self) -> f64 {
        self.waypoints.last().map_or(0.0, |p| p.t)
    }
}

/// Speed and separation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScheduleParams {
    /// Metres per second.
    pub speed: f64,
    /// Least centre-to-centre distance between two boats, metres.
    pub safety_distance: f64,
    /// Granularity of departure delays, seconds.
    pub delay_step: f64,
}

/// Why trajectories could not be scheduled.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum ScheduleError {
    /// The speed, safety distance or delay step is not positive and finite.
    #[error("speed, safety distance and delay step must be positive and finite")]
    BadParams,
    /// The boat of this index has an empty path.
    #[error("boat {0} has an empty path")]
    EmptyPath(usize),
    /// These two boats start closer than the safety distance.
    #[error("boats {0} and {1} start closer than the safety distance")]
    StartsTooClose(usize, usize),
    /// The goals of these two boats are closer than the safety distance.
    #[error("the goals of boats {0} and {1} are closer than the safety distance")]
    GoalsTooClose(usize, usize),
    /// These two boats block each other: each path passes the other's start or goal.
    #[error(
        "boats {0} and {1} block each other (each path passes the other's start or goal); no delay can separate them"
    )]
    Deadlock(usize, usize),
}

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
    let mut legs = Vec::new();
    let mut candidate = Trajectory {
        waypoints: Vec::new(),
    };
    for &boat in &order {
        let horizon = interacting[boat]
            .iter()
            .filter_map(|&other| trajectories[other].as_ref().map(Trajectory::arrival))
            .fold(0.0, f64::max);
        // The legs' durations once; each delay re-times the path with the same sums as `timed`.
        legs.clear();
        legs.extend(
            paths[boat]
                .windows(2)
                .map(|pair| distance(pair[0], pair[1]) / speed),
        );
        let mut delay = 0.0;
        // The boat that blocked the last delay usually blocks the next one too: test it first.
        let mut last_conflict = None;
        loop {
            retime(&mut candidate, &paths[boat], &legs, delay);
            let clashes = |other: usize| {
                trajectories[other]
                    .as_ref()
                    .is_some_and(|t| closer_than(&candidate, t, d))
            };
            let conflict = match last_conflict {
                Some(other) if clashes(other) => Some(other),
                _ => interacting[boat]
                    .iter()
                    .copied()
                    .find(|&other| clashes(other)),
            };
            match conflict {
                None => break,
                // Past the horizon everyone scheduled is parked clear of this path.
                Some(_) if delay > horizon + delay_step => {
                    // The first in order, as the reference reports it.
                    let first = interacting[boat]
                        .iter()
                        .copied()
                        .find(|&other| clashes(other))
                        .unwrap_or(boat);
                    return Err(ScheduleError::Deadlock(first, boat));
                }
                Some(other) => {
                    last_conflict = Some(other);
                    delay += delay_step;
                }
            }
        }
        trajectories[boat] = Some(candidate.clone());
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

/// Waits at the start until `delay`, then follows `path` at full speed: into a reused
/// trajectory, from the legs' durations (the reference's sums, so the same times to the bit).
fn retime(out: &mut Trajectory, path: &[Point], legs: &[f64], delay: f64) {
    let waypoints = &mut out.waypoints;
    waypoints.clear();
    waypoints.push(TimedPoint {
        t: 0.0,
        point: path[0],
    });
    let mut t = delay;
    waypoints.push(TimedPoint { t, point: path[0] });
    for (leg, &point) in legs.iter().zip(&path[1..]) {
        t += leg;
        waypoints.push(TimedPoint { t, point });
    }
}

/// Whether `min_separation(a, b) < d`, with the same arithmetic but no allocation: the merged
/// waypoint times are walked in order with a cursor on each trajectory, and the walk stops at
/// the first instant closer than `d`.
fn closer_than(a: &Trajectory, b: &Trajectory, d: f64) -> bool {
    let (wa, wb) = (&a.waypoints, &b.waypoints);
    if wa.is_empty() || wb.is_empty() {
        return min_separation(a, b) < d;
    }
    if distance(a.at(0.0), b.at(0.0)) < d {
        return true;
    }
    let mut ca = Cursor::default();
    let mut cb = Cursor::default();
    let (mut i, mut j) = (0, 0);
    let mut previous: Option<(Point, Point)> = None;
    let mut last_t = f64::NAN;
    while i < wa.len() || j < wb.len() {
        let t = match (wa.get(i), wb.get(j)) {
            (Some(p), Some(q)) => p.t.min(q.t),
            (Some(p), None) => p.t,
            (None, Some(q)) => q.t,
            (None, None) => break,
        };
        while wa.get(i).is_some_and(|p| p.t == t) {
            i += 1;
        }
        while wb.get(j).is_some_and(|q| q.t == t) {
            j += 1;
        }
        if t == last_t {
            continue;
        }
        last_t = t;
        let (p, q) = (ca.at(wa, t), cb.at(wb, t));
        if let Some((p0, q0)) = previous {
            let start = Point::new(p0.x - q0.x, p0.y - q0.y);
            let end = Point::new(p.x - q.x, p.y - q.y);
            if segment_to_origin(start, end) < d {
                return true;
            }
        }
        previous = Some((p, q));
    }
    previous.is_some_and(|(p, q)| distance(p, q) < d)
}

/// [`Trajectory::at`] for non-decreasing times: the first waypoint later than `t`, found by
/// moving forward only.
#[derive(Default)]
struct Cursor {
    next: usize,
}

impl Cursor {
    fn at(&mut self, w: &[TimedPoint], t: f64) -> Point {
        while self.next < w.len() && w[self.next].t <= t {
            self.next += 1;
        }
        match self.next {
            k if k == w.len() => w[k - 1].point,
            0 => w[0].point,
            k => interpolate(w[k - 1], w[k], t),
        }
    }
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

fn interpolate(a: TimedPoint, b: TimedPoint, t: f64) -> Point {
    let span = b.t - a.t;
    if span <= 0.0 {
        return b.point;
    }
    let s = ((t - a.t) / span).clamp(0.0, 1.0);
    Point::new(
        a.point.x + s * (b.point.x - a.point.x),
        a.point.y + s * (b.point.y - a.point.y),
    )
}

/// Least distance between two trajectories over all time (exact: both move linearly between
/// the merged waypoint times).
pub fn min_separation(a: &Trajectory, b: &Trajectory) -> f64 {
    let mut times: Vec<f64> = a
        .waypoints
        .iter()
        .chain(&b.waypoints)
        .map(|p| p.t)
        .collect();
    times.sort_by(f64::total_cmp);
    times.dedup();
    let mut best = distance(a.at(0.0), b.at(0.0));
    for pair in times.windows(2) {
        let (t0, t1) = (pair[0], pair[1]);
        let p0 = a.at(t0);
        let q0 = b.at(t0);
        let p1 = a.at(t1);
        let q1 = b.at(t1);
        let start = Point::new(p0.x - q0.x, p0.y - q0.y);
        let end = Point::new(p1.x - q1.x, p1.y - q1.y);
        best = best.min(segment_to_origin(start, end));
    }
    if let Some(&t) = times.last() {
        best = best.min(distance(a.at(t), b.at(t)));
    }
    best
}

/// Distance from the origin to the segment `start`-`end`.
fn segment_to_origin(start: Point, end: Point) -> f64 {
    point_segment_distance(Point::new(0.0, 0.0), start, end)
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

#[cfg(test)]
mod tests {
    use super::*;

    const PARAMS: ScheduleParams = ScheduleParams {
        speed: 0.1,
        safety_distance: 0.5,
        delay_step: 0.5,
    };

    #[test]
    fn crossing_paths_are_separated_by_delaying_one_boat() {
        let paths = vec![
            vec![Point::new(-2.0, 0.0), Point::new(2.0, 0.0)],
            vec![Point::new(0.0, -2.0), Point::new(0.0, 2.0)],
        ];
        let trajectories = schedule(&paths, PARAMS).unwrap();
        assert!(min_separation(&trajectories[0], &trajectories[1]) >= 0.5);
        assert!(trajectories[1].departure() > 0.0);
    }

    #[test]
    fn a_boat_whose_start_is_on_another_path_leaves_first() {
        let paths = vec![
            vec![Point::new(-3.0, 0.0), Point::new(3.0, 0.0)],
            vec![Point::new(0.0, 0.0), Point::new(0.0, 3.0)],
        ];
        let trajectories = schedule(&paths, PARAMS).unwrap();
        assert!(min_separation(&trajectories[0], &trajectories[1]) >= 0.5);
        assert_eq!(trajectories[1].departure(), 0.0);
    }

    #[test]
    fn boats_swapping_along_one_line_are_reported_as_deadlocked() {
        let paths = vec![
            vec![Point::new(0.0, 0.0), Point::new(3.0, 0.0)],
            vec![Point::new(3.0, 0.0), Point::new(0.0, 0.0)],
        ];
        assert!(matches!(
            schedule(&paths, PARAMS),
            Err(ScheduleError::GoalsTooClose(0, 1)) | Err(ScheduleError::Deadlock(0, 1))
        ));
    }
}
