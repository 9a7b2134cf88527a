//! A look at an enclave's documents before DDS Security uses them, so that a failure names
//! the file and what is wrong with it: an expired certificate, one its CA did not sign, a
//! key that is not the certificate's, a signed document whose signature does not verify.
//!
//! Diagnostics only: the checks that decide who may do what are RustDDS's builtin plugins',
//! which run after this on the same files. What this adds is what those report too vaguely
//! to act on (a changed governance and a changed permissions document give the same
//! "Contents hash in signature does not match", without the file) or do not check at all
//! (RustDDS 0.15 does not look at the identity certificate's dates: docs/node.md, Security).

use openssl::asn1::Asn1Time;
use openssl::pkcs7::{Pkcs7, Pkcs7Flags};
use openssl::pkey::PKey;
use openssl::stack::Stack;
use openssl::x509::X509;
use openssl::x509::store::X509StoreBuilder;
use std::path::Path;

/// The certificate in the PEM file `name` of `dir`.
fn certificate(dir: &Path, name: &str) -> Result<X509, String> {
    let path = dir.join(name);
    let pem = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    X509::from_pem(&pem).map_err(|e| format!("{}: not a PEM certificate ({e})", path.display()))
}

/// The subject of `cert`, as `CN=...` parts.
fn subject(cert: &X509) -> String {
    cert.subject_name()
        .entries()
        .map(|e| {
            let key = e.object().nid().short_name().unwrap_or("?");
            let value = e.data().to_string().unwrap_or_default();
            format!("{key}={value}")
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Whether `cert` (the file `name` of `dir`) is valid now.
fn in_date(dir: &Path, name: &str, cert: &X509, now: &Asn1Time) -> Result<(), String> {
    let path = dir.join(name);
    if cert.not_after() < now {
        return Err(format!(
            "{}: the certificate of {} expired on {}",
            path.display(),
            subject(cert),
            cert.not_after()
        ));
    }
    if cert.not_before() > now {
        return Err(format!(
            "{}: the certificate of {} is not valid before {}",
            path.display(),
            subject(cert),
            cert.not_before()
        ));
    }
    Ok(())
}

/// Checks the enclave folder `dir` (SROS2's file names, `args::ENCLAVE_FILES`, all present):
/// the identity and permissions CAs' certificates and the enclave's own are valid now, the
/// identity CA signed the enclave's certificate, `key.pem` is its private key, and the
/// permissions CA's signature of `governance.p7s` and of `permissions.p7s` verifies.
/// An error names the file and what is wrong.
pub fn check(dir: &Path) -> Result<(), String> {
    let now = Asn1Time::days_from_now(0).map_err(|e| format!("the current time: {e}"))?;
    let identity_ca = certificate(dir, "identity_ca.cert.pem")?;
    let cert = certificate(dir, "cert.pem")?;
    let permissions_ca = certificate(dir, "permissions_ca.cert.pem")?;
    in_date(dir, "identity_ca.cert.pem", &identity_ca, &now)?;
    in_date(dir, "permissions_ca.cert.pem", &permissions_ca, &now)?;
    in_date(dir, "cert.pem", &cert, &now)?;
    let ca_key = identity_ca
        .public_key()
        .map_err(|e| format!("identity_ca.cert.pem: {e}"))?;
    if !cert.verify(&ca_key).unwrap_or(false) {
        return Err(format!(
            "{}: the certificate of {} is not signed by the identity CA of identity_ca.cert.pem ({})",
            dir.join("cert.pem").display(),
            subject(&cert),
            subject(&identity_ca)
        ));
    }
    let key_path = dir.join("key.pem");
    let key = std::fs::read(&key_path)
        .map_err(|e| e.to_string())
        .and_then(|pem| PKey::private_key_from_pem(&pem).map_err(|e| e.to_string()))
        .map_err(|e| format!("{}: not an unencrypted PEM private key ({e})", key_path.display()))?;
    let cert_key = cert.public_key().map_err(|e| format!("cert.pem: {e}"))?;
    if !cert_key.public_eq(&key) {
        return Err(format!(
            "{}: not the private key of cert.pem ({})",
            key_path.display(),
            subject(&cert)
        ));
    }
    for name in ["governance.p7s", "permissions.p7s"] {
        signed_by(dir, name, &permissions_ca)?;
    }
    Ok(())
}

/// Whether the S/MIME document `name` of `dir` carries a signature of `ca` (or of a
/// certificate `ca` signed) over its content as it is.
fn signed_by(dir: &Path, name: &str, ca: &X509) -> Result<(), String> {
    let path = dir.join(name);
    let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let (pkcs7, content) =
        Pkcs7::from_smime(&bytes).map_err(|e| format!("{}: not an S/MIME signed document ({e})", path.display()))?;
    let content =
        content.ok_or_else(|| format!("{}: a signature without its content (not clear-signed)", path.display()))?;
    let store = X509StoreBuilder::new()
        .and_then(|mut b| b.add_cert(ca.clone()).map(|_| b.build()))
        .map_err(|e| e.to_string())?;
    // The CA as a candidate signer too, for a document signed without its certificate.
    let mut signers = Stack::new().map_err(|e| e.to_string())?;
    signers.push(ca.clone()).map_err(|e| e.to_string())?;
    pkcs7
        .verify(&signers, &store, Some(&content), None, Pkcs7Flags::empty())
        .map_err(|e| {
            format!(
                "{}: its signature does not verify against the permissions CA of \
                 permissions_ca.cert.pem ({}): changed after signing, or signed by another CA ({e})",
                path.display(),
                subject(ca)
            )
        })
}
