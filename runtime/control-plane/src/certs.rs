//! A fleet's certificate authority and the certificates of its hosts (`flotilla certs`), for the
//! mutual TLS of `[link] tls = { ca = ..., cert = ..., key = ... }`.
//!
//! `init DIR` makes `DIR/ca.crt` and `DIR/ca.key`; `issue DIR HOST` makes `DIR/HOST.crt` and
//! `DIR/HOST.key`, signed by that CA, whose common name is the host (the name the router's access
//! control knows it by; `operator` is the operator's). Keys are written 0600 and nothing is
//! overwritten.

use std::io::Write as _;
use std::os::unix::fs::OpenOptionsExt as _;
use std::path::{Path, PathBuf};

use flotilla_transports::remote::LinkTls;
use rcgen::{
    BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, Issuer, KeyPair,
    KeyUsagePurpose,
};
use time::{Duration, OffsetDateTime};

/// The certificates a CLI command dials a secured fleet with (`--tls-dir certs`, as made by
/// `flotilla certs`), for `--host` commands that go over zenoh.
#[derive(Debug, Clone, clap::Args)]
pub struct Identity {
    /// Dial with mutual TLS using DIR/ca.crt and DIR/<tls-name>.{crt,key} (then --connect is
    /// `tls/<ip>:<port>`).
    #[arg(long, env = "FLOTILLA_TLS_DIR", value_name = "DIR")]
    pub tls_dir: Option<PathBuf>,
    /// Whose certificate in --tls-dir: `operator`, or the router's host.
    #[arg(long, env = "FLOTILLA_TLS_NAME", default_value = "operator")]
    pub tls_name: String,
}

impl Identity {
    /// The link's TLS files, if a directory was given.
    pub fn link_tls(&self) -> Option<LinkTls> {
        self.tls_dir.as_ref().map(|dir| {
            let (cert, key) = host_files(dir, &self.tls_name);
            LinkTls {
                ca: ca_files(dir).0,
                cert,
                key,
            }
        })
    }
}

/// Why a CA or a host certificate was not made.
#[derive(Debug, thiserror::Error)]
pub enum CertsError {
    /// The certificate directory could not be created.
    #[error("cannot create {}", path.display())]
    CreateDir {
        /// The directory.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The host name is not one a manifest could use, or is the CA's.
    #[error("host {0:?} must be letters, digits, '-' or '_' (as in a manifest), and not \"ca\"")]
    BadHost(String),
    /// The CA's files could not be read.
    #[error("cannot read {} (make the CA with `flotilla certs init`)", path.display())]
    ReadCa {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The CA's key file holds no private key.
    #[error("{}: not a private key", path.display())]
    NotAKey {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: rcgen::Error,
    },
    /// The CA's certificate file holds no CA certificate.
    #[error("{}: not a CA certificate", path.display())]
    NotACa {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: rcgen::Error,
    },
    /// A subject alternative name is neither an IP address nor a DNS name.
    #[error("a --san is neither an IP address nor a DNS name")]
    BadSan(#[source] rcgen::Error),
    /// The validity period ends past what the calendar holds.
    #[error("validity ends past the calendar")]
    Validity,
    /// Generating a key or signing a certificate failed.
    #[error("cannot make the key or certificate")]
    Generate(#[from] rcgen::Error),
    /// A file to write exists already, or could not be created.
    #[error("cannot create {} (it must not exist yet)", path.display())]
    Create {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A file could not be written.
    #[error("cannot write {}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
}

/// The fleet CA's common name.
const CA_NAME: &str = "flotilla fleet CA";

/// The CA's certificate and key files in `dir`.
pub fn ca_files(dir: &Path) -> (PathBuf, PathBuf) {
    (dir.join("ca.crt"), dir.join("ca.key"))
}

/// A host's certificate and key files in `dir`.
pub fn host_files(dir: &Path, host: &str) -> (PathBuf, PathBuf) {
    (
        dir.join(format!("{host}.crt")),
        dir.join(format!("{host}.key")),
    )
}

/// Makes a CA valid for `days` in `dir` (created if missing); returns its certificate and key files.
pub fn init(dir: &Path, days: u32) -> Result<(PathBuf, PathBuf), CertsError> {
    std::fs::create_dir_all(dir).map_err(|source| CertsError::CreateDir {
        path: dir.to_owned(),
        source,
    })?;
    let (cert_path, key_path) = ca_files(dir);
    let mut params = CertificateParams::new(Vec::<String>::new())?;
    params.distinguished_name.push(DnType::CommonName, CA_NAME);
    // Signs host certificates only, never another CA.
    params.is_ca = IsCa::Ca(BasicConstraints::Constrained(0));
    params.key_usages = vec![
        KeyUsagePurpose::KeyCertSign,
        KeyUsagePurpose::CrlSign,
        KeyUsagePurpose::DigitalSignature,
    ];
    (params.not_before, params.not_after) = validity(days)?;
    let key = KeyPair::generate()?;
    let cert = params.self_signed(&key)?;
    write_new(&key_path, key.serialize_pem().as_bytes(), 0o600)?;
    write_new(&cert_path, cert.pem().as_bytes(), 0o644)?;
    Ok((cert_path, key_path))
}

/// Issues `host`'s certificate from `dir`'s CA, valid for `days`, with `alt_names` besides the
/// host's name; returns its certificate and key files.
pub fn issue(
    dir: &Path,
    host: &str,
    alt_names: &[String],
    days: u32,
) -> Result<(PathBuf, PathBuf), CertsError> {
    if host.is_empty()
        || !host
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        || host == "ca"
    {
        return Err(CertsError::BadHost(host.to_owned()));
    }
    let (ca_cert, ca_key) = ca_files(dir);
    let read = |path: &Path| {
        std::fs::read_to_string(path).map_err(|source| CertsError::ReadCa {
            path: path.to_owned(),
            source,
        })
    };
    let ca_key = KeyPair::from_pem(&read(&ca_key)?).map_err(|source| CertsError::NotAKey {
        path: ca_key.clone(),
        source,
    })?;
    let issuer = Issuer::from_ca_cert_pem(&read(&ca_cert)?, ca_key).map_err(|source| {
        CertsError::NotACa {
            path: ca_cert.clone(),
            source,
        }
    })?;
    let (cert_path, key_path) = host_files(dir, host);
    let names: Vec<String> = std::iter::once(host.to_owned())
        .chain(alt_names.iter().cloned())
        .collect();
    let mut params = CertificateParams::new(names).map_err(CertsError::BadSan)?;
    params.distinguished_name.push(DnType::CommonName, host);
    params.use_authority_key_identifier_extension = true;
    params.key_usages = vec![KeyUsagePurpose::DigitalSignature];
    // A host both dials (client) and, as the router, listens (server).
    params.extended_key_usages = vec![
        ExtendedKeyUsagePurpose::ClientAuth,
        ExtendedKeyUsagePurpose::ServerAuth,
    ];
    (params.not_before, params.not_after) = validity(days)?;
    let key = KeyPair::generate()?;
    let cert = params.signed_by(&key, &issuer)?;
    write_new(&key_path, key.serialize_pem().as_bytes(), 0o600)?;
    write_new(&cert_path, cert.pem().as_bytes(), 0o644)?;
    Ok((cert_path, key_path))
}

/// From an hour ago (clocks differ a little) to `days` from now.
fn validity(days: u32) -> Result<(OffsetDateTime, OffsetDateTime), CertsError> {
    let now = OffsetDateTime::now_utc();
    let until = now
        .checked_add(Duration::days(i64::from(days)))
        .ok_or(CertsError::Validity)?;
    Ok((now - Duration::hours(1), until))
}

/// Writes a file that must not exist yet (nor be a link), with `mode`.
fn write_new(path: &Path, bytes: &[u8], mode: u32) -> Result<(), CertsError> {
    let mut file = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(mode)
        .open(path)
        .map_err(|source| CertsError::Create {
            path: path.to_owned(),
            source,
        })?;
    file.write_all(bytes).map_err(|source| CertsError::Write {
        path: path.to_owned(),
        source,
    })?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use std::os::unix::fs::PermissionsExt as _;

    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("flotilla-certs-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn issued_certificates_name_their_host_and_keys_are_private() {
        let dir = scratch("issue");
        init(&dir, 30).unwrap();
        let (cert, key) = issue(&dir, "boat-7", &["127.0.0.1".into()], 30).unwrap();
        assert_eq!(
            std::fs::metadata(&key).unwrap().permissions().mode() & 0o777,
            0o600
        );
        assert_eq!(
            std::fs::metadata(ca_files(&dir).1)
                .unwrap()
                .permissions()
                .mode()
                & 0o777,
            0o600
        );
        let pem = std::fs::read_to_string(&cert).unwrap();
        let (_, pem) = x509_parser::pem::parse_x509_pem(pem.as_bytes()).unwrap();
        let parsed = pem.parse_x509().unwrap();
        let cn: Vec<&str> = parsed
            .subject()
            .iter_common_name()
            .map(|cn| cn.as_str().unwrap())
            .collect();
        assert_eq!(cn, ["boat-7"]);
        assert!(parsed
            .issuer()
            .iter_common_name()
            .any(|cn| cn.as_str() == Ok(CA_NAME)));
        let san = parsed.subject_alternative_name().unwrap().unwrap();
        assert!(
            san.value
                .general_names
                .contains(&x509_parser::extensions::GeneralName::IPAddress(&[
                    127, 0, 0, 1
                ])),
            "{san:?}"
        );
        assert!(parsed.validity().is_valid());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn nothing_is_overwritten_and_bad_host_names_are_refused() {
        let dir = scratch("refuse");
        init(&dir, 30).unwrap();
        assert!(
            init(&dir, 30).is_err(),
            "a second CA would orphan every issued certificate"
        );
        issue(&dir, "b1", &[], 30).unwrap();
        assert!(issue(&dir, "b1", &[], 30).is_err());
        assert!(issue(&dir, "../b2", &[], 30).is_err());
        assert!(issue(&dir, "ca", &[], 30).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn issuing_without_a_ca_says_how_to_make_one() {
        let dir = scratch("noca");
        let e = issue(&dir, "b1", &[], 30).unwrap_err();
        assert!(e.to_string().contains("flotilla certs init"), "{e}");
    }
}
