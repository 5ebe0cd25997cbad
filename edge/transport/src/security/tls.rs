//! A node's TLS files and the check that a config claiming to be secured
//! really is.

use std::fmt;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::NodeIdentity;
use crate::{ZenohMode, ZenohSettings};

/// `[zenoh.tls]`: the PEM files of a node of a secured site, relative to
/// the config file that names them.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TlsFiles {
    /// The site CA's certificate: the router's certificate must be signed by it.
    pub root_ca: PathBuf,
    /// This node's certificate (its common name is `<role>.<node>`).
    pub cert: PathBuf,
    /// This node's private key.
    pub key: PathBuf,
}

impl TlsFiles {
    /// The files with relative paths taken from `base`.
    pub fn relative_to(&self, base: &Path) -> Self {
        let rebase = |p: &PathBuf| {
            if p.is_relative() {
                base.join(p)
            } else {
                p.clone()
            }
        };
        Self {
            root_ca: rebase(&self.root_ca),
            cert: rebase(&self.cert),
            key: rebase(&self.key),
        }
    }

    fn each(&self) -> [(&'static str, &Path); 3] {
        [
            ("root_ca", &self.root_ca),
            ("cert", &self.cert),
            ("key", &self.key),
        ]
    }
}

/// One way a config that says `secured = true` could still be reached or
/// bypass the router.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SecurityGap {
    /// Not a client of the router: a peer talks to other peers directly,
    /// around the router's access control.
    NotClient(ZenohMode),
    /// No router to connect to.
    NoRouter,
    /// An endpoint that is not `tls/...`.
    PlainEndpoint(String),
    /// A listen endpoint: a secured node only connects out.
    Listens(String),
    /// Multicast scouting on.
    Scouting,
    /// No `[zenoh.tls]` files.
    NoTls,
    /// A TLS file that cannot be read.
    MissingFile { what: &'static str, path: PathBuf },
    /// A Zenoh config file, whose settings the check cannot vouch for.
    ConfigFile(PathBuf),
    /// A certificate whose common name is not this node's (the router
    /// would grant it another node's rights, or none).
    NotThisNode {
        cert: PathBuf,
        found: Option<String>,
        expected: String,
    },
}

impl fmt::Display for SecurityGap {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SecurityGap::NotClient(mode) => write!(
                f,
                "mode is {:?}: a secured node is a client of the router (mode = \"client\")",
                mode.as_str()
            ),
            SecurityGap::NoRouter => {
                f.write_str("no connect endpoint: name the router, e.g. tls/router.lab:7447")
            }
            SecurityGap::PlainEndpoint(e) => {
                write!(f, "endpoint {e} is not TLS: use tls/<host>:<port>")
            }
            SecurityGap::Listens(e) => write!(
                f,
                "listens on {e}: a secured node only connects to the router (listen = [])"
            ),
            SecurityGap::Scouting => f.write_str(
                "multicast scouting is on: peers would find each other around the router",
            ),
            SecurityGap::NoTls => f.write_str(
                "no [zenoh.tls] section: root_ca, cert and key (from `softmesh secure init`)",
            ),
            SecurityGap::MissingFile { what, path } => {
                write!(f, "tls {what} {} cannot be read", path.display())
            }
            SecurityGap::NotThisNode {
                cert,
                found,
                expected,
            } => write!(
                f,
                "tls cert {} is {}, not this node's {expected} (its role and node name)",
                cert.display(),
                match found {
                    Some(cn) => format!("for {cn}"),
                    None => "not a PEM certificate with a common name".to_owned(),
                },
            ),
            SecurityGap::ConfigFile(path) => write!(
                f,
                "config_file {}: a secured node takes its Zenoh settings from [zenoh] only",
                path.display()
            ),
        }
    }
}

/// A config that says `secured = true` and is not: every gap found.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("[zenoh] says secured = true, but: {}", list(.gaps))]
pub struct UnsecuredConfig {
    pub gaps: Vec<SecurityGap>,
}

fn list(gaps: &[SecurityGap]) -> String {
    gaps.iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("; ")
}

impl ZenohSettings {
    /// For `secured = true`: every way these settings could reach the
    /// site around the router's TLS and access control (see
    /// [`SecurityGap`]); `Ok` when none (or when not secured).
    pub fn check_secured(&self) -> Result<(), UnsecuredConfig> {
        as_result(self.secured_gaps())
    }

    /// [`ZenohSettings::check_secured`], and the certificate must be
    /// `node`'s: its common name `<role>.<node>`.
    pub fn check_secured_as(&self, node: &NodeIdentity) -> Result<(), UnsecuredConfig> {
        let mut gaps = self.secured_gaps();
        if let (true, Some(tls)) = (self.secured, &self.tls) {
            if let Ok(pem) = std::fs::read(&tls.cert) {
                let found = common_name(&pem);
                let expected = node.common_name();
                if found.as_deref() != Some(expected.as_str()) {
                    gaps.push(SecurityGap::NotThisNode {
                        cert: tls.cert.clone(),
                        found,
                        expected,
                    });
                }
            }
        }
        as_result(gaps)
    }

    fn secured_gaps(&self) -> Vec<SecurityGap> {
        if !self.secured {
            return Vec::new();
        }
        let mut gaps = Vec::new();
        if self.mode != ZenohMode::Client {
            gaps.push(SecurityGap::NotClient(self.mode));
        }
        if self.connect.is_empty() {
            gaps.push(SecurityGap::NoRouter);
        }
        for endpoint in &self.connect {
            if !endpoint.starts_with("tls/") {
                gaps.push(SecurityGap::PlainEndpoint(endpoint.clone()));
            }
        }
        for endpoint in &self.listen {
            gaps.push(SecurityGap::Listens(endpoint.clone()));
        }
        if self.multicast_scouting {
            gaps.push(SecurityGap::Scouting);
        }
        if let Some(path) = &self.config_file {
            gaps.push(SecurityGap::ConfigFile(path.clone()));
        }
        match &self.tls {
            None => gaps.push(SecurityGap::NoTls),
            Some(tls) => {
                for (what, path) in tls.each() {
                    if std::fs::File::open(path).is_err() {
                        gaps.push(SecurityGap::MissingFile {
                            what,
                            path: path.to_owned(),
                        });
                    }
                }
            }
        }
        gaps
    }

    /// These settings with the TLS files' relative paths taken from
    /// `base` (the directory of the config file that names them).
    pub fn relative_to(mut self, base: &Path) -> Self {
        self.tls = self.tls.map(|t| t.relative_to(base));
        self
    }
}

fn as_result(gaps: Vec<SecurityGap>) -> Result<(), UnsecuredConfig> {
    if gaps.is_empty() {
        Ok(())
    } else {
        Err(UnsecuredConfig { gaps })
    }
}

/// The subject common name of the first certificate in `pem`.
fn common_name(pem: &[u8]) -> Option<String> {
    let (_, pem) = x509_parser::pem::parse_x509_pem(pem).ok()?;
    let cert = pem.parse_x509().ok()?;
    let name = cert.subject().iter_common_name().next()?.as_str().ok()?;
    Some(name.to_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn secured(dir: &Path) -> ZenohSettings {
        for f in ["ca.pem", "n.pem", "n.key"] {
            std::fs::write(dir.join(f), "x").unwrap();
        }
        ZenohSettings {
            mode: ZenohMode::Client,
            connect: vec!["tls/127.0.0.1:7447".into()],
            secured: true,
            tls: Some(TlsFiles {
                root_ca: "ca.pem".into(),
                cert: "n.pem".into(),
                key: "n.key".into(),
            }),
            ..ZenohSettings::default()
        }
        .relative_to(dir)
    }

    fn temp_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("softmesh-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn a_tls_client_with_its_files_is_secured() {
        let dir = temp_dir("secured-ok");
        assert_eq!(secured(&dir).check_secured(), Ok(()));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn every_way_around_the_router_is_named() {
        let dir = temp_dir("secured-gaps");
        let mut settings = secured(&dir);
        settings.mode = ZenohMode::Peer;
        settings.connect.push("tcp/127.0.0.1:7447".into());
        settings.listen.push("tcp/0.0.0.0:0".into());
        settings.multicast_scouting = true;
        std::fs::remove_file(dir.join("n.key")).unwrap();
        let err = settings.check_secured().unwrap_err();
        assert_eq!(
            err.gaps,
            [
                SecurityGap::NotClient(ZenohMode::Peer),
                SecurityGap::PlainEndpoint("tcp/127.0.0.1:7447".into()),
                SecurityGap::Listens("tcp/0.0.0.0:0".into()),
                SecurityGap::Scouting,
                SecurityGap::MissingFile {
                    what: "key",
                    path: dir.join("n.key")
                },
            ]
        );
        let text = err.to_string();
        assert!(text.contains("mode = \"client\""), "{text}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn no_router_and_no_certificates_are_gaps_and_unsecured_settings_pass() {
        let settings = ZenohSettings {
            mode: ZenohMode::Client,
            secured: true,
            ..ZenohSettings::default()
        };
        assert_eq!(
            settings.check_secured().unwrap_err().gaps,
            [SecurityGap::NoRouter, SecurityGap::NoTls]
        );
        assert_eq!(ZenohSettings::default().check_secured(), Ok(()));
    }
}
