//! The hook-and-loop docking mechanism (paper IV-B, V-C, VII-A, VII-C).
//!
//! Body frame as in `hull`: x along the long axis, +y the north long side when the heading is 0.
//! Each module carries two male hooks on its north side and two female loops on its south side, at
//! x = -offset and x = +offset (offset = a quarter of the length), so in the brick pattern (rows
//! shifted by half a module) one hook of the southern module meets one loop of the northern one.
//!
//! - A hook pivots on the north edge and sweeps a circular sector of `hook_reach_m` from lying
//!   along the edge out to `hook_sweep_rad`; its dock point is the middle of that sweep's base.
//! - A loop is a string held out by spring arms: the rectangle from `loop_inset_m` inside the south
//!   edge (the bumper slot) to `loop_reach_m` beyond it, `2 * loop_half_width_m` wide.
//! - The area of acceptance of hook i and loop j at relative heading dpsi is the Minkowski sum of
//!   the hook's sector and the loop's rectangle turned by dpsi and mirrored (paper VII-A: the
//!   convolution of the two swept shapes): the female module's origin, in the male's frame, lies in
//!   it exactly when the two shapes overlap. Beyond `max_relative_heading_rad` nothing catches.
//! - A swept hook whose sector overlaps another hull by more than `strike_allowance_m` strikes it
//!   and pushes the boats apart, unless the two are aligned at zero distance, where the hook's
//!   constant-force spring lets it retract compliantly (zero-distance docking). The hook of a
//!   passive piece (a ramp, a module without thrusters) has no motor to strike with
//!   (`HookDrive::Spring`): it always folds back, and a loop it has caught slides off its end
//!   when the boat pulls away along the edge.
//! - Once caught, the loop's winch pulls the dock points together: a spring-damper whose
//!   stiffness grows from the rope's to `max_stiffness_n_m` with the winch tension.

use std::f64::consts::PI;

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use flotilla_model::geometry::{wrap_angle, Pose2};
use flotilla_model::hull::HullParams;
use flotilla_model::polygon::{ConvexPolygon, PolygonError};
use flotilla_model::{HookCommand, HookState, MechanismCommand, WinchCommand, WinchState};

/// Geometry and stiffness of the docking connectors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DockingParams {
    /// Hull footprint the connectors sit on.
    pub hull_length_m: f64,
    /// Width of that footprint, across the long sides (m).
    pub hull_width_m: f64,
    /// Distance of each connector from the hull centre along the long side.
    pub connector_offset_m: f64,
    /// Radius of the sector a hook sweeps (m).
    pub hook_reach_m: f64,
    /// Angle a hook sweeps out from the edge, in (0, pi] (rad).
    pub hook_sweep_rad: f64,
    /// Half the width of a loop (m).
    pub loop_half_width_m: f64,
    /// How far a loop reaches beyond the south edge (m).
    pub loop_reach_m: f64,
    /// How far inside the south edge a loop starts, in the bumper slot (m).
    pub loop_inset_m: f64,
    /// Largest relative heading at which a hook still catches a loop.
    pub max_relative_heading_rad: f64,
    /// How far a hull may overlap a hook's sector before the hook strikes it.
    pub strike_allowance_m: f64,
    /// Gap and heading within which two hulls count as aligned at zero distance.
    pub zero_distance_gap_m: f64,
    /// Heading difference within which two hulls count as aligned at zero distance (rad).
    pub zero_distance_heading_rad: f64,
    /// Repulsion per metre of a struck hook's overlap.
    pub strike_stiffness_n_m: f64,
    /// Push of a compliantly retracted hook's constant-force spring.
    pub compliant_force_n: f64,
    /// Rope paid out by an extended winch, between the dock points.
    pub rope_length_m: f64,
    /// Time for a winch to draw its rope in from extended to tensioned.
    pub closing_time_s: f64,
    /// Time for a tensioned winch to change its tension from none to full (or back): the paper's
    /// active stiffness changes "in under a second" (VIII-4).
    pub tension_time_s: f64,
    /// Stiffness of the rope alone (winch extended or closing) and at full tension.
    pub rope_stiffness_n_m: f64,
    /// Stiffness of a connection at full tension (N/m).
    pub max_stiffness_n_m: f64,
    /// Damping of a connection (N s/m).
    pub damping_n_s_m: f64,
    /// Yaw stiffness of the bumpers at full tension, and its damping.
    pub max_yaw_stiffness_n_m_rad: f64,
    /// Yaw damping of a connection (N m s/rad).
    pub yaw_damping_n_m_s: f64,
}

impl DockingParams {
    /// The connectors of the paper's module, laid out on `hull`'s footprint.
    pub fn for_hull(hull: &HullParams) -> Self {
        Self {
            hull_length_m: hull.length_m,
            hull_width_m: hull.width_m,
            connector_offset_m: hull.length_m / 4.0,
            hook_reach_m: 0.05,
            hook_sweep_rad: PI / 3.0,
            loop_half_width_m: 0.04,
            loop_reach_m: 0.05,
            loop_inset_m: 0.01,
            max_relative_heading_rad: 20f64.to_radians(),
            strike_allowance_m: 0.02,
            zero_distance_gap_m: 0.01,
            zero_distance_heading_rad: 5f64.to_radians(),
            strike_stiffness_n_m: 60.0,
            compliant_force_n: 0.2,
            rope_length_m: 0.12,
            closing_time_s: 0.8,
            tension_time_s: 0.5,
            rope_stiffness_n_m: 100.0,
            max_stiffness_n_m: 2000.0,
            damping_n_s_m: 30.0,
            max_yaw_stiffness_n_m_rad: 5.0,
            yaw_damping_n_m_s: 0.5,
        }
    }
}

impl Default for DockingParams {
    fn default() -> Self {
        Self::for_hull(&HullParams::default())
    }
}

/// Why docking parameters were rejected.
#[derive(Debug, Error, PartialEq)]
pub enum DockingError {
    /// A parameter is not finite and positive.
    #[error("docking parameter {name} is {value}, it must be finite and positive")]
    NotPositive {
        /// The parameter at fault.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// The hook sweep is outside (0, pi] (rad).
    #[error("hook sweep {0} rad must lie in (0, pi] so the swept area is convex")]
    BadSweep(f64),
    /// A connector's shape has no area.
    #[error("connector shape is degenerate: {0}")]
    Shape(#[from] PolygonError),
}

/// One winch: its state, the rope it has paid out and its tension fraction.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Winch {
    /// Extended, closing or tensioned.
    pub state: WinchState,
    /// Rope paid out between the dock points (m).
    pub rope_m: f64,
    /// Tension, a fraction of the winch's maximum in [0, 1].
    pub tension: f64,
}

/// The state of one module's connectors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Mechanism {
    /// The two hooks, at x = -offset then +offset along the long axis.
    pub hooks: [HookState; 2],
    /// The two winches, at x = -offset then +offset along the long axis.
    pub winches: [Winch; 2],
}

impl Mechanism {
    /// Hooks retracted, winches extended with their rope paid out.
    pub fn new(params: &DockingParams) -> Self {
        let winch = Winch {
            state: WinchState::Extended,
            rope_m: params.rope_length_m,
            tension: 0.0,
        };
        Self {
            hooks: [HookState::Retracted; 2],
            winches: [winch; 2],
        }
    }

    /// Whether hook `hook` is out (swept or compliantly retracted) and can catch a loop.
    pub fn hook_ready(&self, hook: usize) -> bool {
        self.hooks[hook] != HookState::Retracted
    }

    /// Whether loop `loop_index` is held out and can be caught.
    pub fn loop_catchable(&self, loop_index: usize) -> bool {
        self.winches[loop_index].state == WinchState::Extended
    }

    /// Advances the connectors `dt` seconds under `command`; tensions are clamped to [0, 1].
    pub fn apply(&mut self, params: &DockingParams, command: &MechanismCommand, dt: f64) {
        for (hook, cmd) in self.hooks.iter_mut().zip(command.hooks) {
            *hook = match (cmd, *hook) {
                (HookCommand::Retract, _) => HookState::Retracted,
                (HookCommand::Sweep, HookState::Retracted) => HookState::Swept,
                (HookCommand::Sweep, state) => state,
            };
        }
        let rate = params.rope_length_m / params.closing_time_s;
        for (winch, cmd) in self.winches.iter_mut().zip(command.winches) {
            match cmd {
                WinchCommand::Extend => {
                    *winch = Winch {
                        state: WinchState::Extended,
                        rope_m: params.rope_length_m,
                        tension: 0.0,
                    };
                }
                WinchCommand::Close { tension } => {
                    let target = tension.clamp(0.0, 1.0);
                    winch.rope_m = (winch.rope_m - rate * dt).max(0.0);
                    if winch.rope_m > 0.0 {
                        winch.state = WinchState::Closing;
                    } else {
                        // Tension follows the command within the tension time, like the paper's
                        // sub-second stiffness changes.
                        let step = dt / params.tension_time_s;
                        winch.tension += (target - winch.tension).clamp(-step, step);
                        winch.state = WinchState::Tensioned;
                    }
                }
            }
        }
    }

    /// Translational and yaw stiffness of a connection held by winch `loop_index`.
    pub fn connection_stiffness(&self, params: &DockingParams, loop_index: usize) -> (f64, f64) {
        let tension = self.winches[loop_index].tension;
        let k = params.rope_stiffness_n_m
            + tension * (params.max_stiffness_n_m - params.rope_stiffness_n_m);
        (k, tension * params.max_yaw_stiffness_n_m_rad)
    }
}

/// What holds a hook out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HookDrive {
    /// A boat's hook, swept by its motor: it strikes a hull too close.
    Motor,
    /// A passive piece's hook, held out by its spring alone: it folds back under a hull.
    Spring,
}

/// What a swept hook does to a hull near it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HookContact {
    /// The hook does not touch the hull.
    Clear,
    /// Aligned at zero distance: the hook folds back compliantly.
    Compliant,
    /// The hook strikes the hull: overlap beyond the allowance, along `normal` (male frame,
    /// pointing from the hook towards the other hull).
    Strike {
        /// Direction of the strike (unit vector).
        normal: Vector2<f64>,
        /// Overlap beyond the allowance (m).
        depth: f64,
    },
}

/// The connector shapes derived from `DockingParams`.
#[derive(Debug, Clone, PartialEq)]
pub struct DockingModel {
    params: DockingParams,
    footprint: ConvexPolygon,
    hook_areas: [ConvexPolygon; 2],
    loop_areas: [ConvexPolygon; 2],
}

impl DockingModel {
    /// The connector shapes of `params`; fails on a parameter out of range or a degenerate shape.
    pub fn new(params: DockingParams) -> Result<Self, DockingError> {
        for (name, value) in [
            ("hull_length_m", params.hull_length_m),
            ("hull_width_m", params.hull_width_m),
            ("hook_reach_m", params.hook_reach_m),
            ("loop_half_width_m", params.loop_half_width_m),
            ("loop_reach_m", params.loop_reach_m),
            ("max_relative_heading_rad", params.max_relative_heading_rad),
            ("rope_length_m", params.rope_length_m),
            ("closing_time_s", params.closing_time_s),
            ("tension_time_s", params.tension_time_s),
            ("max_stiffness_n_m", params.max_stiffness_n_m),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(DockingError::NotPositive { name, value });
            }
        }
        if !(params.hook_sweep_rad > 0.0 && params.hook_sweep_rad <= PI) {
            return Err(DockingError::BadSweep(params.hook_sweep_rad));
        }
        let half_width = params.hull_width_m / 2.0;
        let hook_area = |i: usize| {
            let pivot = Vector2::new(
                Self::offset(&params, i) - params.hook_reach_m / 2.0,
                half_width,
            );
            let arc = (0..=8).map(|k| {
                let a = params.hook_sweep_rad * k as f64 / 8.0;
                pivot + Vector2::new(a.cos(), a.sin()) * params.hook_reach_m
            });
            ConvexPolygon::hull_of(&std::iter::once(pivot).chain(arc).collect::<Vec<_>>())
        };
        let loop_area = |j: usize| {
            let x = Self::offset(&params, j);
            let (lo, hi) = (
                -half_width - params.loop_reach_m,
                -half_width + params.loop_inset_m,
            );
            let w = params.loop_half_width_m;
            ConvexPolygon::hull_of(&[
                Vector2::new(x - w, lo),
                Vector2::new(x + w, lo),
                Vector2::new(x + w, hi),
                Vector2::new(x - w, hi),
            ])
        };
        Ok(Self {
            params,
            footprint: ConvexPolygon::rectangle(params.hull_length_m, params.hull_width_m)?,
            hook_areas: [hook_area(0)?, hook_area(1)?],
            loop_areas: [loop_area(0)?, loop_area(1)?],
        })
    }

    fn offset(params: &DockingParams, connector: usize) -> f64 {
        if connector == 0 {
            -params.connector_offset_m
        } else {
            params.connector_offset_m
        }
    }

    /// The parameters the shapes come from.
    pub fn params(&self) -> &DockingParams {
        &self.params
    }

    /// Hook `hook`'s dock point on the north edge (male body frame).
    pub fn hook_anchor(&self, hook: usize) -> Vector2<f64> {
        Vector2::new(
            Self::offset(&self.params, hook),
            self.params.hull_width_m / 2.0,
        )
    }

    /// Loop `loop_index`'s dock point on the south edge (female body frame).
    pub fn loop_anchor(&self, loop_index: usize) -> Vector2<f64> {
        Vector2::new(
            Self::offset(&self.params, loop_index),
            -self.params.hull_width_m / 2.0,
        )
    }

    /// The area swept by hook `hook` (male body frame).
    pub fn hook_area(&self, hook: usize) -> &ConvexPolygon {
        &self.hook_areas[hook.min(1)]
    }

    /// The area held out by loop `loop_index` (female body frame).
    pub fn loop_area(&self, loop_index: usize) -> &ConvexPolygon {
        &self.loop_areas[loop_index.min(1)]
    }

    /// The female module's pose in the male's frame once hook `hook` holds loop `loop_index` taut.
    pub fn docked_pose(&self, hook: usize, loop_index: usize) -> Pose2 {
        let d = self.hook_anchor(hook) - self.loop_anchor(loop_index);
        Pose2::new(d.x, d.y, 0.0)
    }

    /// The area of acceptance of hook `hook` and loop `loop_index` at a relative heading: the
    /// positions of the female module's origin, in the male's frame, where the two shapes overlap.
    pub fn acceptance_area(
        &self,
        hook: usize,
        loop_index: usize,
        relative_heading: f64,
    ) -> ConvexPolygon {
        let turned =
            self.loop_area(loop_index)
                .transformed(&Pose2::new(0.0, 0.0, relative_heading));
        self.hook_area(hook).minkowski_sum(&turned.negated())
    }

    /// Whether hook `hook` catches loop `loop_index` with the female module at `relative` (its pose
    /// in the male module's frame).
    pub fn catches(&self, hook: usize, loop_index: usize, relative: &Pose2) -> bool {
        let heading = wrap_angle(relative.heading);
        heading.abs() <= self.params.max_relative_heading_rad
            && self
                .acceptance_area(hook, loop_index, heading)
                .contains(relative.position())
    }

    /// Whether loop `loop_index`, caught on the spring-held hook `hook` of a passive piece, has
    /// slid off it sideways with the female module at `relative`: its dock point has passed the
    /// hook's end by the loop's whole width. Nothing drives such a hook over the loop to keep it,
    /// so a boat pulling away along the edge leaves it behind; a tensioned winch holds the boat
    /// far closer than that.
    pub fn slips_off_passive_hook(&self, hook: usize, loop_index: usize, relative: &Pose2) -> bool {
        let loop_point = relative.transform_point(self.loop_anchor(loop_index));
        let sideways = (loop_point.x - self.hook_anchor(hook).x).abs();
        sideways > self.params.hook_reach_m / 2.0 + 2.0 * self.params.loop_half_width_m
    }

    /// Whether any hook of the male module catches any loop of the female at `relative`.
    pub fn captures(&self, relative: &Pose2) -> bool {
        (0..2).any(|h| (0..2).any(|l| self.catches(h, l, relative)))
    }

    /// What hook `hook`, held out by `drive`, does to a hull whose pose in the male's frame is
    /// `other`.
    pub fn hook_contact(&self, hook: usize, drive: HookDrive, other: &Pose2) -> HookContact {
        let hull = self.footprint.transformed(other);
        let Some(overlap) = self.hook_area(hook).penetration(&hull) else {
            return HookContact::Clear;
        };
        if overlap.depth <= self.params.strike_allowance_m {
            return HookContact::Clear;
        }
        let gap = other.y - self.params.hull_width_m;
        let aligned_at_zero_distance = gap.abs() <= self.params.zero_distance_gap_m
            && wrap_angle(other.heading).abs() <= self.params.zero_distance_heading_rad;
        if drive == HookDrive::Spring || aligned_at_zero_distance {
            return HookContact::Compliant;
        }
        HookContact::Strike {
            normal: overlap.normal,
            depth: overlap.depth - self.params.strike_allowance_m,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> DockingModel {
        DockingModel::new(DockingParams::default()).unwrap()
    }

    #[test]
    fn acceptance_membership_equals_overlap_of_hook_and_loop_shapes() {
        let m = model();
        let mut inside = 0;
        for k in 0..4000 {
            let t = k as f64;
            let rel = Pose2::new(
                -0.35 + 0.7 * ((t * 0.6180339).fract()),
                0.08 + 0.2 * ((t * 0.4142135).fract()),
                -0.3 + 0.6 * ((t * 0.7320508).fract()),
            );
            for (h, l) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                let loop_in_male = m.loop_area(l).transformed(&rel);
                let overlap = m.hook_area(h).penetration(&loop_in_male).is_some();
                let expected = overlap && rel.heading.abs() <= m.params().max_relative_heading_rad;
                let got = m.catches(h, l, &rel);
                // Touching shapes are on the boundary; the two tests may round differently there.
                if got != expected {
                    let depth = m
                        .hook_area(h)
                        .penetration(&loop_in_male)
                        .map_or(0.0, |p| p.depth);
                    assert!(
                        depth < 1e-9,
                        "pose {rel:?} pair ({h},{l}): area says {got}, shapes say {expected}"
                    );
                }
                inside += usize::from(got);
            }
        }
        assert!(
            inside > 100,
            "the sampled poses should hit the area of acceptance: {inside}"
        );
    }

    #[test]
    fn capture_region_matches_its_geometry_in_gap_offset_and_angle() {
        let m = model();
        let p = *m.params();
        let nominal = m.docked_pose(1, 0);
        // The gap band: the loop reaches the hook from -inset up to hook extent + loop reach.
        let hook_extent = p.hook_reach_m * p.hook_sweep_rad.sin();
        let at_gap =
            |gap: f64, dx: f64, heading: f64| Pose2::new(nominal.x + dx, nominal.y + gap, heading);
        assert!(m.catches(1, 0, &at_gap(0.05, 0.0, 0.0)));
        assert!(m.catches(1, 0, &at_gap(hook_extent + p.loop_reach_m - 1e-4, 0.0, 0.0)));
        assert!(!m.catches(1, 0, &at_gap(hook_extent + p.loop_reach_m + 1e-4, 0.0, 0.0)));
        assert!(m.catches(1, 0, &at_gap(-p.loop_inset_m + 1e-4, 0.0, 0.0)));
        assert!(!m.catches(1, 0, &at_gap(-p.loop_inset_m - 1e-4, 0.0, 0.0)));
        // Sideways: the hook's base spans [-reach/2, +reach/2] about its dock point, the loop +-half width.
        let reach_side = p.hook_reach_m / 2.0 + p.loop_half_width_m;
        assert!(m.catches(1, 0, &at_gap(0.001, reach_side - 1e-4, 0.0)));
        assert!(!m.catches(1, 0, &at_gap(0.001, reach_side + 1e-4, 0.0)));
        assert!(m.catches(1, 0, &at_gap(0.001, -reach_side + 1e-4, 0.0)));
        assert!(!m.catches(1, 0, &at_gap(0.001, -reach_side - 1e-4, 0.0)));
        // Angle: inside the limit it catches, just beyond it does not, even at the centre.
        assert!(m.catches(1, 0, &at_gap(0.04, 0.0, p.max_relative_heading_rad - 1e-3)));
        assert!(!m.catches(1, 0, &at_gap(0.04, 0.0, p.max_relative_heading_rad + 1e-3)));
        assert!(!m.catches(1, 0, &at_gap(0.04, 0.0, -p.max_relative_heading_rad - 1e-3)));
    }

    #[test]
    fn brick_offsets_pair_one_hook_with_one_loop() {
        let m = model();
        let half = m.params().hull_length_m / 2.0;
        let east = Pose2::new(half + 0.01, m.params().hull_width_m + 0.04, 0.0);
        assert!(m.catches(1, 0, &east) && !m.catches(0, 0, &east) && !m.catches(0, 1, &east));
        let west = Pose2::new(-half - 0.01, m.params().hull_width_m + 0.04, 0.0);
        assert!(m.catches(0, 1, &west) && !m.catches(1, 1, &west));
        // A module to the south of the male side, or alongside it, is never caught.
        assert!(!m.captures(&Pose2::new(0.0, -m.params().hull_width_m - 0.04, 0.0)));
        assert!(!m.captures(&Pose2::new(m.params().hull_length_m + 0.04, 0.0, 0.0)));
    }

    #[test]
    fn a_hook_too_close_strikes_and_at_zero_distance_retracts_compliantly() {
        let m = model();
        let w = m.params().hull_width_m;
        let nominal = m.docked_pose(1, 0);
        assert_eq!(
            m.hook_contact(1, HookDrive::Motor, &Pose2::new(nominal.x, w + 0.08, 0.0)),
            HookContact::Clear
        );
        match m.hook_contact(1, HookDrive::Motor, &Pose2::new(nominal.x, w + 0.015, 0.0)) {
            HookContact::Strike { normal, depth } => {
                assert!(
                    normal.y > 0.9 && depth > 0.0,
                    "pushes the other hull north: {normal:?}"
                );
            }
            other => panic!("expected a strike, got {other:?}"),
        }
        assert_eq!(
            m.hook_contact(1, HookDrive::Motor, &Pose2::new(nominal.x, w + 0.002, 0.0)),
            HookContact::Compliant
        );
        // Zero distance but twisted: strikes.
        assert!(matches!(
            m.hook_contact(1, HookDrive::Motor, &Pose2::new(nominal.x, w + 0.002, 0.2)),
            HookContact::Strike { .. }
        ));
    }

    #[test]
    fn a_winch_closes_within_its_closing_time_and_its_stiffness_follows_the_tension() {
        let p = DockingParams::default();
        let mut mech = Mechanism::new(&p);
        let close = MechanismCommand {
            hooks: [HookCommand::Sweep; 2],
            winches: [WinchCommand::Close { tension: 0.5 }, WinchCommand::Extend],
        };
        mech.apply(&p, &close, 0.01);
        assert_eq!(mech.winches[0].state, WinchState::Closing);
        assert_eq!(mech.hooks, [HookState::Swept; 2]);
        let mut t = 0.01;
        while mech.winches[0].state != WinchState::Tensioned && t < 5.0 {
            mech.apply(&p, &close, 0.01);
            t += 0.01;
        }
        assert!((t - p.closing_time_s).abs() < 0.03, "closed after {t} s");
        for _ in 0..200 {
            mech.apply(&p, &close, 0.01);
        }
        let (half_k, half_yaw) = mech.connection_stiffness(&p, 0);
        let full = MechanismCommand {
            winches: [WinchCommand::Close { tension: 1.0 }, WinchCommand::Extend],
            ..close
        };
        for _ in 0..200 {
            mech.apply(&p, &full, 0.01);
        }
        let (full_k, full_yaw) = mech.connection_stiffness(&p, 0);
        assert!(half_k < full_k && half_yaw < full_yaw);
        assert!((full_k - p.max_stiffness_n_m).abs() < 1e-9);
        assert!(mech.loop_catchable(1) && !mech.loop_catchable(0));
    }

    #[test]
    fn bad_docking_parameters_are_rejected() {
        let params = DockingParams {
            hook_sweep_rad: 4.0,
            ..DockingParams::default()
        };
        assert_eq!(DockingModel::new(params), Err(DockingError::BadSweep(4.0)));
        let params = DockingParams {
            closing_time_s: 0.0,
            ..DockingParams::default()
        };
        assert!(matches!(
            DockingModel::new(params),
            Err(DockingError::NotPositive { .. })
        ));
    }
}
