//! Assignment against brute force, and schedules sampled finely for collisions.

use flotilla_planning::{
    distance, min_separation, plan_trajectories, solve_bottleneck, solve_sum, ConvexPolygon, Costs,
    Point, TrajectoryParams,
};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Every way to give each row of the smaller side a distinct column: (sum, max, sum of squares).
fn brute_force(values: &[f64], rows: usize, cols: usize) -> Vec<(f64, f64, f64)> {
    fn walk(
        values: &[f64],
        rows: usize,
        cols: usize,
        row: usize,
        used: &mut Vec<bool>,
        acc: (f64, f64, f64),
        out: &mut Vec<(f64, f64, f64)>,
    ) {
        let transposed = rows > cols;
        let (small, large) = if transposed {
            (cols, rows)
        } else {
            (rows, cols)
        };
        if row == small {
            out.push(acc);
            return;
        }
        for col in 0..large {
            if !used[col] {
                used[col] = true;
                let value = if transposed {
                    values[col * cols + row]
                } else {
                    values[row * cols + col]
                };
                walk(
                    values,
                    rows,
                    cols,
                    row + 1,
                    used,
                    (acc.0 + value, acc.1.max(value), acc.2 + value * value),
                    out,
                );
                used[col] = false;
            }
        }
    }
    let mut out = Vec::new();
    walk(
        values,
        rows,
        cols,
        0,
        &mut vec![false; rows.max(cols)],
        (0.0, 0.0, 0.0),
        &mut out,
    );
    out
}

fn assert_is_assignment(columns: &[Option<usize>], rows: usize, cols: usize) {
    let assigned: Vec<usize> = columns.iter().flatten().copied().collect();
    assert_eq!(assigned.len(), rows.min(cols));
    let mut unique = assigned.clone();
    unique.sort_unstable();
    unique.dedup();
    assert_eq!(unique.len(), assigned.len());
    assert!(assigned.iter().all(|&c| c < cols));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn assignments_equal_brute_force_for_small_square_and_rectangular_matrices(
        rows in 1usize..6, cols in 1usize..6, seed in any::<u64>(), integer in any::<bool>()
    ) {
        let mut random = ChaCha8Rng::seed_from_u64(seed);
        // Integer costs make ties common, which is where tie-breaking goes wrong.
        let values: Vec<f64> = (0..rows * cols)
            .map(|_| if integer { f64::from(random.gen_range(0..5)) } else { random.gen_range(0.0..10.0) })
            .collect();
        let costs = Costs { values: &values, rows, cols };
        let all = brute_force(&values, rows, cols);
        let best_sum = all.iter().map(|a| a.0).fold(f64::INFINITY, f64::min);
        let sum = solve_sum(costs).unwrap();
        assert_is_assignment(&sum.columns, rows, cols);
        prop_assert!((sum.total_cost - best_sum).abs() < 1e-9, "sum {} vs {}", sum.total_cost, best_sum);
        let best_max = all.iter().map(|a| a.1).fold(f64::INFINITY, f64::min);
        let best_squares = all.iter().filter(|a| a.1 == best_max).map(|a| a.2).fold(f64::INFINITY, f64::min);
        let bottleneck = solve_bottleneck(costs).unwrap();
        assert_is_assignment(&bottleneck.columns, rows, cols);
        let squares: f64 = bottleneck.columns.iter().enumerate()
            .filter_map(|(r, c)| c.map(|c| values[r * cols + c].powi(2))).sum();
        prop_assert_eq!(bottleneck.max_cost, best_max);
        prop_assert!((squares - best_squares).abs() < 1e-9, "squares {} vs {}", squares, best_squares);
    }
}

#[test]
fn the_sum_solver_agrees_with_brute_force_on_a_larger_random_instance_of_ties() {
    // 8 x 8 with costs in 0..3: many optimal assignments, many equal reduced costs.
    let mut random = ChaCha8Rng::seed_from_u64(7);
    for _ in 0..20 {
        let values: Vec<f64> = (0..64).map(|_| f64::from(random.gen_range(0..3))).collect();
        let best = brute_force(&values, 8, 8)
            .iter()
            .map(|a| a.0)
            .fold(f64::INFINITY, f64::min);
        assert_eq!(
            solve_sum(Costs {
                values: &values,
                rows: 8,
                cols: 8
            })
            .unwrap()
            .total_cost,
            best
        );
    }
}

/// Boats and goals on jittered grids (so starts and goals are apart), a wall between.
fn scenario(seed: u64, boats: usize, goals: usize) -> (Vec<Point>, Vec<Point>, Vec<ConvexPolygon>) {
    let mut random = ChaCha8Rng::seed_from_u64(seed);
    let grid = |random: &mut ChaCha8Rng, x0: f64, count: usize| -> Vec<Point> {
        let mut cells: Vec<usize> = (0..36).collect();
        for i in (1..cells.len()).rev() {
            cells.swap(i, random.gen_range(0..=i));
        }
        cells[..count]
            .iter()
            .map(|&k| {
                Point::new(
                    x0 + (k % 6) as f64 * 1.2 + random.gen_range(-0.2..0.2),
                    (k / 6) as f64 * 1.2 + random.gen_range(-0.2..0.2),
                )
            })
            .collect()
    };
    let starts = grid(&mut random, 0.0, boats);
    let ends = grid(&mut random, 10.0, goals);
    let wall = ConvexPolygon::spanning(Point::new(8.0, 1.5), Point::new(8.6, 4.5)).unwrap();
    (starts, ends, vec![wall])
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn schedules_keep_every_pair_apart_when_sampled_finely(seed in any::<u64>(), boats in 1usize..10, goals in 1usize..10) {
        let (starts, ends, obstacles) = scenario(seed, boats, goals);
        let params = TrajectoryParams { boat_radius: 0.25, safety_distance: 0.6, speed: 0.5, delay_step: 0.5 };
        let plan = plan_trajectories(&starts, &ends, &obstacles, params).unwrap();
        prop_assert_eq!(plan.boats.iter().filter(|b| b.goal.is_some()).count(), boats.min(goals));
        let end = plan.makespan + 1.0;
        let steps = (end / 0.01) as usize;
        for step in 0..=steps {
            let t = step as f64 * 0.01;
            let positions: Vec<Point> = plan.boats.iter().map(|b| b.trajectory.at(t)).collect();
            for a in 0..positions.len() {
                for b in a + 1..positions.len() {
                    prop_assert!(distance(positions[a], positions[b]) >= params.safety_distance - 1e-9,
                        "boats {} and {} at t = {}: {}", a, b, t, distance(positions[a], positions[b]));
                }
            }
        }
        for boat in &plan.boats {
            for pair in boat.path.windows(2) {
                prop_assert!(obstacles.iter().all(|o| !o.inflate(params.boat_radius * 0.999).blocks(pair[0], pair[1])));
            }
            let last = boat.trajectory.waypoints.last().unwrap().point;
            prop_assert_eq!(last, boat.goal.map_or(starts[boat.boat], |g| ends[g]));
        }
        for a in 0..plan.boats.len() {
            for b in a + 1..plan.boats.len() {
                prop_assert!(min_separation(&plan.boats[a].trajectory, &plan.boats[b].trajectory) >= params.safety_distance);
            }
        }
    }
}
