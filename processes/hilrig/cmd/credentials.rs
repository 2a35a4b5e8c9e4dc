//! `hilrig credentials CONFIG --out DIR`: the link's credentials for a rig's hosts, made with
//! rcgen (ring backend: no C toolchain beyond a compiler, no cmake).
//!
//! It writes a rig CA certificate (`rig-ca.pem`) and, per `[[host]]`, a certificate
//! (`HOST.pem`) and a private key (`HOST.key`, mode 0600). Each host certificate names the
//! host (DNS name and common name) and the addresses of its `listen` endpoints, which is what a
//! connecting bridge verifies, and may both serve and connect (TLS server and client use). The
//! CA's own key is never written: no one can sign another certificate for this rig later;
//! adding a host means making and handing out a new set. Nothing existing is overwritten.

use crate::args::CredentialsArgs;
use hilrig_runtime::exit;
use rcgen::{
    BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, Issuer, KeyPair,
    KeyUsagePurpose, SanType,
};
use std::io::Write;
use std::net::IpAddr;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};

/// Years a certificate stays valid from the day it was made.
const VALID_YEARS: i32 = 5;

/// Writes the credentials; the exit code.
pub fn run(args: CredentialsArgs) -> i32 {
    let label = args.config.display().to_string();
    let text = match std::fs::read_to_string(&args.config) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("hilrig: {label}: cannot read the file: {e}");
            return exit::CONFIG;
        }
    };
    let (rig, hosts) = match hilrig_config::listen_addresses(&text, &label) {
        Ok(h) => h,
        Err(errors) => return super::config_errors(&errors),
    };
    let files = match make(&rig, &hosts) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("hilrig: cannot make the credentials: {e}");
            return exit::INTERNAL;
        }
    };
    if let Some(code) = write_all(&args.out, &files) {
        return code;
    }
    print_keys(&args, &hosts);
    exit::OK
}

/// One file to write: name in the output folder, contents, whether it is secret.
struct File {
    name: String,
    text: String,
    secret: bool,
}

/// The CA certificate and every host's certificate and key.
fn make(rig: &str, hosts: &[(String, Vec<IpAddr>)]) -> Result<Vec<File>, rcgen::Error> {
    let ca_key = KeyPair::generate()?;
    let mut ca = CertificateParams::new(Vec::<String>::new())?;
    ca.is_ca = IsCa::Ca(BasicConstraints::Constrained(0));
    ca.distinguished_name
        .push(DnType::CommonName, format!("hilrig rig '{rig}' CA"));
    ca.key_usages = vec![
        KeyUsagePurpose::KeyCertSign,
        KeyUsagePurpose::DigitalSignature,
    ];
    set_validity(&mut ca);
    let ca_cert = ca.self_signed(&ca_key)?;
    let issuer = Issuer::new(ca, ca_key);
    let mut files = vec![File {
        name: "rig-ca.pem".to_string(),
        text: ca_cert.pem(),
        secret: false,
    }];
    for (name, ips) in hosts {
        let key = KeyPair::generate()?;
        let mut p = CertificateParams::new(vec![name.clone()])?;
        p.subject_alt_names
            .extend(ips.iter().map(|ip| SanType::IpAddress(*ip)));
        p.distinguished_name.push(DnType::CommonName, name.clone());
        p.key_usages = vec![KeyUsagePurpose::DigitalSignature];
        p.extended_key_usages = vec![
            ExtendedKeyUsagePurpose::ServerAuth,
            ExtendedKeyUsagePurpose::ClientAuth,
        ];
        set_validity(&mut p);
        let cert = p.signed_by(&key, &issuer)?;
        files.push(File {
            name: format!("{name}.pem"),
            text: cert.pem(),
            secret: false,
        });
        files.push(File {
            name: format!("{name}.key"),
            text: key.serialize_pem(),
            secret: true,
        });
    }
    Ok(files)
}

/// Valid from the start of today (UTC) for [`VALID_YEARS`].
fn set_validity(p: &mut CertificateParams) {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (year, month, day) = civil_date((secs / 86_400) as i64);
    p.not_before = rcgen::date_time_ymd(year, month, day);
    p.not_after = rcgen::date_time_ymd(year + VALID_YEARS, month, day.min(28));
}

/// The Gregorian date of `days` since 1970-01-01 (H. Hinnant's `civil_from_days`).
fn civil_date(days: i64) -> (i32, u8, u8) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = (doy - (153 * mp + 2) / 5 + 1) as u8;
    let month = if mp < 10 { mp + 3 } else { mp - 9 } as u8;
    let year = (yoe + era * 400 + i64::from(month <= 2)) as i32;
    (year, month, day)
}

/// Writes every file into `out` (created), none over an existing one; the exit code on failure.
fn write_all(out: &Path, files: &[File]) -> Option<i32> {
    if let Some(f) = files.iter().find(|f| out.join(&f.name).exists()) {
        eprintln!(
            "hilrig: '{}' exists: remove it or choose another --out (credentials are never \
             overwritten)",
            out.join(&f.name).display()
        );
        return Some(exit::CONFIG);
    }
    if let Err(e) = std::fs::create_dir_all(out) {
        eprintln!("hilrig: cannot create '{}': {e}", out.display());
        return Some(exit::INTERNAL);
    }
    for f in files {
        let path = out.join(&f.name);
        if let Err(e) = write_new(&path, &f.text, if f.secret { 0o600 } else { 0o644 }) {
            eprintln!("hilrig: cannot write '{}': {e}", path.display());
            return Some(exit::INTERNAL);
        }
    }
    None
}

/// Creates `path` with `mode` (a key is never, even briefly, readable by others).
fn write_new(path: &PathBuf, text: &str, mode: u32) -> std::io::Result<()> {
    let mut file = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(mode)
        .open(path)?;
    file.write_all(text.as_bytes())?;
    file.sync_all()
}

/// What was written, and the keys each `[[host]]` takes (paths relative to the config's folder
/// where the output is inside it).
fn print_keys(args: &CredentialsArgs, hosts: &[(String, Vec<IpAddr>)]) {
    let config_dir = super::beside(&args.config, "");
    let shown = relative(&args.out, &config_dir);
    println!(
        "wrote {}: rig-ca.pem and, per host, HOST.pem and HOST.key (0600); the CA's key is not \
         kept. Give each host the CA certificate and its own certificate and key, and add to \
         each [[host]] (with quic/ endpoints):",
        args.out.display()
    );
    for (name, _) in hosts {
        println!(
            "  [[host]] name = \"{name}\": ca_certificate = \"{shown}/rig-ca.pem\", \
             certificate = \"{shown}/{name}.pem\", private_key = \"{shown}/{name}.key\""
        );
    }
}

/// `path` relative to `dir` when inside it, else as given.
fn relative(path: &Path, dir: &Path) -> String {
    let abs = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    abs(path)
        .strip_prefix(abs(dir))
        .map(|p| p.display().to_string())
        .unwrap_or_else(|_| path.display().to_string())
}

#[cfg(test)]
mod tests {
    #[test]
    fn civil_dates_of_known_days() {
        assert_eq!(super::civil_date(0), (1970, 1, 1));
        assert_eq!(super::civil_date(11_016), (2000, 2, 29));
        assert_eq!(super::civil_date(20_808), (2026, 12, 21));
    }
}
