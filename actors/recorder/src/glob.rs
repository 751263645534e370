//! Topic globs: `*` matches within one `/`-separated segment, `**` across segments.

/// A pattern over topic names, e.g. `flotilla/boat/*/pose` or `flotilla/**`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicGlob {
    pattern: String,
}

/// Why a glob was refused.
#[derive(Debug, thiserror::Error)]
#[error("topic glob {pattern:?}: {reason}")]
pub struct GlobError {
    /// The glob as given.
    pub pattern: String,
    /// What is wrong with it.
    pub reason: &'static str,
}

impl TopicGlob {
    /// Parses `pattern`; an empty one, or one with `***`, is refused.
    pub fn parse(pattern: &str) -> Result<Self, GlobError> {
        let error = |reason| GlobError {
            pattern: pattern.to_owned(),
            reason,
        };
        if pattern.is_empty() {
            return Err(error("is empty"));
        }
        if pattern.contains("***") {
            return Err(error(
                "has `***`: use `*` within a segment or `**` across them",
            ));
        }
        if pattern.len() > 1024 {
            return Err(error("is longer than 1024 bytes"));
        }
        Ok(Self {
            pattern: pattern.to_owned(),
        })
    }

    /// Every topic.
    pub fn all() -> Self {
        Self {
            pattern: "**".to_owned(),
        }
    }

    /// Whether `topic` matches.
    pub fn matches(&self, topic: &str) -> bool {
        matches(self.pattern.as_bytes(), topic.as_bytes())
    }

    /// The glob as given.
    pub fn as_str(&self) -> &str {
        &self.pattern
    }
}

impl std::str::FromStr for TopicGlob {
    type Err = GlobError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::parse(s)
    }
}

/// Whether `topic` matches the glob `pattern` (same rules as [`TopicGlob`]).
pub fn glob_matches(pattern: &str, topic: &str) -> bool {
    matches(pattern.as_bytes(), topic.as_bytes())
}

fn matches(pattern: &[u8], text: &[u8]) -> bool {
    match pattern {
        [] => text.is_empty(),
        [b'*', b'*', rest @ ..] => (0..=text.len()).any(|skip| matches(rest, &text[skip..])),
        [b'*', rest @ ..] => {
            // A single star never crosses a separator.
            let segment = text.iter().position(|&c| c == b'/').unwrap_or(text.len());
            (0..=segment).any(|skip| matches(rest, &text[skip..]))
        }
        [c, rest @ ..] => text.first() == Some(c) && matches(rest, &text[1..]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn glob(p: &str) -> TopicGlob {
        TopicGlob::parse(p).unwrap()
    }

    #[test]
    fn a_star_matches_within_one_segment_only() {
        assert!(glob("flotilla/boat/*/pose").matches("flotilla/boat/12/pose"));
        assert!(!glob("flotilla/boat/*/pose").matches("flotilla/boat/1/2/pose"));
        assert!(!glob("flotilla/*").matches("flotilla/boat/1"));
    }

    #[test]
    fn a_double_star_matches_across_segments() {
        assert!(glob("flotilla/**").matches("flotilla/boat/1/pose"));
        assert!(glob("**/pose").matches("flotilla/boat/1/pose"));
        assert!(glob("**").matches("anything/at/all"));
        assert!(!glob("flotilla/**/plan").matches("flotilla/boat/1/pose"));
    }

    #[test]
    fn a_literal_glob_matches_only_itself() {
        assert!(glob("flotilla/fleet/poses").matches("flotilla/fleet/poses"));
        assert!(!glob("flotilla/fleet/poses").matches("flotilla/fleet/poses2"));
    }

    #[test]
    fn empty_and_triple_star_globs_are_refused() {
        assert!(TopicGlob::parse("").is_err());
        assert!(TopicGlob::parse("a/***").is_err());
    }
}
