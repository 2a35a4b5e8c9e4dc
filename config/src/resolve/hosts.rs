//! `[[host]]`, `[rig] plant_host` and `[[unit]] host`, checked: unique host names with TCP
//! endpoints, and every host named by the plant or a unit one of them. What hosts are for:
//! [`Host`].

use crate::raw::RawHost;
use crate::resolve::check::Check;
use crate::rig::Host;
use std::net::SocketAddr;

/// The transport this build's bridge speaks (the `zenoh` crate's `transport_tcp` feature only:
/// no TLS or QUIC stacks to build, nothing a plain machine lacks).
const TRANSPORT: &str = "tcp/";

/// `[[host]]`, in config order.
pub(crate) fn resolve_hosts(c: &mut Check, raw: &[RawHost]) -> Vec<Host> {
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
        if h.listen.is_empty() {
            c.fail(
                &format!("{key}.listen"),
                "give at least one Zenoh endpoint to listen on, e.g. [\"tcp/10.0.0.2:7447\"]",
            );
        }
        for (j, endpoint) in h.listen.iter().enumerate() {
            let addr = endpoint.strip_prefix(TRANSPORT).unwrap_or("");
            if addr.parse::<SocketAddr>().is_err() {
                c.fail(
                    &format!("{key}.listen[{j}]"),
                    format!(
                        "'{endpoint}' is not a Zenoh TCP endpoint: write tcp/ADDRESS:PORT with a \
                         numeric address, e.g. \"tcp/10.0.0.2:7447\" (this build speaks TCP only)"
                    ),
                );
            }
        }
        hosts.push(Host {
            name: h.name.clone(),
            listen: h.listen.clone(),
        });
    }
    hosts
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
