//! The run's figures, computed from the pool's truth: separation, collisions, tracking error and
//! localization error.

use std::collections::{HashMap, HashSet, VecDeque};

use flotilla_messages::truth::{BoatTruth, Body, PoolEvent};
use flotilla_model::Pose2;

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
pub fn min_separation(boats: &[BoatTruth]) -> Option<f64> {
    let mut least: Option<f64> = None;
    for (i, a) in boats.iter().enumerate() {
        for b in &boats[i + 1..] {
            let d = (a.pose.x - b.pose.x).hypot(a.pose.y - b.pose.y);
            least = Some(least.map_or(d, |l| l.min(d)));
        }
    }
    least
}

/// Contacts between a boat and another boat or a passive module, each pair once. Not counted:
/// two pieces docked to each other; two pieces both in the structure when they touched (modules
/// that share a row sit end to end); a boat meeting the structure less than
/// [`DOCKING_CONTACT_S`] before it is caught there (a docking boat meets its neighbours). Of the
/// rest, a contact that closed faster than [`COLLISION_SPEED_M_S`] is a collision, a slower one a
/// touch (boats brushing as they pass).
#[derive(Debug, Clone, Default)]
pub struct Collisions {
    in_structure: HashSet<Body>,
    docked_pairs: HashSet<(Body, Body)>,
    /// When each body was last caught by a hook (or caught a loop).
    caught_at: HashMap<Body, f64>,
    contacts: Vec<Contact>,
}

/// One collision: when, between which bodies, how fast they closed.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Collision {
    pub time_s: f64,
    pub a: Body,
    pub b: Body,
    pub closing_speed_m_s: f64,
}

/// A pair's first contact and the fastest it closed.
#[derive(Debug, Clone, Copy)]
struct Contact {
    first: Collision,
    fastest_m_s: f64,
    /// The boat of the pair that was free when it touched the structure, if that was it.
    met_structure: Option<Body>,
}

/// Half the boats' typical commanded speed (0.1 m/s); docking approaches run at 0.05 m/s.
pub const COLLISION_SPEED_M_S: f64 = 0.05;
/// A boat that meets the structure and is caught there within this long was docking.
pub const DOCKING_CONTACT_S: f64 = 30.0;

fn pair(a: Body, b: Body) -> (Body, Body) {
    (a.min(b), a.max(b))
}

fn hull(body: Body) -> bool {
    matches!(body, Body::Boat(_) | Body::Module(_))
}

impl Collisions {
    /// Takes the events of the truth frame at `time_s`.
    pub fn observe(&mut self, time_s: f64, events: &[PoolEvent]) {
        for event in events {
            match *event {
                PoolEvent::Captured { male, female, .. } | PoolEvent::Docked { male, female } => {
                    self.in_structure.extend([male, female]);
                    self.docked_pairs.insert(pair(male, female));
                    for body in [male, female] {
                        self.caught_at.entry(body).or_insert(time_s);
                    }
                }
                PoolEvent::Recycled { boat, module } => self.recycle(boat, module),
                PoolEvent::ContactBegan {
                    a,
                    b,
                    closing_speed_m_s,
                } if hull(a)
                    && hull(b)
                    && matches!((a, b), (Body::Boat(_), _) | (_, Body::Boat(_))) =>
                {
                    self.touch(time_s, a, b, closing_speed_m_s)
                }
                _ => {}
            }
        }
    }

    fn touch(&mut self, time_s: f64, a: Body, b: Body, closing_speed_m_s: f64) {
        let (a_in, b_in) = (
            self.in_structure.contains(&a),
            self.in_structure.contains(&b),
        );
        if a_in && b_in {
            return;
        }
        let (a, b) = pair(a, b);
        if let Some(contact) = self
            .contacts
            .iter_mut()
            .find(|c| (c.first.a, c.first.b) == (a, b))
        {
            contact.fastest_m_s = contact.fastest_m_s.max(closing_speed_m_s);
            return;
        }
        let met_structure = match (
            self.in_structure.contains(&a),
            self.in_structure.contains(&b),
        ) {
            (true, false) => Some(b),
            (false, true) => Some(a),
            _ => None,
        };
        self.contacts.push(Contact {
            first: Collision {
                time_s,
                a,
                b,
                closing_speed_m_s,
            },
            fastest_m_s: closing_speed_m_s,
            met_structure,
        });
    }

    /// `boat` was replaced by `module`: the module takes its place in the structure and its
    /// connections; the boat, put back outside, starts afresh.
    fn recycle(&mut self, boat: u32, module: u32) {
        let (boat, module) = (Body::Boat(boat), Body::Module(module));
        self.in_structure.remove(&boat);
        self.in_structure.insert(module);
        let moved: Vec<_> = self
            .docked_pairs
            .iter()
            .filter(|(a, b)| *a == boat || *b == boat)
            .copied()
            .collect();
        for (a, b) in moved {
            self.docked_pairs.remove(&(a, b));
            let other = if a == boat { b } else { a };
            self.docked_pairs.insert(pair(module, other));
        }
        if let Some(at) = self.caught_at.remove(&boat) {
            self.caught_at.insert(module, at);
        }
    }

    /// Contacts that count: not between docked pieces, not a docking boat meeting the
    /// structure it was then caught by.
    fn counted(&self) -> impl Iterator<Item = &Contact> + '_ {
        self.contacts.iter().filter(|c| {
            let docked = self.docked_pairs.contains(&(c.first.a, c.first.b));
            let docking = c.met_structure.is_some_and(|boat| {
                self.caught_at.get(&boat).is_some_and(|&at| {
                    at >= c.first.time_s && at - c.first.time_s <= DOCKING_CONTACT_S
                })
            });
            !docked && !docking
        })
    }

    /// Pairs that hit each other faster than [`COLLISION_SPEED_M_S`].
    pub fn count(&self) -> usize {
        self.log().len()
    }

    /// Each colliding pair, in order of first contact: when they first touched and the fastest
    /// they closed.
    pub fn log(&self) -> Vec<Collision> {
        self.counted()
            .filter(|c| c.fastest_m_s > COLLISION_SPEED_M_S)
            .map(|c| Collision {
                closing_speed_m_s: c.fastest_m_s,
                ..c.first
            })
            .collect()
    }

    /// Pairs that touched, slower than a collision.
    pub fn touches(&self) -> usize {
        self.counted()
            .filter(|c| c.fastest_m_s <= COLLISION_SPEED_M_S)
            .count()
    }
}

/// The last few seconds of truth, to compare estimates stamped a little earlier.
#[derive(Debug, Clone, Default)]
pub struct TruthHistory {
    frames: VecDeque<(f64, Vec<BoatTruth>)>,
    keep_s: f64,
}

impl TruthHistory {
    pub fn new(keep_s: f64) -> Self {
        Self {
            frames: VecDeque::new(),
            keep_s,
        }
    }

    pub fn push(&mut self, time_s: f64, boats: Vec<BoatTruth>) {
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

/// How far a pose's position lies from the point (`x`, `y`) (m).
pub fn pose_distance(pose: &Pose2, (x, y): (f64, f64)) -> f64 {
    flotilla_model::distance(pose.position(), flotilla_model::Point::new(x, y))
}

#[cfg(test)]
mod tests {
    use flotilla_model::Twist2;

    use super::*;

    fn at(boat: u32, x: f64, y: f64, vx: f64) -> BoatTruth {
        BoatTruth {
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
        let touch = |a, b| PoolEvent::ContactBegan {
            a: Body::Boat(a),
            b: Body::Boat(b),
            closing_speed_m_s: 0.2,
        };
        let mut collisions = Collisions::default();
        collisions.observe(
            0.0,
            &[
                touch(0, 1),
                touch(1, 0),
                PoolEvent::ContactBegan {
                    a: Body::Boat(0),
                    b: Body::Anchored(0),
                    closing_speed_m_s: 0.2,
                },
                PoolEvent::WallContact { boat: 2 },
            ],
        );
        assert_eq!(collisions.count(), 1);
    }

    #[test]
    fn boats_that_dock_together_or_already_belong_to_the_structure_do_not_collide() {
        let touch = |a, b| PoolEvent::ContactBegan {
            a: Body::Boat(a),
            b: Body::Boat(b),
            closing_speed_m_s: 0.2,
        };
        let dock = |a, b| PoolEvent::Docked {
            male: Body::Boat(a),
            female: Body::Boat(b),
        };
        let mut collisions = Collisions::default();
        collisions.observe(0.0, &[touch(0, 1)]);
        collisions.observe(0.0, &[dock(1, 0), dock(2, 0)]);
        // 1 and 2 share a row: both in the structure, touching end to end.
        collisions.observe(0.0, &[touch(1, 2), touch(3, 0)]);
        assert_eq!(
            collisions.count(),
            1,
            "only the free boat 3 hitting the structure"
        );
    }

    #[test]
    fn a_slow_brush_is_a_touch_not_a_collision() {
        let contact = |a, b, speed| PoolEvent::ContactBegan {
            a: Body::Boat(a),
            b: Body::Boat(b),
            closing_speed_m_s: speed,
        };
        let mut collisions = Collisions::default();
        collisions.observe(
            0.0,
            &[
                contact(0, 1, 0.01),
                contact(2, 3, COLLISION_SPEED_M_S * 2.0),
            ],
        );
        assert_eq!((collisions.count(), collisions.touches()), (1, 1));
    }

    #[test]
    fn a_recycled_boat_leaves_the_structure_and_its_module_stays() {
        let mut collisions = Collisions::default();
        collisions.observe(
            0.0,
            &[
                PoolEvent::Docked {
                    male: Body::Boat(1),
                    female: Body::Anchored(0),
                },
                PoolEvent::Recycled { boat: 1, module: 0 },
                PoolEvent::ContactBegan {
                    a: Body::Boat(1),
                    b: Body::Module(0),
                    closing_speed_m_s: 0.2,
                },
            ],
        );
        assert_eq!(
            collisions.count(),
            1,
            "the boat, back outside, hit the structure"
        );
        collisions.observe(
            0.0,
            &[
                PoolEvent::Docked {
                    male: Body::Module(0),
                    female: Body::Boat(2),
                },
                PoolEvent::ContactBegan {
                    a: Body::Boat(2),
                    b: Body::Module(0),
                    closing_speed_m_s: 0.2,
                },
            ],
        );
        assert_eq!(
            collisions.count(),
            1,
            "a boat docked to a module touches it"
        );
    }

    #[test]
    fn a_boat_that_meets_the_structure_and_is_caught_there_soon_after_was_docking() {
        let mut collisions = Collisions::default();
        let hit = |boat| PoolEvent::ContactBegan {
            a: Body::Boat(boat),
            b: Body::Module(0),
            closing_speed_m_s: 0.08,
        };
        collisions.observe(0.0, &[PoolEvent::Recycled { boat: 9, module: 0 }]);
        collisions.observe(10.0, &[hit(1), hit(2)]);
        // Caught by the ramp beyond the module it brushed on the way in.
        let caught = PoolEvent::Captured {
            male: Body::Anchored(0),
            female: Body::Boat(1),
            hook: 0,
            loop_index: 0,
        };
        collisions.observe(10.0 + DOCKING_CONTACT_S / 2.0, &[caught]);
        let log = collisions.log();
        assert_eq!(log.len(), 1, "boat 2 was never caught: {log:?}");
        assert_eq!(log[0].a, Body::Boat(2));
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
