#include "services/cli/app.hpp"

#include <charconv>
#include <cstdint>
#include <exception>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <system_error>

#include <CLI/CLI.hpp>

#include "services/cli/commands.hpp"
#include "services/logging.hpp"
#include "services/stop_signal.hpp"
#include "services/version.hpp"

namespace rigloop::services::cli {

std::vector<std::string> SplitCommaList(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) out.push_back(item);
  return out;
}

CLI::Validator SeedValidator(std::uint64_t max) {
  return CLI::Validator(
      [max](std::string& text) -> std::string {
        std::uint64_t value = 0;
        const char* end = text.data() + text.size();
        const std::from_chars_result parsed = std::from_chars(text.data(), end, value);
        if (text.empty() || parsed.ec != std::errc() || parsed.ptr != end || value > max) {
          return "a seed is a whole number from 0 to " + std::to_string(max) + ", not '" + text +
                 "'";
        }
        return std::string();
      },
      "");
}

namespace {

constexpr int kExitFailure = 1;
constexpr int kExitBadInput = 2;

int OneLineError(const std::string& message, int code) {
  std::string line = message;
  for (char& c : line) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  std::cerr << "rigloop: error: " << line << "\n";
  return code;
}

}  // namespace

int RunRigloop(int argc, char** argv, std::span<const RegisterCommand> commands) {
  CLI::App app{"rigloop: off-line drive-file correction for servo-hydraulic test rigs"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("rigloop ") + Version());
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error or off")
      ->capture_default_str();
  app.parse_complete_callback([&log_level] { SetLogLevel(log_level); });

  InstallStopHandlers();
  CommandContext context;
  for (const RegisterCommand add : commands) add(app, context);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    return OneLineError(std::string(e.what()) + " (see --help)", kExitBadInput);
  } catch (const std::invalid_argument& e) {
    return OneLineError(e.what(), kExitBadInput);
  } catch (const std::exception& e) {
    return OneLineError(e.what(), kExitFailure);
  }
  return context.exit_code;
}

}  // namespace rigloop::services::cli
