//! The link's credentials from the command line: `hilrig credentials` makes them, `hilrig check`
//! and `hilrig bridge` read them (a missing file or a key others may read is refused, naming
//! the key and the path), and a rig with remote units is refused without them unless it says
//! `insecure_link = true`, which every process then warns about. No network is needed: each
//! refusal comes before a bridge opens a socket.

use crate::harness::*;
use std::os::unix::fs::PermissionsExt;
use std::time::Duration;

/// The car with its rear unit on "stand-b": `rig_extra` goes into `[rig]`, `host_extra` into
/// each `[[host]]` (`HOST` replaced by its name).
fn two_hosts(rig_extra: &str, scheme: &str, host_extra: &str) -> String {
    let host = |name: &str, addr: &str| {
        format!(
            "\n[[host]]\nname = \"{name}\"\nlisten = [\"{scheme}/{addr}:7447\"]\n{}\n",
            host_extra.replace("HOST", name)
        )
    };
    car_config("lockstep", "builtin:accel-brake", 1.0)
        .replace(
            "rate_hz = 1000",
            &format!("rate_hz = 1000\nplant_host = \"control\"\n{rig_extra}"),
        )
        .replace(
            "inertia_kgm2 = 0.06\n",
            "inertia_kgm2 = 0.06\nhost = \"stand-b\"\n",
        )
        + &host("control", "10.0.0.1")
        + &host("stand-b", "10.0.0.2")
}

const CREDS: &str = "ca_certificate = \"creds/rig-ca.pem\"\ncertificate = \"creds/HOST.pem\"\n\
                     private_key = \"creds/HOST.key\"";

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn mode(path: &std::path::Path) -> u32 {
    std::fs::metadata(path).unwrap().permissions().mode() & 0o777
}

#[test]
fn credentials_are_made_for_every_host_and_checked() {
    let sb = Sandbox::new("credentials-made");
    let path = sb.write("rig.toml", &two_hosts("", "quic", CREDS));
    let config = path.to_str().unwrap();
    let t = Duration::from_secs(30);
    let out = sb.run(&["credentials", config, "--out", "creds"], t);
    assert!(out.status.success(), "{}", describe(&out));
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(
        said.contains("private_key = \"creds/stand-b.key\""),
        "{said}"
    );
    assert_eq!(mode(&sb.dir.join("creds/rig-ca.pem")), 0o644);
    for host in ["control", "stand-b"] {
        assert_eq!(mode(&sb.dir.join(format!("creds/{host}.key"))), 0o600);
        let cert = std::fs::read_to_string(sb.dir.join(format!("creds/{host}.pem"))).unwrap();
        assert!(cert.starts_with("-----BEGIN CERTIFICATE-----"), "{cert}");
    }
    assert!(
        !sb.dir.join("creds/rig-ca.key").exists(),
        "the CA's key is not kept"
    );
    // Never over existing credentials.
    let again = sb.run(&["credentials", config, "--out", "creds"], t);
    assert_eq!(again.status.code(), Some(2), "{}", describe(&again));
    assert!(
        stderr(&again).contains("never overwritten"),
        "{}",
        describe(&again)
    );

    let out = sb.run(&["check", config], t);
    assert!(out.status.success(), "{}", describe(&out));

    // A key others may read: refused by check and by the bridge, before any socket.
    let key = sb.dir.join("creds/stand-b.key");
    std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o644)).unwrap();
    for args in [
        &["check", config][..],
        &["check", config, "--host", "stand-b"],
        &["bridge", config, "--host", "stand-b"],
    ] {
        let out = sb.run(args, t);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", describe(&out));
        let err = stderr(&out);
        assert!(
            err.contains("host[1].private_key") && err.contains(key.to_str().unwrap()),
            "{args:?}: {err}"
        );
    }
    // The plant's host holds no other host's key: `--host` checks its own only.
    let out = sb.run(&["check", config, "--host", "control"], t);
    assert!(out.status.success(), "{}", describe(&out));

    std::fs::remove_file(sb.dir.join("creds/control.key")).unwrap();
    let out = sb.run(&["check", config, "--host", "control"], t);
    assert_eq!(out.status.code(), Some(2), "{}", describe(&out));
    assert!(
        stderr(&out).contains("host[0].private_key"),
        "{}",
        describe(&out)
    );
    assert!(stderr(&out).contains("control.key"), "{}", describe(&out));
}

#[test]
fn a_remote_rig_without_credentials_is_refused_unless_insecure_link_says_so() {
    let sb = Sandbox::new("credentials-none");
    let t = Duration::from_secs(30);
    let path = sb.write("rig.toml", &two_hosts("", "tcp", ""));
    let out = sb.run(&["check", path.to_str().unwrap()], t);
    assert_eq!(out.status.code(), Some(2), "{}", describe(&out));
    let err = stderr(&out);
    assert!(
        err.contains("host[0].ca_certificate") && err.contains("insecure_link = true"),
        "{err}"
    );

    let path = sb.write(
        "insecure.toml",
        &two_hosts("insecure_link = true", "tcp", ""),
    );
    let out = sb.run(&["check", path.to_str().unwrap()], t);
    assert!(out.status.success(), "{}", describe(&out));
    assert!(
        stderr(&out).contains("WARNING: INSECURE LINK"),
        "{}",
        describe(&out)
    );
}
