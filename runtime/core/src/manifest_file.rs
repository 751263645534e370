//! A manifest as a program writes one: the document `flotilla up` reads, serialised with serde
//! and toml (so every string is escaped the way TOML escapes it). `Manifest::parse` reads it
//! back; the round trip is tested below.

use std::path::PathBuf;

use flotilla_transports::remote::LinkRole;
use serde::Serialize;

use crate::manifest::{Direction, SupervisorSettings};

/// A whole manifest.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ManifestFile {
    /// The host's name.
    pub host: String,
    /// The host's iceoryx2 prefix.
    pub prefix: String,
    /// How the host joins the fleet's zenoh network, if it does.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub link: Option<LinkSection>,
    /// The root supervisor's settings.
    pub root: SupervisorSettings,
    /// The root's children, in start order.
    #[serde(rename = "child")]
    pub children: Vec<ChildEntry>,
    /// The topics the host's gateway forwards.
    #[serde(rename = "bridge")]
    pub bridges: Vec<BridgeEntry>,
}

/// The `[link]` section.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LinkSection {
    /// Router or client.
    pub role: LinkRole,
    /// Endpoints a router listens on.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub listen: Vec<String>,
    /// Endpoints a client dials.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub connect: Vec<String>,
    /// The host's TLS files, relative to the manifest's folder.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tls: Option<TlsFiles>,
    /// The other hosts' manifests, from which a router derives its access control.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fleet: Option<Vec<PathBuf>>,
}

/// A host's certificate authority, certificate and key.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TlsFiles {
    /// The fleet's certificate authority.
    pub ca: PathBuf,
    /// The host's certificate.
    pub cert: PathBuf,
    /// The host's private key.
    pub key: PathBuf,
}

/// One `[[child]]`: an actor under the root supervisor.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChildEntry {
    /// The child's name in the tree.
    pub name: String,
    /// The actor kind (`flotilla actor KIND`).
    pub actor: String,
    /// The actor's arguments.
    pub args: Vec<String>,
    /// Killed and restarted when silent this long (ms); 0 is off.
    pub heartbeat_ms: u64,
}

/// One `[[bridge]]`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BridgeEntry {
    /// The local topic.
    pub topic: String,
    /// Which way it crosses the gateway.
    pub direction: Direction,
}

impl ManifestFile {
    /// The manifest as TOML text.
    pub fn to_toml(&self) -> Result<String, toml::ser::Error> {
        toml::to_string(self)
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::manifest::{ChildKind, Manifest};

    #[test]
    fn a_written_manifest_reads_back_with_every_value_and_awkward_strings_intact() {
        let file = ManifestFile {
            host: "boat-1".into(),
            prefix: "boat-1".into(),
            link: Some(LinkSection {
                role: LinkRole::Client,
                listen: Vec::new(),
                connect: vec!["tcp/127.0.0.1:7447".into()],
                tls: None,
                fleet: None,
            }),
            root: SupervisorSettings {
                max_restarts: 25,
                ..SupervisorSettings::default()
            },
            children: vec![ChildEntry {
                name: "boat".into(),
                actor: "boat".into(),
                // Quotes, a backslash, a newline and a unicode escape: TOML's escaping, not Rust's.
                args: vec!["--note=\"a\\b\"\n\u{7f}é".into(), "--boat=-1,2,0.5".into()],
                heartbeat_ms: 3000,
            }],
            bridges: vec![BridgeEntry {
                topic: "flotilla/boat/1/pose".into(),
                direction: Direction::In,
            }],
        };
        let text = file.to_toml().unwrap();
        let manifest = Manifest::parse(Path::new("boat-1.toml"), &text).unwrap();
        assert_eq!(manifest.host, "boat-1");
        assert_eq!(manifest.root.max_restarts, 25);
        let ChildKind::Actor(boat) = &manifest.children[0].kind else {
            panic!("the boat is an actor: {:?}", manifest.children[0]);
        };
        assert_eq!(
            (boat.kind.as_str(), &boat.args),
            ("boat", &file.children[0].args)
        );
        assert_eq!(manifest.bridges[0].topic, "flotilla/boat/1/pose");
        assert_eq!(manifest.bridges[0].direction, Direction::In);
        let link = manifest.link.expect("a link");
        assert_eq!(link.role, LinkRole::Client);
        assert_eq!(link.connect, ["tcp/127.0.0.1:7447"]);
    }
}
