//! DDS Security (issue 20): the `ROS_SECURITY_*` variables and `--enclave` → the participant's
//! security configuration, as rcl decides it, with the checks that make a bad keystore a clear
//! error naming the file.
//!
//! - `ROS_SECURITY_ENABLE` not exactly `true` (or unset): an open participant, nothing changes.
//! - `ROS_SECURITY_ENABLE=true`: `ROS_SECURITY_KEYSTORE` is the keystore (SROS2 layout,
//!   `enclaves/<enclave>/{cert.pem, key.pem, identity_ca.cert.pem, permissions_ca.cert.pem,
//!   governance.p7s, permissions.p7s}`); the enclave is `ROS_SECURITY_ENCLAVE_OVERRIDE`, else
//!   `--ros-args --enclave /x`, else the node's fully qualified name (rcl's default is `/`; one
//!   identity per node is what `tools/make_keystore.sh` makes).
//! - `ROS_SECURITY_STRATEGY=Enforce`: any problem is an error and the node refuses to start;
//!   never an open participant. `Permissive` (or unset): a missing or unusable enclave is logged
//!   and the participant is open, as rcl does. Any other value is an error.
//!
//! [`plan`] is pure (the environment is passed in); [`check_enclave`] reads the files and checks
//! what can be checked before DDS sees them (files present, certificate valid now and signed by
//! the identity CA, permissions granted to this certificate's subject and for this enclave, not
//! expired, made for this formation). The DDS handshake itself (rustdds `security`) verifies the
//! signatures and enforces the permissions; it is compiled in only with the cargo feature
//! `security`.

use std::path::{Path, PathBuf};

/// The variables [`plan`] reads (each `None` when unset).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SecurityEnv {
    pub enable: Option<String>,
    pub strategy: Option<String>,
    pub keystore: Option<String>,
    pub enclave_override: Option<String>,
}

impl SecurityEnv {
    /// `ROS_SECURITY_ENABLE`, `ROS_SECURITY_STRATEGY`, `ROS_SECURITY_KEYSTORE`,
    /// `ROS_SECURITY_ENCLAVE_OVERRIDE` from the process environment.
    pub fn from_env() -> Self {
        let var = |name: &str| std::env::var(name).ok();
        SecurityEnv {
            enable: var("ROS_SECURITY_ENABLE"),
            strategy: var("ROS_SECURITY_STRATEGY"),
            keystore: var("ROS_SECURITY_KEYSTORE"),
            enclave_override: var("ROS_SECURITY_ENCLAVE_OVERRIDE"),
        }
    }
}

/// What to do when the enclave is unusable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Strategy {
    /// Refuse to start (`ROS_SECURITY_STRATEGY=Enforce`).
    Enforce,
    /// Log and run open (`Permissive`, the default).
    Permissive,
}

/// The six files of an enclave, by their SROS2 names.
pub const ENCLAVE_FILES: [&str; 6] =
    ["cert.pem", "key.pem", "identity_ca.cert.pem", "permissions_ca.cert.pem", "governance.p7s", "permissions.p7s"];

/// A secured participant's enclave.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Enclave {
    /// The enclave name, absolute (`/agent_3/agent_node`).
    pub name: String,
    /// `KEYSTORE/enclaves/<name>`.
    pub dir: PathBuf,
    pub strategy: Strategy,
}

/// The decision of [`plan`].
#[derive(Debug, Clone, PartialEq)]
pub enum SecurityPlan {
    /// `ROS_SECURITY_ENABLE` is not `true`: an open participant.
    Open,
    /// Security asked for, permissive, but not possible: an open participant, and why.
    OpenPermissive(SecurityError),
    /// A secured participant from this enclave (the files still to be checked).
    Secure(Enclave),
}

/// Why security cannot be set up. With `Enforce` every one of these stops the node.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SecurityError {
    #[error("ROS_SECURITY_STRATEGY='{value}': expected Enforce or Permissive")]
    BadStrategy { value: String },
    #[error("ROS_SECURITY_ENABLE=true but ROS_SECURITY_KEYSTORE is not set")]
    NoKeystore,
    #[error("ROS_SECURITY_KEYSTORE={}: not a directory", path.display())]
    KeystoreMissing { path: PathBuf },
    #[error("enclave '{name}' (from {from}): {reason}")]
    BadEnclaveName { name: String, from: &'static str, reason: &'static str },
    #[error("enclave '{name}': no directory {} in the keystore", dir.display())]
    EnclaveMissing { name: String, dir: PathBuf },
    #[error("enclave '{name}': missing file {}", file.display())]
    FileMissing { name: String, file: PathBuf },
    #[error("{}: cannot be read: {reason}", file.display())]
    Unreadable { file: PathBuf, reason: String },
    #[error("{}: the certificate expired ({not_after})", file.display())]
    CertExpired { file: PathBuf, not_after: String },
    #[error("{}: the certificate is not valid before {not_before}", file.display())]
    CertNotYetValid { file: PathBuf, not_before: String },
    #[error("{}: the certificate is not signed by the identity CA {}", file.display(), ca.display())]
    CertUntrusted { file: PathBuf, ca: PathBuf },
    #[error("{}: the permissions are granted to '{granted}', but the certificate's subject is '{subject}'", file.display())]
    PermissionsSubject { file: PathBuf, granted: String, subject: String },
    #[error("{}: the permissions are for enclave '{found}', not for this node's enclave '{expected}'", file.display())]
    PermissionsEnclave { file: PathBuf, expected: String, found: String },
    #[error("{}: the permissions expired ({not_after})", file.display())]
    PermissionsExpired { file: PathBuf, not_after: String },
    #[error("{}: {reason}", file.display())]
    PermissionsFormat { file: PathBuf, reason: &'static str },
    #[error(
        "{}: the keystore was made for another formation (design fingerprint {found}, this node's is {expected})",
        file.display()
    )]
    OtherFormation { file: PathBuf, expected: u64, found: u64 },
    #[error("DDS Security asked for (ROS_SECURITY_ENABLE=true, Enforce) but this node was built without the cargo feature `security`")]
    NotBuilt,
    #[error("enclave {}: the DDS participant refused it: {reason}", dir.display())]
    Dds { dir: PathBuf, reason: String },
}

/// The enclave name as given, checked: absolute, no empty, `.` or `..` component.
fn enclave_name(name: &str, from: &'static str) -> Result<String, SecurityError> {
    let bad = |reason| SecurityError::BadEnclaveName { name: name.to_string(), from, reason };
    if !name.starts_with('/') {
        return Err(bad("must be absolute (start with '/')"));
    }
    let trimmed = name.trim_end_matches('/');
    if trimmed.is_empty() {
        return Ok("/".into());
    }
    if trimmed[1..].split('/').any(|c| c.is_empty() || c == "." || c == "..") {
        return Err(bad("empty, '.' or '..' path component"));
    }
    Ok(trimmed.to_string())
}

/// The decision: open, or secure from which enclave; errors are what Enforce refuses.
/// `ros_enclave` is `--ros-args --enclave`, `node_fqn` the node's name (the default enclave),
/// `built_with_security` whether DDS Security is compiled in.
pub fn plan(
    env: &SecurityEnv,
    ros_enclave: Option<&str>,
    node_fqn: &str,
    built_with_security: bool,
) -> Result<SecurityPlan, SecurityError> {
    if env.enable.as_deref() != Some("true") {
        return Ok(SecurityPlan::Open);
    }
    let strategy = match env.strategy.as_deref() {
        Some("Enforce") => Strategy::Enforce,
        None | Some("Permissive") | Some("") => Strategy::Permissive,
        Some(v) => return Err(SecurityError::BadStrategy { value: v.to_string() }),
    };
    let or_open = |e: SecurityError| match strategy {
        Strategy::Enforce => Err(e),
        Strategy::Permissive => Ok(SecurityPlan::OpenPermissive(e)),
    };
    if !built_with_security {
        return or_open(SecurityError::NotBuilt);
    }
    let keystore = match env.keystore.as_deref() {
        Some(k) if !k.is_empty() => PathBuf::from(k),
        _ => return or_open(SecurityError::NoKeystore),
    };
    let (given, from) = match (env.enclave_override.as_deref(), ros_enclave) {
        (Some(o), _) if !o.is_empty() => (o, "ROS_SECURITY_ENCLAVE_OVERRIDE"),
        (_, Some(e)) => (e, "--enclave"),
        _ => (node_fqn, "the node's name"),
    };
    let name = enclave_name(given, from)?;
    let dir = keystore.join("enclaves").join(name.trim_start_matches('/'));
    Ok(SecurityPlan::Secure(Enclave { name, dir, strategy }))
}

/// The file `name` of an enclave directory.
pub fn enclave_file(dir: &Path, name: &str) -> PathBuf {
    dir.join(name)
}

/// The grant of a `permissions.p7s` (signed with `openssl smime -sign -text`: the XML is the
/// first, clear-text part; the signature is verified by DDS, not here).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Grant {
    /// `<grant name="...">`: the enclave it was made for.
    pub name: String,
    /// `<subject_name>`: the certificate subject it is granted to.
    pub subject: String,
    /// `<not_after>` of its validity (`YYYY-MM-DDThh:mm:ss`).
    pub not_after: String,
    /// The formation's design fingerprint (`<!-- formation design_fingerprint: N -->`), if any.
    pub fingerprint: Option<u64>,
}

fn between<'a>(text: &'a str, open: &str, close: &str) -> Option<&'a str> {
    let start = text.find(open)? + open.len();
    let len = text[start..].find(close)?;
    Some(text[start..start + len].trim())
}

/// Parse the one grant of a permissions document (the keystore tool writes one per enclave).
pub fn parse_grant(text: &str, file: &Path) -> Result<Grant, SecurityError> {
    let fmt = |reason| SecurityError::PermissionsFormat { file: file.to_path_buf(), reason };
    if text.matches("<grant ").count() != 1 {
        return Err(fmt("expected exactly one <grant>"));
    }
    let name = between(text, "<grant name=\"", "\"").ok_or_else(|| fmt("no <grant name=\"...\">"))?;
    let subject = between(text, "<subject_name>", "</subject_name>").ok_or_else(|| fmt("no <subject_name>"))?;
    let not_after = between(text, "<not_after>", "</not_after>").ok_or_else(|| fmt("no <not_after>"))?;
    let fingerprint = match between(text, "<!-- formation design_fingerprint:", "-->") {
        Some(v) => Some(v.parse().map_err(|_| fmt("a design_fingerprint that is not an integer"))?),
        None => None,
    };
    Ok(Grant { name: name.into(), subject: subject.into(), not_after: not_after.into(), fingerprint })
}

/// A certificate subject as DDS compares them: `CN=a, O=b` and `CN=a,O=b` are equal.
fn normalize_subject(s: &str) -> String {
    s.split(',').map(str::trim).collect::<Vec<_>>().join(",")
}

/// Check a grant against the enclave, the certificate's subject, the time and the formation.
/// `now` is `YYYY-MM-DDThh:mm:ss` UTC (see [`iso_utc`]).
pub fn check_grant(
    grant: &Grant,
    file: &Path,
    enclave: &str,
    cert_subject: &str,
    now: &str,
    fingerprint: Option<u64>,
) -> Result<(), SecurityError> {
    let file = file.to_path_buf();
    if grant.name != enclave {
        return Err(SecurityError::PermissionsEnclave { file, expected: enclave.into(), found: grant.name.clone() });
    }
    if normalize_subject(&grant.subject) != normalize_subject(cert_subject) {
        return Err(SecurityError::PermissionsSubject {
            file,
            granted: grant.subject.clone(),
            subject: cert_subject.into(),
        });
    }
    if grant.not_after.as_str() <= now {
        return Err(SecurityError::PermissionsExpired { file, not_after: grant.not_after.clone() });
    }
    if let (Some(expected), Some(found)) = (fingerprint, grant.fingerprint) {
        if expected != found {
            return Err(SecurityError::OtherFormation { file, expected, found });
        }
    }
    Ok(())
}

/// `secs` since the Unix epoch as `YYYY-MM-DDThh:mm:ss` (UTC, proleptic Gregorian).
pub fn iso_utc(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    // civil_from_days (H. Hinnant)
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}", rem / 3600, rem / 60 % 60, rem % 60)
}

/// The current time for [`check_grant`].
pub fn now_iso() -> String {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    iso_utc(secs)
}

/// Every file of the enclave present (the first missing one named).
pub fn check_files(enclave: &Enclave) -> Result<(), SecurityError> {
    if !enclave.dir.is_dir() {
        let keystore = enclave.dir.ancestors().nth(enclave.name.matches('/').count() + 1).map(Path::to_path_buf);
        if let Some(k) = keystore.filter(|k| !k.is_dir()) {
            return Err(SecurityError::KeystoreMissing { path: k });
        }
        return Err(SecurityError::EnclaveMissing { name: enclave.name.clone(), dir: enclave.dir.clone() });
    }
    for f in ENCLAVE_FILES {
        let file = enclave_file(&enclave.dir, f);
        if !file.is_file() {
            return Err(SecurityError::FileMissing { name: enclave.name.clone(), file });
        }
    }
    Ok(())
}

fn read_text(file: &Path) -> Result<String, SecurityError> {
    std::fs::read_to_string(file)
        .map_err(|e| SecurityError::Unreadable { file: file.to_path_buf(), reason: e.to_string() })
}

/// Everything checkable before DDS: files, certificate (valid now, signed by the identity CA),
/// permissions (for this enclave and certificate, not expired, for this formation when
/// `fingerprint` is given).
pub fn check_enclave(enclave: &Enclave, fingerprint: Option<u64>) -> Result<(), SecurityError> {
    check_files(enclave)?;
    let subject = certificate_subject(&enclave.dir)?;
    let file = enclave_file(&enclave.dir, "permissions.p7s");
    let grant = parse_grant(&read_text(&file)?, &file)?;
    check_grant(&grant, &file, &enclave.name, &subject, &now_iso(), fingerprint)
}

/// The certificate's subject (`CN=...`), after checking it is valid now and signed by the
/// enclave's identity CA.
#[cfg(feature = "security")]
fn certificate_subject(dir: &Path) -> Result<String, SecurityError> {
    use openssl::{asn1::Asn1Time, nid::Nid, x509::X509};
    let file = enclave_file(dir, "cert.pem");
    let ca_file = enclave_file(dir, "identity_ca.cert.pem");
    let load = |f: &Path| {
        let bytes =
            std::fs::read(f).map_err(|e| SecurityError::Unreadable { file: f.into(), reason: e.to_string() })?;
        X509::from_pem(&bytes).map_err(|e| SecurityError::Unreadable { file: f.into(), reason: e.to_string() })
    };
    let cert = load(&file)?;
    let ca = load(&ca_file)?;
    let now = Asn1Time::days_from_now(0)
        .map_err(|e| SecurityError::Unreadable { file: file.clone(), reason: e.to_string() })?;
    if cert.not_after() < now {
        return Err(SecurityError::CertExpired { file, not_after: cert.not_after().to_string() });
    }
    if cert.not_before() > now {
        return Err(SecurityError::CertNotYetValid { file, not_before: cert.not_before().to_string() });
    }
    let trusted = ca.public_key().and_then(|k| cert.verify(&k)).unwrap_or(false);
    if !trusted {
        return Err(SecurityError::CertUntrusted { file, ca: ca_file });
    }
    let parts: Vec<String> = cert
        .subject_name()
        .entries()
        .map(|e| {
            let key = match e.object().nid() {
                Nid::COMMONNAME => "CN".to_string(),
                Nid::ORGANIZATIONNAME => "O".to_string(),
                Nid::COUNTRYNAME => "C".to_string(),
                n => n.short_name().unwrap_or("?").to_string(),
            };
            format!("{key}={}", String::from_utf8_lossy(e.data().as_slice()))
        })
        .collect();
    Ok(parts.join(","))
}

#[cfg(not(feature = "security"))]
fn certificate_subject(_dir: &Path) -> Result<String, SecurityError> {
    Err(SecurityError::NotBuilt)
}

/// Whether DDS Security is compiled in (the cargo feature `security`).
pub const BUILT_WITH_SECURITY: bool = cfg!(feature = "security");

#[cfg(test)]
mod tests {
    use super::*;

    fn env(enable: &str, strategy: Option<&str>, keystore: Option<&str>, over: Option<&str>) -> SecurityEnv {
        SecurityEnv {
            enable: Some(enable.into()),
            strategy: strategy.map(Into::into),
            keystore: keystore.map(Into::into),
            enclave_override: over.map(Into::into),
        }
    }

    fn secure(p: SecurityPlan) -> Enclave {
        match p {
            SecurityPlan::Secure(e) => e,
            other => panic!("expected Secure, got {other:?}"),
        }
    }

    #[test]
    fn nothing_set_or_not_exactly_true_is_open() {
        assert_eq!(plan(&SecurityEnv::default(), Some("/x"), "/n", true), Ok(SecurityPlan::Open));
        for v in ["false", "TRUE", "1", ""] {
            assert_eq!(plan(&env(v, Some("Enforce"), Some("/ks"), None), None, "/n", true), Ok(SecurityPlan::Open));
        }
    }

    #[test]
    fn enclave_from_override_then_flag_then_node_name() {
        let e = secure(plan(&env("true", Some("Enforce"), Some("/ks"), Some("/o")), Some("/f"), "/a/n", true).unwrap());
        assert_eq!((e.name.as_str(), e.dir.as_path()), ("/o", Path::new("/ks/enclaves/o")));
        assert_eq!(e.strategy, Strategy::Enforce);
        let e = secure(plan(&env("true", None, Some("/ks"), None), Some("/f/g/"), "/a/n", true).unwrap());
        assert_eq!((e.name.as_str(), e.dir.as_path()), ("/f/g", Path::new("/ks/enclaves/f/g")));
        assert_eq!(e.strategy, Strategy::Permissive);
        let e = secure(
            plan(&env("true", Some("Permissive"), Some("/ks"), Some("")), None, "/agent_3/agent_node", true).unwrap(),
        );
        assert_eq!(e.dir, Path::new("/ks/enclaves/agent_3/agent_node"));
    }

    #[test]
    fn enforce_refuses_what_permissive_runs_open() {
        let e = plan(&env("true", Some("Enforce"), None, None), None, "/n", true);
        assert_eq!(e, Err(SecurityError::NoKeystore));
        let p = plan(&env("true", Some("Permissive"), None, None), None, "/n", true);
        assert_eq!(p, Ok(SecurityPlan::OpenPermissive(SecurityError::NoKeystore)));
        assert_eq!(
            plan(&env("true", Some("Enforce"), Some("/ks"), None), None, "/n", false),
            Err(SecurityError::NotBuilt)
        );
        assert_eq!(
            plan(&env("true", None, Some("/ks"), None), None, "/n", false),
            Ok(SecurityPlan::OpenPermissive(SecurityError::NotBuilt))
        );
    }

    #[test]
    fn bad_strategy_and_enclave_names_are_errors() {
        let e = plan(&env("true", Some("enforce"), Some("/ks"), None), None, "/n", true).unwrap_err();
        assert_eq!(e.to_string(), "ROS_SECURITY_STRATEGY='enforce': expected Enforce or Permissive");
        for bad in ["rel", "/a/../b", "/a//b", "/./a"] {
            let e = plan(&env("true", Some("Enforce"), Some("/ks"), Some(bad)), None, "/n", true).unwrap_err();
            assert!(
                matches!(e, SecurityError::BadEnclaveName { from: "ROS_SECURITY_ENCLAVE_OVERRIDE", .. }),
                "{bad}: {e}"
            );
        }
    }

    const P7S: &str = "MIME-Version: 1.0\nContent-Type: multipart/signed; boundary=\"X\"\n\n--X\nContent-Type: text/plain\r\n\r\n<?xml?>\n<!-- formation design_fingerprint: 42 -->\n<dds><permissions>\n<grant name=\"/agent_3/agent_node\">\n<subject_name>CN=/agent_3/agent_node</subject_name>\n<validity><not_before>2024-01-01T00:00:00</not_before><not_after>2036-01-01T00:00:00</not_after></validity>\n</grant></permissions></dds>\n--X--\n";

    #[test]
    fn grant_is_parsed_from_the_clear_text_part() {
        let g = parse_grant(P7S, Path::new("p.p7s")).unwrap();
        assert_eq!(g.name, "/agent_3/agent_node");
        assert_eq!(g.subject, "CN=/agent_3/agent_node");
        assert_eq!(g.not_after, "2036-01-01T00:00:00");
        assert_eq!(g.fingerprint, Some(42));
        let two = P7S.replace("</grant>", "</grant><grant name=\"x\"></grant>");
        assert!(matches!(parse_grant(&two, Path::new("p")), Err(SecurityError::PermissionsFormat { .. })));
    }

    #[test]
    fn grant_checks_name_the_file_and_the_reason() {
        let f = Path::new("/ks/enclaves/agent_3/agent_node/permissions.p7s");
        let g = parse_grant(P7S, f).unwrap();
        let now = "2026-12-23T21:00:00";
        let (enc, subj) = ("/agent_3/agent_node", "CN=/agent_3/agent_node");
        assert_eq!(check_grant(&g, f, enc, subj, now, Some(42)), Ok(()));
        assert_eq!(check_grant(&g, f, enc, subj, now, None), Ok(()));
        let e = check_grant(&g, f, "/agent_4/agent_node", subj, now, None).unwrap_err();
        assert_eq!(
            e.to_string(),
            "/ks/enclaves/agent_3/agent_node/permissions.p7s: the permissions are for enclave '/agent_3/agent_node', not for this node's enclave '/agent_4/agent_node'"
        );
        let e = check_grant(&g, f, enc, "CN=/agent_4/agent_node", now, None).unwrap_err();
        assert!(matches!(e, SecurityError::PermissionsSubject { .. }), "{e}");
        let e = check_grant(&g, f, enc, subj, "2036-01-01T00:00:01", None).unwrap_err();
        assert!(matches!(e, SecurityError::PermissionsExpired { .. }), "{e}");
        let e = check_grant(&g, f, enc, subj, now, Some(7)).unwrap_err();
        assert!(e.to_string().contains("made for another formation (design fingerprint 42, this node's is 7)"), "{e}");
    }

    #[test]
    fn iso_utc_matches_known_dates() {
        assert_eq!(iso_utc(0), "1970-01-01T00:00:00");
        assert_eq!(iso_utc(951_782_400), "2000-02-29T00:00:00");
        assert_eq!(iso_utc(1_798_059_599), "2026-12-23T20:59:59");
    }

    #[test]
    fn missing_keystore_enclave_and_file_are_named() {
        let tmp = tempfile::tempdir().unwrap();
        let ks = tmp.path().join("ks");
        let enc = |name: &str| Enclave {
            name: name.into(),
            dir: ks.join("enclaves").join(name.trim_start_matches('/')),
            strategy: Strategy::Enforce,
        };
        assert_eq!(check_files(&enc("/a/n")), Err(SecurityError::KeystoreMissing { path: ks.clone() }));
        std::fs::create_dir_all(ks.join("enclaves/a/n")).unwrap();
        assert!(matches!(check_files(&enc("/b/n")), Err(SecurityError::EnclaveMissing { .. })));
        for f in &ENCLAVE_FILES[..5] {
            std::fs::write(ks.join("enclaves/a/n").join(f), "x").unwrap();
        }
        let e = check_files(&enc("/a/n")).unwrap_err();
        assert_eq!(
            e,
            SecurityError::FileMissing { name: "/a/n".into(), file: ks.join("enclaves/a/n/permissions.p7s") }
        );
        std::fs::write(ks.join("enclaves/a/n/permissions.p7s"), "x").unwrap();
        assert_eq!(check_files(&enc("/a/n")), Ok(()));
    }
}

/// The certificate checks with real X.509 certificates (made here with openssl).
#[cfg(all(test, feature = "security"))]
mod cert_tests {
    use openssl::{
        asn1::Asn1Time,
        bn::BigNum,
        ec::{EcGroup, EcKey},
        hash::MessageDigest,
        nid::Nid,
        pkey::{PKey, Private},
        x509::{X509Name, X509},
    };

    use super::*;

    fn key() -> PKey<Private> {
        PKey::from_ec_key(EcKey::generate(&EcGroup::from_curve_name(Nid::X9_62_PRIME256V1).unwrap()).unwrap()).unwrap()
    }

    /// A certificate for `cn`, signed by `issuer` (self-signed when `None`), valid from
    /// `from_days` to `to_days` days from now.
    fn cert(
        cn: &str,
        key: &PKey<Private>,
        issuer: Option<(&X509, &PKey<Private>)>,
        from_days: i32,
        to_days: i32,
    ) -> X509 {
        let mut name = X509Name::builder().unwrap();
        name.append_entry_by_nid(Nid::COMMONNAME, cn).unwrap();
        let name = name.build();
        let mut b = X509::builder().unwrap();
        b.set_version(2).unwrap();
        b.set_serial_number(&BigNum::from_u32(7).unwrap().to_asn1_integer().unwrap()).unwrap();
        b.set_subject_name(&name).unwrap();
        b.set_issuer_name(issuer.map(|(c, _)| c.subject_name()).unwrap_or(&name)).unwrap();
        b.set_pubkey(key).unwrap();
        let at = |d: i32| {
            Asn1Time::from_unix(
                std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_secs() as i64
                    + i64::from(d) * 86_400,
            )
            .unwrap()
        };
        b.set_not_before(&at(from_days)).unwrap();
        b.set_not_after(&at(to_days)).unwrap();
        b.sign(issuer.map(|(_, k)| k).unwrap_or(key), MessageDigest::sha256()).unwrap();
        b.build()
    }

    fn write(dir: &Path, cert: &X509, ca: &X509) {
        std::fs::write(dir.join("cert.pem"), cert.to_pem().unwrap()).unwrap();
        std::fs::write(dir.join("identity_ca.cert.pem"), ca.to_pem().unwrap()).unwrap();
    }

    #[test]
    fn valid_expired_and_forged_certificates() {
        let tmp = tempfile::tempdir().unwrap();
        let (ca_key, rogue_key, node_key) = (key(), key(), key());
        let ca = cert("ca", &ca_key, None, -1, 3650);
        let rogue = cert("ca", &rogue_key, None, -1, 3650);
        let d = tmp.path();
        write(d, &cert("/agent_3/agent_node", &node_key, Some((&ca, &ca_key)), -1, 365), &ca);
        assert_eq!(certificate_subject(d), Ok("CN=/agent_3/agent_node".to_string()));
        write(d, &cert("/agent_3/agent_node", &node_key, Some((&ca, &ca_key)), -10, -2), &ca);
        let e = certificate_subject(d).unwrap_err();
        assert!(matches!(&e, SecurityError::CertExpired { file, .. } if file == &d.join("cert.pem")), "{e}");
        assert!(e.to_string().contains("cert.pem: the certificate expired"), "{e}");
        write(d, &cert("/agent_3/agent_node", &node_key, Some((&ca, &ca_key)), 2, 10), &ca);
        assert!(matches!(certificate_subject(d), Err(SecurityError::CertNotYetValid { .. })));
        write(d, &cert("/agent_3/agent_node", &node_key, Some((&rogue, &rogue_key)), -1, 365), &ca);
        let e = certificate_subject(d).unwrap_err();
        assert!(matches!(e, SecurityError::CertUntrusted { .. }), "{e}");
    }
}
