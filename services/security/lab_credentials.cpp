#include "services/security/lab_credentials.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <set>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include "services/io/atomic_file.hpp"
#include "services/security/pki.hpp"

namespace rigloop::services::security {
namespace fs = std::filesystem;
namespace {

constexpr mode_t kPrivateMode = 0600;
constexpr mode_t kPublicMode = 0644;
constexpr const char* kIdentityCaCert = "identity_ca.pem";
constexpr const char* kPermissionsCaCert = "permissions_ca.pem";
constexpr const char* kGovernance = "governance.p7s";
constexpr const char* kCaDir = "ca";
constexpr const char* kIdentityCaKey = "ca/identity_ca_key.pem";
constexpr const char* kPermissionsCaKey = "ca/permissions_ca_key.pem";

std::string Join(const std::string& dir, const std::string& name) {
  return (fs::path(dir) / name).string();
}

// The file's text. @throws std::invalid_argument "FILE: missing" / "FILE: cannot be read".
std::string ReadFile(const std::string& path) {
  std::error_code error;
  if (!fs::exists(path, error)) throw std::invalid_argument(path + ": missing");
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  if (!in && !in.eof()) throw std::invalid_argument(path + ": cannot be read");
  if (text.str().empty()) throw std::invalid_argument(path + ": empty");
  return text.str();
}

ossl::Certificate LoadCertificate(const std::string& path) {
  std::string reason;
  ossl::Certificate certificate = ReadCertificatePem(ReadFile(path), &reason);
  if (!certificate) throw std::invalid_argument(path + ": " + reason);
  return certificate;
}

ossl::Key LoadKey(const std::string& path) {
  std::string reason;
  ossl::Key key = ReadPrivateKeyPem(ReadFile(path), &reason);
  if (!key) throw std::invalid_argument(path + ": " + reason);
  return key;
}

// @throws std::invalid_argument unless `certificate` is valid at `now`.
void RequireCurrent(X509* certificate, const std::string& path, std::time_t now) {
  if (NotAfter(certificate) < now) {
    throw std::invalid_argument(path + ": certificate expired on " +
                                FormatUtc(NotAfter(certificate)));
  }
  if (NotBefore(certificate) > now) {
    throw std::invalid_argument(path + ": certificate not valid before " +
                                FormatUtc(NotBefore(certificate)));
  }
}

ossl::Certificate LoadCa(const std::string& path, std::time_t now) {
  ossl::Certificate ca = LoadCertificate(path);
  if (!IsSelfSigned(ca.get())) {
    throw std::invalid_argument(path + ": not a self-signed CA certificate");
  }
  RequireCurrent(ca.get(), path, now);
  return ca;
}

// The signed text of an S/MIME document. @throws std::invalid_argument "FILE: why".
std::string LoadSigned(const std::string& path, X509* permissions_ca) {
  std::string content, reason;
  if (!VerifySmime(ReadFile(path), permissions_ca, &content, &reason)) {
    throw std::invalid_argument(path + ": " + reason);
  }
  return content;
}

// The text between <tag> and </tag> ("" if there is none).
std::string Element(const std::string& xml, const std::string& tag) {
  const std::string open = "<" + tag + ">", close = "</" + tag + ">";
  const auto begin = xml.find(open);
  if (begin == std::string::npos) return {};
  const auto end = xml.find(close, begin);
  if (end == std::string::npos) return {};
  return xml.substr(begin + open.size(), end - begin - open.size());
}

// "2027-12-16T04:05:06" as UTC, or -1.
std::time_t ParseIsoUtc(const std::string& text) {
  std::tm tm{};
  std::istringstream in(text);
  in >> std::get_time(&tm, "%Y-%m-%dT%H:%M:%S");
  if (in.fail()) return -1;
  return timegm(&tm);
}

std::string OctalMode(mode_t mode) {
  char text[8];
  std::snprintf(text, sizeof text, "%04o", static_cast<unsigned>(mode & 07777));
  return text;
}

void MakePrivateDir(const std::string& path) {
  fs::create_directories(path);
  fs::permissions(path, fs::perms::owner_all, fs::perm_options::replace);
}

}  // namespace

bool LabInitOptions::Validate(std::string* error) const {
  auto fail = [&](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (dir.empty()) return fail("no directory given");
  if (identities.empty()) return fail("--nodes names no identity");
  std::set<std::string> names;
  for (const auto& identity : identities) {
    if (identity.name == kCaDir) return fail("identity 'ca' is reserved (the CA keys' folder)");
    if (!names.insert(identity.name).second) {
      return fail("identity '" + identity.name + "' given twice");
    }
  }
  if (ca_days < 1 || ca_days > 36500) {
    return fail("--ca-days must be 1..36500, not " + std::to_string(ca_days));
  }
  if (node_days < 1 || node_days > 36500) {
    return fail("--days must be 1..36500, not " + std::to_string(node_days));
  }
  if (domains.min < 0 || domains.max > 232 || domains.min > domains.max) {
    return fail("--domains must be MIN-MAX within 0-232, not " + std::to_string(domains.min) + "-" +
                std::to_string(domains.max));
  }
  return true;
}

IdentityFiles FilesOf(const std::string& dir, const std::string& identity) {
  const std::string root = fs::absolute(dir).lexically_normal().string();
  IdentityFiles files;
  files.identity_ca = Join(root, kIdentityCaCert);
  files.permissions_ca = Join(root, kPermissionsCaCert);
  files.governance = Join(root, kGovernance);
  files.certificate = Join(root, identity + "/cert.pem");
  files.private_key = Join(root, identity + "/key.pem");
  files.permissions = Join(root, identity + "/permissions.p7s");
  return files;
}

void IssueIdentity(const std::string& dir, const IdentitySpec& spec, std::time_t not_before,
                   std::time_t not_after, const std::string& organisation) {
  const IdentityFiles files = FilesOf(dir, spec.name);
  ossl::Certificate identity_ca = LoadCertificate(files.identity_ca);
  ossl::Key identity_ca_key = LoadKey(Join(dir, kIdentityCaKey));
  ossl::Certificate permissions_ca = LoadCertificate(files.permissions_ca);
  ossl::Key permissions_ca_key = LoadKey(Join(dir, kPermissionsCaKey));

  CertificateFields fields;
  fields.common_name = spec.name;
  fields.organisation = organisation;
  fields.not_before = not_before;
  fields.not_after = not_after;
  ossl::Key key = GenerateP256Key();
  ossl::Certificate certificate =
      IssueCertificate(fields, key.get(), identity_ca.get(), identity_ca_key.get());

  // The grant's domains are the governance's: one range for the whole lab.
  DomainRange domains;
  const std::string governance = LoadSigned(files.governance, permissions_ca.get());
  domains.min = std::stoi(Element(governance, "min").empty() ? "0" : Element(governance, "min"));
  domains.max = std::stoi(Element(governance, "max").empty() ? "232" : Element(governance, "max"));
  const std::string permissions = PermissionsXml(spec.name, SubjectRfc2253(certificate.get()),
                                                 not_before, not_after, spec.role, domains);

  fs::create_directories(fs::path(files.certificate).parent_path());
  io::WriteFileAtomically(files.private_key, PrivateKeyPem(key.get()), kPrivateMode);
  io::WriteFileAtomically(files.certificate, CertificatePem(certificate.get()), kPublicMode);
  io::WriteFileAtomically(files.permissions,
                          SignSmime(permissions, permissions_ca.get(), permissions_ca_key.get()),
                          kPublicMode);
}

void InitLab(const LabInitOptions& options) {
  std::string error;
  if (!options.Validate(&error)) throw std::invalid_argument(error);
  std::error_code ignored;
  if (fs::exists(options.dir) && !fs::is_empty(options.dir, ignored)) {
    throw std::invalid_argument(options.dir +
                                ": not empty (init writes a new lab's CAs; choose an empty or new "
                                "directory)");
  }
  fs::create_directories(options.dir);
  MakePrivateDir(Join(options.dir, kCaDir));
  const std::time_t now = std::time(nullptr);
  // Back-dated by an hour: hosts whose clocks lag a little still accept the certificates.
  const std::time_t start = now - 3600;

  CertificateFields ca;
  ca.organisation = options.organisation;
  ca.not_before = start;
  ca.not_after = now + static_cast<std::time_t>(options.ca_days) * 86400;
  ca.certificate_authority = true;
  for (const auto& [name, cert_file, key_file] :
       {std::tuple{"rigloop identity CA", kIdentityCaCert, kIdentityCaKey},
        std::tuple{"rigloop permissions CA", kPermissionsCaCert, kPermissionsCaKey}}) {
    ca.common_name = name;
    ossl::Key key = GenerateP256Key();
    ossl::Certificate certificate = IssueCertificate(ca, key.get(), nullptr, key.get());
    io::WriteFileAtomically(Join(options.dir, key_file), PrivateKeyPem(key.get()), kPrivateMode);
    io::WriteFileAtomically(Join(options.dir, cert_file), CertificatePem(certificate.get()),
                            kPublicMode);
  }
  {
    ossl::Certificate permissions_ca = LoadCertificate(Join(options.dir, kPermissionsCaCert));
    ossl::Key permissions_ca_key = LoadKey(Join(options.dir, kPermissionsCaKey));
    io::WriteFileAtomically(
        Join(options.dir, kGovernance),
        SignSmime(GovernanceXml(options.domains), permissions_ca.get(), permissions_ca_key.get()),
        kPublicMode);
  }
  const std::time_t end = now + static_cast<std::time_t>(options.node_days) * 86400;
  for (const auto& identity : options.identities) {
    IssueIdentity(options.dir, identity, start, end, options.organisation);
  }
}

VerifiedIdentity VerifyIdentity(const std::string& dir, const std::string& identity) {
  if (dir.empty()) throw std::invalid_argument("no security directory given");
  if (!fs::is_directory(dir)) throw std::invalid_argument(dir + ": no such directory");
  if (identity.empty()) throw std::invalid_argument("no identity given (--identity NAME)");
  VerifiedIdentity verified;
  verified.files = FilesOf(dir, identity);
  const IdentityFiles& f = verified.files;
  if (!fs::is_directory(fs::path(f.certificate).parent_path())) {
    throw std::invalid_argument(fs::path(f.certificate).parent_path().string() +
                                ": missing (no identity '" + identity + "' in " + dir + ")");
  }
  const std::time_t now = std::time(nullptr);
  ossl::Certificate identity_ca = LoadCa(f.identity_ca, now);
  ossl::Certificate permissions_ca = LoadCa(f.permissions_ca, now);

  ossl::Certificate certificate = LoadCertificate(f.certificate);
  RequireCurrent(certificate.get(), f.certificate, now);
  std::string reason;
  if (!VerifyIssuedBy(certificate.get(), identity_ca.get(), &reason)) {
    throw std::invalid_argument(f.certificate + ": not issued by " + f.identity_ca + " (" + reason +
                                ")");
  }
  ossl::Key key = LoadKey(f.private_key);
  if (X509_check_private_key(certificate.get(), key.get()) != 1) {
    ossl::DrainErrors();
    throw std::invalid_argument(f.private_key + ": not the private key of " + f.certificate);
  }
  struct stat info {};
  if (::stat(f.private_key.c_str(), &info) == 0 && (info.st_mode & 077) != 0) {
    throw std::invalid_argument(f.private_key + ": readable by others (mode " +
                                OctalMode(info.st_mode) + "); chmod 600 it");
  }

  const std::string governance = LoadSigned(f.governance, permissions_ca.get());
  if (Element(governance, "domain_access_rules").empty()) {
    throw std::invalid_argument(f.governance + ": no domain_access_rules in the signed document");
  }
  const std::string permissions = LoadSigned(f.permissions, permissions_ca.get());
  verified.subject = SubjectRfc2253(certificate.get());
  verified.not_after = NotAfter(certificate.get());
  const std::string grant_subject = Element(permissions, "subject_name");
  if (grant_subject != verified.subject) {
    throw std::invalid_argument(f.permissions + ": grants '" + grant_subject + "', not " +
                                verified.subject + " of " + f.certificate);
  }
  const std::time_t grant_begin = ParseIsoUtc(Element(permissions, "not_before"));
  const std::time_t grant_end = ParseIsoUtc(Element(permissions, "not_after"));
  if (grant_begin < 0 || grant_end < 0) {
    throw std::invalid_argument(f.permissions + ": the grant has no readable validity");
  }
  if (grant_end < now) {
    throw std::invalid_argument(f.permissions + ": the grant expired on " + FormatUtc(grant_end));
  }
  if (grant_begin > now) {
    throw std::invalid_argument(f.permissions + ": the grant is not valid before " +
                                FormatUtc(grant_begin));
  }
  for (auto at = permissions.find("<partition>"); at != std::string::npos;
       at = permissions.find("<partition>", at + 1)) {
    const auto begin = at + std::string("<partition>").size();
    const auto end = permissions.find("</partition>", begin);
    if (end == std::string::npos) break;
    verified.partitions.push_back(permissions.substr(begin, end - begin));
  }
    if (const auto at = permissions.find("(role "); at != std::string::npos) {
    verified.role = permissions.substr(at + 6, permissions.find(')', at) - at - 6);
  }
  return verified;
}

std::string FormatUtc(std::time_t time) {
  std::tm tm{};
  gmtime_r(&time, &tm);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%d %H:%M:%S UTC", &tm);
  return text;
}

std::vector<std::string> IdentitiesIn(const std::string& dir) {
  std::vector<std::string> names;
  std::error_code error;
  for (const auto& entry : fs::directory_iterator(dir, error)) {
    if (entry.is_directory() && fs::exists(entry.path() / "cert.pem")) {
      names.push_back(entry.path().filename().string());
    }
  }
  std::sort(names.begin(), names.end());
  return names;
}

std::vector<std::pair<std::string, std::string>> SecurityProperties(const IdentityFiles& files) {
  const auto uri = [](const std::string& path) { return "file://" + path; };
  return {
      {"dds.sec.auth.plugin", "builtin.PKI-DH"},
      {"dds.sec.auth.builtin.PKI-DH.identity_ca", uri(files.identity_ca)},
      {"dds.sec.auth.builtin.PKI-DH.identity_certificate", uri(files.certificate)},
      {"dds.sec.auth.builtin.PKI-DH.private_key", uri(files.private_key)},
      {"dds.sec.access.plugin", "builtin.Access-Permissions"},
      {"dds.sec.access.builtin.Access-Permissions.permissions_ca", uri(files.permissions_ca)},
      {"dds.sec.access.builtin.Access-Permissions.governance", uri(files.governance)},
      {"dds.sec.access.builtin.Access-Permissions.permissions", uri(files.permissions)},
      {"dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC"},
  };
}

}  // namespace rigloop::services::security
