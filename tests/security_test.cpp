// The credentials of a secured lab (services/security): what `rigloop security init` writes
// (real OpenSSL, cross-checked with the openssl command line), the permissions of each role,
// VerifyIdentity's one-line reasons for missing, tampered, expired and foreign files, and
// `security check` and a node refusing to start on them (exit 2 before any participant exists).
#include <sys/stat.h>

#include <ctime>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "services/security/access_documents.hpp"
#include "services/security/lab_credentials.hpp"
#include "services/security/pki.hpp"
#include "tests/support/process.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services::security {
namespace {

namespace fs = std::filesystem;
using rigloop::testing::ReadText;
using rigloop::testing::RigloopExecutable;
using rigloop::testing::RunProcess;
using rigloop::testing::WriteText;

const std::vector<std::string> kNodes = {"rig-sim", "identifier", "corrector", "campaign"};

int CountLines(const std::string& text) {
  int lines = 0;
  for (char c : text) lines += c == '\n';
  return lines;
}

mode_t ModeOf(const std::string& path) {
  struct stat info {};
  EXPECT_EQ(::stat(path.c_str(), &info), 0) << path;
  return info.st_mode & 07777;
}

// The message VerifyIdentity throws ("" if it verifies).
std::string Refusal(const std::string& dir, const std::string& identity) {
  try {
    VerifyIdentity(dir, identity);
    return "";
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
}

class LabCredentials : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new std::string(rigloop::testing::TempDir("security"));
    LabInitOptions options;
    options.dir = *root_ + "/lab";
    for (const auto& name : kNodes) options.identities.push_back(ParseIdentitySpec(name));
    InitLab(options);
  }
  static void TearDownTestSuite() {
    delete root_;
    root_ = nullptr;
  }

  // A fresh copy of the lab, to damage.
  std::string CopyOfLab(const std::string& tag) const {
    const std::string copy = *root_ + "/" + tag;
    fs::copy(*root_ + "/lab", copy, fs::copy_options::recursive);
    return copy;
  }

  static std::string Lab() { return *root_ + "/lab"; }
  static std::string* root_;
};
std::string* LabCredentials::root_ = nullptr;

TEST_F(LabCredentials, InitWritesEveryFileAndKeysOnlyTheOwnerCanRead) {
  for (const auto& name : kNodes) {
    const IdentityFiles files = FilesOf(Lab(), name);
    for (const auto& path : {files.identity_ca, files.permissions_ca, files.governance,
                             files.certificate, files.private_key, files.permissions}) {
      EXPECT_TRUE(fs::is_regular_file(path)) << path;
    }
    EXPECT_EQ(ModeOf(files.private_key), 0600u) << files.private_key;
    const VerifiedIdentity identity = VerifyIdentity(Lab(), name);
    EXPECT_EQ(identity.subject, "CN=" + name + ",O=rigloop lab");
    // Valid for the default 365 days, give or take the hour it is back-dated.
    const double days = std::difftime(identity.not_after, std::time(nullptr)) / 86400.0;
    EXPECT_NEAR(days, 365.0, 0.1);
  }
  EXPECT_EQ(ModeOf(Lab() + "/ca"), 0700u);
  EXPECT_EQ(ModeOf(Lab() + "/ca/identity_ca_key.pem"), 0600u);
  EXPECT_EQ(ModeOf(Lab() + "/ca/permissions_ca_key.pem"), 0600u);
  EXPECT_EQ(IdentitiesIn(Lab()),
            (std::vector<std::string>{"campaign", "corrector", "identifier", "rig-sim"}));
  // No temporary file of the atomic writes is left.
  for (const auto& entry : fs::recursive_directory_iterator(Lab())) {
    EXPECT_EQ(entry.path().string().find(".tmp."), std::string::npos) << entry.path();
  }
}

// The openssl command line, a second implementation, reads what init wrote as what it claims
// to be: certificates issued by the identity CA, ECDSA P-256 keys, S/MIME signatures of the
// permissions CA.
TEST_F(LabCredentials, TheOpensslCommandLineVerifiesWhatInitWrote) {
  const IdentityFiles files = FilesOf(Lab(), "corrector");
  const auto chain =
      RunProcess({"/usr/bin/openssl", "verify", "-CAfile", files.identity_ca, files.certificate});
  EXPECT_EQ(chain.exit_code, 0) << chain.out << chain.err;
  const auto key =
      RunProcess({"/usr/bin/openssl", "pkey", "-in", files.private_key, "-noout", "-text"});
  EXPECT_EQ(key.exit_code, 0) << key.err;
  EXPECT_NE(key.out.find("prime256v1"), std::string::npos) << key.out;
  const auto cert =
      RunProcess({"/usr/bin/openssl", "x509", "-in", files.certificate, "-noout", "-text"});
  EXPECT_NE(cert.out.find("ecdsa-with-SHA256"), std::string::npos) << cert.out;
  for (const auto& document : {files.governance, files.permissions}) {
    const auto smime = RunProcess({"/usr/bin/openssl", "smime", "-verify", "-text", "-in", document,
                                   "-CAfile", files.permissions_ca});
    EXPECT_EQ(smime.exit_code, 0) << document << ": " << smime.err;
    EXPECT_NE(smime.out.find("<dds>"), std::string::npos) << smime.out;
  }
  // And the permissions are not signed by the identity CA.
  const auto wrong = RunProcess({"/usr/bin/openssl", "smime", "-verify", "-text", "-in",
                                 files.permissions, "-CAfile", files.identity_ca});
  EXPECT_NE(wrong.exit_code, 0);
}

// Each role's grant as the signed document states it: only a rig reads drives and writes
// responses, only a corrector writes drives.
TEST_F(LabCredentials, PermissionsAllowExactlyTheTopicsOfTheRole) {
  auto between = [](const std::string& text, const std::string& open, const std::string& close) {
    const auto begin = text.find(open);
    if (begin == std::string::npos) return std::string();
    return text.substr(begin, text.find(close, begin) - begin);
  };
  for (const auto& name : kNodes) {
    const std::string text = ReadText(FilesOf(Lab(), name).permissions);
    const std::string publish = between(text, "<publish>", "</publish>");
    const std::string subscribe = between(text, "<subscribe>", "</subscribe>");
    const bool rig = name == "rig-sim", corrector = name == "corrector";
    EXPECT_EQ(publish.find("<topic>rigloop/drive</topic>") != std::string::npos, corrector) << name;
    EXPECT_EQ(subscribe.find("<topic>rigloop/drive</topic>") != std::string::npos, rig) << name;
    EXPECT_EQ(publish.find("<topic>rigloop/response</topic>") != std::string::npos, rig) << name;
    EXPECT_EQ(subscribe.find("<topic>rigloop/response</topic>") != std::string::npos, corrector)
        << name;
    EXPECT_NE(text.find("<default>DENY</default>"), std::string::npos) << name;
    EXPECT_NE(text.find("<subject_name>CN=" + name + ",O=rigloop lab</subject_name>"),
              std::string::npos)
        << name;
    // Nothing beyond the role's table.
    const RoleTopics topics = TopicsOf(ParseIdentitySpec(name).role);
    int listed = 0;
    for (auto at = text.find("<topic>"); at != std::string::npos;
         at = text.find("<topic>", at + 1)) {
      ++listed;
    }
    EXPECT_EQ(listed, static_cast<int>(topics.publish.size() + topics.subscribe.size())) << name;
  }
  EXPECT_EQ(ParseIdentitySpec("bridge-3").role, Role::kRig);
  EXPECT_EQ(ParseIdentitySpec("lab-pc=corrector").role, Role::kCorrector);
  EXPECT_THROW(ParseIdentitySpec("laptop"), std::invalid_argument);
  EXPECT_THROW(ParseIdentitySpec("a/b"), std::invalid_argument);
  EXPECT_THROW(ParseIdentitySpec("x=driver"), std::invalid_argument);
}

TEST_F(LabCredentials, OneChangedByteInThePermissionsIsRefusedNamingTheFile) {
  const std::string lab = CopyOfLab("tampered");
  const std::string file = FilesOf(lab, "identifier").permissions;
  std::string text = ReadText(file);
  // In the signed XML: "rigloop/model" -> "rigloop/modem"; and, separately, in the signature.
  const auto at = text.find("rigloop/model");
  ASSERT_NE(at, std::string::npos);
  const std::string original = text;
  text[at + 12] = 'm';
  WriteText(file, text);
  std::string why = Refusal(lab, "identifier");
  EXPECT_EQ(why.rfind(file + ": ", 0), 0u) << why;
  EXPECT_NE(why.find("does not verify"), std::string::npos) << why;

  text = original;
  const auto signature = text.find("MII", text.rfind("application/x-pkcs7-signature"));
  ASSERT_NE(signature, std::string::npos);
  text[signature + 40] = text[signature + 40] == 'A' ? 'B' : 'A';
  WriteText(file, text);
  why = Refusal(lab, "identifier");
  EXPECT_EQ(why.rfind(file + ": ", 0), 0u) << why;
  WriteText(file, original);
  EXPECT_EQ(Refusal(lab, "identifier"), "");
}

TEST_F(LabCredentials, AnExpiredOrNotYetValidCertificateIsRefusedWithItsDate) {
  const std::string lab = CopyOfLab("expired");
  const std::time_t now = std::time(nullptr);
  IssueIdentity(lab, ParseIdentitySpec("corrector"), now - 10 * 86400, now - 86400);
  const std::string why = Refusal(lab, "corrector");
  EXPECT_EQ(why.rfind(FilesOf(lab, "corrector").certificate + ": certificate expired on ", 0), 0u)
      << why;
  IssueIdentity(lab, ParseIdentitySpec("identifier"), now + 86400, now + 10 * 86400);
  EXPECT_NE(Refusal(lab, "identifier").find("not valid before"), std::string::npos);
}

TEST_F(LabCredentials, ACertificateOfAnotherLabsCaIsRefused) {
  const std::string lab = CopyOfLab("foreign");
  LabInitOptions other;
  other.dir = *root_ + "/other_lab";
  other.identities = {ParseIdentitySpec("corrector")};
  InitLab(other);
  // Its certificate and key, with this lab's permissions and CAs.
  fs::copy_file(FilesOf(other.dir, "corrector").certificate, FilesOf(lab, "corrector").certificate,
                fs::copy_options::overwrite_existing);
  fs::copy_file(FilesOf(other.dir, "corrector").private_key, FilesOf(lab, "corrector").private_key,
                fs::copy_options::overwrite_existing);
  const std::string why = Refusal(lab, "corrector");
  EXPECT_EQ(why.rfind(FilesOf(lab, "corrector").certificate + ": not issued by ", 0), 0u) << why;
  // Its permissions, signed by the other permissions CA.
  const std::string lab2 = CopyOfLab("foreign_permissions");
  fs::copy_file(FilesOf(other.dir, "corrector").permissions, FilesOf(lab2, "corrector").permissions,
                fs::copy_options::overwrite_existing);
  EXPECT_EQ(Refusal(lab2, "corrector").rfind(FilesOf(lab2, "corrector").permissions + ": ", 0), 0u);
}

TEST_F(LabCredentials, MissingWrongOrExposedFilesAreNamed) {
  const std::string lab = CopyOfLab("damaged");
  fs::remove(FilesOf(lab, "campaign").governance);
  EXPECT_EQ(Refusal(lab, "campaign"), FilesOf(lab, "campaign").governance + ": missing");
  EXPECT_NE(Refusal(lab, "nobody").find("no identity 'nobody'"), std::string::npos);

  const std::string lab2 = CopyOfLab("wrong_key");
  fs::copy_file(FilesOf(lab2, "campaign").private_key, FilesOf(lab2, "corrector").private_key,
                fs::copy_options::overwrite_existing);
  EXPECT_EQ(Refusal(lab2, "corrector"), FilesOf(lab2, "corrector").private_key +
                                            ": not the private key of " +
                                            FilesOf(lab2, "corrector").certificate);
  // A grant for another subject: campaign's permissions beside corrector's certificate.
  fs::copy_file(FilesOf(lab2, "campaign").permissions, FilesOf(lab2, "rig-sim").permissions,
                fs::copy_options::overwrite_existing);
  EXPECT_NE(Refusal(lab2, "rig-sim").find("grants 'CN=campaign,O=rigloop lab', not CN=rig-sim"),
            std::string::npos);
  fs::permissions(FilesOf(lab2, "identifier").private_key, fs::perms::others_read,
                  fs::perm_options::add);
  EXPECT_NE(Refusal(lab2, "identifier").find("readable by others (mode 0604)"), std::string::npos);
  WriteText(FilesOf(lab2, "campaign").certificate, "-----BEGIN CERTIFICATE-----\nAAAA\n");
  EXPECT_NE(Refusal(lab2, "campaign").find("not a PEM certificate"), std::string::npos);
}

TEST_F(LabCredentials, InitRefusesBadOptionsAndAnExistingLab) {
  LabInitOptions options;
  options.dir = Lab();
  options.identities = {ParseIdentitySpec("rig-sim")};
  EXPECT_THROW(InitLab(options), std::invalid_argument);  // not empty
  options.dir = *root_ + "/never";
  options.identities.push_back(ParseIdentitySpec("rig-sim"));
  std::string error;
  EXPECT_FALSE(options.Validate(&error));
  EXPECT_NE(error.find("given twice"), std::string::npos);
  options.identities.pop_back();
  options.node_days = 0;
  EXPECT_FALSE(options.Validate(&error));
  options.node_days = 1;
  options.domains = {5, 300};
  EXPECT_FALSE(options.Validate(&error));
  EXPECT_FALSE(fs::exists(options.dir));
}

TEST_F(LabCredentials, CheckCommandListsEachIdentityAndRefusesATamperedFileInOneLine) {
  const auto good = RunProcess({RigloopExecutable(), "security", "check", Lab()});
  EXPECT_EQ(good.exit_code, 0) << good.err;
  for (const auto& name : kNodes) {
    EXPECT_NE(good.out.find(name + " ("), std::string::npos) << good.out;
  }
  EXPECT_NE(good.out.find("valid until"), std::string::npos) << good.out;
  EXPECT_EQ(CountLines(good.err), 0) << good.err;

  const std::string lab = CopyOfLab("check_tampered");
  const std::string file = FilesOf(lab, "rig-sim").permissions;
  std::string text = ReadText(file);
  text[text.find("rigloop/response") + 8] = 'R';
  WriteText(file, text);
  const auto bad = RunProcess({RigloopExecutable(), "security", "check", lab});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_EQ(CountLines(bad.err), 1) << bad.err;
  EXPECT_NE(bad.err.find(file + ": signature does not verify"), std::string::npos) << bad.err;

  // Soon-expiring certificates are warned about.
  const std::string lab2 = CopyOfLab("check_soon");
  const std::time_t now = std::time(nullptr);
  IssueIdentity(lab2, ParseIdentitySpec("campaign"), now - 3600, now + 5 * 86400 - 600);
  const auto soon = RunProcess({RigloopExecutable(), "security", "check", lab2});
  EXPECT_EQ(soon.exit_code, 0) << soon.err;
  EXPECT_NE(soon.err.find("expires soon: campaign in 4 days"), std::string::npos) << soon.err;
}

TEST_F(LabCredentials, InitCommandWritesALabAndRefusesAnEntryWithoutRole) {
  const std::string dir = *root_ + "/cli_lab";
  const auto made = RunProcess({RigloopExecutable(), "security", "init", dir, "--nodes",
                                "rig-sim,bridge-2,identifier,corrector,campaign,lab-pc=campaign"});
  EXPECT_EQ(made.exit_code, 0) << made.err;
  EXPECT_NE(made.out.find("bridge-2 (rig)"), std::string::npos) << made.out;
  EXPECT_EQ(IdentitiesIn(dir).size(), 6u);
  const auto bad = RunProcess(
      {RigloopExecutable(), "security", "init", *root_ + "/cli_lab2", "--nodes", "rig-sim,laptop"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_EQ(CountLines(bad.err), 1) << bad.err;
  EXPECT_NE(bad.err.find("'laptop' has no role"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(*root_ + "/cli_lab2"));
}

// A node refuses to start on credentials that do not verify: exit 2, one line naming the
// file and why, before any participant is created (nothing reaches the domain).
TEST_F(LabCredentials, ANodeRefusesToStartOnTamperedExpiredOrMissingCredentials) {
  const std::string lab = CopyOfLab("node_refusal");
  const std::string permissions = FilesOf(lab, "identifier").permissions;
  std::string text = ReadText(permissions);
  text[text.find("<default>DENY") + 9] = 'E';  // DENY -> DENE... one byte
  WriteText(permissions, text);
  const std::time_t now = std::time(nullptr);
  IssueIdentity(lab, ParseIdentitySpec("corrector"), now - 10 * 86400, now - 86400);
  const std::string profile = rigloop::testing::SourcePath("config/dds/loopback-secure.xml");
  struct Case {
    std::vector<std::string> argv;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {{"node", "identifier", "--security", lab}, permissions + ": signature does not verify"},
      {{"node", "corrector", "--security", lab},
       FilesOf(lab, "corrector").certificate + ": certificate expired on "},
      {{"node", "rig-sim", "--rig",
        rigloop::testing::SourcePath("config/rigs/msp25_bypass_closed.yaml"), "--security", lab,
        "--identity", "bridge"},
       "no identity 'bridge'"},
      // The secured profile without credentials.
      {{"node", "identifier"}, "enables DDS Security: give --security DIR --identity NAME"},
  };
  for (const auto& c : cases) {
    std::vector<std::string> argv = {RigloopExecutable()};
    argv.insert(argv.end(), c.argv.begin(), c.argv.end());
    argv.insert(argv.end(), {"--dds-profile", profile, "--dds-domain", "109"});
    const auto result = RunProcess(argv, std::chrono::seconds(60));
    EXPECT_EQ(result.exit_code, 2) << c.argv[1] << ": " << result.err;
    EXPECT_EQ(CountLines(result.err), 1) << result.err;
    EXPECT_NE(result.err.find(c.expected), std::string::npos) << result.err;
  }
  // The environment variables say the same as the options.
  const std::string env_lab = "RIGLOOP_SECURITY_DIR=" + lab;
  const auto by_env =
      RunProcess({"/usr/bin/env", env_lab, "RIGLOOP_IDENTITY=corrector", RigloopExecutable(),
                  "node", "corrector", "--dds-profile", profile, "--dds-domain", "109"},
                 std::chrono::seconds(60));
  EXPECT_EQ(by_env.exit_code, 2) << by_env.err;
  EXPECT_NE(by_env.err.find("certificate expired on"), std::string::npos) << by_env.err;
  // A processes-mode campaign checks its nodes' identities before it starts any.
  const auto campaign =
      RunProcess({RigloopExecutable(), "campaign", "--security", lab, "--out", lab + "/never",
                  "--dds-profile", profile, "--dds-domain", "109"},
                 std::chrono::seconds(60));
  EXPECT_EQ(campaign.exit_code, 2) << campaign.err;
  EXPECT_NE(campaign.err.find(permissions), std::string::npos) << campaign.err;
  EXPECT_FALSE(fs::exists(lab + "/never"));
}

// The grants admit every partition; a grant without <partitions> (what `init` wrote before
// partitions) admits the default one only, and a node asked for another refuses to start with
// one line naming the file, before Fast DDS would refuse each of its writers and readers.
TEST_F(LabCredentials, AGrantWithoutPartitionsIsRefusedInANamedPartitionInOneLine) {
  const std::string lab = CopyOfLab("no_partitions");
  // '*' in each criterion: the identifier's publish and subscribe.
  EXPECT_EQ(VerifyIdentity(lab, "identifier").partitions, (std::vector<std::string>{"*", "*"}));
  std::string reason;
  const auto ca = ReadCertificatePem(ReadText(lab + "/permissions_ca.pem"), &reason);
  const auto key = ReadPrivateKeyPem(ReadText(lab + "/ca/permissions_ca_key.pem"), &reason);
  ASSERT_TRUE(ca && key) << reason;
  const std::string permissions = FilesOf(lab, "identifier").permissions;
  std::string text;
  ASSERT_TRUE(VerifySmime(ReadText(permissions), ca.get(), &text, &reason)) << reason;
  for (auto at = text.find("<partitions>"); at != std::string::npos;
       at = text.find("<partitions>")) {
    const std::string end = "</partitions>";
    text.erase(at, text.find(end, at) + end.size() - at);
  }
  ASSERT_EQ(text.find("partition"), std::string::npos) << text;
  WriteText(permissions, SignSmime(text, ca.get(), key.get()));
  EXPECT_TRUE(VerifyIdentity(lab, "identifier").partitions.empty());
  const std::string profile = rigloop::testing::SourcePath("config/dds/loopback-secure.xml");
  const auto refused = RunProcess({RigloopExecutable(), "node", "identifier", "--security", lab,
                                   "--dds-profile", profile, "--dds-domain", "109",
                                   "--dds-partition", "campaign-7"},
                                  std::chrono::seconds(60));
  EXPECT_EQ(refused.exit_code, 2) << refused.err;
  EXPECT_EQ(CountLines(refused.err), 1) << refused.err;
  EXPECT_NE(refused.err.find(permissions +
                             ": the grant admits the default partition only, not partition "
                             "'campaign-7'"),
            std::string::npos)
      << refused.err;
}

// The shipped secured lab profiles name the plugins: as templates they are refused, filled in
// they refuse to start without credentials (both before any participant exists).
TEST(SecureProfiles, RefuseToStartAsTemplatesOrWithoutCredentials) {
  const std::string dir = rigloop::testing::TempDir("secure_profiles");
  for (const std::string name : {"lab-network-secure.xml", "lab-peers-secure.xml"}) {
    const std::string shipped = rigloop::testing::SourcePath("config/dds/" + name);
    const auto template_run = RunProcess({RigloopExecutable(), "node", "identifier",
                                          "--dds-profile", shipped, "--dds-domain", "109"},
                                         std::chrono::seconds(60));
    EXPECT_EQ(template_run.exit_code, 2) << template_run.err;
    EXPECT_NE(template_run.err.find("is a template"), std::string::npos) << template_run.err;
    std::string text = ReadText(shipped);
    for (const std::string placeholder : {"EDIT-ME-INTERFACE-ADDRESS", "EDIT-ME-PEER-ADDRESS"}) {
      for (auto at = text.find(placeholder); at != std::string::npos; at = text.find(placeholder)) {
        text.replace(at, placeholder.size(), "127.0.0.1");
      }
    }
    const std::string filled = WriteText(dir + "/" + name, text);
    const auto bare = RunProcess(
        {RigloopExecutable(), "node", "identifier", "--dds-profile", filled, "--dds-domain", "109"},
        std::chrono::seconds(60));
    EXPECT_EQ(bare.exit_code, 2) << name << ": " << bare.err;
    EXPECT_EQ(CountLines(bare.err), 1) << bare.err;
    EXPECT_NE(bare.err.find("enables DDS Security"), std::string::npos) << bare.err;
  }
}

}  // namespace
}  // namespace rigloop::services::security
