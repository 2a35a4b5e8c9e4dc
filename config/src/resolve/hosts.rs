//! `[[host]]`, `[rig] plant_host`, `[rig] insecure_link` and `[[unit]] host`, checked: unique
//! host names with QUIC (or, on an insecure link, TCP) endpoints, each host's credentials, and
//! every host named by the plant or a unit one of them. What hosts are for: [`Host`].
//!
//! The credential files are not read here: every host loads the same file, and each machine
//! holds only its own private key. [`check_credential_files`] reads them for the hosts a
//! command is about (`hilrig check`, and each bridge for its own host at start).

use crate::error::{ConfigError, ConfigErrors};
use crate::raw::RawHost;
use crate::resolve::check::Check;
use crate::resolve::files::config_path;
use crate::rig::{Credentials, Host, Rig};
use std::net::{IpAddr, SocketAddr};
use std::os::unix::fs::PermissionsExt;
use std::path::Path;

/// The transport of an authenticated link: QUIC, whose TLS 1.3 handshake authenticates both
/// hosts (the `zenoh` crate's `transport_quic` feature).
const QUIC: &str = "quic/";
/// Zenoh's TLS over TCP, which this build does not speak (see [`resolve_listen`]).
const TLS: &str = "tls/";
/// The transport of an insecure link (`[rig] insecure_link = true`).
const TCP: &str = "tcp/";

/// `[[host]]`, in config order; credential paths resolve from `dir`.
pub(crate) fn resolve_hosts(c: &mut Check, raw: &[RawHost], dir: Option<&Path>) -> Vec<Host> {
    let mut hosts = Vec::new();
    for (i, h) in raw.iter().enumerate() {
        let key = format!("host[{i}]");
        c.id(&format!("{key}.name"), &h.name);
        if raw[..i].iter().any(|o| o.name == h.name) {
            c.fail(
                &format!("{key}.name"),
                format!("host name '{}' is used twice", h.name),
            );
        }
        let credentials = resolve_credentials(c, &key, h, dir);
        resolve_listen(c, &key, &h.listen, credentials.is_some());
        hosts.push(Host {
            name: h.name.clone(),
            listen: h.listen.clone(),
            credentials,
        });
    }
    hosts
}

/// A host's three credential keys: all or none.
fn resolve_credentials(
    c: &mut Check,
    key: &str,
    h: &RawHost,
    dir: Option<&Path>,
) -> Option<Credentials> {
    let given = [
        ("ca_certificate", &h.ca_certificate),
        ("certificate", &h.certificate),
        ("private_key", &h.private_key),
    ];
    match given.iter().filter(|(_, v)| v.is_some()).count() {
        0 => return None,
        3 => {}
        _ => {
            for (name, _) in given.iter().filter(|(_, v)| v.is_none()) {
                c.fail(
                    &format!("{key}.{name}"),
                    "missing: a host's credentials are ca_certificate, certificate and \
                     private_key, all three or none",
                );
            }
            return None;
        }
    }
    let path = |v: &Option<String>| config_path(v.as_deref().unwrap_or_default(), dir);
    Some(Credentials {
        ca_certificate: path(&h.ca_certificate),
        certificate: path(&h.certificate),
        private_key: path(&h.private_key),
    })
}

/// A host's `listen` endpoints: `quic/ADDR:PORT` with credentials, `tcp/ADDR:PORT` without.
/// `tls/` is refused with its reason: Zenoh 1.10's TLS-over-TCP link lets its reader and writer
/// use one rustls connection at once, and under a rig's traffic in both directions the writer
/// sees the reader's transient state and drops the link within seconds.
fn resolve_listen(c: &mut Check, key: &str, listen: &[String], secured: bool) {
    if listen.is_empty() {
        c.fail(
            &format!("{key}.listen"),
            "give at least one Zenoh endpoint to listen on, e.g. [\"quic/10.0.0.2:7447\"]",
        );
    }
    let (want, other) = if secured { (QUIC, TCP) } else { (TCP, QUIC) };
    for (j, endpoint) in listen.iter().enumerate() {
        let shown = bounded(endpoint);
        let reason = match endpoint.strip_prefix(want) {
            Some(addr) if addr.parse::<SocketAddr>().is_ok() => continue,
            Some(_) => format!(
                "'{shown}' is not a Zenoh endpoint: write {want}ADDRESS:PORT with a numeric \
                 address, e.g. \"{want}10.0.0.2:7447\""
            ),
            None if endpoint.starts_with(TLS) => format!(
                "'{shown}' is Zenoh's TLS over TCP, which drops a rig's link under traffic in \
                 both directions (Zenoh 1.10): write \"{want}…\"{}",
                if secured {
                    " (QUIC: TLS 1.3 with mutual authentication, over UDP)"
                } else {
                    ""
                }
            ),
            None if endpoint.starts_with(other) && secured => format!(
                "'{shown}' is plain TCP, but this host has credentials: write \"{QUIC}…\" (the \
                 link is QUIC: TLS 1.3 with mutual authentication)"
            ),
            None if endpoint.starts_with(other) => format!(
                "'{shown}' is QUIC, but this host has no credentials: give its ca_certificate, \
                 certificate and private_key (or, on an insecure link, write \"{TCP}…\")"
            ),
            None => format!(
                "'{shown}' is not a Zenoh endpoint this build speaks: write {want}ADDRESS:PORT, \
                 e.g. \"{want}10.0.0.2:7447\""
            ),
        };
        c.fail(&format!("{key}.listen[{j}]"), reason);
    }
}

/// `text`, cut to 80 characters (an endpoint is quoted in errors; a long one is not echoed whole).
fn bounded(text: &str) -> String {
    match text.char_indices().nth(80) {
        Some((cut, _)) => format!("{}…", &text[..cut]),
        None => text.to_string(),
    }
}

/// `[rig] insecure_link`: required to be true for a rig with remote units whose hosts have no
/// credentials, refused beside credentials. `remote`: some unit runs on another host than the
/// plant.
pub(crate) fn resolve_insecure_link(
    c: &mut Check,
    insecure_link: Option<bool>,
    hosts: &[Host],
    remote: bool,
) -> bool {
    let insecure = insecure_link.unwrap_or(false);
    for (i, h) in hosts.iter().enumerate() {
        match (&h.credentials, insecure) {
            (Some(_), true) => c.fail(
                "rig.insecure_link",
                format!(
                    "is true, but host[{i}] ('{}') has credentials: remove insecure_link to \
                     authenticate the link, or the host's credentials to run it insecure",
                    h.name
                ),
            ),
            (None, false) if remote => c.fail(
                &format!("host[{i}].ca_certificate"),
                format!(
                    "host '{}' has no credentials, and units run on other hosts than the \
                     plant: give its ca_certificate, certificate and private_key (`hilrig \
                     credentials CONFIG --out DIR` makes them), or set `insecure_link = true` \
                     in [rig] to let anyone on the network command the rig",
                    h.name
                ),
            ),
            _ => {}
        }
    }
    insecure
}

/// Reads the credential files of `host` (every host when `None`): each must be a readable PEM
/// file of its kind, and a private key readable and writable by its owner only. Errors name the
/// config file, the `host[i]` key and the path; a file's contents are never quoted.
pub fn check_credential_files(rig: &Rig, host: Option<&str>) -> Result<(), ConfigErrors> {
    let mut errors = Vec::new();
    for (i, h) in rig.hosts.iter().enumerate() {
        if host.is_some_and(|name| name != h.name) {
            continue;
        }
        let Some(cred) = &h.credentials else { continue };
        let mut fail = |name: &str, reason: String| {
            errors.push(ConfigError::new(
                &rig.source.label,
                &format!("host[{i}].{name}"),
                reason,
            ))
        };
        for (name, path, kind) in [
            ("ca_certificate", &cred.ca_certificate, PemKind::Certificate),
            ("certificate", &cred.certificate, PemKind::Certificate),
            ("private_key", &cred.private_key, PemKind::PrivateKey),
        ] {
            if let Err(reason) = check_pem_file(path, kind) {
                fail(name, reason);
            }
        }
    }
    if errors.is_empty() {
        Ok(())
    } else {
        Err(ConfigErrors(errors))
    }
}

/// A rig's name and its hosts' names with the addresses each listens on.
pub type HostAddresses = (String, Vec<(String, Vec<IpAddr>)>);

/// The `[rig] name` of rig file `text` (labelled `label` in errors), its `[[host]]` names and
/// the addresses each listens on, read without the rest of the rig's checks: what `hilrig
/// credentials` makes certificates for, before the file names any credentials.
pub fn listen_addresses(text: &str, label: &str) -> Result<HostAddresses, ConfigErrors> {
    let raw: crate::raw::RawRig =
        toml::from_str(text).map_err(|e| ConfigError::from_toml(label, text, &e))?;
    let mut c = Check::new(label);
    c.id("rig.name", &raw.rig.name);
    if raw.host.is_empty() {
        c.fail(
            "host",
            "no [[host]] table: a rig on one machine has no link to secure",
        );
    }
    let mut out = Vec::new();
    for (i, h) in raw.host.iter().enumerate() {
        c.id(&format!("host[{i}].name"), &h.name);
        let mut ips = Vec::new();
        for (j, endpoint) in h.listen.iter().enumerate() {
            let addr = endpoint
                .strip_prefix(QUIC)
                .or_else(|| endpoint.strip_prefix(TCP))
                .and_then(|a| a.parse::<SocketAddr>().ok());
            match addr {
                Some(a) => ips.push(a.ip()),
                None => c.fail(
                    &format!("host[{i}].listen[{j}]"),
                    format!(
                        "'{}' is not a Zenoh endpoint: write {QUIC}ADDRESS:PORT with a numeric \
                         address, e.g. \"{QUIC}10.0.0.2:7447\"",
                        bounded(endpoint)
                    ),
                ),
            }
        }
        out.push((h.name.clone(), ips));
    }
    c.finish(|| (raw.rig.name, out))
}

/// What a credential file holds.
#[derive(Clone, Copy, PartialEq, Eq)]
enum PemKind {
    Certificate,
    PrivateKey,
}

/// Longest credential file read, bytes (a certificate chain is a few kB).
const MAX_PEM_BYTES: u64 = 1 << 20;

/// Why `path` is not a usable file of `kind`, if it is not.
fn check_pem_file(path: &Path, kind: PemKind) -> Result<(), String> {
    let shown = path.display();
    let hint = "(relative paths resolve from the config file's folder)";
    let meta = std::fs::metadata(path).map_err(|e| format!("cannot read '{shown}': {e} {hint}"))?;
    if !meta.is_file() {
        return Err(format!("'{shown}' is not a file"));
    }
    let mode = meta.permissions().mode() & 0o777;
    if kind == PemKind::PrivateKey && mode & 0o077 != 0 {
        return Err(format!(
            "'{shown}' is a private key that group or others may access (mode {mode:03o}): \
             make it its owner's only (chmod 600 '{shown}')"
        ));
    }
    if meta.len() > MAX_PEM_BYTES {
        return Err(format!("'{shown}' is not a PEM file (larger than 1 MiB)"));
    }
    let text = std::fs::read(path).map_err(|e| format!("cannot read '{shown}': {e} {hint}"))?;
    let text = String::from_utf8_lossy(&text);
    let ok = match kind {
        PemKind::Certificate => text.contains("-----BEGIN CERTIFICATE-----"),
        PemKind::PrivateKey => text
            .lines()
            .any(|l| l.starts_with("-----BEGIN ") && l.trim_end().ends_with("PRIVATE KEY-----")),
    };
    if !ok {
        let what = match kind {
            PemKind::Certificate => "a PEM certificate (-----BEGIN CERTIFICATE-----)",
            PemKind::PrivateKey => "a PEM private key (-----BEGIN PRIVATE KEY-----)",
        };
        return Err(format!("'{shown}' is not {what}"));
    }
    Ok(())
}

/// `[rig] plant_host`, checked against the hosts; required once any unit names a host.
pub(crate) fn resolve_plant_host(
    c: &mut Check,
    plant_host: Option<&str>,
    hosts: &[Host],
    unit_hosts: &[Option<&str>],
) -> Option<String> {
    let known = |name: &str| hosts.iter().any(|h| h.name == name);
    let names = || {
        hosts
            .iter()
            .map(|h| h.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    if let Some(p) = plant_host
        && !known(p)
    {
        c.fail(
            "rig.plant_host",
            format!("no [[host]] named '{p}' (hosts: {})", names()),
        );
    }
    for (i, host) in unit_hosts.iter().enumerate() {
        if let Some(h) = host {
            if !known(h) {
                c.fail(
                    &format!("unit[{i}].host"),
                    format!(
                        "no [[host]] named '{h}' (hosts: {})",
                        if hosts.is_empty() {
                            "none".to_string()
                        } else {
                            names()
                        }
                    ),
                );
            } else if plant_host.is_none() {
                c.fail(
                    "rig.plant_host",
                    format!(
                        "unit[{i}] runs on host '{h}': say which [[host]] the plant runs on \
                         (`plant_host = \"…\"` in [rig])"
                    ),
                );
            }
        }
    }
    plant_host.map(str::to_string)
}
