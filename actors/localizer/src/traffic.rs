//! What the distributor sent each boat: messages and bytes, poses and plans apart.

use std::collections::BTreeMap;

use serde::Serialize;

/// What one boat was sent by the distributor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct BoatTraffic {
    /// Pose messages sent.
    pub poses: u64,
    /// Plan messages sent.
    pub plans: u64,
    /// Encoded bytes sent, poses and plans together.
    pub bytes: u64,
}

/// Per-boat counters, by boat id.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Traffic {
    boats: BTreeMap<u32, BoatTraffic>,
}

impl Traffic {
    /// Counts a pose message of `bytes` bytes sent to `boat`.
    pub fn pose_sent(&mut self, boat: u32, bytes: usize) {
        let entry = self.boats.entry(boat).or_default();
        entry.poses += 1;
        entry.bytes += bytes as u64;
    }

    /// Counts a plan message of `bytes` bytes sent to `boat`.
    pub fn plan_sent(&mut self, boat: u32, bytes: usize) {
        let entry = self.boats.entry(boat).or_default();
        entry.plans += 1;
        entry.bytes += bytes as u64;
    }

    /// What `boat` was sent so far (zero for a boat never sent anything).
    pub fn boat(&self, boat: u32) -> BoatTraffic {
        self.boats.get(&boat).copied().unwrap_or_default()
    }

    /// What all boats together were sent so far.
    pub fn total(&self) -> BoatTraffic {
        self.boats
            .values()
            .fold(BoatTraffic::default(), |sum, b| BoatTraffic {
                poses: sum.poses + b.poses,
                plans: sum.plans + b.plans,
                bytes: sum.bytes + b.bytes,
            })
    }

    /// Every boat's counters, by boat id in ascending order.
    pub fn iter(&self) -> impl Iterator<Item = (u32, BoatTraffic)> + '_ {
        self.boats.iter().map(|(&boat, &traffic)| (boat, traffic))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_boat_is_counted_apart_and_the_total_sums_them() {
        let mut traffic = Traffic::default();
        traffic.pose_sent(1, 40);
        traffic.pose_sent(1, 40);
        traffic.plan_sent(2, 100);
        assert_eq!(
            traffic.boat(1),
            BoatTraffic {
                poses: 2,
                plans: 0,
                bytes: 80
            }
        );
        assert_eq!(
            traffic.boat(2),
            BoatTraffic {
                poses: 0,
                plans: 1,
                bytes: 100
            }
        );
        assert_eq!(traffic.boat(3), BoatTraffic::default());
        assert_eq!(
            traffic.total(),
            BoatTraffic {
                poses: 2,
                plans: 1,
                bytes: 180
            }
        );
    }
}
