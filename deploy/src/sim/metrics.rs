//! The run's figures, computed from the pool's truth: separation, collisions, tracking error and
//! localization error.

use std::collections::{HashMap, HashSet, VecDeque};

use flotilla_physics::{BodyId, GroundTruth, Pose2, WorldEvent};

/// Root mean square of position errors.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Rmse {
    sum_sq: f64,
    count: u64,
}

impl Rmse {
    pub fn add(&mut self, error_m: f64) {
        self.sum_sq += error_m * error_m;
        self.count += 1;
    }

    pub fn value(&self) -> Option<f64> {
        (self.count > 0).then(|| (self.sum_sq / self.count as f64).sqrt())
    }

    pub fn count(&self) -> u64 {
        self.count
    }
}

/// Least centre-to-centre distance between any two boats.
pub fn min_separation(boats: &[GroundTruth]) -> Option<f64> {
    let mut least: Option<f64> = None;
    for (i, a) in boats.iter().enumerate() {
        for b in &boats[i + 1..] {
            let d = (a.pose.x - b.pose.x).hypot(a.pose.y - b.pose.y);
            least = Some(least.map_or(d, |l| l.min(d)));
        }
    }
    least
}

/// Contacts between a boat and another boat or a passive module: each pair counts once, unless
/// the two docked to each other or both were already part of the structure when they touched
/// (modules that share a row sit end to end, and a docking boat meets its neighbours). A contact
/// that closed faster than [`COLLISION_SPEED_M_S`] is a collision; slower ones are touches
/// (boats brushing as they pass at station-keeping speed).
#[derive(Debug, Clone, Default)]
pub struct Collisions {
    log: Vec<Collision>,
    in_structure: HashSet<BodyId>,
    docked_pairs: HashSet<(BodyId, BodyId)>,
    /// Each touching pair and the fastest closing speed it touched with.
    touched_pairs: HashMap<(BodyId, BodyId), f64>,
}

/// One collision: when, between which bodies, how fast they closed.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Collision {
    pub time_s: f64,
    pub a: BodyId,
    pub b: BodyId,
    pub closing_speed_m_s: f64,
}

/// Half the boats' typical commanded speed (0.1 m/s).
pub const COLLISION_SPEED_M_S: f64 = 0.05;

fn pair(a: BodyId, b: BodyId) -> (BodyId, BodyId) {
    (a.min(b), a.max(b))
}

fn hull(body: BodyId) -> bool {
    matches!(body, BodyId::Boat(_) | BodyId::Module(_))
}

impl Collisions {
    /// Takes the events of the truth frame at `time_s`.
    pub fn observe(&mut self, time_s: f64, events: &[WorldEvent]) {
        for event in events {
            match *event {
                WorldEvent::Captured { male, female, .. } | WorldEvent::Docked { male, female } => {
                    self.in_structure.extend([male, female]);
                    self.docked_pairs.insert(pair(male, female));
                }
                WorldEvent::Recycled { boat, module } => {
                    // The boat is put back outside; its module stays in the structure.
                    self.in_structure.remove(&BodyId::Boat(boat));
                    self.in_structure.insert(BodyId::Module(module));
                }
                WorldEvent::ContactBegan {
                    a,
                    b,
                    closing_speed_m_s,
                } if hull(a)
                    && hull(b)
                    && matches!((a, b), (BodyId::Boat(_), _) | (_, BodyId::Boat(_))) =>
                {
                    if !(self.in_structure.contains(&a) && self.in_structure.contains(&b)) {
                        let fastest = self.touched_pairs.entry(pair(a, b)).or_insert(0.0);
                        if *fastest <= COLLISION_SPEED_M_S && closing_speed_m_s > COLLISION_SPEED_M_S {
                            self.log.push(Collision { time_s, a, b, closing_speed_m_s });
                        }
                        *fastest = fastest.max(closing_speed_m_s);
                    }
                }
                _ => {}
            }
        }
    }

    fn undocked(&self) -> impl Iterator<Item = f64> + '_ {
        self.touched_pairs
            .iter()
            .filter(|(p, _)| !self.docked_pairs.contains(p))
            .map(|(_, &speed)| speed)
    }

    /// Pairs that hit each other faster than [`COLLISION_SPEED_M_S`].
    pub fn count(&self) -> usize {
        self.undocked().filter(|&s| s > COLLISION_SPEED_M_S).count()
    }

    /// Each colliding pair's first collision, in order.
    pub fn log(&self) -> Vec<Collision> {
        self.log
            .iter()
            .filter(|c| !self.docked_pairs.contains(&pair(c.a, c.b)))
            .copied()
            .collect()
    }

    /// Pairs that touched, at any speed.
    pub fn touches(&self) -> usize {
        self.undocked().count()
    }
}

/// The last few seconds of truth, to compare estimates stamped a little earlier.
#[derive(Debug, Clone, Default)]
pub struct TruthHistory {
    frames: VecDeque<(f64, Vec<GroundTruth>)>,
    keep_s: f64,
}

impl TruthHistory {
    pub fn new(keep_s: f64) -> Self {
        Self {
            frames: VecDeque::new(),
            keep_s,
        }
    }

    pub fn push(&mut self, time_s: f64, boats: Vec<GroundTruth>) {
        self.frames.push_back((time_s, boats));
        while self
            .frames
            .front()
            .is_some_and(|(t, _)| time_s - t > self.keep_s)
        {
            self.frames.pop_front();
        }
    }

    /// Where `boat` was at `time_s`: the nearest frame, moved on by its velocity.
    pub fn position_at(&self, boat: u32, time_s: f64) -> Option<(f64, f64)> {
        let (t, boats) = self
            .frames
            .iter()
            .min_by(|a, b| (a.0 - time_s).abs().total_cmp(&(b.0 - time_s).abs()))?;
        let truth = boats.iter().find(|g| g.boat == boat)?;
        let dt = time_s - t;
        Some((
            truth.pose.x + truth.velocity.x * dt,
            truth.pose.y + truth.velocity.y * dt,
        ))
    }
}

pub fn distance(pose: &Pose2, (x, y): (f64, f64)) -> f64 {
    (pose.x - x).hypot(pose.y - y)
}

#[cfg(test)]
mod tests {
    use flotilla_physics::Twist2;

    use super::*;

    fn at(boat: u32, x: f64, y: f64, vx: f64) -> GroundTruth {
        GroundTruth {
            boat,
            time_s: 0.0,
            pose: Pose2::new(x, y, 0.0),
            velocity: Twist2 {
                x: vx,
                y: 0.0,
                yaw: 0.0,
            },
        }
    }

    #[test]
    fn rmse_is_the_root_of_the_mean_square() {
        let mut rmse = Rmse::default();
        assert_eq!(rmse.value(), None);
        rmse.add(3.0);
        rmse.add(4.0);
        assert!((rmse.value().unwrap() - 12.5f64.sqrt()).abs() < 1e-12);
        assert_eq!(rmse.count(), 2);
    }

    #[test]
    fn the_least_separation_is_over_every_pair() {
        let boats = [
            at(0, 0.0, 0.0, 0.0),
            at(1, 3.0, 0.0, 0.0),
            at(2, 3.0, 0.5, 0.0),
        ];
        assert_eq!(min_separation(&boats), Some(0.5));
        assert_eq!(min_separation(&boats[..1]), None);
    }

    #[test]
    fn only_contacts_of_a_boat_with_a_boat_or_module_count_and_each_pair_counts_once() {
        let touch = |a, b| WorldEvent::ContactBegan {
            a: BodyId::Boat(a),
            b: BodyId::Boat(b),
            closing_speed_m_s: 0.2,
        };
        let mut collisions = Collisions::default();
        collisions.observe(0.0, &[
            touch(0, 1),
            touch(1, 0),
            WorldEvent::ContactBegan {
                a: BodyId::Boat(0),
                b: BodyId::Anchored(0),
                closing_speed_m_s: 0.2,
            },
            WorldEvent::WallContact { boat: 2 },
        ]);
        assert_eq!(collisions.count(), 1);
    }

    #[test]
    fn boats_that_dock_together_or_already_belong_to_the_structure_do_not_collide() {
        let touch = |a, b| WorldEvent::ContactBegan {
            a: BodyId::Boat(a),
            b: BodyId::Boat(b),
            closing_speed_m_s: 0.2,
        };
        let dock = |a, b| WorldEvent::Docked { male: BodyId::Boat(a), female: BodyId::Boat(b) };
        let mut collisions = Collisions::default();
        collisions.observe(0.0, &[touch(0, 1)]);
        collisions.observe(0.0, &[dock(1, 0), dock(2, 0)]);
        // 1 and 2 share a row: both in the structure, touching end to end.
        collisions.observe(0.0, &[touch(1, 2), touch(3, 0)]);
        assert_eq!(collisions.count(), 1, "only the free boat 3 hitting the structure");
    }

    #[test]
    fn a_slow_brush_is_a_touch_not_a_collision() {
        let contact = |a, b, speed| WorldEvent::ContactBegan {
            a: BodyId::Boat(a),
            b: BodyId::Boat(b),
            closing_speed_m_s: speed,
        };
        let mut collisions = Collisions::default();
        collisions.observe(0.0, &[contact(0, 1, 0.01), contact(2, 3, COLLISION_SPEED_M_S * 2.0)]);
        assert_eq!((collisions.count(), collisions.touches()), (1, 2));
    }

    #[test]
    fn a_recycled_boat_leaves_the_structure_and_its_module_stays() {
        let mut collisions = Collisions::default();
        collisions.observe(0.0, &[
            WorldEvent::Docked { male: BodyId::Boat(1), female: BodyId::Anchored(0) },
            WorldEvent::Recycled { boat: 1, module: 0 },
            WorldEvent::ContactBegan { a: BodyId::Boat(1), b: BodyId::Module(0), closing_speed_m_s: 0.2 },
        ]);
        assert_eq!(collisions.count(), 1, "the boat, back outside, hit the structure");
        collisions.observe(0.0, &[
            WorldEvent::Docked { male: BodyId::Module(0), female: BodyId::Boat(2) },
            WorldEvent::ContactBegan { a: BodyId::Boat(2), b: BodyId::Module(0), closing_speed_m_s: 0.2 },
        ]);
        assert_eq!(collisions.count(), 1, "a boat docked to a module touches it");
    }

    #[test]
    fn truth_between_frames_is_the_nearest_frame_moved_by_its_velocity() {
        let mut history = TruthHistory::new(1.0);
        history.push(0.0, vec![at(0, 0.0, 0.0, 1.0)]);
        history.push(0.1, vec![at(0, 0.1, 0.0, 1.0)]);
        let (x, _) = history.position_at(0, 0.12).unwrap();
        assert!((x - 0.12).abs() < 1e-12);
        assert_eq!(history.position_at(1, 0.1), None);
        history.push(5.0, vec![at(0, 5.0, 0.0, 0.0)]);
        assert_eq!(
            history.position_at(0, 0.0),
            Some((5.0, 0.0)),
            "frames older than keep_s are gone"
        );
    }
}
