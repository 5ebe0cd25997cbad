//! A mesh's identity: which processes exchange samples with each other.
//!
//! A mesh is a site plus an optional domain (like `ROS_DOMAIN_ID`). Every
//! key a process builds is scoped by its mesh ([`crate::keys`]), and the
//! iceoryx2 service names are those keys, so two meshes on one host (or one
//! Zenoh network) never see each other's samples:
//!
//! | mesh                      | keys                                   |
//! |---------------------------|----------------------------------------|
//! | site `lab`, no domain     | `softmesh/lab/raw/j1/a1` (the classic layout) |
//! | site `lab`, domain `7`    | `softmesh.7/lab/raw/j1/a1`             |
//!
//! A domain is a key segment (1..=64 bytes of `[A-Za-z0-9_.-]`). Processes
//! take it from their config (`domain = ...`), a `--domain` flag, or the
//! [`DOMAIN_ENV`] environment variable as fallback ([`choose_domain`]).

use std::fmt;
use std::str::FromStr;

use crate::error::SchemaError;
use crate::keys::{validate_segment, Site, ROOT};

/// The environment variable every softmesh process reads its domain from
/// when neither its flags nor its config set one.
pub const DOMAIN_ENV: &str = "SOFTMESH_DOMAIN";

/// Separates [`ROOT`] from the domain in the first key segment
/// (`softmesh.<domain>`).
pub const DOMAIN_SEPARATOR: char = '.';

/// A validated domain name (a key segment, e.g. `7` or `bench-a`).
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Domain(String);

impl Domain {
    /// Validates and wraps `name`.
    pub fn new(name: &str) -> Result<Self, SchemaError> {
        validate_segment("domain", name)?;
        Ok(Self(name.to_owned()))
    }

    /// The domain name.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl FromStr for Domain {
    type Err = SchemaError;

    fn from_str(s: &str) -> Result<Self, SchemaError> {
        Self::new(s)
    }
}

impl fmt::Display for Domain {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// A mesh's identity: the site plus an optional domain.
#[derive(Debug, Clone, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Mesh {
    site: Site,
    domain: Option<Domain>,
}

impl Mesh {
    /// Validates both names; `domain: None` gives the classic,
    /// unscoped layout `softmesh/<site>/...`.
    pub fn new(site: &str, domain: Option<&str>) -> Result<Self, SchemaError> {
        Ok(Self {
            site: Site::new(site)?,
            domain: domain.map(Domain::new).transpose()?,
        })
    }

    /// A mesh from names already validated.
    pub fn from_parts(site: Site, domain: Option<Domain>) -> Self {
        Self { site, domain }
    }

    /// The site.
    pub fn site(&self) -> &Site {
        &self.site
    }

    /// The domain, if any.
    pub fn domain(&self) -> Option<&Domain> {
        self.domain.as_ref()
    }

    /// The same site in another domain.
    pub fn with_domain(self, domain: Option<Domain>) -> Self {
        Self { domain, ..self }
    }
}

impl From<Site> for Mesh {
    fn from(site: Site) -> Self {
        Self { site, domain: None }
    }
}

impl fmt::Display for Mesh {
    /// `site lab` or `site lab, domain 7`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "site {}", self.site)?;
        if let Some(domain) = &self.domain {
            write!(f, ", domain {domain}")?;
        }
        Ok(())
    }
}

/// What scopes a key: a site and perhaps a domain. Every key builder in
/// [`crate::keys`] takes one. A plain site name (`"lab"`, a `String`, a
/// [`Site`]) is a mesh without a domain; a process on a mesh passes its
/// [`Mesh`].
pub trait KeyScope {
    /// The site segment (validated when a key is built).
    fn site_name(&self) -> &str;
    /// The domain segment, if any (validated when a key is built).
    fn domain_name(&self) -> Option<&str>;
}

impl KeyScope for str {
    fn site_name(&self) -> &str {
        self
    }
    fn domain_name(&self) -> Option<&str> {
        None
    }
}

impl KeyScope for String {
    fn site_name(&self) -> &str {
        self
    }
    fn domain_name(&self) -> Option<&str> {
        None
    }
}

impl KeyScope for Site {
    fn site_name(&self) -> &str {
        self.as_str()
    }
    fn domain_name(&self) -> Option<&str> {
        None
    }
}

impl KeyScope for Mesh {
    fn site_name(&self) -> &str {
        self.site.as_str()
    }
    fn domain_name(&self) -> Option<&str> {
        self.domain.as_ref().map(Domain::as_str)
    }
}

impl<T: KeyScope + ?Sized> KeyScope for &T {
    fn site_name(&self) -> &str {
        (**self).site_name()
    }
    fn domain_name(&self) -> Option<&str> {
        (**self).domain_name()
    }
}

/// The first key segment of a scope: `softmesh`, or `softmesh.<domain>`.
pub fn root_segment(domain: Option<&str>) -> Result<String, SchemaError> {
    match domain {
        None => Ok(ROOT.to_owned()),
        Some(domain) => {
            validate_segment("domain", domain)?;
            Ok(format!("{ROOT}{DOMAIN_SEPARATOR}{domain}"))
        }
    }
}

/// The domain a first key segment names: `Some(None)` for `softmesh`,
/// `Some(Some(domain))` for `softmesh.<domain>`, `None` for anything else.
pub fn parse_root(segment: &str) -> Option<Option<&str>> {
    if segment == ROOT {
        return Some(None);
    }
    let domain = segment.strip_prefix(ROOT)?.strip_prefix(DOMAIN_SEPARATOR)?;
    validate_segment("domain", domain).ok()?;
    Some(Some(domain))
}

/// The domain a process uses: its flag, else its config, else the
/// environment ([`DOMAIN_ENV`]; empty counts as unset).
pub fn choose_domain<'a>(
    flag: Option<&'a str>,
    config: Option<&'a str>,
    env: Option<&'a str>,
) -> Option<&'a str> {
    flag.or(config)
        .or(env.map(str::trim).filter(|e| !e.is_empty()))
}
