//! The connector policy: which hooks and winches each boat works, and when a docked pair is
//! closed.

use flotilla_model::{BoatId, HookCommand, MechanismCommand, WinchCommand};
use flotilla_planning::{Cell, Point, SiteId};

use super::{Machine, STANDOFF_CLEARANCE_M};
use crate::docking::Stage;
use crate::state::{long_side_cells, Approach, BoatState, Holder, Neighbour, SiteState, State};

impl Machine {
    /// Whether a boat waiting at the row standoff point `standoff` already lies along a piece on
    /// its south side: it then slides in leaning on that row of pieces. Without one there, it
    /// would meet the first piece's corner low.
    pub(super) fn leans_south(&self, state: &State, standoff: Point) -> bool {
        let (length, width) = (state.module.length, state.module.width);
        state.occupied().iter().any(|q| {
            (q.y - (standoff.y - width)).abs() < STANDOFF_CLEARANCE_M
                && (q.x - standoff.x).abs() < length
        })
    }

    /// Hooks swept once a boat is stabilising or docked; a winch closed where its loop faces a
    /// piece it is joined to (a docked boat, a module, a fixed piece) or the docking boat that
    /// is closing on it. A boat sliding in along a row keeps its hooks in and its loops drawn
    /// in until it holds at the centroid: out, they would strike or be caught by the pieces it
    /// slides past. Backing out after an attempt over passive pieces only, its loops are out
    /// (see `only_passive_pieces_south`). In transit (free, or on its way to the standoff
    /// point) and docking from the south, a boat keeps its loops drawn in: out, a hook it passes
    /// (a ramp's, a docked boat's) would catch one and hold the boat there.
    pub(super) fn mechanism_for(&self, state: &State, boat: BoatId) -> MechanismCommand {
        let mut command = MechanismCommand::default();
        let close = WinchCommand::Close {
            tension: self.config.docking.winch_tension,
        };
        let b = &state.boats[boat];
        let (site, stage, attempt) = match b.state {
            BoatState::Free { .. } => {
                command.winches = [close; 2];
                return command;
            }
            BoatState::Docking {
                site,
                stage,
                attempt,
                ..
            } => (site, Some(stage), attempt),
            BoatState::Docked { site } | BoatState::Returning { site, .. } => (site, None, 0),
        };
        let approach = match state.sites[site].state {
            SiteState::Active { approach, .. } if stage.is_some() => Some(approach),
            _ => None,
        };
        let sliding = approach.is_some_and(Approach::along_row)
            && matches!(
                stage,
                Some(Stage::Standoff | Stage::Stabilise | Stage::Approach)
            );
        if sliding {
            // Backing out after an attempt with only passive pieces below, loops out: one that a
            // ramp's or module's hook caught slides off as the boat pulls away along the row,
            // where drawing it in would dock the boat there.
            let backing_out = stage == Some(Stage::Standoff) && attempt > 0;
            if !(backing_out && self.only_passive_pieces_south(state, site)) {
                command.winches = [close; 2];
            }
            return command;
        }
        if stage == Some(Stage::Standoff) {
            command.winches = [close; 2];
            return command;
        }
        if approach == Some(Approach::FromSouth) {
            command.winches = [close; 2];
        }
        command.hooks = [HookCommand::Sweep; 2];
        if stage.is_none() {
            self.let_go_of_failed_attempts(state, site, &mut command);
        }
        let here = state.sites[site].location;
        for (cell, is_north) in long_side_cells(&self.blueprint, site) {
            // This boat's loops are on its south side.
            if is_north {
                continue;
            }
            let Some((other, there)) = self.joining(state, cell) else {
                continue;
            };
            if !self.pair_closed(state, boat, other) {
                continue;
            }
            // The loop under the piece: west, east, or both for a piece right below.
            let dx = there.x - here.x;
            if dx.abs() < state.module.length / 4.0 {
                command.winches = [close; 2];
            } else {
                command.winches[if dx > 0.0 { 1 } else { 0 }] = close;
            }
        }
        command
    }

    /// A piece in the structure at `site` retracts the hook facing a site to its north whose
    /// boat backs out after a failed attempt: a caught loop is held until its hook retracts, so
    /// the boat, judged off its site, would stay tethered there for good.
    pub(super) fn let_go_of_failed_attempts(
        &self,
        state: &State,
        site: SiteId,
        command: &mut MechanismCommand,
    ) {
        let here = state.sites[site].location;
        for (cell, is_north) in long_side_cells(&self.blueprint, site) {
            let Cell::Site(north) = cell else { continue };
            if !is_north {
                continue;
            }
            let SiteState::Active {
                docking: Some(boat),
                ..
            } = state.sites[north].state
            else {
                continue;
            };
            let backing_out = matches!(
                state.boats[boat].state,
                BoatState::Docking { stage: Stage::Standoff, attempt, .. } if attempt > 0
            );
            if !backing_out {
                continue;
            }
            // The hook under that site: west, east, or both for a site right above.
            let dx = state.sites[north].location.x - here.x;
            if dx.abs() < state.module.length / 4.0 {
                command.hooks = [HookCommand::Retract; 2];
            } else {
                command.hooks[if dx > 0.0 { 1 } else { 0 }] = HookCommand::Retract;
            }
        }
    }

    /// Whether every piece on the south side of `site` (facing its loops) is passive: a fixed
    /// piece or a module, whose hooks let go of a loop pulled away along the row.
    pub(super) fn only_passive_pieces_south(&self, state: &State, site: SiteId) -> bool {
        long_side_cells(&self.blueprint, site)
            .filter(|&(_, is_north)| !is_north)
            .all(|(cell, _)| !matches!(self.joining(state, cell), Some((Neighbour::Boat(_), _))))
    }

    /// The piece at `cell` (a boat docked or docking there, a module, a fixed piece) and where
    /// it is meant to sit.
    pub(super) fn joining(&self, state: &State, cell: Cell) -> Option<(Neighbour, Point)> {
        match cell {
            Cell::Fixed(piece) => Some((Neighbour::Fixed(piece), *state.fixed.get(piece)?)),
            Cell::Site(site) => {
                let s = state.site(site)?;
                let piece = match s.state {
                    SiteState::Filled {
                        by: Holder::Boat(boat),
                    } => Neighbour::Boat(boat),
                    SiteState::Filled { by: Holder::Module } => Neighbour::Module(site),
                    SiteState::Active {
                        docking: Some(boat),
                        ..
                    } => Neighbour::Boat(boat),
                    _ => return None,
                };
                Some((piece, s.location))
            }
        }
    }

    /// Whether the connection between boat `a` and the piece `b` is to be closed: both in the
    /// structure, or one docking boat closing on the other.
    pub(super) fn pair_closed(&self, state: &State, a: BoatId, b: Neighbour) -> bool {
        let closing = |docking: BoatId, other: Neighbour| {
            let BoatState::Docking { site, stage, .. } = state.boats[docking].state else {
                return false;
            };
            let SiteState::Active { neighbours, .. } = &state.sites[site].state else {
                return false;
            };
            match stage {
                Stage::Close => neighbours.first() == Some(&other),
                Stage::ZeroDistance => neighbours.iter().take(2).any(|&n| n == other),
                _ => false,
            }
        };
        let docked = |x: BoatId| {
            matches!(
                state.boats[x].state,
                BoatState::Docked { .. } | BoatState::Returning { .. }
            )
        };
        match b {
            Neighbour::Boat(other) => {
                (docked(a) && docked(other)) || closing(a, b) || closing(other, Neighbour::Boat(a))
            }
            Neighbour::Fixed(_) | Neighbour::Module(_) => docked(a) || closing(a, b),
        }
    }
}
