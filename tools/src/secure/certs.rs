//! The site CA and the certificates it signs (rcgen): ECDSA P-256 keys,
//! one certificate per node with `<role>.<node>` as its common name, and
//! the router's with the names and addresses nodes reach it by.

use std::net::IpAddr;
use std::path::Path;

use rcgen::{
    BasicConstraints, CertificateParams, DistinguishedName, DnType, ExtendedKeyUsagePurpose, IsCa,
    Issuer, KeyPair, KeyUsagePurpose, SanType,
};
use time::{Duration, OffsetDateTime};

use crate::ToolError;

/// A PEM certificate and its PEM private key.
pub struct Issued {
    pub cert_pem: String,
    pub key_pem: String,
}

/// The site's certificate authority: its certificate and signing key.
pub struct SiteCa {
    cert_pem: String,
    key: KeyPair,
}

fn failed(what: &str) -> impl Fn(rcgen::Error) -> ToolError + '_ {
    move |e| ToolError::Failed(format!("{what}: {e}"))
}

fn name(common_name: &str, site: &str) -> DistinguishedName {
    let mut dn = DistinguishedName::new();
    dn.push(DnType::OrganizationName, format!("softmesh site {site}"));
    dn.push(DnType::CommonName, common_name);
    dn
}

/// When a certificate made now is valid: from an hour ago (clocks of a
/// site's hosts differ) for `days` days.
fn validity(params: &mut CertificateParams, days: u32) {
    let now = OffsetDateTime::now_utc();
    params.not_before = now - Duration::hours(1);
    params.not_after = now + Duration::days(i64::from(days));
}

impl SiteCa {
    /// A new CA for `site`, valid `days` days.
    pub fn create(site: &str, days: u32) -> Result<Self, ToolError> {
        let key = KeyPair::generate().map_err(failed("CA key"))?;
        let mut params = CertificateParams::default();
        params.distinguished_name = name(&format!("softmesh {site} CA"), site);
        params.is_ca = IsCa::Ca(BasicConstraints::Constrained(0));
        params.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign];
        validity(&mut params, days);
        let cert = params.self_signed(&key).map_err(failed("CA certificate"))?;
        Ok(Self {
            cert_pem: cert.pem(),
            key,
        })
    }

    /// The CA kept in `ca.pem` and `ca.key` (to issue new certificates
    /// that the site's nodes already trust).
    pub fn load(cert: &Path, key: &Path) -> Result<Self, ToolError> {
        let read = |path: &Path| {
            std::fs::read_to_string(path).map_err(|e| ToolError::File {
                path: path.to_owned(),
                detail: e.to_string(),
            })
        };
        let cert_pem = read(cert)?;
        let key = KeyPair::from_pem(&read(key)?).map_err(|e| ToolError::File {
            path: key.to_owned(),
            detail: format!("not a private key: {e}"),
        })?;
        Issuer::from_ca_cert_pem(&cert_pem, &key).map_err(|e| ToolError::File {
            path: cert.to_owned(),
            detail: format!("not a CA certificate: {e}"),
        })?;
        Ok(Self { cert_pem, key })
    }

    /// The CA's certificate (every node's `root_ca`).
    pub fn cert_pem(&self) -> &str {
        &self.cert_pem
    }

    /// The CA's private key: keep it off the robot.
    pub fn key_pem(&self) -> String {
        self.key.serialize_pem()
    }

    /// A node's client certificate: `common_name`, valid `days` days
    /// (negative: already expired, for tests of refusal).
    pub fn issue_node(
        &self,
        common_name: &str,
        site: &str,
        days: i64,
    ) -> Result<Issued, ToolError> {
        let mut params = CertificateParams::new(Vec::<String>::new()).map_err(failed("node"))?;
        params.distinguished_name = name(common_name, site);
        params.extended_key_usages = vec![ExtendedKeyUsagePurpose::ClientAuth];
        let now = OffsetDateTime::now_utc();
        if days >= 0 {
            params.not_before = now - Duration::hours(1);
            params.not_after = now + Duration::days(days);
        } else {
            params.not_before = now + Duration::days(days * 2);
            params.not_after = now + Duration::days(days);
        }
        self.sign(params, common_name)
    }

    /// The router's server certificate for the DNS names and IP addresses
    /// in `addresses` (what nodes connect to), valid `days` days.
    pub fn issue_router(
        &self,
        site: &str,
        addresses: &[String],
        days: u32,
    ) -> Result<Issued, ToolError> {
        let mut params = CertificateParams::default();
        params.distinguished_name = name(&format!("router.{site}"), site);
        params.subject_alt_names = addresses
            .iter()
            .map(|a| match a.parse::<IpAddr>() {
                Ok(ip) => Ok(SanType::IpAddress(ip)),
                Err(_) => a.clone().try_into().map(SanType::DnsName).map_err(|_| {
                    ToolError::Usage(format!(
                        "router address {a:?} is not a host name or IP address"
                    ))
                }),
            })
            .collect::<Result<_, _>>()?;
        // Routers of a site also link to each other: server and client.
        params.extended_key_usages = vec![
            ExtendedKeyUsagePurpose::ServerAuth,
            ExtendedKeyUsagePurpose::ClientAuth,
        ];
        validity(&mut params, days);
        self.sign(params, "router")
    }

    fn sign(&self, params: CertificateParams, what: &str) -> Result<Issued, ToolError> {
        let key = KeyPair::generate().map_err(failed(what))?;
        let issuer = Issuer::from_ca_cert_pem(&self.cert_pem, &self.key).map_err(failed("CA"))?;
        let cert = params.signed_by(&key, &issuer).map_err(failed(what))?;
        Ok(Issued {
            cert_pem: cert.pem(),
            key_pem: key.serialize_pem(),
        })
    }
}
