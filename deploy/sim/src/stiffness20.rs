//! Scenario stiffness20, the paper's active stiffness experiment (VIII-4): 20 boats placed docked
//! as a 4 x 5 brick raft in the pool's waves of 1 m wavelength (2 cm high), the connections soft
//! for the first half of the run and stiffened to the paper's 2 kN m/rad halfway, through the
//! stiffness actor, on the topic `flotilla stiffness set` uses. The summary gives the relative
//! motion between neighbours and the modules' roll and pitch amplitudes in each half, their
//! ratios and how long the change took from command to the pool applying it; `stiffness.svg`
//! plots them over time.

use flotilla_messages::stiffness::{OutOfPlaneFrame, StiffnessCommand, TensionApplied};
use flotilla_model::Pose2;
use flotilla_physics::{DockingModel, DockingParams};
use flotilla_waves::Scale;
use serde_json::{json, Map, Value};

use super::monitor::Observed;
use super::scenario::{ActorLine, Scenario};

/// The paper's raft: 20 modules.
pub const BOATS: usize = 20;
const COLUMNS: usize = 5;
/// Run length without `--sim-seconds`.
pub const DEFAULT_SECONDS: f64 = 60.0;
/// The pool's waves for this experiment: crest to trough (m).
const WAVE_HEIGHT_M: f64 = 0.02;
/// High stiffness: the paper's full pretension (N m/rad per joint).
const HIGH_NM_RAD: f64 = 2000.0;
/// A half's figures start this long after its stiffness is in effect (s): the quasi-steady
/// response has then settled into the new stiffness.
const SETTLE_S: f64 = 1.0;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum Stiffness20Error {
    #[error("stiffness20 lays out 2 to {BOATS} boats in rows of {COLUMNS}, not {0}")]
    FleetSize(usize),
    #[error("stiffness20 needs at least 4 simulated seconds, not {0}")]
    TooShort(f64),
}

/// One out-of-plane frame, reduced to the figures plotted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub time_s: f64,
    /// Largest relative vertical motion across any docked joint (m).
    pub relative_m: f64,
    /// Largest roll and pitch of any boat (rad).
    pub roll_rad: f64,
    pub pitch_rad: f64,
    /// Mean roll stiffness of the docked joints (N m/rad).
    pub stiffness_nm_rad: f64,
    pub joints: usize,
}

/// What the launcher sees of the out-of-plane motion and the stiffness changes.
#[derive(Debug, Default)]
pub struct StiffnessTrace {
    pub samples: Vec<Sample>,
    /// Every order the pool reported in effect, once each.
    pub applied: Vec<TensionApplied>,
    /// Pool times the launcher commanded a map.
    pub commanded_s: Vec<f64>,
}

impl StiffnessTrace {
    pub fn frame(&mut self, frame: &OutOfPlaneFrame) {
        if self
            .samples
            .last()
            .is_some_and(|s| frame.time_s <= s.time_s)
        {
            return;
        }
        let max = |values: &mut dyn Iterator<Item = f64>| values.fold(0.0, f64::max);
        let joints = frame.joints.len();
        self.samples.push(Sample {
            time_s: frame.time_s,
            relative_m: max(&mut frame.joints.iter().map(|j| j.relative_m.abs())),
            roll_rad: max(&mut frame.modules.iter().map(|m| m.roll_rad.abs())),
            pitch_rad: max(&mut frame.modules.iter().map(|m| m.pitch_rad.abs())),
            stiffness_nm_rad: frame.joints.iter().map(|j| j.roll_nm_rad).sum::<f64>()
                / joints.max(1) as f64,
            joints,
        });
        if let Some(applied) = frame.applied {
            if self.applied.last().is_none_or(|a| a.seq != applied.seq) {
                self.applied.push(applied);
            }
        }
    }

    pub fn commanded(&mut self, time_s: f64, _command: &StiffnessCommand) {
        self.commanded_s.push(time_s);
    }

    /// The largest (relative motion, roll, pitch) over `from_s..to_s`, if any sample lies there.
    pub fn amplitudes(&self, from_s: f64, to_s: f64) -> Option<[f64; 3]> {
        let window: Vec<&Sample> = self
            .samples
            .iter()
            .filter(|s| s.time_s >= from_s && s.time_s <= to_s)
            .collect();
        if window.is_empty() {
            return None;
        }
        let max = |f: fn(&Sample) -> f64| window.iter().map(|s| f(s)).fold(0.0, f64::max);
        Some([
            max(|s| s.relative_m),
            max(|s| s.roll_rad),
            max(|s| s.pitch_rad),
        ])
    }
}

/// The brick raft: rows of [`COLUMNS`] from the south, every other row shifted half a module,
/// each boat at the docked pose of the boats it holds (hooks north) and is held by.
pub fn raft(boats: usize) -> Vec<Pose2> {
    let docking = DockingModel::new(DockingParams::default()).expect("default docking is valid");
    let east = docking.docked_pose(1, 0);
    let west = docking.docked_pose(0, 1);
    let pitch = east.x - west.x;
    let rows = boats.div_ceil(COLUMNS);
    (0..boats)
        .map(|k| {
            let (row, col) = (k / COLUMNS, k % COLUMNS);
            let shift = if row % 2 == 1 { east.x } else { 0.0 };
            let x = (col as f64 - (COLUMNS as f64 - 1.0) / 2.0) * pitch + shift - east.x / 2.0;
            let y = (row as f64 - (rows as f64 - 1.0) / 2.0) * east.y;
            Pose2::new(x, y, 0.0)
        })
        .collect()
}

pub struct Stiffness20 {
    starts: Vec<Pose2>,
    duration_s: f64,
    low_nm_rad: f64,
}

impl Stiffness20 {
    pub fn new(boats: usize, sim_seconds: Option<f64>) -> Result<Self, Stiffness20Error> {
        if !(2..=BOATS).contains(&boats) {
            return Err(Stiffness20Error::FleetSize(boats));
        }
        let duration_s = sim_seconds.unwrap_or(DEFAULT_SECONDS);
        if duration_s.is_nan() || duration_s < 4.0 {
            return Err(Stiffness20Error::TooShort(duration_s));
        }
        Ok(Self {
            starts: raft(boats),
            duration_s,
            // The softest the pads go: the winches slack, the faces only touching.
            low_nm_rad: Scale::Pool
                .roll_per_joint_at_tension(0.0)
                .expect("tension 0 is in range"),
        })
    }

    /// When the launcher commands the high stiffness: halfway between the first out-of-plane
    /// frame it saw (the pool runs while the boats' hosts start) and the run's end.
    fn switch_s(&self, trace: &StiffnessTrace) -> Option<f64> {
        let first = trace.samples.first()?.time_s;
        Some(first + (self.duration_s - first).max(0.0) / 2.0)
    }

    /// The halves' windows: from the low order (or the first frame) and the high one being in
    /// effect, plus the settling time, to the high command and the end.
    fn halves(&self, trace: &StiffnessTrace) -> ([f64; 2], [f64; 2], Option<TensionApplied>) {
        let switch = trace.commanded_s.first().copied().unwrap_or(f64::INFINITY);
        let first = trace.samples.first().map_or(0.0, |s| s.time_s);
        let low_from = trace
            .applied
            .iter()
            .find(|a| a.commanded_s < switch - 0.5)
            .map_or(first, |a| a.applied_s.max(first));
        let high = trace
            .applied
            .iter()
            .find(|a| a.commanded_s >= switch - 0.5)
            .copied();
        let high_from = high.map_or(f64::INFINITY, |a| a.applied_s);
        (
            [low_from + SETTLE_S, switch],
            [high_from + SETTLE_S, f64::INFINITY],
            high,
        )
    }
}

impl Scenario for Stiffness20 {
    fn start_poses(&self) -> &[Pose2] {
        &self.starts
    }

    fn central_actors(&self) -> Vec<ActorLine> {
        vec![ActorLine {
            name: "stiffness".into(),
            kind: "stiffness".into(),
            args: vec![
                "--boats".into(),
                self.starts.len().to_string(),
                "--initial".into(),
                self.low_nm_rad.to_string(),
            ],
        }]
    }

    fn pool_args(&self) -> Vec<String> {
        vec![
            "--await-boats".into(),
            "--docked-start".into(),
            "--docked-tension".into(),
            "0".into(),
            "--wave-height-m".into(),
            WAVE_HEIGHT_M.to_string(),
        ]
    }

    fn boat_args(&self) -> Vec<String> {
        vec!["--docked".into()]
    }

    fn stiffness_command(&self, observed: &Observed) -> Option<StiffnessCommand> {
        let due = self
            .switch_s(&observed.stiffness)
            .is_some_and(|switch| observed.time_s >= switch);
        due.then(|| StiffnessCommand {
            uniform: Some(HIGH_NM_RAD),
            connections: Vec::new(),
        })
    }

    fn done(&self, observed: &Observed) -> bool {
        observed.time_s >= self.duration_s
    }

    /// Boats in a docked joint at the end.
    fn reached(&self, observed: &Observed) -> usize {
        observed.stiffness.samples.last().map_or(0, |s| s.joints)
    }

    fn repeatable_in_lockstep(&self) -> bool {
        // The stiffness actor acts on commands as they come, not on pool rounds.
        false
    }

    fn headline(&self, observed: &Observed) -> String {
        let summary = self.summary(observed);
        let f = |key: &str| summary.get(key).and_then(Value::as_f64).unwrap_or(f64::NAN);
        format!(
            "relative motion {:.3} mm soft, {:.3} mm stiff (x{:.1} less), roll {:.2} deg / {:.2} deg, stiffened in {:.2} s",
            1e3 * f("relative_motion_low_m"),
            1e3 * f("relative_motion_high_m"),
            f("relative_motion_ratio"),
            f("roll_low_rad").to_degrees(),
            f("roll_high_rad").to_degrees(),
            f("stiffness_change_s")
        )
    }

    fn progress(&self, observed: &Observed) -> String {
        let last = observed.stiffness.samples.last();
        format!(
            "joints {}  K {:.0} N m/rad  relative {:.1} mm",
            last.map_or(0, |s| s.joints),
            last.map_or(f64::NAN, |s| s.stiffness_nm_rad),
            last.map_or(f64::NAN, |s| 1e3 * s.relative_m)
        )
    }

    fn summary(&self, observed: &Observed) -> Map<String, Value> {
        let trace = &observed.stiffness;
        let (low, high, applied) = self.halves(trace);
        let [rel_low, roll_low, pitch_low] = trace
            .amplitudes(low[0], low[1])
            .map_or([None; 3], |a| a.map(Some));
        let [rel_high, roll_high, pitch_high] = trace
            .amplitudes(high[0], high[1])
            .map_or([None; 3], |a| a.map(Some));
        let ratio = |a: Option<f64>, b: Option<f64>| match (a, b) {
            (Some(a), Some(b)) if b > 0.0 => Some(a / b),
            _ => None,
        };
        let mut map = Map::new();
        map.insert("stiffness_low_nm_rad".into(), json!(self.low_nm_rad));
        map.insert("out_of_plane_frames".into(), json!(trace.samples.len()));
        map.insert(
            "out_of_plane_from_s".into(),
            json!(trace.samples.first().map(|s| s.time_s)),
        );
        map.insert("stiffness_high_nm_rad".into(), json!(HIGH_NM_RAD));
        map.insert("wave_height_m".into(), json!(WAVE_HEIGHT_M));
        map.insert("wavelength_m".into(), json!(1.0));
        map.insert("switch_s".into(), json!(trace.commanded_s.first()));
        map.insert("low_window_s".into(), json!(low));
        map.insert("high_window_s".into(), json!([high[0], observed.time_s]));
        map.insert(
            "docked_joints".into(),
            json!(trace.samples.last().map_or(0, |s| s.joints)),
        );
        map.insert("relative_motion_low_m".into(), json!(rel_low));
        map.insert("relative_motion_high_m".into(), json!(rel_high));
        map.insert(
            "relative_motion_ratio".into(),
            json!(ratio(rel_low, rel_high)),
        );
        map.insert("roll_low_rad".into(), json!(roll_low));
        map.insert("roll_high_rad".into(), json!(roll_high));
        map.insert("roll_ratio".into(), json!(ratio(roll_low, roll_high)));
        map.insert("pitch_low_rad".into(), json!(pitch_low));
        map.insert("pitch_high_rad".into(), json!(pitch_high));
        map.insert("pitch_ratio".into(), json!(ratio(pitch_low, pitch_high)));
        map.insert(
            "stiffness_change_s".into(),
            json!(applied.map(|a| a.applied_s - a.commanded_s)),
        );
        map.insert(
            "stiffness_commanded_s".into(),
            json!(applied.map(|a| a.commanded_s)),
        );
        map.insert(
            "stiffness_applied_s".into(),
            json!(applied.map(|a| a.applied_s)),
        );
        map
    }

    fn figures(&self, observed: &Observed) -> Vec<(String, String)> {
        vec![(
            "stiffness.svg".into(),
            plot(
                &observed.stiffness,
                observed
                    .stiffness
                    .commanded_s
                    .first()
                    .copied()
                    .unwrap_or(f64::NAN),
            ),
        )]
    }
}

/// Relative motion (mm) and roll (deg) of the raft over time, the switch marked.
fn plot(trace: &StiffnessTrace, switch_s: f64) -> String {
    let (width, height, margin) = (900.0, 420.0, 60.0);
    let end = trace.samples.last().map_or(1.0, |s| s.time_s).max(1.0);
    let rel_max = trace
        .samples
        .iter()
        .map(|s| s.relative_m)
        .fold(1e-6, f64::max)
        * 1e3;
    let roll_max = trace
        .samples
        .iter()
        .map(|s| s.roll_rad.to_degrees())
        .fold(1e-6, f64::max);
    let x = |t: f64| margin + (width - 2.0 * margin) * t / end;
    let panel = |top: f64, value: f64, max: f64| top + 150.0 * (1.0 - value / max);
    let path = |top: f64, max: f64, f: &dyn Fn(&Sample) -> f64| {
        trace
            .samples
            .iter()
            .enumerate()
            .map(|(k, s)| {
                format!(
                    "{}{:.1},{:.1}",
                    if k == 0 { "M" } else { " L" },
                    x(s.time_s),
                    panel(top, f(s), max)
                )
            })
            .collect::<String>()
    };
    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"{height}\" font-family=\"sans-serif\" font-size=\"12\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
         <text x=\"{margin}\" y=\"20\">stiffness20: largest relative motion between neighbours and largest roll, 20 docked boats, 1 m waves</text>\n"
    );
    for (top, label, max, colour) in [
        (40.0, "relative motion (mm)", rel_max, "#c0392b"),
        (230.0, "roll (deg)", roll_max, "#2471a3"),
    ] {
        svg.push_str(&format!(
            "<rect x=\"{margin}\" y=\"{top}\" width=\"{}\" height=\"150\" fill=\"none\" stroke=\"#999\"/>\n\
             <text x=\"{}\" y=\"{}\">{label}, max {max:.2}</text>\n",
            width - 2.0 * margin,
            margin + 5.0,
            top + 14.0
        ));
        let f: &dyn Fn(&Sample) -> f64 = if top < 100.0 {
            &|s: &Sample| s.relative_m * 1e3
        } else {
            &|s: &Sample| s.roll_rad.to_degrees()
        };
        svg.push_str(&format!(
            "<path d=\"{}\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"1\"/>\n",
            path(top, max, f)
        ));
    }
    let sx = x(switch_s);
    svg.push_str(&format!(
        "<line x1=\"{sx:.1}\" y1=\"40\" x2=\"{sx:.1}\" y2=\"380\" stroke=\"black\" stroke-dasharray=\"4 3\"/>\n\
         <text x=\"{:.1}\" y=\"398\">stiffness commanded high ({switch_s:.1} s)</text>\n\
         <text x=\"{margin}\" y=\"414\">pool time 0 to {end:.1} s</text>\n</svg>\n",
        sx + 4.0
    ));
    svg
}

#[cfg(test)]
mod tests {
    use flotilla_physics::{World, WorldConfig};

    use super::*;

    #[test]
    fn the_raft_is_laid_out_docked_every_inner_boat_holding_two_neighbours() {
        let mut world = World::new(WorldConfig {
            disturbances: flotilla_physics::DisturbanceParams::calm(),
            ..WorldConfig::default()
        })
        .unwrap();
        for pose in raft(BOATS) {
            world.add_boat(pose).unwrap();
        }
        // 3 row pairs, 5 boats a row: 9 joints each (brick), 27 in all.
        assert_eq!(world.dock_placed(0.01, 0.0), 27);
        assert!(Stiffness20::new(1, None).is_err());
        assert!(Stiffness20::new(20, Some(2.0)).is_err());
    }

    #[test]
    fn each_half_is_judged_after_its_stiffness_is_in_effect() {
        let scenario = Stiffness20::new(20, Some(20.0)).unwrap();
        let trace = StiffnessTrace {
            commanded_s: vec![10.0],
            applied: vec![
                TensionApplied {
                    seq: 1,
                    commanded_s: 0.5,
                    applied_s: 0.9,
                },
                TensionApplied {
                    seq: 2,
                    commanded_s: 10.0,
                    applied_s: 10.6,
                },
            ],
            samples: Vec::new(),
        };
        let (low, high, applied) = scenario.halves(&trace);
        assert_eq!(low, [1.9, 10.0]);
        assert_eq!(high[0], 11.6);
        assert_eq!(applied.unwrap().seq, 2);
    }
}
