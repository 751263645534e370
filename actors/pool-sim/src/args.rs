//! Command-line values of the pool and the cameras: poses, rectangles and occlusions written as
//! comma-separated numbers.

use flotilla_model::{Pose2, Rect};
use flotilla_physics::camera::Occlusion;
use thiserror::Error;

/// Why a command-line value is not the numbers it should be.
#[derive(Debug, Error, PartialEq)]
pub enum ParseArgError {
    /// The value does not have the number of fields it should.
    #[error("`{text}`: expected {expected} comma-separated numbers")]
    Count {
        /// The value given.
        text: String,
        /// How many numbers it should have.
        expected: usize,
    },
    /// A field is not a finite number.
    #[error("`{text}`: `{field}` is not a finite number")]
    Number {
        /// The value given.
        text: String,
        /// The field that is not a number.
        field: String,
    },
    /// A rectangle has no area.
    #[error("`{text}`: width and height must be positive")]
    Empty {
        /// The value given.
        text: String,
    },
    /// An occlusion's time window is empty.
    #[error("`{text}`: the occlusion must end after it starts")]
    Window {
        /// The value given.
        text: String,
    },
}

fn numbers<const N: usize>(text: &str) -> Result<[f64; N], ParseArgError> {
    let fields: Vec<&str> = text.split(',').map(str::trim).collect();
    if fields.len() != N {
        return Err(ParseArgError::Count {
            text: text.to_owned(),
            expected: N,
        });
    }
    let mut values = [0.0; N];
    for (value, field) in values.iter_mut().zip(fields) {
        *value = field
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| ParseArgError::Number {
                text: text.to_owned(),
                field: field.to_owned(),
            })?;
    }
    Ok(values)
}

/// `x,y,heading` in metres and radians.
pub fn parse_pose(text: &str) -> Result<Pose2, ParseArgError> {
    let [x, y, heading] = numbers::<3>(text)?;
    Ok(Pose2::new(x, y, heading))
}

/// `centre_x,centre_y,width,height` in metres (an axis-aligned rectangle).
pub fn parse_rect(text: &str) -> Result<Rect, ParseArgError> {
    let [x, y, width, height] = numbers::<4>(text)?;
    if width <= 0.0 || height <= 0.0 {
        return Err(ParseArgError::Empty {
            text: text.to_owned(),
        });
    }
    Ok(Rect::centred(x, y, width, height))
}

/// `centre_x,centre_y,width,height,from_s,to_s`: a world rectangle the cameras do not see into
/// from pool time `from_s` until `to_s`.
pub fn parse_occlusion(text: &str) -> Result<Occlusion, ParseArgError> {
    let [x, y, width, height, start_s, end_s] = numbers::<6>(text)?;
    if width <= 0.0 || height <= 0.0 {
        return Err(ParseArgError::Empty {
            text: text.to_owned(),
        });
    }
    if end_s <= start_s {
        return Err(ParseArgError::Window {
            text: text.to_owned(),
        });
    }
    Ok(Occlusion {
        region: Rect::centred(x, y, width, height),
        start_s,
        end_s,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pose_reads_as_x_y_heading() {
        assert_eq!(
            parse_pose("-5.5, 1.25,0.3"),
            Ok(Pose2::new(-5.5, 1.25, 0.3))
        );
    }

    #[test]
    fn a_rect_reads_as_centre_and_size() {
        let rect = parse_rect("1,2,4,2").unwrap();
        assert_eq!(
            (rect.min_x, rect.min_y, rect.max_x, rect.max_y),
            (-1.0, 1.0, 3.0, 3.0)
        );
    }

    #[test]
    fn an_occlusion_reads_as_a_rect_and_its_window() {
        let occlusion = parse_occlusion("-2,0.5,1,1,10,30").unwrap();
        assert_eq!(occlusion.region, Rect::centred(-2.0, 0.5, 1.0, 1.0));
        assert_eq!((occlusion.start_s, occlusion.end_s), (10.0, 30.0));
    }

    #[test]
    fn malformed_values_are_rejected_with_what_was_wrong() {
        assert!(matches!(
            parse_occlusion("0,0,1,1,5"),
            Err(ParseArgError::Count { expected: 6, .. })
        ));
        assert!(matches!(
            parse_occlusion("0,0,1,1,5,5"),
            Err(ParseArgError::Window { .. })
        ));
        assert!(matches!(
            parse_occlusion("0,0,-1,1,0,5"),
            Err(ParseArgError::Empty { .. })
        ));
        assert_eq!(
            parse_pose("1,2"),
            Err(ParseArgError::Count {
                text: "1,2".into(),
                expected: 3
            })
        );
        assert!(
            matches!(parse_pose("1,x,2"), Err(ParseArgError::Number { field, .. }) if field == "x")
        );
        assert!(matches!(
            parse_pose("1,inf,2"),
            Err(ParseArgError::Number { .. })
        ));
        assert!(matches!(
            parse_rect("0,0,0,1"),
            Err(ParseArgError::Empty { .. })
        ));
    }
}
