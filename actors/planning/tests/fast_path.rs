//! The fast trajectory planner against the reference (the previous algorithms, kept in
//! `flotilla_planning::reference`) on random fleets: the same path lengths, the same optimal
//! assignment cost, the same schedule.

use flotilla_planning::{
    distance, generate, min_separation, plan_trajectories, reference, solve_bottleneck, solve_sum,
    ConvexPolygon, Costs, Point, TrajectoryParams, VisibilityGraph,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
}

/// Boats in the west, goals in the east, random rectangles and hexagons between.
fn random_field(seed: u64, boats: usize) -> (Vec<Point>, Vec<Point>, Vec<ConvexPolygon>) {
    let mut random = ChaCha8Rng::seed_from_u64(seed);
    let mut obstacles = Vec::new();
    for _ in 0..random.gen_range(1..7) {
        let (cx, cy) = (random.gen_range(8.0..22.0), random.gen_range(0.0..14.0));
        if random.gen_bool(0.5) {
            let (w, h) = (random.gen_range(0.2..2.0), random.gen_range(0.5..4.0));
            obstacles.push(
                ConvexPolygon::spanning(Point::new(cx, cy), Point::new(cx + w, cy + h)).unwrap(),
            );
        } else {
            let r = random.gen_range(0.3..1.5);
            let hexagon = (0..6)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / 6.0 + 0.3;
                    Point::new(cx + r * a.cos(), cy + r * a.sin())
                })
                .collect();
            obstacles.push(ConvexPolygon::new(hexagon).unwrap());
        }
    }
    let graph = VisibilityGraph::new(&obstacles, 0.26);
    let mut grid = |x0: f64| -> Vec<Point> {
        (0..boats)
            .map(|k| {
                Point::new(
                    x0 + (k % 6) as f64 * 1.2 + random.gen_range(-0.2..0.2),
                    (k / 6) as f64 * 1.2 + random.gen_range(-0.2..0.2),
                )
            })
            .collect()
    };
    let starts: Vec<Point> = grid(0.0);
    let ends: Vec<Point> = grid(24.0);
    assert!(starts.iter().chain(&ends).all(|&p| graph.is_free(p)));
    (starts, ends, obstacles)
}

#[test]
fn pruned_visibility_graph_gives_the_reference_shortest_path_lengths() {
    for seed in 0..40 {
        let (starts, ends, obstacles) = random_field(seed, 24);
        let fast = VisibilityGraph::new(&obstacles, 0.26);
        let dense = reference::DenseVisibilityGraph::new(&obstacles, 0.26);
        let a = fast.path_lengths(&starts, &ends);
        let b = dense.path_lengths(&starts, &ends);
        for (k, (x, y)) in a.iter().zip(&b).enumerate() {
            assert!(
                close(*x, *y),
                "seed {seed}, pair {k}: fast {x}, reference {y}"
            );
        }
        for (s, &start) in starts.iter().enumerate().step_by(5) {
            let goal = ends[(s * 7) % ends.len()];
            let path = fast.shortest_path(start, goal).unwrap();
            let length: f64 = path.windows(2).map(|w| distance(w[0], w[1])).sum();
            let expected = b[s * ends.len() + (s * 7) % ends.len()];
            assert!(
                close(length, expected),
                "seed {seed}: {length} vs {expected}"
            );
            assert!(path.windows(2).all(|w| fast.visible(w[0], w[1])));
        }
    }
}

#[test]
fn warm_started_assignment_has_the_reference_optimal_cost_on_random_matrices() {
    let mut random = ChaCha8Rng::seed_from_u64(20);
    for case in 0..60 {
        let (rows, cols) = (random.gen_range(1..40), random.gen_range(1..40));
        // Euclidean (nearly degenerate), integer (many ties) and uniform costs.
        let values: Vec<f64> = match case % 3 {
            0 => {
                let a: Vec<Point> = (0..rows)
                    .map(|_| Point::new(random.gen(), random.gen()))
                    .collect();
                let b: Vec<Point> = (0..cols)
                    .map(|_| Point::new(random.gen::<f64>() + 2.0, random.gen()))
                    .collect();
                a.iter()
                    .flat_map(|p| b.iter().map(move |q| distance(*p, *q)))
                    .collect()
            }
            1 => (0..rows * cols)
                .map(|_| random.gen_range(0..5) as f64)
                .collect(),
            _ => (0..rows * cols).map(|_| random.gen::<f64>()).collect(),
        };
        let costs = Costs {
            values: &values,
            rows,
            cols,
        };
        let fast = solve_bottleneck(costs).unwrap();
        let slow = reference::solve_bottleneck(costs).unwrap();
        assert_eq!(fast.max_cost, slow.max_cost, "case {case}");
        let squares = |columns: &[Option<usize>]| -> f64 {
            columns
                .iter()
                .enumerate()
                .filter_map(|(r, c)| c.map(|c| values[r * cols + c].powi(2)))
                .sum()
        };
        assert!(
            close(squares(&fast.columns), squares(&slow.columns)),
            "case {case}"
        );
        let sum = solve_sum(costs).unwrap();
        assert!(sum.total_cost <= slow.total_cost + 1e-9, "case {case}");
        let mut used = vec![false; cols];
        for c in sum.columns.iter().flatten() {
            assert!(!std::mem::replace(&mut used[*c], true));
        }
    }
}

#[test]
fn fast_planner_matches_reference_on_random_fleets() {
    let params = TrajectoryParams {
        boat_radius: 0.26,
        safety_distance: 0.55,
        speed: 0.5,
        delay_step: 0.5,
    };
    for seed in 0..12 {
        let (starts, ends, obstacles) = random_field(seed, 30);
        let fast = plan_trajectories(&starts, &ends, &obstacles, params).unwrap();
        let slow =
            reference::plan_trajectories_by_stage(&starts, &ends, &obstacles, params, |_| {})
                .unwrap();
        assert!(close(fast.max_length, slow.max_length), "seed {seed}");
        assert!(
            close(fast.sum_of_squared_lengths, slow.sum_of_squared_lengths),
            "seed {seed}"
        );
        for a in 0..fast.boats.len() {
            for b in a + 1..fast.boats.len() {
                let gap = min_separation(&fast.boats[a].trajectory, &fast.boats[b].trajectory);
                assert!(
                    gap >= params.safety_distance,
                    "seed {seed}: {a}, {b}: {gap}"
                );
            }
        }
        // Same paths give the same schedule, to the bit.
        let paths: Vec<Vec<Point>> = slow.boats.iter().map(|b| b.path.clone()).collect();
        let ours = flotilla_planning::schedule(&paths, params.schedule()).unwrap();
        let theirs = reference::schedule(&paths, params.schedule()).unwrap();
        assert_eq!(ours, theirs, "seed {seed}");
    }
}

#[test]
fn fast_planner_matches_reference_on_the_benchmark_pool_scaled_down() {
    let fleet = generate::crossing_fleet(120, 0x7a11).unwrap();
    let params = TrajectoryParams::default();
    let fast = plan_trajectories(&fleet.boats, &fleet.goals, &fleet.obstacles, params).unwrap();
    let slow = reference::plan_trajectories_by_stage(
        &fleet.boats,
        &fleet.goals,
        &fleet.obstacles,
        params,
        |_| {},
    )
    .unwrap();
    assert!(close(fast.max_length, slow.max_length));
    assert!(close(
        fast.sum_of_squared_lengths,
        slow.sum_of_squared_lengths
    ));
    assert!(close(fast.makespan, slow.makespan));
}
