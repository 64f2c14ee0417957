// `rigloop security init DIR --nodes ...` writes a secured lab's credentials (CAs, governance,
// one certificate, key and permissions document per identity); `rigloop security check DIR`
// verifies them as a node would and says when each certificate expires (docs/security.md).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "services/cli/commands.hpp"
#include "services/security/lab_credentials.hpp"

namespace rigloop::services::cli {
namespace {

struct InitCliOptions {
  std::string dir;
  std::string nodes;
  std::string organisation = "rigloop lab";
  int days = 365;
  int ca_days = 3650;
  std::string domains = "0-232";
};

struct CheckCliOptions {
  std::string dir;
  std::string identity;
  int warn_days = 30;
};

security::DomainRange ParseDomains(const std::string& text) {
  security::DomainRange range;
  const auto dash = text.find('-');
  try {
    std::size_t used = 0;
    if (dash == std::string::npos) {
      range.min = range.max = std::stoi(text, &used);
      if (used != text.size()) throw std::invalid_argument(text);
    } else {
      range.min = std::stoi(text.substr(0, dash), &used);
      if (used != dash) throw std::invalid_argument(text);
      range.max = std::stoi(text.substr(dash + 1), &used);
      if (used != text.size() - dash - 1) throw std::invalid_argument(text);
    }
  } catch (const std::exception&) {
    throw std::invalid_argument("--domains must be N or MIN-MAX (domain ids 0-232), not '" + text +
                                "'");
  }
  return range;
}

int RunInit(const InitCliOptions& cli) {
  security::LabInitOptions options;
  options.dir = cli.dir;
  options.organisation = cli.organisation;
  options.node_days = cli.days;
  options.ca_days = cli.ca_days;
  options.domains = ParseDomains(cli.domains);
  for (const std::string& entry : SplitCommaList(cli.nodes)) {
    if (entry.empty()) {
      throw std::invalid_argument("--nodes has an empty entry: '" + cli.nodes + "'");
    }
    options.identities.push_back(security::ParseIdentitySpec(entry));
  }
  security::InitLab(options);
  std::cout << "secured lab in " << cli.dir << ": identity CA, permissions CA, governance.p7s\n";
  for (const auto& identity : options.identities) {
    std::cout << "  " << identity.name << " (" << security::ToString(identity.role)
              << "): " << cli.dir << "/" << identity.name
              << "/{cert.pem,key.pem,permissions.p7s}\n";
  }
  std::cout << "CA keys in " << cli.dir << "/ca/: keep them off the nodes' hosts\n";
  return 0;
}

int RunCheck(const CheckCliOptions& cli) {
  std::vector<std::string> identities;
  if (!cli.identity.empty()) {
    identities.push_back(cli.identity);
  } else {
    identities = security::IdentitiesIn(cli.dir);
    if (identities.empty()) {
      throw std::invalid_argument(cli.dir + ": no identities (DIR/NAME/cert.pem)");
    }
  }
  const std::time_t now = std::time(nullptr);
  std::vector<std::string> expiring;
  for (const std::string& name : identities) {
    const security::VerifiedIdentity identity = security::VerifyIdentity(cli.dir, name);
    const double days = std::difftime(identity.not_after, now) / 86400.0;
    char left[32];
    std::snprintf(left, sizeof left, "%.0f days", std::floor(days));
    std::cout << name << " (" << (identity.role.empty() ? "?" : identity.role)
              << "): " << identity.subject << ", valid until "
              << security::FormatUtc(identity.not_after) << " (" << left << ")\n";
    if (days < cli.warn_days) expiring.push_back(name + " in " + left);
  }
  std::cout << "chain and signatures verify: identity CA, permissions CA, governance and "
            << identities.size() << " identit" << (identities.size() == 1 ? "y" : "ies") << "\n";
  for (const std::string& line : expiring) {
    std::cerr << "rigloop: warning: certificate expires soon: " << line << "\n";
  }
  return 0;
}

}  // namespace

void RegisterSecurityCommands(CLI::App& root, CommandContext& context) {
  CLI::App* group = root.add_subcommand(
      "security", "Credentials of a secured lab network (DDS Security, docs/security.md)");
  group->require_subcommand(1);

  auto init = std::make_shared<InitCliOptions>();
  CLI::App* init_cmd = group->add_subcommand(
      "init",
      "Write a new lab's identity CA and permissions CA, the signed governance, and for each "
      "identity a certificate, a private key (mode 0600) and a signed permissions document "
      "allowing exactly its role's topics");
  init_cmd->add_option("DIR", init->dir, "The new credentials directory (absent or empty)")
      ->required();
  init_cmd
      ->add_option("--nodes", init->nodes,
                   "Comma-separated identities: NAME or NAME=ROLE (roles rig, identifier, "
                   "corrector, campaign; a NAME starting with rig-sim, bridge or echo is a "
                   "rig, ping a corrector), e.g. rig-sim,identifier,corrector,campaign")
      ->required();
  init_cmd->add_option("--organisation", init->organisation, "O= of every certificate")
      ->capture_default_str();
  init_cmd
      ->add_option("--days", init->days,
                   "Validity of each identity's certificate and permissions, days")
      ->capture_default_str();
  init_cmd->add_option("--ca-days", init->ca_days, "Validity of the two CA certificates, days")
      ->capture_default_str();
  init_cmd
      ->add_option("--domains", init->domains,
                   "DDS domain ids the governance and permissions cover: N or MIN-MAX")
      ->capture_default_str();
  init_cmd->callback([init, &context] { context.exit_code = RunInit(*init); });

  auto check = std::make_shared<CheckCliOptions>();
  CLI::App* check_cmd = group->add_subcommand(
      "check",
      "Verify a credentials directory as each node does before it starts: CA certificates, "
      "each certificate's chain, key and dates, the signatures of the governance and "
      "permissions; print when each certificate expires. A bad, missing or tampered file is "
      "one line naming it, exit 2");
  check_cmd->add_option("DIR", check->dir, "The credentials directory")->required();
  check_cmd->add_option("--identity", check->identity, "Check only this identity (default: all)");
  check_cmd
      ->add_option("--warn-days", check->warn_days,
                   "Warn about certificates that expire within this many days")
      ->capture_default_str();
  check_cmd->callback([check, &context] { context.exit_code = RunCheck(*check); });
}

}  // namespace rigloop::services::cli
