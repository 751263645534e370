//! The launch manifests of a simulated run: one central host and one host per boat, each its own
//! iceoryx2 prefix, linked through their gateways over zenoh on loopback. The same files run under
//! `flotilla up` (central first).

use std::fmt::Write as _;

use flotilla_physics::camera::paper_rig;
use flotilla_physics::{Pose2, Rect};

use super::scenario::ActorLine;

/// Heartbeat deadline of every simulated actor: generous, as dozens of debug-built processes
/// share two cores.
const HEARTBEAT_MS: u64 = 10_000;

/// What the manifests are made from.
#[derive(Debug, Clone)]
pub struct Fleet {
    /// Prefix of this run's hosts; central is `<run>c`, boat N `<run>bN`.
    pub run: String,
    pub port: u16,
    pub speed: f64,
    pub seed: u64,
    pub calibration_error: bool,
    pub starts: Vec<Pose2>,
    pub obstacles: Vec<Rect>,
    /// Land-anchored pieces (the blueprint's fixed `##` ramps), module-sized, heading given.
    pub anchored: Vec<Pose2>,
    pub extra: Vec<ActorLine>,
}

impl Fleet {
    pub fn central_host(&self) -> String {
        format!("{}c", self.run)
    }

    pub fn boat_host(&self, boat: usize) -> String {
        format!("{}b{boat}", self.run)
    }

    fn endpoint(&self) -> String {
        format!("tcp/127.0.0.1:{}", self.port)
    }

    pub fn central_manifest(&self) -> String {
        let host = self.central_host();
        let mut toml = header(&host, "router", "listen", &self.endpoint());
        child(&mut toml, "gateway", "gateway", &[]);
        let mut pool = vec![
            "--speed".to_owned(),
            self.speed.to_string(),
            "--seed".to_owned(),
            self.seed.to_string(),
        ];
        for start in &self.starts {
            // `=` keeps a leading minus from reading as a flag.
            pool.push(format!("--boat={},{},{}", start.x, start.y, start.heading));
        }
        for r in &self.obstacles {
            pool.push(format!(
                "--obstacle={},{},{},{}",
                (r.min_x + r.max_x) / 2.0,
                (r.min_y + r.max_y) / 2.0,
                r.max_x - r.min_x,
                r.max_y - r.min_y
            ));
        }
        for piece in &self.anchored {
            pool.push(format!("--anchored={},{},{}", piece.x, piece.y, piece.heading));
        }
        child(&mut toml, "pool", "pool", &pool);
        for camera in paper_rig(false) {
            let mut args = vec![
                "--id".to_owned(),
                camera.id.to_string(),
                "--seed".to_owned(),
                self.seed.to_string(),
            ];
            if self.calibration_error {
                args.push("--calibration-error".to_owned());
            }
            child(&mut toml, &format!("camera-{}", camera.id), "camera", &args);
        }
        child(&mut toml, "localizer", "localizer", &[]);
        child(
            &mut toml,
            "distributor",
            "distributor",
            &["--boats".to_owned(), self.starts.len().to_string()],
        );
        for line in &self.extra {
            child(&mut toml, &line.name, &line.kind, &line.args);
        }
        for boat in 0..self.starts.len() {
            bridge(&mut toml, &format!("flotilla/boat/{boat}/pose"), "out");
            bridge(&mut toml, &format!("flotilla/boat/{boat}/plan"), "out");
            bridge(&mut toml, &format!("flotilla/boat/{boat}/actuation"), "in");
        }
        toml
    }

    pub fn boat_manifest(&self, boat: usize) -> String {
        let mut toml = header(&self.boat_host(boat), "client", "connect", &self.endpoint());
        child(&mut toml, "gateway", "gateway", &[]);
        child(
            &mut toml,
            "boat",
            "boat",
            &[
                "--id".to_owned(),
                boat.to_string(),
                "--speed".to_owned(),
                self.speed.to_string(),
            ],
        );
        bridge(&mut toml, &format!("flotilla/boat/{boat}/pose"), "in");
        bridge(&mut toml, &format!("flotilla/boat/{boat}/plan"), "in");
        bridge(&mut toml, &format!("flotilla/boat/{boat}/actuation"), "out");
        toml
    }
}

fn header(host: &str, role: &str, endpoints: &str, endpoint: &str) -> String {
    format!(
        "host = {host:?}\nprefix = {host:?}\n\n[link]\nrole = {role:?}\n{endpoints} = [{endpoint:?}]\n\n\
         [root]\nstrategy = \"one_for_one\"\nmax_restarts = 20\nwithin_s = 60\n"
    )
}

fn child(toml: &mut String, name: &str, kind: &str, args: &[String]) {
    let _ = write!(toml, "\n[[child]]\nname = {name:?}\nactor = {kind:?}\nargs = {args:?}\nheartbeat_ms = {HEARTBEAT_MS}\n");
}

fn bridge(toml: &mut String, topic: &str, direction: &str) {
    let _ = write!(
        toml,
        "\n[[bridge]]\ntopic = {topic:?}\ndirection = {direction:?}\n"
    );
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use flotilla_runtime::manifest::{ChildKind, Direction, Manifest};

    use super::*;

    fn fleet() -> Fleet {
        Fleet {
            run: "simtest".into(),
            port: 7999,
            speed: 2.5,
            seed: 4,
            calibration_error: true,
            starts: vec![Pose2::new(-5.0, 1.0, 0.5), Pose2::new(-4.0, -1.0, -0.5)],
            obstacles: vec![Rect::centred(0.0, 0.0, 1.0, 1.0)],
            anchored: vec![Pose2::new(3.0, 1.0, 0.0)],
            extra: vec![ActorLine {
                name: "planner".into(),
                kind: "free10-planner".into(),
                args: vec!["--boats".into(), "2".into()],
            }],
        }
    }

    #[test]
    fn the_central_manifest_runs_the_pool_cameras_localizer_distributor_and_bridges_every_boat() {
        let manifest =
            Manifest::parse(Path::new("central.toml"), &fleet().central_manifest()).unwrap();
        assert_eq!(manifest.host, "simtestc");
        let names: Vec<&str> = manifest.children.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "gateway",
                "pool",
                "camera-0",
                "camera-1",
                "camera-2",
                "camera-3",
                "localizer",
                "distributor",
                "planner"
            ]
        );
        let ChildKind::Actor(pool) = &manifest.children[1].kind else {
            panic!("pool is an actor")
        };
        assert!(
            pool.args.iter().any(|a| a == "--boat=-4,-1,-0.5"),
            "{:?}",
            pool.args
        );
        assert!(
            pool.args.iter().any(|a| a == "--obstacle=0,0,1,1"),
            "{:?}",
            pool.args
        );
        assert!(
            pool.args.iter().any(|a| a == "--anchored=3,1,0"),
            "{:?}",
            pool.args
        );
        assert_eq!(manifest.bridges.len(), 6);
        let inbound: Vec<&str> = manifest
            .bridges
            .iter()
            .filter(|b| b.direction == Direction::In)
            .map(|b| b.topic.as_str())
            .collect();
        assert_eq!(
            inbound,
            ["flotilla/boat/0/actuation", "flotilla/boat/1/actuation"]
        );
    }

    #[test]
    fn a_boat_manifest_dials_central_and_bridges_only_its_own_topics() {
        let manifest = Manifest::parse(Path::new("boat.toml"), &fleet().boat_manifest(1)).unwrap();
        assert_eq!(manifest.prefix, "simtestb1");
        assert!(manifest
            .bridges
            .iter()
            .all(|b| b.topic.starts_with("flotilla/boat/1/")));
        let out: Vec<&str> = manifest
            .bridges
            .iter()
            .filter(|b| b.direction == Direction::Out)
            .map(|b| b.topic.as_str())
            .collect();
        assert_eq!(out, ["flotilla/boat/1/actuation"]);
        let link = manifest.link.unwrap();
        assert_eq!(link.connect, ["tcp/127.0.0.1:7999"]);
    }
}
