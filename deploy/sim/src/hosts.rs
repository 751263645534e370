//! The launch manifests of a simulated run: one central host and one host per boat, each its own
//! iceoryx2 prefix, linked through their gateways over zenoh on loopback. The same files run under
//! `flotilla up` (central first).

use std::path::PathBuf;

use flotilla_model::paper_rig;
use flotilla_model::{Pose2, Rect};
use flotilla_physics::camera::Occlusion;
use flotilla_runtime::manifest::{Direction, Strategy, SupervisorSettings};
use flotilla_runtime::manifest_file::{
    BridgeEntry, ChildEntry, LinkSection, ManifestFile, TlsFiles,
};
use flotilla_transports::remote::LinkRole;

use super::scenario::ActorLine;

/// Restart intensity window of every tree (s).
const INTENSITY_WINDOW_S: u64 = 60;
/// Heartbeat deadline of every simulated actor: generous, as dozens of debug-built processes
/// share two cores.
const HEARTBEAT_MS: u64 = 10_000;
/// The actor kind that issues the boats' plans in an assembly: in lock step the pool's first
/// round waits for it, and it acts on pool time only.
const COORDINATOR: &str = "coordinator";
/// Simulated seconds per lock-step round: one boat control period.
const LOCKSTEP_PERIOD_S: f64 = 0.04;

/// What the manifests are made from.
#[derive(Debug, Clone)]
pub struct Fleet {
    /// Prefix of this run's hosts; central is `<run>c`, boat N `<run>bN`.
    pub run: String,
    pub port: u16,
    /// Where central's router listens and the others dial: loopback unless every host has a
    /// network namespace of its own (`--network netns`).
    pub central_addr: Option<std::net::Ipv4Addr>,
    pub speed: f64,
    pub seed: u64,
    pub calibration_error: bool,
    pub starts: Vec<Pose2>,
    pub obstacles: Vec<Rect>,
    /// Land-anchored pieces (the blueprint's fixed `##` ramps), module-sized, heading given.
    pub anchored: Vec<Pose2>,
    /// Boats per boat host (1: every boat its own computer, as in the pool).
    pub boats_per_host: usize,
    /// Still water: no current, gusts or waves.
    pub calm: bool,
    /// The period of `--chaos` kills, if any.
    pub chaos_every: Option<std::time::Duration>,
    pub extra: Vec<ActorLine>,
    /// `--blackbox S`: every host keeps its last S seconds in a `blackbox` recorder writing
    /// into this folder.
    pub blackbox: Option<(f64, PathBuf)>,
    /// Lock-step pool, cameras, localizer and boats.
    pub lockstep: bool,
    /// The pool stops here (simulated seconds).
    pub sim_seconds: Option<f64>,
    /// Camera shadows given on the command line, else the scenario's defaults ...
    pub occlusions: Vec<Occlusion>,
    pub default_occlusions: Vec<Occlusion>,
    /// ... unless there are to be none.
    pub no_occlusion: bool,
    /// Mutual TLS and access control (`--secure`): see `secure.rs`.
    pub secure: bool,
    /// The scenario's own arguments to the pool and to every boat.
    pub pool_args: Vec<String>,
    pub boat_args: Vec<String>,
}

impl Fleet {
    pub fn central_host(&self) -> String {
        format!("{}c", self.run)
    }

    pub fn boat_host(&self, boat: usize) -> String {
        format!("{}b{boat}", self.run)
    }

    /// The shadows every camera gets: those given, else the scenario's.
    pub fn camera_occlusions(&self) -> Vec<Occlusion> {
        if self.no_occlusion {
            Vec::new()
        } else if !self.occlusions.is_empty() {
            self.occlusions.clone()
        } else {
            self.default_occlusions.clone()
        }
    }

    fn endpoint(&self) -> String {
        let scheme = if self.secure { "tls" } else { "tcp" };
        format!("{scheme}/{}:{}", self.central_ip(), self.port)
    }

    /// The central router's address.
    pub fn central_ip(&self) -> std::net::Ipv4Addr {
        self.central_addr.unwrap_or(std::net::Ipv4Addr::LOCALHOST)
    }

    pub fn central_manifest(&self) -> ManifestFile {
        let host = self.central_host();
        let link = super::secure::central_link(self, &host);
        let mut file = self.manifest(host, LinkRole::Router, link);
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
        if self.calm {
            pool.push("--calm".to_owned());
        }
        for piece in &self.anchored {
            pool.push(format!(
                "--anchored={},{},{}",
                piece.x, piece.y, piece.heading
            ));
        }
        let coordinated = self.extra.iter().any(|line| line.kind == COORDINATOR);
        if self.lockstep {
            pool.extend([
                "--lockstep".to_owned(),
                "--truth-period-s".to_owned(),
                LOCKSTEP_PERIOD_S.to_string(),
            ]);
            if coordinated {
                pool.push("--await-coordinator".to_owned());
            }
        }
        if let Some(until) = self.sim_seconds {
            pool.extend(["--until-s".to_owned(), until.to_string()]);
        }
        pool.extend(self.pool_args.iter().cloned());
        let occlusions = self.camera_occlusions();
        child(&mut file, "pool", "pool", &pool);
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
            if self.lockstep {
                args.push("--lockstep".to_owned());
            }
            for o in &occlusions {
                let r = o.region;
                args.push(format!(
                    "--occlusion={},{},{},{},{},{}",
                    (r.min_x + r.max_x) / 2.0,
                    (r.min_y + r.max_y) / 2.0,
                    r.max_x - r.min_x,
                    r.max_y - r.min_y,
                    o.start_s,
                    o.end_s
                ));
            }
            child(&mut file, &format!("camera-{}", camera.id), "camera", &args);
        }
        let lockstep: &[String] = if self.lockstep {
            &["--lockstep".to_owned()]
        } else {
            &[]
        };
        child(&mut file, "localizer", "localizer", lockstep);
        child(
            &mut file,
            "distributor",
            "distributor",
            &["--boats".to_owned(), self.starts.len().to_string()],
        );
        for line in &self.extra {
            let mut args = line.args.clone();
            if self.lockstep && line.kind == COORDINATOR {
                args.push("--lockstep".to_owned());
            }
            child(&mut file, &line.name, &line.kind, &args);
        }
        for boat in 0..self.starts.len() {
            bridge_boat(&mut file, boat, Direction::Out, Direction::In);
        }
        bridge_traces(&mut file, Direction::In);
        file
    }

    /// A host's manifest with its link and root settings and its gateway, to add children to.
    fn manifest(
        &self,
        host: String,
        role: LinkRole,
        secure: Option<(TlsFiles, Vec<PathBuf>)>,
    ) -> ManifestFile {
        let endpoints = vec![self.endpoint()];
        let (listen, connect) = match role {
            LinkRole::Router => (endpoints, Vec::new()),
            LinkRole::Client | LinkRole::Peer => (Vec::new(), endpoints),
        };
        let (tls, fleet) = secure.unzip();
        let mut file = ManifestFile {
            prefix: host.clone(),
            host,
            link: Some(LinkSection {
                role,
                listen,
                connect,
                tls,
                fleet,
            }),
            root: SupervisorSettings {
                strategy: Strategy::OneForOne,
                max_restarts: self.max_restarts(),
                within_s: INTENSITY_WINDOW_S as f64,
            },
            children: Vec::new(),
            bridges: Vec::new(),
        };
        child(&mut file, "gateway", "gateway", &[]);
        if let Some((seconds, dir)) = &self.blackbox {
            let args = super::record::blackbox_args(*seconds, dir, &file.host);
            child(&mut file, "blackbox", "recorder", &args);
        }
        file
    }

    /// Boat hosts: one per boat, or one per `boats_per_host` boats.
    pub fn boat_hosts(&self) -> usize {
        self.starts.len().div_ceil(self.boats_per_host.max(1))
    }

    /// Every tree's restart intensity: twenty restarts a minute of its own, on top of what
    /// `--chaos` injects (which could otherwise exhaust central's on its own).
    fn max_restarts(&self) -> u32 {
        let injected = self.chaos_every.map_or(0.0, |every| {
            (INTENSITY_WINDOW_S as f64 / every.as_secs_f64().max(1e-3)).ceil()
        });
        20 + injected.min(10_000.0) as u32
    }

    /// The boats on boat host `host`.
    pub fn boats_of(&self, host: usize) -> std::ops::Range<usize> {
        let k = self.boats_per_host.max(1);
        host * k..((host + 1) * k).min(self.starts.len())
    }

    pub fn boat_manifest(&self, host: usize) -> ManifestFile {
        let link = super::secure::boat_link(self, &self.boat_host(host));
        let mut file = self.manifest(self.boat_host(host), LinkRole::Client, link);
        let boats = self.boats_of(host);
        let shared = boats.len() > 1;
        for boat in boats.clone() {
            let mut args = vec![
                "--id".to_owned(),
                boat.to_string(),
                "--speed".to_owned(),
                self.speed.to_string(),
            ];
            if self.lockstep {
                args.push("--lockstep".to_owned());
            }
            args.extend(self.boat_args.iter().cloned());
            let name = if shared {
                format!("boat-{boat}")
            } else {
                "boat".to_owned()
            };
            child(&mut file, &name, "boat", &args);
        }
        for boat in boats {
            bridge_boat(&mut file, boat, Direction::In, Direction::Out);
        }
        bridge_traces(&mut file, Direction::Out);
        file
    }
}

/// Adds actor `name` of `kind` with `args` to the root of `file`.
fn child(file: &mut ManifestFile, name: &str, kind: &str, args: &[String]) {
    file.children.push(ChildEntry {
        name: name.to_owned(),
        actor: kind.to_owned(),
        args: args.to_vec(),
        heartbeat_ms: HEARTBEAT_MS,
    });
}

/// Bridges the trace events (`flotilla/telemetry/trace`) from the boats' hosts to central, so a
/// recording there holds a REPLAN's whole timeline, the boats' receives included.
fn bridge_traces(file: &mut ManifestFile, direction: Direction) {
    file.bridges.push(BridgeEntry {
        topic: flotilla_runtime::trace_telemetry::TRACE_TOPIC.to_owned(),
        direction,
    });
}

/// Bridges boat `boat`'s topics: its pose, plan and tension set points `to_boat`, its
/// actuation `from_boat`.
fn bridge_boat(file: &mut ManifestFile, boat: usize, to_boat: Direction, from_boat: Direction) {
    for (topic, direction) in [
        ("pose", to_boat),
        ("plan", to_boat),
        ("tension", to_boat),
        ("actuation", from_boat),
    ] {
        file.bridges.push(BridgeEntry {
            topic: format!("flotilla/boat/{boat}/{topic}"),
            direction,
        });
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use flotilla_runtime::manifest::{ChildKind, Direction, Manifest};

    use super::super::free10::DEFAULT_OCCLUSION;
    use super::*;

    fn fleet() -> Fleet {
        Fleet {
            run: "simtest".into(),
            port: 7999,
            central_addr: None,
            speed: 2.5,
            seed: 4,
            calibration_error: true,
            starts: vec![Pose2::new(-5.0, 1.0, 0.5), Pose2::new(-4.0, -1.0, -0.5)],
            obstacles: vec![Rect::centred(0.0, 0.0, 1.0, 1.0)],
            anchored: vec![Pose2::new(3.0, 1.0, 0.0)],
            boats_per_host: 1,
            calm: false,
            chaos_every: None,
            extra: vec![ActorLine {
                name: "planner".into(),
                kind: "free10-planner".into(),
                args: vec!["--boats".into(), "2".into()],
            }],
            blackbox: None,
            lockstep: true,
            sim_seconds: Some(12.5),
            occlusions: vec![Occlusion {
                region: Rect::centred(-2.0, 0.5, 1.0, 1.0),
                start_s: 10.0,
                end_s: 30.0,
            }],
            default_occlusions: Vec::new(),
            no_occlusion: false,
            pool_args: Vec::new(),
            boat_args: Vec::new(),
            secure: false,
        }
    }

    fn args_of<'m>(manifest: &'m Manifest, name: &str) -> &'m [String] {
        let child = manifest.children.iter().find(|c| c.name == name).unwrap();
        let ChildKind::Actor(actor) = &child.kind else {
            panic!("{name} is an actor")
        };
        &actor.args
    }

    #[test]
    fn a_black_box_runs_on_every_host_writing_a_file_named_after_it() {
        let boxed = Fleet {
            blackbox: Some((7.5, PathBuf::from("/out/blackbox"))),
            ..fleet()
        };
        let manifests = [
            boxed.central_manifest(),
            boxed.boat_manifest(0),
            boxed.boat_manifest(1),
        ];
        for file in manifests {
            let manifest = Manifest::parse(Path::new("m.toml"), &file.to_toml().unwrap()).unwrap();
            let args = args_of(&manifest, "blackbox");
            let out = format!("/out/blackbox/{}.mcap", file.host);
            assert_eq!(args, ["--blackbox", "7.5", "--out", out.as_str()]);
        }
        assert!(fleet()
            .central_manifest()
            .children
            .iter()
            .all(|c| c.name != "blackbox"));
    }

    #[test]
    fn lock_step_the_time_limit_and_the_shadows_reach_the_actors_that_need_them() {
        let fleet = fleet();
        let central = Manifest::parse(
            Path::new("central.toml"),
            &fleet.central_manifest().to_toml().unwrap(),
        )
        .unwrap();
        let pool = args_of(&central, "pool");
        assert!(
            pool.windows(2).any(|w| w == ["--until-s", "12.5"]),
            "{pool:?}"
        );
        assert!(pool.iter().any(|a| a == "--lockstep"));
        for camera in ["camera-0", "camera-3"] {
            let args = args_of(&central, camera);
            assert!(args.iter().any(|a| a == "--lockstep"));
            assert!(
                args.iter().any(|a| a == "--occlusion=-2,0.5,1,1,10,30"),
                "{args:?}"
            );
        }
        assert_eq!(args_of(&central, "localizer"), ["--lockstep"]);
        let boat = Manifest::parse(
            Path::new("boat.toml"),
            &fleet.boat_manifest(0).to_toml().unwrap(),
        )
        .unwrap();
        assert!(args_of(&boat, "boat").iter().any(|a| a == "--lockstep"));
    }

    #[test]
    fn the_scenario_shadows_apply_unless_shadows_are_given_or_switched_off() {
        let mut fleet = fleet();
        fleet.default_occlusions = vec![DEFAULT_OCCLUSION];
        let given = fleet.occlusions.clone();
        assert_eq!(fleet.camera_occlusions(), given);
        fleet.occlusions.clear();
        assert_eq!(fleet.camera_occlusions(), [DEFAULT_OCCLUSION]);
        fleet.no_occlusion = true;
        assert!(fleet.camera_occlusions().is_empty());
    }

    #[test]
    fn the_central_manifest_runs_the_pool_cameras_localizer_distributor_and_bridges_every_boat() {
        let manifest = Manifest::parse(
            Path::new("central.toml"),
            &fleet().central_manifest().to_toml().unwrap(),
        )
        .unwrap();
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
        assert_eq!(manifest.bridges.len(), 9);
        let inbound: Vec<&str> = manifest
            .bridges
            .iter()
            .filter(|b| b.direction == Direction::In)
            .map(|b| b.topic.as_str())
            .collect();
        assert_eq!(
            inbound,
            [
                "flotilla/boat/0/actuation",
                "flotilla/boat/1/actuation",
                "flotilla/telemetry/trace"
            ]
        );
    }

    #[test]
    fn a_boat_manifest_dials_central_and_bridges_only_its_own_topics() {
        let manifest = Manifest::parse(
            Path::new("boat.toml"),
            &fleet().boat_manifest(1).to_toml().unwrap(),
        )
        .unwrap();
        assert_eq!(manifest.prefix, "simtestb1");
        assert!(manifest
            .bridges
            .iter()
            .all(|b| b.topic.starts_with("flotilla/boat/1/")
                || b.topic == "flotilla/telemetry/trace"));
        let out: Vec<&str> = manifest
            .bridges
            .iter()
            .filter(|b| b.direction == Direction::Out)
            .map(|b| b.topic.as_str())
            .collect();
        assert_eq!(
            out,
            ["flotilla/boat/1/actuation", "flotilla/telemetry/trace"]
        );
        let link = manifest.link.unwrap();
        assert_eq!(link.connect, ["tcp/127.0.0.1:7999"]);
    }

    #[test]
    fn chaos_raises_every_tree_restart_intensity_by_the_kills_it_injects_a_minute() {
        let calm = Manifest::parse(
            Path::new("central.toml"),
            &fleet().central_manifest().to_toml().unwrap(),
        )
        .unwrap();
        let chaotic = Fleet {
            chaos_every: Some(std::time::Duration::from_secs(2)),
            ..fleet()
        };
        let chaotic = Manifest::parse(
            Path::new("central.toml"),
            &chaotic.central_manifest().to_toml().unwrap(),
        )
        .unwrap();
        assert_eq!(calm.root.max_restarts + 30, chaotic.root.max_restarts);
    }

    #[test]
    fn boats_shared_on_a_host_each_run_their_own_process_behind_one_gateway() {
        let fleet = Fleet {
            starts: vec![Pose2::new(0.0, 0.0, 0.0); 5],
            boats_per_host: 2,
            ..fleet()
        };
        assert_eq!(fleet.boat_hosts(), 3);
        let manifest = Manifest::parse(
            Path::new("boat.toml"),
            &fleet.boat_manifest(1).to_toml().unwrap(),
        )
        .unwrap();
        let names: Vec<&str> = manifest.children.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["gateway", "boat-2", "boat-3"]);
        assert_eq!(manifest.bridges.len(), 9);
        let last = Manifest::parse(
            Path::new("boat.toml"),
            &fleet.boat_manifest(2).to_toml().unwrap(),
        )
        .unwrap();
        assert_eq!(
            last.children.len(),
            2,
            "the last host holds the one boat left"
        );
    }
}
