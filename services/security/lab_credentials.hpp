// A secured lab's credentials directory: what `rigloop security init` writes, what
// `rigloop security check` and every secured node verify before a participant is created, and
// the Fast DDS properties that point the builtin security plugins at it (docs/security.md).
//
//   DIR/identity_ca.pem        the identity CA's certificate (PKI-DH trusts peers it issued)
//   DIR/permissions_ca.pem     the permissions CA's certificate (it signs the documents)
//   DIR/governance.p7s         the governance document, S/MIME signed by the permissions CA
//   DIR/NAME/cert.pem          identity NAME's certificate, issued by the identity CA
//   DIR/NAME/key.pem           its private key (mode 0600)
//   DIR/NAME/permissions.p7s   its permissions document, S/MIME signed by the permissions CA
//   DIR/ca/*_key.pem           the two CAs' private keys (mode 0600, DIR/ca mode 0700): needed
//                              only to issue credentials; keep them off the nodes' hosts
// Keys are ECDSA P-256, signatures ecdsa-with-SHA256 (what the builtin plugins take).
#pragma once

#include <ctime>
#include <string>
#include <vector>

#include "services/security/access_documents.hpp"

namespace rigloop::services::security {

struct LabInitOptions {
  std::string dir;
  std::vector<IdentitySpec> identities;
  std::string organisation = "rigloop lab";
  int ca_days = 3650;   // validity of the two CA certificates
  int node_days = 365;  // validity of each identity's certificate and permissions grant
  DomainRange domains;
  // False, with the reason, for no identities, a name given twice, validities outside
  // 1..36500 days, or a domain range outside 0..232.
  bool Validate(std::string* error) const;
};

// Creates DIR (or uses it if empty) and writes the CAs, the governance and every identity's
// certificate, key and permissions. @throws std::invalid_argument for bad options or a DIR that
// already holds files; std::runtime_error if OpenSSL or a write fails.
void InitLab(const LabInitOptions& options);

// Issues (or re-issues) identity `spec` in an initialised DIR from its CA keys, valid over
// [not_before, not_after] (UTC): what InitLab does for each identity. Also how an expired
// credential is made on purpose (tests). @throws as InitLab.
void IssueIdentity(const std::string& dir, const IdentitySpec& spec, std::time_t not_before,
                   std::time_t not_after, const std::string& organisation = "rigloop lab");

// The files one identity's participant uses.
struct IdentityFiles {
  std::string identity_ca;
  std::string permissions_ca;
  std::string governance;
  std::string certificate;
  std::string private_key;
  std::string permissions;
};
IdentityFiles FilesOf(const std::string& dir, const std::string& identity);

// What a verified identity is.
struct VerifiedIdentity {
  IdentityFiles files;
  std::string subject;        // RFC 2253
  std::time_t not_after = 0;  // the certificate's end
  std::string role;           // from the permissions' comment, for messages ("rig", ...)
  // The grant's partition patterns (<partition> elements); none: the default partition only,
  // as in the documents of an `init` before partitions (DDS Security 1.1's reading).
  std::vector<std::string> partitions;
};

// Checks everything the builtin plugins will check, so that a node refuses to start with a
// clear reason instead of Fast DDS's log: every file present and readable; both CA
// certificates self-signed and valid now; the identity's certificate issued by the identity CA
// and valid now; the private key the certificate's; the governance and the permissions signed
// by the permissions CA and unchanged; a grant in the permissions for the certificate's subject,
// valid now. @throws std::invalid_argument "FILE: why" on the first problem.
VerifiedIdentity VerifyIdentity(const std::string& dir, const std::string& identity);

// The identities of DIR (subdirectories holding a cert.pem), sorted.
std::vector<std::string> IdentitiesIn(const std::string& dir);

// "2027-12-16 04:05:06 UTC".
std::string FormatUtc(std::time_t time);

// Name/value pairs of the participant properties that enable PKI-DH, Access-Permissions and
// AES-GCM-GMAC with these files (file:// URIs of absolute paths).
std::vector<std::pair<std::string, std::string>> SecurityProperties(const IdentityFiles& files);

}  // namespace rigloop::services::security
