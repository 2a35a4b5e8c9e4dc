//! The link's credentials in a rig file: required for units on other hosts unless the rig says
//! `insecure_link = true`, all three keys or none, TLS endpoints with them, and the files
//! themselves (readable PEM, a private key its owner's only) checked with every error naming the
//! file, the key and the path.

mod common;

use common::{named, refused};
use hilrig_config::{BUILTIN_RIGS, check_credential_files, parse};
use std::os::unix::fs::PermissionsExt;
use std::path::Path;

/// The car with its rear unit on host "stand-b", plant on "control"; `rig_extra` goes into
/// `[rig]`, `a` and `b` into each `[[host]]`.
fn remote_car(rig_extra: &str, scheme: &str, a: &str, b: &str) -> String {
    let car = BUILTIN_RIGS
        .iter()
        .find(|(n, _)| *n == "awd-car")
        .map(|(_, t)| t.to_string())
        .unwrap();
    let text = car
        .replacen(
            "rate_hz = 1000",
            &format!("rate_hz = 1000\nplant_host = \"control\"\n{rig_extra}"),
            1,
        )
        .replacen(
            "inertia_kgm2 = 0.06\n",
            "inertia_kgm2 = 0.06\nhost = \"stand-b\"\nlatency_budget_ticks = 2\n",
            1,
        );
    format!(
        "{text}\n[[host]]\nname = \"control\"\nlisten = [\"{scheme}/10.0.0.1:7447\"]\n{a}\n\
         \n[[host]]\nname = \"stand-b\"\nlisten = [\"{scheme}/10.0.0.2:7447\"]\n{b}\n"
    )
}

fn creds(host: &str) -> String {
    format!(
        "ca_certificate = \"creds/rig-ca.pem\"\ncertificate = \"creds/{host}.pem\"\n\
         private_key = \"creds/{host}.key\""
    )
}

fn secured() -> String {
    remote_car("", "quic", &creds("control"), &creds("stand-b"))
}

#[test]
fn a_remote_rig_without_credentials_is_refused_unless_it_says_insecure_link() {
    let label = "broken/no-credentials.toml";
    let e = refused(label, &remote_car("", "tcp", "", ""));
    for (i, host) in ["control", "stand-b"].iter().enumerate() {
        named(
            &e,
            label,
            &format!("host[{i}].ca_certificate"),
            &[host, "no credentials", "insecure_link = true"],
        );
    }
    let rig = parse(
        &remote_car("insecure_link = true", "tcp", "", ""),
        "ok",
        None,
    )
    .expect("an insecure two-host rig");
    assert!(rig.insecure_link && rig.link_is_insecure());
    assert!(rig.hosts.iter().all(|h| h.credentials.is_none()));

    // One machine: no link, nothing to secure, nothing to warn about.
    let car = parse(BUILTIN_RIGS[0].1, "builtin", None).unwrap();
    assert!(!car.link_is_insecure());
}

#[test]
fn credentials_resolve_from_the_config_folder_and_need_quic_endpoints() {
    let rig = parse(&secured(), "rig.toml", Some(Path::new("/lab/rig"))).expect("secured rig");
    assert!(!rig.insecure_link && !rig.link_is_insecure());
    let c = rig.hosts[1].credentials.as_ref().unwrap();
    assert_eq!(c.ca_certificate, Path::new("/lab/rig/creds/rig-ca.pem"));
    assert_eq!(c.certificate, Path::new("/lab/rig/creds/stand-b.pem"));
    assert_eq!(c.private_key, Path::new("/lab/rig/creds/stand-b.key"));

    let label = "broken/tcp-with-credentials.toml";
    let text = remote_car("", "tcp", &creds("control"), &creds("stand-b"));
    named(
        &refused(label, &text),
        label,
        "host[1].listen[0]",
        &["plain TCP", "quic/"],
    );

    let label = "broken/partial.toml";
    let partial = creds("stand-b").replace("private_key = \"creds/stand-b.key\"", "");
    let text = remote_car("", "quic", &creds("control"), &partial);
    named(
        &refused(label, &text),
        label,
        "host[1].private_key",
        &["all three or none"],
    );

    let label = "broken/both.toml";
    let text = remote_car(
        "insecure_link = true",
        "quic",
        &creds("control"),
        &creds("stand-b"),
    );
    named(
        &refused(label, &text),
        label,
        "rig.insecure_link",
        &["has credentials"],
    );

    // Zenoh's TLS over TCP is refused with its reason, with credentials or without.
    let label = "broken/tls.toml";
    let text = remote_car("", "tls", &creds("control"), &creds("stand-b"));
    named(
        &refused(label, &text),
        label,
        "host[0].listen[0]",
        &["TLS over TCP", "both directions", "quic/"],
    );
}

/// A folder with the secured rig and its files (contents only as PEM-shaped as the check reads).
fn folder(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("hilrig-cred-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("creds")).unwrap();
    let cert = "-----BEGIN CERTIFICATE-----\nMIIB\n-----END CERTIFICATE-----\n";
    let key = "-----BEGIN PRIVATE KEY-----\nMIGH\n-----END PRIVATE KEY-----\n";
    std::fs::write(dir.join("creds/rig-ca.pem"), cert).unwrap();
    for host in ["control", "stand-b"] {
        std::fs::write(dir.join(format!("creds/{host}.pem")), cert).unwrap();
        let path = dir.join(format!("creds/{host}.key"));
        std::fs::write(&path, key).unwrap();
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o600)).unwrap();
    }
    dir
}

#[test]
fn credential_files_must_exist_be_pem_and_keep_the_key_private() {
    let dir = folder("files");
    let rig = parse(&secured(), "rig.toml", Some(&dir)).unwrap();
    check_credential_files(&rig, None).expect("every file in place");

    let key = dir.join("creds/stand-b.key");
    std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o644)).unwrap();
    let e = check_credential_files(&rig, None).unwrap_err();
    let m = named(
        &e,
        "rig.toml",
        "host[1].private_key",
        &["mode 644", "chmod 600"],
    );
    assert!(m.reason.contains(&key.display().to_string()), "{m}");
    // Only the host asked about: the plant's host does not hold stand-b's key.
    check_credential_files(&rig, Some("control")).expect("control's files are fine");
    assert!(check_credential_files(&rig, Some("stand-b")).is_err());
    std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o620)).unwrap();
    assert!(
        check_credential_files(&rig, Some("stand-b")).is_err(),
        "group-writable"
    );
    std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o600)).unwrap();

    std::fs::remove_file(dir.join("creds/rig-ca.pem")).unwrap();
    std::fs::write(dir.join("creds/control.pem"), "secret line\n").unwrap();
    let e = check_credential_files(&rig, None).unwrap_err();
    named(
        &e,
        "rig.toml",
        "host[0].ca_certificate",
        &["cannot read", "rig-ca.pem"],
    );
    named(&e, "rig.toml", "host[1].ca_certificate", &["cannot read"]);
    let m = named(
        &e,
        "rig.toml",
        "host[0].certificate",
        &["is not a PEM certificate"],
    );
    assert!(!m.reason.contains("secret line"), "never quoted: {m}");
    let _ = std::fs::remove_dir_all(&dir);
}
