//! Topic declarations: every topic's name pattern, limits and first segment size, written once,
//! so that the actors that open a topic, the gateway that bridges it and the manifest loader that
//! checks a bridge all agree on them.

use std::fmt::Display;

use crate::link_class::LinkClass;
use crate::topic::{EncodedTopic, TopicLimits};

/// The stand-in for one path segment in a pattern (a boat's or a camera's id).
pub const ANY_SEGMENT: &str = "{}";

/// One topic as every process declares it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicDeclaration {
    /// The topic's name; a segment `{}` stands for any one segment (`flotilla/boat/{}/plan`).
    pub pattern: &'static str,
    /// The limits its service is opened with.
    pub limits: TopicLimits,
    /// Largest encoded message its publishers size their first segment for (bytes).
    pub initial_max_len: usize,
    /// How it crosses a link between hosts.
    pub link: LinkClass,
    /// The least rate its publishers keep in real time (Hz), when it is a stream; 0 for topics
    /// that carry events. A dashboard warns of a stream below it.
    pub min_rate_hz: u32,
}

impl TopicDeclaration {
    /// A topic named `pattern` opened with `limits`, publishers sized for `initial_max_len`,
    /// crossing links in the class its limits give ([`LinkClass::of`]).
    pub const fn new(pattern: &'static str, limits: TopicLimits, initial_max_len: usize) -> Self {
        Self {
            pattern,
            limits,
            initial_max_len,
            link: LinkClass::of(limits),
            min_rate_hz: 0,
        }
    }

    /// The same topic, a stream whose publishers keep at least `hz` in real time.
    pub const fn at_least_hz(self, hz: u32) -> Self {
        Self {
            min_rate_hz: hz,
            ..self
        }
    }

    /// The same topic crossing links in `class`: a boat's own commands keep only their newest
    /// locally (state limits) but must not wait behind state on the WiFi.
    pub const fn crossing_as(self, class: LinkClass) -> Self {
        Self {
            link: class,
            ..self
        }
    }

    /// Whether `name` is this topic (or one of its instances, for a pattern with `{}`).
    pub fn matches(&self, name: &str) -> bool {
        let mut given = name.split('/');
        let mut declared = self.pattern.split('/');
        loop {
            match (given.next(), declared.next()) {
                (None, None) => return true,
                (Some(g), Some(ANY_SEGMENT)) if !g.is_empty() => {}
                (Some(g), Some(d)) if g == d => {}
                _ => return false,
            }
        }
    }

    /// The topic's name with every `{}` replaced by `id`.
    pub fn name_for(&self, id: impl Display) -> String {
        self.pattern.replace(ANY_SEGMENT, &id.to_string())
    }

    /// The encoded topic of a pattern without `{}`.
    pub fn encoded<M>(&self) -> EncodedTopic<M> {
        EncodedTopic::new(self.pattern, self.limits, self.initial_max_len)
    }

    /// The encoded topic of this pattern's instance for `id`.
    pub fn encoded_for<M>(&self, id: impl Display) -> EncodedTopic<M> {
        EncodedTopic::new(self.name_for(id), self.limits, self.initial_max_len)
    }
}

/// The declaration among `declarations` that `name` is an instance of.
pub fn declaration_of<'a>(
    declarations: &'a [TopicDeclaration],
    name: &str,
) -> Option<&'a TopicDeclaration> {
    declarations.iter().find(|d| d.matches(name))
}

#[cfg(test)]
mod tests {
    use super::*;

    const PLAN: TopicDeclaration =
        TopicDeclaration::new("flotilla/boat/{}/plan", TopicLimits::STATE, 1024);

    #[test]
    fn a_pattern_matches_its_instances_and_nothing_else() {
        assert!(PLAN.matches("flotilla/boat/3/plan"));
        assert!(!PLAN.matches("flotilla/boat//plan"));
        assert!(!PLAN.matches("flotilla/boat/3/plan/extra"));
        assert!(!PLAN.matches("flotilla/boat/3"));
        assert!(!PLAN.matches("flotilla/boat/3/pose"));
        assert_eq!(PLAN.name_for(12), "flotilla/boat/12/plan");
    }

    #[test]
    fn a_topic_is_found_by_the_declaration_it_instantiates() {
        let fixed = TopicDeclaration::new("flotilla/fleet/plans", TopicLimits::COMMANDS, 64);
        let all = [fixed, PLAN];
        assert_eq!(declaration_of(&all, "flotilla/fleet/plans"), Some(&fixed));
        assert_eq!(declaration_of(&all, "flotilla/boat/0/plan"), Some(&PLAN));
        assert_eq!(declaration_of(&all, "user/topic"), None);
    }
}
