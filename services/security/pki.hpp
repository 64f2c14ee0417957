// The X.509 and S/MIME pieces of a secured lab, on OpenSSL's C API: ECDSA P-256 keys,
// certificates signed with ecdsa-with-SHA256 (what Fast DDS's builtin PKI-DH and
// Access-Permissions plugins take), PEM files, and S/MIME signatures (PKCS#7, detached,
// text/plain) over the governance and permissions documents, verified the way the
// Access-Permissions plugin verifies them. Used by lab_credentials.cpp; the header exposes
// OpenSSL types, so only services/security includes it.
#pragma once

#include <ctime>
#include <string>

#include "services/security/openssl.hpp"

namespace rigloop::services::security {

// What IssueCertificate writes into a certificate. Times are UTC, s since the epoch.
struct CertificateFields {
  std::string common_name;
  std::string organisation;
  std::time_t not_before = 0;
  std::time_t not_after = 0;
  // A CA: basicConstraints CA:TRUE, keyUsage keyCertSign, cRLSign and digitalSignature (the
  // permissions CA signs the documents itself). Else an end entity: CA:FALSE, digitalSignature.
  bool certificate_authority = false;
};

// A new ECDSA key on the NIST P-256 curve (prime256v1). @throws std::runtime_error.
ossl::Key GenerateP256Key();

// A version 3 certificate for `subject_key` with a random 64-bit serial, signed with SHA-256 by
// `issuer_key`; self-signed when `issuer` is null (then `issuer_key` is the subject's own).
// @throws std::runtime_error naming the OpenSSL call that failed.
ossl::Certificate IssueCertificate(const CertificateFields& fields, EVP_PKEY* subject_key,
                                   X509* issuer, EVP_PKEY* issuer_key);

std::string CertificatePem(X509* certificate);
// PKCS#8, unencrypted: the node's key file, protected by its mode (0600), as PKI-DH reads it
// with an empty password.
std::string PrivateKeyPem(EVP_PKEY* key);
// The first certificate / private key of a PEM text; null if there is none (the reason in
// `*reason`).
ossl::Certificate ReadCertificatePem(const std::string& pem, std::string* reason);
ossl::Key ReadPrivateKeyPem(const std::string& pem, std::string* reason);

// `text` signed by `signer` with `key` as an S/MIME multipart/signed message (the signer's
// certificate included, the content marked text/plain): the format of
// `openssl smime -sign -text` that the Access-Permissions plugin reads.
std::string SignSmime(const std::string& text, X509* signer, EVP_PKEY* key);
// True if `smime` is a signed message whose signer certificate chains to `ca` and whose
// signature covers its content unchanged; then `*content` is the signed text (without the
// text/plain header). Else false with the reason.
bool VerifySmime(const std::string& smime, X509* ca, std::string* content, std::string* reason);

// True if `certificate` is signed by `ca` (a chain of one) and both are valid now; else false
// with OpenSSL's reason ("certificate signature failure", "certificate has expired", ...).
bool VerifyIssuedBy(X509* certificate, X509* ca, std::string* reason);
// True if `certificate` is self-signed (its signature verifies with its own key).
bool IsSelfSigned(X509* certificate);

// The subject as RFC 2253 text ("CN=rig-sim,O=rigloop lab"), the form in which PKI-DH compares
// it with a permissions grant's subject_name.
std::string SubjectRfc2253(X509* certificate);
std::time_t NotBefore(X509* certificate);
std::time_t NotAfter(X509* certificate);

}  // namespace rigloop::services::security
