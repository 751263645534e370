//! What the dashboard knows of the fleet: the latest tree and statistics report of every host
//! and actor, the pool's truth and the sensed poses, the clocks and a log tail. Collectors feed
//! it; [`Fleet::snapshot`] turns it into the JSON the API serves and the page draws. Only the
//! latest value per key is kept, so nothing here grows with time (the log tail is bounded).

use std::collections::{BTreeMap, VecDeque};
use std::time::{Duration, Instant};

use flotilla_messages::topics::DECLARATIONS;
use flotilla_runtime::restart_storm::{RestartWindow, STORM_WINDOW};
use flotilla_runtime::telemetry::LogRecord;
use flotilla_runtime::topic_stats::{Direction, StatsReport};
use flotilla_runtime::tree_telemetry::TreeReport;
use flotilla_transports::declaration_of;
use serde_json::{json, Value};

/// Log records the tail keeps.
const LOG_TAIL: usize = 200;
/// A topic without a new report for this long is stale (a health banner).
pub const STALE_AFTER: Duration = Duration::from_secs(3);
/// An actor's statistics older than this no longer count (it died or was restarted).
const FORGET_AFTER: Duration = Duration::from_secs(10);
/// A clock bound past this is a warning.
pub const CLOCK_BOUND_WARN_NS: u64 = 5_000_000;
/// A site is filled when a hull is this close to it (m), as the sim judges.
const SITE_TOLERANCE_M: f64 = 0.05;
/// A stream is judged against its declared rate only once its publishers have reported this
/// long (their rates are averaged over 5 s).
pub const RATE_GRACE: Duration = Duration::from_secs(10);
/// The pool's speed (simulated seconds per wall second) is taken over this much wall time.
const SPEED_WINDOW: Duration = Duration::from_secs(10);

/// A pose on the map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapPose {
    /// East (m).
    pub x: f64,
    /// North (m).
    pub y: f64,
    /// Heading (rad, counter-clockwise from east).
    pub heading: f64,
}

/// A host's clock model, as its shared memory shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct ClockView {
    /// Whether the model is synced.
    pub synced: bool,
    /// Local minus fleet time (ns).
    pub offset_ns: i64,
    /// Drift against fleet time (ppm).
    pub drift_ppm: f64,
    /// Error bound (ns).
    pub bound_ns: u64,
}

#[derive(Debug)]
struct HostEntry {
    tree: TreeReport,
    received: Instant,
    /// The tree's restarts in the storm rule's window.
    restarts: RestartWindow,
    clock: Option<ClockView>,
}

/// The dashboard's view of the fleet.
#[derive(Debug)]
pub struct Fleet {
    started: Instant,
    hosts: BTreeMap<String, HostEntry>,
    /// Each actor's latest statistics, when they came and since when it has been reporting.
    stats: BTreeMap<(String, String), (StatsReport, Instant, Instant)>,
    logs: VecDeque<LogRecord>,
    truth: BTreeMap<u32, MapPose>,
    sensed: BTreeMap<u32, MapPose>,
    modules: Vec<MapPose>,
    sim_time_s: Option<f64>,
    /// Recent (wall time, pool time) pairs, for the pool's speed.
    sim_clock: VecDeque<(Instant, f64)>,
    sites: Vec<(f64, f64)>,
    pool: Option<[f64; 4]>,
    /// Malformed telemetry messages seen (dropped).
    malformed: u64,
}

impl Default for Fleet {
    fn default() -> Self {
        Self::new()
    }
}

impl Fleet {
    /// An empty view.
    pub fn new() -> Self {
        Self {
            started: Instant::now(),
            hosts: BTreeMap::new(),
            stats: BTreeMap::new(),
            logs: VecDeque::new(),
            truth: BTreeMap::new(),
            sensed: BTreeMap::new(),
            modules: Vec::new(),
            sim_time_s: None,
            sim_clock: VecDeque::new(),
            sites: Vec::new(),
            pool: None,
            malformed: 0,
        }
    }

    /// The pool's walls `[min_x, min_y, max_x, max_y]` and the structure's sites, for the map.
    pub fn set_map(&mut self, pool: [f64; 4], sites: Vec<(f64, f64)>) {
        self.pool = Some(pool);
        self.sites = sites;
    }

    /// A host's supervision tree report.
    pub fn tree(&mut self, report: TreeReport) {
        let now = Instant::now();
        let entry = self
            .hosts
            .entry(report.host.clone())
            .or_insert_with(|| HostEntry {
                tree: report.clone(),
                received: now,
                restarts: RestartWindow::default(),
                clock: None,
            });
        entry.restarts.observe(&report, now);
        entry.tree = report;
        entry.received = now;
    }

    /// A host's clock model.
    pub fn clock(&mut self, host: &str, clock: Option<ClockView>) {
        if let Some(entry) = self.hosts.get_mut(host) {
            entry.clock = clock;
        }
    }

    /// An actor's statistics report.
    pub fn stats(&mut self, report: StatsReport) {
        let now = Instant::now();
        let key = (report.host.clone(), report.actor.clone());
        // An actor silent past the forgetting age (restarted, or back after a partition) reports
        // anew.
        let since = match self.stats.get(&key) {
            Some((_, received, since)) if now.duration_since(*received) <= FORGET_AFTER => *since,
            _ => now,
        };
        self.stats.insert(key, (report, now, since));
    }

    /// A log record for the tail.
    pub fn log(&mut self, record: LogRecord) {
        if self.logs.len() == LOG_TAIL {
            self.logs.pop_front();
        }
        self.logs.push_back(record);
    }

    /// A telemetry message that did not decode.
    pub fn malformed(&mut self) {
        self.malformed += 1;
    }

    /// The pool's truth (simulation only).
    pub fn truth(&mut self, time_s: f64, boats: impl IntoIterator<Item = (u32, MapPose)>) {
        let now = Instant::now();
        self.sim_time_s = Some(time_s);
        self.sim_clock.push_back((now, time_s));
        while self
            .sim_clock
            .front()
            .is_some_and(|&(at, _)| now.duration_since(at) > SPEED_WINDOW)
        {
            self.sim_clock.pop_front();
        }
        self.truth = boats.into_iter().collect();
    }

    /// Passive modules in the pool (simulation only).
    pub fn modules(&mut self, modules: Vec<MapPose>) {
        self.modules = modules;
    }

    /// The localizer's poses.
    pub fn sensed(&mut self, boats: impl IntoIterator<Item = (u32, MapPose)>) {
        self.sensed = boats.into_iter().collect();
    }

    /// Every host with its actors.
    pub fn hosts_json(&self) -> Value {
        let now = Instant::now();
        Value::Array(
            self.hosts
                .iter()
                .map(|(name, entry)| {
                    let actors: Vec<Value> = entry
                        .tree
                        .nodes
                        .iter()
                        .map(|node| {
                            json!({
                                "name": node.name,
                                "path": node.path,
                                "supervisor": node.supervisor,
                                "state": node.state,
                                "pid": node.pid,
                                "restarts": node.restarts,
                                "uptime_s": node.uptime_s,
                                "last_exit": node.last_exit,
                            })
                        })
                        .collect();
                    json!({
                        "name": name,
                        "prefix": entry.tree.prefix,
                        "report_age_s": now.duration_since(entry.received).as_secs_f64(),
                        "restarts_in_window": entry.restarts.len(),
                        "last_event": entry.tree.event.as_ref().map(|e| json!({
                            "kind": e.kind, "name": e.name, "pid": e.pid, "reason": e.reason,
                        })),
                        "actors": actors,
                    })
                })
                .collect(),
        )
    }

    /// Every topic of every host, its rate and latency measured by its own actors.
    pub fn topics_json(&self) -> Value {
        #[derive(Default)]
        struct Sum {
            pub_rate: f64,
            sub_rate: f64,
            pub_bytes: u64,
            sub_bytes: u64,
            bytes_per_s: f64,
            messages: u64,
            drops: u64,
            p50: Option<u64>,
            p99: Option<u64>,
            publishers: Vec<String>,
            subscribers: Vec<String>,
            age: Duration,
            /// How long its newest publisher has been reporting.
            reporting: Option<Duration>,
        }
        let now = Instant::now();
        let mut topics: BTreeMap<(String, String), Sum> = BTreeMap::new();
        for ((host, actor), (report, received, since)) in &self.stats {
            let age = now.duration_since(*received);
            if age > FORGET_AFTER {
                continue;
            }
            for stat in &report.topics {
                let sum = topics
                    .entry((host.clone(), stat.topic.clone()))
                    .or_insert_with(|| Sum {
                        age,
                        ..Sum::default()
                    });
                sum.age = sum.age.min(age);
                match stat.direction {
                    Direction::Publish => {
                        sum.pub_rate += stat.rate_hz;
                        sum.pub_bytes += stat.bytes;
                        sum.bytes_per_s += stat.bytes_per_s;
                        sum.messages += stat.messages;
                        sum.publishers.push(actor.clone());
                        let reporting = now.duration_since(*since);
                        sum.reporting = Some(sum.reporting.map_or(reporting, |r| r.min(reporting)));
                    }
                    Direction::Subscribe => {
                        sum.sub_rate = sum.sub_rate.max(stat.rate_hz);
                        sum.sub_bytes = sum.sub_bytes.max(stat.bytes);
                        sum.drops += stat.drops;
                        sum.p50 = sum.p50.max(stat.p50_latency_us);
                        sum.p99 = sum.p99.max(stat.p99_latency_us);
                        sum.subscribers.push(actor.clone());
                    }
                }
            }
        }
        Value::Array(
            topics
                .into_iter()
                .map(|((host, name), sum)| {
                    let published = !sum.publishers.is_empty();
                    let min_rate_hz =
                        declaration_of(DECLARATIONS, &name).map_or(0, |d| d.min_rate_hz);
                    json!({
                        "min_rate_hz": min_rate_hz,
                        "reporting_s": sum.reporting.map(|r| r.as_secs_f64()),
                        "name": name,
                        "host": host,
                        "rate_hz": if published { sum.pub_rate } else { sum.sub_rate },
                        "p50_latency_us": sum.p50,
                        "p99_latency_us": sum.p99,
                        "drops": sum.drops,
                        "bytes": if published { sum.pub_bytes } else { sum.sub_bytes },
                        "bytes_per_s": sum.bytes_per_s,
                        "messages": sum.messages,
                        "publishers": sum.publishers,
                        "subscribers": sum.subscribers,
                        "age_s": sum.age.as_secs_f64(),
                    })
                })
                .collect(),
        )
    }

    fn clocks_json(&self) -> Value {
        Value::Array(
            self.hosts
                .iter()
                .map(|(host, entry)| match &entry.clock {
                    Some(c) => json!({
                        "host": host, "synced": c.synced, "offset_ns": c.offset_ns,
                        "drift_ppm": c.drift_ppm,
                        "bound_ns": c.synced.then_some(c.bound_ns),
                    }),
                    None => json!({"host": host, "synced": false}),
                })
                .collect(),
        )
    }

    fn boats_json(&self) -> Value {
        let pose = |p: &MapPose| json!({"x": p.x, "y": p.y, "heading": p.heading});
        let ids: std::collections::BTreeSet<u32> = self
            .truth
            .keys()
            .chain(self.sensed.keys())
            .copied()
            .collect();
        Value::Array(
            ids.into_iter()
                .map(|id| {
                    json!({
                        "id": id,
                        "truth": self.truth.get(&id).map(pose),
                        "sensed": self.sensed.get(&id).map(pose),
                    })
                })
                .collect(),
        )
    }

    fn sites_json(&self) -> Value {
        let hulls: Vec<&MapPose> = self.truth.values().chain(&self.modules).collect();
        Value::Array(
            self.sites
                .iter()
                .enumerate()
                .map(|(id, &(x, y))| {
                    let filled = hulls
                        .iter()
                        .any(|h| (h.x - x).hypot(h.y - y) <= SITE_TOLERANCE_M);
                    json!({"id": id, "x": x, "y": y, "state": if filled { "filled" } else { "open" }})
                })
                .collect(),
        )
    }

    /// The health rules that hold now, each a banner.
    pub fn health(&self) -> Vec<Value> {
        let mut banners = Vec::new();
        for (host, entry) in &self.hosts {
            if entry.restarts.is_storm() {
                banners.push(json!({
                    "rule": "restart_storm", "level": "error", "host": host,
                    "message": format!("restart storm on {host}: {} restarts in {} s",
                        entry.restarts.len(), STORM_WINDOW.as_secs()),
                }));
            }
            if entry.received.elapsed() > STALE_AFTER {
                banners.push(json!({
                    "rule": "host_silent", "level": "error", "host": host,
                    "message": format!("no tree report from {host} for {:.0} s", entry.received.elapsed().as_secs_f64()),
                }));
            }
            if let Some(clock) = &entry.clock {
                if clock.synced && clock.bound_ns > CLOCK_BOUND_WARN_NS {
                    banners.push(json!({
                        "rule": "clock_bound", "level": "warn", "host": host,
                        "message": format!("clock of {host}: bound {:.1} ms exceeds {:.1} ms",
                            clock.bound_ns as f64 / 1e6, CLOCK_BOUND_WARN_NS as f64 / 1e6),
                    }));
                }
            }
        }
        let speed = self.pool_speed();
        if let Value::Array(topics) = self.topics_json() {
            for topic in topics {
                let (name, host) = (
                    topic["name"].as_str().unwrap_or(""),
                    topic["host"].as_str().unwrap_or(""),
                );
                if topic["age_s"].as_f64().unwrap_or(0.0) > STALE_AFTER.as_secs_f64() {
                    banners.push(json!({
                        "rule": "stale_topic", "level": "warn", "host": host,
                        "message": format!("topic {name} on {host}: no statistics for {:.0} s",
                            topic["age_s"].as_f64().unwrap_or(0.0)),
                    }));
                    continue;
                }
                let declared = topic["min_rate_hz"].as_f64().unwrap_or(0.0);
                let judged = topic["reporting_s"]
                    .as_f64()
                    .is_some_and(|s| s >= RATE_GRACE.as_secs_f64());
                let (Some(speed), true) = (speed, judged && declared > 0.0) else {
                    continue;
                };
                let rate = topic["rate_hz"].as_f64().unwrap_or(0.0);
                if rate < declared * speed {
                    banners.push(json!({
                        "rule": "rate_below_declaration", "level": "warn", "host": host,
                        "message": format!(
                            "topic {name} on {host}: {rate:.1} Hz, below its declared {declared:.0} Hz{}",
                            if speed == 1.0 { String::new() } else { format!(" at the pool's x{speed:.2}") }),
                    }));
                }
            }
        }
        banners
    }

    /// How fast the pool runs (simulated seconds per wall second) over the last
    /// [`SPEED_WINDOW`]: 1 for a real fleet (no pool), `None` while a simulation's rate is not
    /// known yet (under 2 s of its truth seen).
    fn pool_speed(&self) -> Option<f64> {
        if self.sim_time_s.is_none() {
            return Some(1.0);
        }
        let (&(first_at, first_s), &(last_at, last_s)) =
            (self.sim_clock.front()?, self.sim_clock.back()?);
        let wall = last_at.duration_since(first_at).as_secs_f64();
        (wall >= 2.0).then(|| ((last_s - first_s) / wall).max(0.0))
    }

    /// The log tail, oldest first, of the records `filter` lets through.
    pub fn logs_json(&self, filter: &LogFilter) -> Value {
        Value::Array(
            self.logs
                .iter()
                .filter(|r| filter.admits(r))
                .map(|r| {
                    json!({
                        "host": r.host, "actor": r.actor, "level": r.level, "text": r.text,
                        "unix_ns": r.unix_ns,
                    })
                })
                .collect(),
        )
    }

    /// Everything at once: what `/api/snapshot` serves and the page's live stream carries.
    pub fn snapshot(&self) -> Value {
        json!({
            "uptime_s": self.started.elapsed().as_secs_f64(),
            "sim_time_s": self.sim_time_s,
            "hosts": self.hosts_json(),
            "topics": self.topics_json(),
            "clocks": self.clocks_json(),
            "boats": self.boats_json(),
            "modules": self.modules.iter().map(|m| json!({"x": m.x, "y": m.y, "heading": m.heading})).collect::<Vec<_>>(),
            "sites": self.sites_json(),
            "pool": self.pool.map(|[a, b, c, d]| json!({"min_x": a, "min_y": b, "max_x": c, "max_y": d})),
            "logs": self.logs_json(&LogFilter::default()),
            "health": self.health(),
            "malformed_messages": self.malformed,
        })
    }
}

/// Which log records to show: `/api/logs?host=H&actor=A&level=WARN`, and the page's filters.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Deserialize)]
pub struct LogFilter {
    /// Only this host's records.
    pub host: Option<String>,
    /// Only records of actors whose name contains this.
    pub actor: Option<String>,
    /// Only records at this level or more severe (`ERROR`, `WARN`, `INFO`, `DEBUG`, `TRACE`).
    pub level: Option<String>,
}

impl LogFilter {
    /// Whether `record` passes every filter given; an empty filter is no filter.
    pub fn admits(&self, record: &LogRecord) -> bool {
        fn given(f: &Option<String>) -> Option<&str> {
            f.as_deref().filter(|v| !v.is_empty())
        }
        given(&self.host).is_none_or(|host| record.host == host)
            && given(&self.actor).is_none_or(|actor| record.actor.contains(actor))
            && given(&self.level).is_none_or(|level| severity(&record.level) >= severity(level))
    }
}

/// A level's severity, most severe highest; an unknown level is the least severe.
fn severity(level: &str) -> u8 {
    match level.to_ascii_uppercase().as_str() {
        "ERROR" => 4,
        "WARN" => 3,
        "INFO" => 2,
        "DEBUG" => 1,
        _ => 0,
    }
}

#[cfg(test)]
mod tests {
    use flotilla_runtime::topic_stats::TopicStat;

    use flotilla_runtime::tree_telemetry::TreeNode;

    use super::*;

    fn tree(host: &str, restarts: u32) -> TreeReport {
        TreeReport {
            host: host.into(),
            prefix: host.into(),
            unix_ns: 0,
            fleet: None,
            nodes: vec![TreeNode {
                name: "ticker".into(),
                path: "root/ticker".into(),
                supervisor: false,
                state: "running".into(),
                pid: Some(7),
                restarts,
                uptime_s: Some(1.0),
                last_exit: None,
            }],
            event: None,
        }
    }

    #[test]
    fn a_snapshot_names_every_host_actor_and_topic_with_the_api_fields() {
        let mut fleet = Fleet::new();
        fleet.tree(tree("demo", 0));
        fleet.stats(StatsReport {
            host: "demo".into(),
            actor: "ticker".into(),
            pid: 7,
            unix_ns: 0,
            fleet: None,
            topics: vec![TopicStat {
                topic: "flotilla/demo/tick".into(),
                direction: Direction::Publish,
                messages: 100,
                bytes: 2400,
                drops: 0,
                rate_hz: 10.0,
                bytes_per_s: 240.0,
                p50_latency_us: None,
                p99_latency_us: None,
            }],
        });
        let snapshot = fleet.snapshot();
        assert_eq!(snapshot["hosts"][0]["name"], "demo");
        assert_eq!(snapshot["hosts"][0]["actors"][0]["name"], "ticker");
        assert_eq!(snapshot["hosts"][0]["actors"][0]["pid"], 7);
        assert_eq!(snapshot["hosts"][0]["actors"][0]["restarts"], 0);
        assert_eq!(snapshot["topics"][0]["name"], "flotilla/demo/tick");
        assert_eq!(snapshot["topics"][0]["rate_hz"], 10.0);
        assert_eq!(snapshot["topics"][0]["bytes"], 2400);
        assert!(snapshot["clocks"].is_array() && snapshot["boats"].is_array());
    }

    #[test]
    fn three_restarts_within_the_window_raise_a_restart_storm_banner() {
        let mut fleet = Fleet::new();
        fleet.tree(tree("demo", 0));
        assert!(fleet.health().is_empty());
        fleet.tree(tree("demo", 3));
        let health = fleet.health();
        assert_eq!(health.len(), 1);
        assert_eq!(health[0]["rule"], "restart_storm");
    }

    fn publishing(topic: &str, rate_hz: f64) -> StatsReport {
        StatsReport {
            host: "central".into(),
            actor: "localizer".into(),
            pid: 9,
            unix_ns: 0,
            fleet: None,
            topics: vec![TopicStat {
                topic: topic.into(),
                direction: Direction::Publish,
                messages: 1000,
                bytes: 64_000,
                drops: 0,
                rate_hz,
                bytes_per_s: rate_hz * 64.0,
                p50_latency_us: None,
                p99_latency_us: None,
            }],
        }
    }

    /// As if every actor had been reporting for longer than the grace.
    fn reporting_for_long(fleet: &mut Fleet) {
        for (_, _, since) in fleet.stats.values_mut() {
            *since -= RATE_GRACE + Duration::from_secs(1);
        }
    }

    fn rules(fleet: &Fleet) -> Vec<String> {
        fleet
            .health()
            .iter()
            .map(|b| b["rule"].as_str().unwrap_or("").to_owned())
            .collect()
    }

    #[test]
    fn a_stream_below_its_declared_rate_is_warned_of_once_it_has_reported_past_the_grace() {
        let mut fleet = Fleet::new();
        fleet.stats(publishing("flotilla/fleet/poses", 3.0));
        assert!(rules(&fleet).is_empty(), "judged before its rate settles");
        reporting_for_long(&mut fleet);
        assert_eq!(rules(&fleet), ["rate_below_declaration"]);
        let message = fleet.health()[0]["message"].to_string();
        assert!(
            message.contains("3.0 Hz, below its declared 10 Hz"),
            "{message}"
        );
        fleet.stats(publishing("flotilla/fleet/poses", 12.0));
        assert!(rules(&fleet).is_empty());
    }

    #[test]
    fn a_topic_without_a_declared_rate_is_never_judged_by_it() {
        let mut fleet = Fleet::new();
        fleet.stats(publishing("flotilla/fleet/plans", 0.2));
        fleet.stats(publishing("user/undeclared", 0.1));
        reporting_for_long(&mut fleet);
        assert!(rules(&fleet).is_empty());
    }

    #[test]
    fn a_slow_simulation_scales_the_declared_rate_by_the_pools_speed() {
        let mut fleet = Fleet::new();
        fleet.truth(0.0, []);
        fleet.stats(publishing("flotilla/boat/3/pose", 3.0));
        reporting_for_long(&mut fleet);
        assert!(
            rules(&fleet).is_empty(),
            "the pool's speed is not known yet"
        );
        // The pool ran 1 s in the last 4 s of wall time: x0.25, so 2.5 Hz is the least.
        let now = Instant::now();
        fleet.sim_clock = VecDeque::from([(now - Duration::from_secs(4), 0.0), (now, 1.0)]);
        assert!(rules(&fleet).is_empty(), "3 Hz at x0.25");
        fleet.stats(publishing("flotilla/boat/3/pose", 2.0));
        assert_eq!(rules(&fleet), ["rate_below_declaration"]);
        assert!(fleet.health()[0]["message"].to_string().contains("x0.25"));
    }

    #[test]
    fn a_site_is_filled_when_a_true_hull_sits_on_it() {
        let mut fleet = Fleet::new();
        fleet.set_map([-3.0, -2.0, 3.0, 2.0], vec![(0.0, 0.0), (1.0, 0.0)]);
        fleet.truth(
            1.0,
            [(
                0,
                MapPose {
                    x: 0.01,
                    y: 0.0,
                    heading: 0.0,
                },
            )],
        );
        let snapshot = fleet.snapshot();
        assert_eq!(snapshot["sites"][0]["state"], "filled");
        assert_eq!(snapshot["sites"][1]["state"], "open");
        assert_eq!(snapshot["boats"][0]["truth"]["x"], 0.01);
    }

    fn record(host: &str, actor: &str, level: &str) -> LogRecord {
        LogRecord {
            host: host.into(),
            actor: actor.into(),
            level: level.into(),
            target: "flotilla::test".into(),
            text: format!("{actor} says {level}"),
            unix_ns: 0,
            fleet: None,
        }
    }

    #[test]
    fn the_log_tail_is_filtered_by_host_actor_and_least_level() {
        let mut fleet = Fleet::new();
        for (host, actor, level) in [
            ("central", "coordinator", "INFO"),
            ("central", "camera-1", "WARN"),
            ("boat-0", "boat-0", "ERROR"),
            ("boat-0", "gateway", "DEBUG"),
        ] {
            fleet.log(record(host, actor, level));
        }
        let shown = |filter: LogFilter| -> Vec<String> {
            fleet
                .logs_json(&filter)
                .as_array()
                .unwrap()
                .iter()
                .map(|r| r["actor"].as_str().unwrap().to_owned())
                .collect()
        };
        assert_eq!(shown(LogFilter::default()).len(), 4);
        let only = |host: &str, actor: &str, level: &str| LogFilter {
            host: Some(host.into()),
            actor: Some(actor.into()),
            level: Some(level.into()),
        };
        assert_eq!(shown(only("central", "", "")), ["coordinator", "camera-1"]);
        assert_eq!(shown(only("", "camera", "")), ["camera-1"]);
        assert_eq!(shown(only("", "", "warn")), ["camera-1", "boat-0"]);
        assert_eq!(shown(only("boat-0", "", "INFO")), ["boat-0"]);
    }
}
