#include "services/cli/file_commands.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <string>
#include <string_view>

#include "services/cli/commands.hpp"

namespace rigloop::services::cli {

std::span<const RegisterCommand> FileCommands() {
  static constexpr RegisterCommand kCommands[] = {RegisterIdentifyCommand, RegisterSimulateCommand,
                                                  RegisterReferenceCommand, RegisterConvertCommand,
                                                  RegisterReportCommand};
  return kCommands;
}

std::span<const std::string_view> AllCommandNames() {
  static constexpr std::string_view kNames[] = {"dds",      "node",      "campaign",
                                                "identify", "simulate",  "reference",
                                                "convert",  "report",    "security"};
  return kNames;
}

namespace {

constexpr std::string_view kFileCommandNames[] = {"identify", "simulate", "reference", "convert",
                                                  "report"};
constexpr std::string_view kLogLevel = "--log-level";

bool IsOneOf(std::string_view word, std::span<const std::string_view> names) {
  for (const std::string_view name : names) {
    if (word == name) return true;
  }
  return false;
}

}  // namespace

bool IsFileCommandLine(int argc, char** argv) {
  int i = 1;
  while (i < argc) {
    const std::string_view word = argv[i];
    if (word == kLogLevel) {
      if (i + 1 >= argc) return false;
      const std::string_view value = argv[i + 1];
      if (value.empty() || value.front() == '-' || IsOneOf(value, AllCommandNames())) return false;
      i += 2;
    } else if (word.starts_with(kLogLevel) && word.size() > kLogLevel.size() &&
               word[kLogLevel.size()] == '=') {
      ++i;
    } else {
      return IsOneOf(word, kFileCommandNames);
    }
  }
  return false;
}

std::string AllCommandsExecutable(std::error_code& error) {
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", error);
  if (error) return std::string();
  return (self.parent_path() / "rigloop-all").string();
}

int RunWithAllCommands(char** argv) {
  std::error_code found;
  const std::string path = AllCommandsExecutable(found);
  if (found) {
    // Not "rigloop-all" alone: execv would take it from the working directory, whatever it is.
    std::cerr << "rigloop: error: this command runs in rigloop-all beside this executable, whose "
                 "folder cannot be read from /proc/self/exe: "
              << found.message() << "\n";
    return 1;
  }
  ::execv(path.c_str(), argv);
  const int error = errno;
  const bool missing = error == ENOENT || error == ENOTDIR;
  std::cerr << "rigloop: error: this command runs in " << path << ", which "
            << (missing ? "is missing (build the target rigloop, which makes it)"
                        : std::string("cannot be run: ") + std::strerror(error))
            << "\n";
  // Not bad input: the installation is incomplete, a failure like any other (exit 1).
  return 1;
}

}  // namespace rigloop::services::cli
