//! Stiffness maps: what a user asks for (N m/rad of roll stiffness per brick joint at pool scale)
//! and the winch tension that gives it.
//!
//! A map file is TOML:
//!
//! ```toml
//! uniform = 200.0          # every connection not listed (optional)
//! [[connection]]
//! male = 0                 # the boat whose hooks hold the joint (south)
//! female = 5               # the boat whose loop is held (north)
//! roll_nm_rad = 2000.0
//! ```

use flotilla_messages::stiffness::{ConnectionStiffness, StiffnessCommand};
use flotilla_waves::{BumperError, Scale};
use serde::Deserialize;
use thiserror::Error;

/// Why a stiffness map was refused.
#[derive(Debug, Error, PartialEq)]
pub enum MapError {
    /// The file is not TOML of the map's form; the parser's message.
    #[error("stiffness map: {0}")]
    Toml(String),
    /// A stiffness outside what the connector's bumper can give.
    #[error("{what}: {reason}")]
    Stiffness {
        /// Which stiffness: `uniform` or the connection's ends.
        what: String,
        /// Why (not a `#[source]`: the message carries it, for replies that send only one).
        reason: BumperError,
    },
    /// Neither a uniform stiffness nor a connection.
    #[error("the map sets no stiffness: give `uniform` or at least one `[[connection]]`")]
    Empty,
    /// A connection between boats that are not docked to each other now.
    #[error("connection {male} -> {female} is not docked now: its winch is unknown")]
    NotDocked {
        /// The boat whose hooks hold the joint.
        male: u32,
        /// The boat whose loop is held.
        female: u32,
    },
    /// A connection given twice.
    #[error("connection {male} -> {female} is listed twice")]
    Duplicate {
        /// The boat whose hooks hold the joint.
        male: u32,
        /// The boat whose loop is held.
        female: u32,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MapFile {
    uniform: Option<f64>,
    #[serde(default)]
    connection: Vec<ConnectionEntry>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ConnectionEntry {
    male: u32,
    female: u32,
    roll_nm_rad: f64,
}

/// The winch tension fraction that gives a brick joint `roll_nm_rad` at pool scale.
pub fn tension_for(roll_nm_rad: f64) -> Result<f64, BumperError> {
    Scale::Pool.tension_for_roll_per_joint(roll_nm_rad)
}

/// Checks every stiffness of `command` is within the connector's range.
pub fn validate(command: &StiffnessCommand) -> Result<(), MapError> {
    if command.uniform.is_none() && command.connections.is_empty() {
        return Err(MapError::Empty);
    }
    if let Some(uniform) = command.uniform {
        tension_for(uniform).map_err(|reason| MapError::Stiffness {
            what: "uniform".into(),
            reason,
        })?;
    }
    for (k, c) in command.connections.iter().enumerate() {
        tension_for(c.roll_nm_rad).map_err(|reason| MapError::Stiffness {
            what: format!("connection {} -> {}", c.male, c.female),
            reason,
        })?;
        if command.connections[..k]
            .iter()
            .any(|o| (o.male, o.female) == (c.male, c.female))
        {
            return Err(MapError::Duplicate {
                male: c.male,
                female: c.female,
            });
        }
    }
    Ok(())
}

/// A map file's text as a checked command.
pub fn parse_map(text: &str) -> Result<StiffnessCommand, MapError> {
    let file: MapFile = toml::from_str(text).map_err(|e| MapError::Toml(e.to_string()))?;
    let command = StiffnessCommand {
        uniform: file.uniform,
        connections: file
            .connection
            .into_iter()
            .map(|c| ConnectionStiffness {
                male: c.male,
                female: c.female,
                roll_nm_rad: c.roll_nm_rad,
            })
            .collect(),
    };
    validate(&command)?;
    Ok(command)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_papers_two_kilonewton_metres_per_radian_is_full_tension_and_the_floor_is_none() {
        assert!((tension_for(2000.0).unwrap() - 1.0).abs() < 1e-9);
        let floor = Scale::Pool.roll_per_joint_at_tension(0.0).unwrap();
        assert!(tension_for(floor).unwrap().abs() < 1e-9);
        let mid = Scale::Pool.roll_per_joint_at_tension(0.4).unwrap();
        assert!((tension_for(mid).unwrap() - 0.4).abs() < 1e-9);
    }

    #[test]
    fn a_map_reads_uniform_and_per_connection_stiffness() {
        let command = parse_map(
            "uniform = 500.0\n[[connection]]\nmale = 0\nfemale = 5\nroll_nm_rad = 2000\n",
        )
        .unwrap();
        assert_eq!(command.uniform, Some(500.0));
        assert_eq!(
            command.connections,
            vec![ConnectionStiffness {
                male: 0,
                female: 5,
                roll_nm_rad: 2000.0
            }]
        );
    }

    #[test]
    fn out_of_range_malformed_or_empty_maps_are_refused_with_the_reason() {
        let too_stiff = parse_map("uniform = 5000.0\n").unwrap_err();
        assert!(
            too_stiff
                .to_string()
                .contains("outside the connector's range"),
            "{too_stiff}"
        );
        assert!(matches!(
            parse_map("uniform = -1.0\n"),
            Err(MapError::Stiffness { .. })
        ));
        assert!(matches!(
            parse_map("uniform = \"x\"\n"),
            Err(MapError::Toml(_))
        ));
        assert!(matches!(
            parse_map("unifrom = 100.0\n"),
            Err(MapError::Toml(_))
        ));
        assert_eq!(parse_map(""), Err(MapError::Empty));
        let twice = "[[connection]]\nmale = 1\nfemale = 2\nroll_nm_rad = 100\n".repeat(2);
        assert_eq!(
            parse_map(&twice),
            Err(MapError::Duplicate { male: 1, female: 2 })
        );
    }
}
