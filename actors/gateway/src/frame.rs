//! What crosses the wire: a topic's postcard bytes wrapped with their origin.

use serde::{Deserialize, Serialize};

/// One local message on the wire, with the host it came from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Frame {
    /// Wire format version; a frame of another version is dropped as malformed.
    pub version: u8,
    /// The host whose gateway sent the frame.
    pub origin_host: String,
    /// The sending gateway's count of frames sent, from 1.
    pub seq: u64,
    /// The local topic's message bytes, forwarded without decoding.
    pub payload: Vec<u8>,
}

/// The wire format version this build writes and accepts.
pub const FRAME_VERSION: u8 = 1;

/// Why received bytes are not a frame.
#[derive(Debug, thiserror::Error)]
pub enum FrameError {
    /// The bytes are not a postcard frame.
    #[error("frame does not decode: {0}")]
    Decode(#[from] postcard::Error),
    /// The frame is of another wire format version.
    #[error("frame version {0} is not {FRAME_VERSION}")]
    Version(u8),
}

impl Frame {
    /// The frame's postcard bytes.
    pub fn encode(&self) -> Result<Vec<u8>, postcard::Error> {
        postcard::to_stdvec(self)
    }

    /// The frame in `bytes`; fails if they do not decode or are of another version.
    pub fn decode(bytes: &[u8]) -> Result<Self, FrameError> {
        let frame: Frame = postcard::from_bytes(bytes)?;
        if frame.version != FRAME_VERSION {
            return Err(FrameError::Version(frame.version));
        }
        Ok(frame)
    }
}

/// The zenoh key a local topic travels under when `origin` publishes it. The key names its
/// publisher, so a router's access control can let each host put only under its own name, and a
/// receiver can hold a frame's claimed origin to the key it came on.
pub fn wire_key(origin: &str, topic: &str) -> String {
    format!("{WIRE_PREFIX}{origin}/{}", topic.trim_start_matches('/'))
}

/// The key expression that matches `topic` from every publisher.
pub fn wire_pattern(topic: &str) -> String {
    wire_key("*", topic)
}

/// The publisher a wire key names, if it is a wire key.
pub fn origin_of(key: &str) -> Option<&str> {
    key.strip_prefix(WIRE_PREFIX)
        .and_then(|rest| rest.split_once('/'))
        .map(|(origin, _)| origin)
}

const WIRE_PREFIX: &str = "flotilla/from/";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_round_trips() {
        let frame = Frame {
            version: FRAME_VERSION,
            origin_host: "boat-7".into(),
            seq: 9,
            payload: vec![1, 2, 3],
        };
        assert_eq!(Frame::decode(&frame.encode().unwrap()).unwrap(), frame);
    }

    #[test]
    fn garbage_and_truncated_frames_are_errors_not_panics() {
        let frame = Frame {
            version: FRAME_VERSION,
            origin_host: "h".into(),
            seq: 1,
            payload: vec![7; 40],
        };
        let bytes = frame.encode().unwrap();
        for cut in 0..bytes.len() {
            assert!(Frame::decode(&bytes[..cut]).is_err(), "truncated at {cut}");
        }
        assert!(Frame::decode(&[0xff; 16]).is_err());
    }

    #[test]
    fn a_wire_key_names_its_publisher_and_the_pattern_matches_every_publisher() {
        let key = wire_key("boat-7", "/flotilla/boat/7/pose");
        assert_eq!(key, "flotilla/from/boat-7/flotilla/boat/7/pose");
        assert_eq!(origin_of(&key), Some("boat-7"));
        assert_eq!(
            wire_pattern("flotilla/boat/7/pose"),
            "flotilla/from/*/flotilla/boat/7/pose"
        );
        assert_eq!(origin_of("flotilla/topic/x"), None);
    }

    #[test]
    fn frame_of_another_version_is_rejected() {
        let frame = Frame {
            version: 9,
            origin_host: "h".into(),
            seq: 1,
            payload: vec![],
        };
        assert!(matches!(
            Frame::decode(&frame.encode().unwrap()),
            Err(FrameError::Version(9))
        ));
    }
}
