//! `replay --diff`: what the live actors publish while a recording is replayed into their host,
//! compared with what the recording says they published, to the first divergence.
//!
//! Messages are paired by their own time when they carry one (a top-level `time_s`, as poses
//! and frames do: the replayed inputs keep their times, so an actor's answer to the same input
//! has the same time), else by order from the replay's first message. Numbers match within an
//! absolute tolerance; everything else must be equal.

use std::collections::BTreeMap;

use serde::Serialize;
use serde_json::Value;

use crate::glob::TopicGlob;

/// The top-level field messages are paired by, when they have it.
pub const KEY_FIELD: &str = "time_s";
/// Two keys this close are the same time (they are copied, not computed).
const SAME_KEY: f64 = 1e-9;

/// What to compare.
#[derive(Debug, Clone)]
pub struct DiffConfig {
    /// The topics the live actors publish that are compared (none of them replayed).
    pub globs: Vec<TopicGlob>,
    /// Numbers within this of each other match.
    pub tolerance: f64,
    /// Fields, by name at any depth, that are not compared (`velocity`: a filter's derivative
    /// settles slower than its pose).
    pub ignore: Vec<String>,
    /// Live messages that arrive in the replay's first this-many recorded seconds are not
    /// compared (a filter settling from its own start).
    pub after_s: f64,
    /// How long to go on listening after the last replayed message (wall seconds).
    pub grace_s: f64,
}

/// Where a live message first differs from its recorded one.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Divergence {
    /// The topic.
    pub topic: String,
    /// The message's pairing: `time_s=...` or `#n` (order).
    pub at: String,
    /// The JSON path of the first difference (`poses[1].x`).
    pub path: String,
    /// The recorded value there.
    pub recorded: Value,
    /// The live value there.
    pub live: Value,
}

/// What `--diff` found.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct DiffReport {
    /// Live messages compared with a recorded one, per topic.
    pub compared: BTreeMap<String, u64>,
    /// Live messages with no recorded counterpart (a time the recording does not have).
    pub unmatched: u64,
    /// Live messages skipped by `after_s`.
    pub skipped: u64,
    /// The largest difference between two numbers among the messages compared.
    pub worst_abs: f64,
    /// The first live message that differed, if one did.
    pub first_divergence: Option<Divergence>,
}

impl DiffReport {
    /// Messages compared on every topic.
    pub fn total_compared(&self) -> u64 {
        self.compared.values().sum()
    }
}

#[derive(Debug, Default)]
struct TopicTable {
    /// Recorded messages by key, when they have one.
    by_key: Vec<(f64, Value)>,
    /// Recorded messages in order, from the replay's first message on.
    in_order: Vec<Value>,
    /// Live messages seen, for pairing by order.
    live_seen: usize,
}

/// The recorded side of a diff and the comparison of each live message as it comes.
#[derive(Debug)]
pub struct Differ {
    config: DiffConfig,
    tables: BTreeMap<String, TopicTable>,
    report: DiffReport,
}

impl Differ {
    /// A diff of the topics `config` names, nothing recorded yet.
    pub fn new(config: DiffConfig) -> Self {
        Self {
            config,
            tables: BTreeMap::new(),
            report: DiffReport::default(),
        }
    }

    /// Whether `topic` is one to compare.
    pub fn compares(&self, topic: &str) -> bool {
        self.config.globs.iter().any(|g| g.matches(topic))
    }

    /// A recorded message of a compared topic, in the file's order; `replay_started`: whether
    /// the replay's first message came before it (messages paired by order count from there).
    pub fn recorded(&mut self, topic: &str, message: Value, replay_started: bool) {
        let table = self.tables.entry(topic.to_owned()).or_default();
        match key_of(&message) {
            Some(key) => table.by_key.push((key, message)),
            None if replay_started => table.in_order.push(message),
            None => {}
        }
    }

    /// The topics recorded for comparison.
    pub fn topics(&self) -> impl Iterator<Item = &str> {
        self.tables.keys().map(String::as_str)
    }

    /// A live message on `topic`, `replay_s` recorded seconds into the replay.
    pub fn live(&mut self, topic: &str, message: &Value, replay_s: f64) {
        if replay_s < self.config.after_s {
            self.report.skipped += 1;
            if let Some(table) = self.tables.get_mut(topic) {
                table.live_seen += usize::from(key_of(message).is_none());
            }
            return;
        }
        let Some(table) = self.tables.get_mut(topic) else {
            self.report.unmatched += 1;
            return;
        };
        let (at, recorded) = match key_of(message) {
            Some(key) => {
                let found = table
                    .by_key
                    .binary_search_by(|(k, _)| k.total_cmp(&key))
                    .ok()
                    .or_else(|| {
                        // Equal within rounding: the nearest neighbour of the insertion point.
                        let i = table.by_key.partition_point(|(k, _)| *k < key);
                        [i.wrapping_sub(1), i].into_iter().find(|&j| {
                            table
                                .by_key
                                .get(j)
                                .is_some_and(|(k, _)| (k - key).abs() <= SAME_KEY)
                        })
                    });
                (
                    format!("{KEY_FIELD}={key}"),
                    found.map(|i| &table.by_key[i].1),
                )
            }
            None => {
                let n = table.live_seen;
                table.live_seen += 1;
                (format!("#{n}"), table.in_order.get(n))
            }
        };
        let Some(recorded) = recorded else {
            self.report.unmatched += 1;
            return;
        };
        *self.report.compared.entry(topic.to_owned()).or_insert(0) += 1;
        let mut worst = self.report.worst_abs;
        let rule = Rule {
            tolerance: self.config.tolerance,
            ignore: &self.config.ignore,
        };
        let mismatch = rule.compare(recorded, message, "", &mut worst);
        self.report.worst_abs = worst;
        if let (Some((path, recorded, live)), None) = (mismatch, &self.report.first_divergence) {
            self.report.first_divergence = Some(Divergence {
                topic: topic.to_owned(),
                at,
                path,
                recorded,
                live,
            });
        }
    }

    /// Sorts the recorded messages for pairing; call once the file is read.
    pub fn seal(&mut self) {
        for table in self.tables.values_mut() {
            table.by_key.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
    }

    /// What was found.
    pub fn report(&self) -> &DiffReport {
        &self.report
    }

    /// How long to listen after the last replayed message, in wall seconds.
    pub fn grace_s(&self) -> f64 {
        self.config.grace_s
    }
}

fn key_of(message: &Value) -> Option<f64> {
    message.get(KEY_FIELD).and_then(Value::as_f64)
}

/// How two messages are compared.
#[derive(Debug, Clone, Copy)]
pub struct Rule<'a> {
    /// Numbers within this of each other match.
    pub tolerance: f64,
    /// Object fields, by name, that are not compared.
    pub ignore: &'a [String],
}

impl Rule<'_> {
    /// The first place `live` differs from `recorded` (path, recorded value, live value),
    /// keeping the largest difference between two numbers in `worst`.
    pub fn compare(
        &self,
        recorded: &Value,
        live: &Value,
        path: &str,
        worst: &mut f64,
    ) -> Option<(String, Value, Value)> {
        let differ = || Some((display(path), recorded.clone(), live.clone()));
        match (recorded, live) {
            (Value::Number(a), Value::Number(b)) => {
                let (a, b) = (
                    a.as_f64().unwrap_or(f64::NAN),
                    b.as_f64().unwrap_or(f64::NAN),
                );
                let d = (a - b).abs();
                *worst = worst.max(d);
                // A NaN difference is a difference.
                (d.is_nan() || d > self.tolerance).then(differ).flatten()
            }
            (Value::Array(a), Value::Array(b)) => {
                if a.len() != b.len() {
                    let at = format!("{}.len()", display(path));
                    return Some((at, a.len().into(), b.len().into()));
                }
                let mut first = None;
                for (i, (x, y)) in a.iter().zip(b).enumerate() {
                    let found = self.compare(x, y, &format!("{path}[{i}]"), worst);
                    first = first.or(found);
                }
                first
            }
            (Value::Object(a), Value::Object(b)) => {
                let field = |key: &str| {
                    if path.is_empty() {
                        key.to_owned()
                    } else {
                        format!("{path}.{key}")
                    }
                };
                let compared = |key: &String| !self.ignore.contains(key);
                let mut first = None;
                for (key, x) in a.iter().filter(|(k, _)| compared(k)) {
                    let found = match b.get(key) {
                        Some(y) => self.compare(x, y, &field(key), worst),
                        None => Some((field(key), x.clone(), Value::Null)),
                    };
                    first = first.or(found);
                }
                if first.is_none() {
                    let extra = b
                        .iter()
                        .find(|(key, _)| compared(key) && !a.contains_key(*key));
                    if let Some((key, y)) = extra {
                        first = Some((field(key), Value::Null, y.clone()));
                    }
                }
                first
            }
            _ => (recorded != live).then(differ).flatten(),
        }
    }
}

fn display(path: &str) -> String {
    if path.is_empty() {
        "(the message)".to_owned()
    } else {
        path.to_owned()
    }
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    use super::*;

    fn differ(tolerance: f64, after_s: f64) -> Differ {
        Differ::new(DiffConfig {
            globs: vec![TopicGlob::parse("flotilla/fleet/**").unwrap()],
            tolerance,
            ignore: Vec::new(),
            after_s,
            grace_s: 0.0,
        })
    }

    fn compare(
        recorded: &Value,
        live: &Value,
        tolerance: f64,
        path: &str,
        worst: &mut f64,
    ) -> Option<(String, Value, Value)> {
        let rule = Rule {
            tolerance,
            ignore: &[],
        };
        rule.compare(recorded, live, path, worst)
    }

    #[test]
    fn ignored_fields_are_not_compared_at_any_depth() {
        let ignore = ["velocity".to_owned()];
        let rule = Rule {
            tolerance: 0.0,
            ignore: &ignore,
        };
        let a = json!({"poses": [{"x": 1.0, "velocity": {"yaw": 0.5}}]});
        let b = json!({"poses": [{"x": 1.0, "velocity": {"yaw": -0.5}}]});
        assert_eq!(rule.compare(&a, &b, "", &mut 0.0), None);
    }

    #[test]
    fn numbers_within_the_tolerance_match_and_the_worst_difference_is_kept() {
        let mut worst = 0.0;
        let a = json!({"poses": [{"x": 1.0, "y": 2.0}]});
        let b = json!({"poses": [{"x": 1.004, "y": 2.0}]});
        assert_eq!(compare(&a, &b, 0.01, "", &mut worst), None);
        assert!((worst - 0.004).abs() < 1e-12);
    }

    #[test]
    fn the_first_difference_is_named_by_its_path() {
        let mut worst = 0.0;
        let a = json!({"poses": [{"x": 1.0}, {"x": 5.0, "name": "a"}]});
        let b = json!({"poses": [{"x": 1.0}, {"x": 5.5, "name": "b"}]});
        let (path, recorded, live) = compare(&a, &b, 0.1, "", &mut worst).unwrap();
        assert_eq!(path, "poses[1].name");
        assert_eq!((recorded, live), (json!("a"), json!("b")));
        // Keys compare in order: `name` before `x` in serde_json's sorted map.
        let b = json!({"poses": [{"x": 1.0}, {"x": 5.5, "name": "a"}]});
        let (path, _, _) = compare(&a, &b, 0.1, "", &mut worst).unwrap();
        assert_eq!(path, "poses[1].x");
    }

    #[test]
    fn a_missing_field_a_longer_array_and_a_nan_are_differences() {
        let mut worst = 0.0;
        assert!(compare(&json!({"a": 1}), &json!({}), 1.0, "", &mut worst).is_some());
        assert!(compare(&json!({}), &json!({"a": 1}), 1.0, "", &mut worst).is_some());
        let (path, ..) = compare(&json!([1]), &json!([1, 2]), 1.0, "v", &mut worst).unwrap();
        assert_eq!(path, "v.len()");
        assert!(compare(&json!(null), &json!(1.0), 1.0, "", &mut worst).is_some());
    }

    #[test]
    fn live_messages_pair_with_the_recorded_one_of_the_same_time() {
        let mut diff = differ(0.01, 0.0);
        for t in [0.1, 0.2, 0.3] {
            diff.recorded(
                "flotilla/fleet/poses",
                json!({"time_s": t, "x": t * 10.0}),
                false,
            );
        }
        diff.seal();
        diff.live(
            "flotilla/fleet/poses",
            &json!({"time_s": 0.2, "x": 2.0}),
            1.0,
        );
        diff.live(
            "flotilla/fleet/poses",
            &json!({"time_s": 0.25, "x": 2.5}),
            1.0,
        );
        let report = diff.report();
        assert_eq!(report.total_compared(), 1);
        assert_eq!(report.unmatched, 1);
        assert_eq!(report.first_divergence, None);
        diff.live(
            "flotilla/fleet/poses",
            &json!({"time_s": 0.3, "x": 9.0}),
            1.0,
        );
        let divergence = diff.report().first_divergence.clone().unwrap();
        assert_eq!(divergence.at, "time_s=0.3");
        assert_eq!(divergence.path, "x");
    }

    #[test]
    fn messages_without_a_time_pair_by_order_and_early_ones_are_skipped() {
        let mut diff = differ(0.0, 1.0);
        // Before the replay's first message: not paired.
        diff.recorded("flotilla/fleet/plans", json!({"seq": 99}), false);
        for n in 0..3 {
            diff.recorded("flotilla/fleet/plans", json!({"seq": n}), true);
        }
        diff.seal();
        diff.live("flotilla/fleet/plans", &json!({"seq": 0}), 0.5);
        diff.live("flotilla/fleet/plans", &json!({"seq": 1}), 1.5);
        diff.live("flotilla/fleet/plans", &json!({"seq": 7}), 2.0);
        let report = diff.report();
        assert_eq!((report.skipped, report.total_compared()), (1, 2));
        let divergence = report.first_divergence.as_ref().unwrap();
        assert_eq!(
            (divergence.at.as_str(), divergence.path.as_str()),
            ("#2", "seq")
        );
    }
}
