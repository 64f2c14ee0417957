// The two executables (services/cli/file_commands.hpp): rigloop runs the file-to-file commands
// without Fast DDS or OpenSSL loaded and hands every other command line to rigloop-all,
// with the same results as that executable run directly; the command lines it keeps; and a
// missing rigloop-all is one line with exit code 1 (an incomplete installation, not bad input).
#include <elf.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <CLI/CLI.hpp>
#include <gtest/gtest.h>

#include "services/cli/app.hpp"
#include "services/cli/commands.hpp"
#include "services/cli/file_commands.hpp"
#include "tests/support/process.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop {
namespace {

using services::cli::AllCommandNames;
using services::cli::AllCommands;
using services::cli::FileCommands;
using services::cli::IsFileCommandLine;
using testing::RigloopExecutable;
using testing::RunProcess;

std::string AllCommandsPath() {
  return (std::filesystem::path(RigloopExecutable()).parent_path() / "rigloop-all").string();
}

bool IsFileLine(std::vector<std::string> words) {
  words.insert(words.begin(), "rigloop");
  std::vector<char*> argv;
  for (std::string& word : words) argv.push_back(word.data());
  argv.push_back(nullptr);
  return IsFileCommandLine(static_cast<int>(words.size()), argv.data());
}

TEST(FileCommands, TheNamesAreTheRootAppsSubcommandsInOrder) {
  CLI::App app;
  services::cli::CommandContext context;
  for (const auto add : AllCommands()) add(app, context);
  std::vector<std::string> names;
  for (const CLI::App* command : app.get_subcommands({})) names.push_back(command->get_name());
  const std::vector<std::string> listed(AllCommandNames().begin(), AllCommandNames().end());
  EXPECT_EQ(names, listed);
}

TEST(FileCommands, AreAPartOfAllCommandsInTheSameOrder) {
  const auto all = AllCommands();
  auto at = all.begin();
  for (const auto command : FileCommands()) {
    at = std::find(at, all.end(), command);
    ASSERT_NE(at, all.end()) << "a file command out of AllCommands' order";
  }
}

TEST(FileCommands, KeepsOnlyAFileCommandAfterTheLogLevel) {
  EXPECT_TRUE(IsFileLine({"simulate", "--rig", "r.yaml"}));
  EXPECT_TRUE(IsFileLine({"identify"}));
  EXPECT_TRUE(IsFileLine({"reference", "--help"}));
  EXPECT_TRUE(IsFileLine({"convert", "a.csv", "b.rsp"}));
  EXPECT_TRUE(IsFileLine({"report", "DIR"}));
  EXPECT_TRUE(IsFileLine({"--log-level", "debug", "simulate"}));
  EXPECT_TRUE(IsFileLine({"--log-level=warn", "convert"}));
  EXPECT_TRUE(IsFileLine({"--log-level", "off", "--log-level", "off", "report"}));

  EXPECT_FALSE(IsFileLine({}));
  EXPECT_FALSE(IsFileLine({"node", "rig-sim"}));
  EXPECT_FALSE(IsFileLine({"campaign"}));
  EXPECT_FALSE(IsFileLine({"dds", "echo"}));
  EXPECT_FALSE(IsFileLine({"security", "check", "DIR"}));
  EXPECT_FALSE(IsFileLine({"--help"}));
  EXPECT_FALSE(IsFileLine({"-h", "simulate"}));
  EXPECT_FALSE(IsFileLine({"--version"}));
  EXPECT_FALSE(IsFileLine({"Simulate"}));
  EXPECT_FALSE(IsFileLine({"simulate-x"}));
  EXPECT_FALSE(IsFileLine({"--log-level"}));
  EXPECT_FALSE(IsFileLine({"--log-level", "debug"}));
  // The root app does not take an option or a subcommand's name for the level's value.
  EXPECT_FALSE(IsFileLine({"--log-level", "--help", "simulate"}));
  EXPECT_FALSE(IsFileLine({"--log-level", "node", "convert"}));
  EXPECT_FALSE(IsFileLine({"--log-level", "simulate", "simulate"}));
  EXPECT_FALSE(IsFileLine({"--", "simulate"}));
}

// The DT_NEEDED entries of a 64-bit ELF file: the shared libraries the loader maps at its start.
std::string NeededLibraries(const std::string& path) {
  const std::string bytes = testing::ReadText(path);
  const auto at = [&bytes](std::size_t offset, std::size_t size) {
    if (offset + size > bytes.size()) throw std::runtime_error("truncated ELF file");
    return bytes.data() + offset;
  };
  Elf64_Ehdr header;
  std::memcpy(&header, at(0, sizeof header), sizeof header);
  const auto section = [&](std::size_t index) {
    Elf64_Shdr shdr;
    std::memcpy(&shdr, at(header.e_shoff + index * header.e_shentsize, sizeof shdr), sizeof shdr);
    return shdr;
  };
  std::string needed;
  for (std::size_t i = 0; i < header.e_shnum; ++i) {
    const Elf64_Shdr dynamic = section(i);
    if (dynamic.sh_type != SHT_DYNAMIC) continue;
    const Elf64_Shdr strings = section(dynamic.sh_link);
    for (std::size_t offset = 0; offset + sizeof(Elf64_Dyn) <= dynamic.sh_size;
         offset += sizeof(Elf64_Dyn)) {
      Elf64_Dyn entry;
      std::memcpy(&entry, at(dynamic.sh_offset + offset, sizeof entry), sizeof entry);
      if (entry.d_tag == DT_NEEDED) {
        needed += std::string(at(strings.sh_offset + entry.d_un.d_val, 1)) + "\n";
      }
    }
  }
  return needed;
}

TEST(FileCommands, RigloopLoadsNeitherFastDdsNorOpenSsl) {
  const std::string front = NeededLibraries(RigloopExecutable());
  const std::string all = NeededLibraries(AllCommandsPath());
  EXPECT_NE(front.find("libsundials_cvode"), std::string::npos) << front;
  for (const char* library : {"libfastrtps", "libfastcdr", "libcrypto", "libssl"}) {
    EXPECT_EQ(front.find(library), std::string::npos) << front;
  }
  // What the other commands need is there (libssl comes with libfastrtps).
  for (const char* library : {"libfastrtps", "libfastcdr", "libcrypto"}) {
    EXPECT_NE(all.find(library), std::string::npos) << all;
  }
}

// Each command line run through rigloop and through rigloop-all directly, both started by
// the same path (a symbolic link, pointed at one and then the other), so that the usage lines
// CLI11 prints from argv[0] are the same: exit code, stdout and stderr equal.
TEST(FileCommands, EveryCommandLineGivesWhatRigloopAllGives) {
  const std::string dir = testing::TempDir("file_commands_same");
  const std::string link = dir + "/rigloop";
  const std::string out = dir + "/out.csv";
  const std::vector<std::vector<std::string>> lines = {
      {"--help"},
      {"--version"},
      {},
      {"frobnicate"},
      {"simulate", "--help"},
      {"identify", "--help"},
      {"reference", "--help"},
      {"convert", "--help"},
      {"report", "--help"},
      {"node", "--help"},
      {"campaign", "--help"},
      {"simulate"},
      {"simulate", "--bogus"},
      {"--log-level", "loud", "simulate", "--help"},
      {"--log-level", "node", "convert"},
      {"reference", "--kind", "road", "--duration", "0.5", "--rate", "1024", "--seed", "3",
       "--out", out},
      {"reference", "--kind", "nope", "--out", out},
      {"convert", dir + "/missing.csv", out},
      {"dds", "echo", "--count", "-1"},
      {"security", "check", dir + "/missing"},
  };
  for (const auto& words : lines) {
    std::vector<std::string> argv = words;
    argv.insert(argv.begin(), link);
    std::string label;
    for (const std::string& word : words) label += " " + word;
    testing::ProcessResult results[2];
    for (int i = 0; i < 2; ++i) {
      std::filesystem::remove(link);
      std::filesystem::create_symlink(i == 0 ? RigloopExecutable() : AllCommandsPath(), link);
      std::filesystem::remove(out);
      results[i] = RunProcess(argv);
    }
    EXPECT_EQ(results[0].exit_code, results[1].exit_code) << label;
    EXPECT_EQ(results[0].out, results[1].out) << label;
    EXPECT_EQ(results[0].err, results[1].err) << label;
  }
}

TEST(FileCommands, AMissingRigloopAllIsOneLineWithExitCode1) {
  const std::string dir = testing::TempDir("file_commands_missing");
  const std::string alone = dir + "/rigloop";
  std::filesystem::copy_file(RigloopExecutable(), alone);
  const auto node = RunProcess({alone, "node", "identifier"});
  EXPECT_EQ(node.exit_code, 1);  // 2 is for bad input or usage
  EXPECT_EQ(node.err, "rigloop: error: this command runs in " + dir +
                          "/rigloop-all, which is missing (build the target rigloop, "
                          "which makes it)\n");
  EXPECT_EQ(node.out, "");
  // The file commands do not need it.
  const auto simulate = RunProcess({alone, "simulate", "--help"});
  EXPECT_EQ(simulate.exit_code, 0) << simulate.err;
  EXPECT_NE(simulate.out.find("--drive"), std::string::npos);
}

// Without /proc (a mount namespace with an empty /proc over it: root with CAP_SYS_ADMIN, else
// skipped) the folder of rigloop is unknown; it ran "rigloop-all" from the working directory,
// whatever that was. Now a command it hands on is one line with exit code 1, and nothing runs.
TEST(FileCommands, WithoutProcNoRigloopAllIsTakenFromTheWorkingDirectory) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "AddressSanitizer reads /proc/self/maps at start";
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
  GTEST_SKIP() << "AddressSanitizer reads /proc/self/maps at start";
#endif
#endif
  const std::string dir = testing::TempDir("file_commands_no_proc");
  const std::string marker = dir + "/ran";
  testing::WriteText(dir + "/rigloop-all", "#!/bin/sh\ntouch " + marker + "\n");
  std::filesystem::permissions(dir + "/rigloop-all", std::filesystem::perms::owner_all);
  const std::string unshare = "/usr/bin/unshare";
  const std::vector<std::string> namespace_argv = {unshare, "-m", "--propagation", "private",
                                                   "/bin/sh", "-c"};
  std::vector<std::string> probe = namespace_argv;
  probe.push_back("mount -t tmpfs none /proc");
  if (!std::filesystem::exists(unshare) || RunProcess(probe).exit_code != 0) {
    GTEST_SKIP() << "no mount namespace here (needs root with CAP_SYS_ADMIN)";
  }
  std::vector<std::string> argv = namespace_argv;
  argv.insert(argv.end(), {"mount -t tmpfs none /proc && cd \"$1\" && exec \"$2\" node --help",
                           "sh", dir, RigloopExecutable()});
  const auto run = RunProcess(argv);
  EXPECT_EQ(run.exit_code, 1) << run.err;
  EXPECT_EQ(run.out, "");
  EXPECT_EQ(run.err,
            "rigloop: error: this command runs in rigloop-all beside this executable, whose "
            "folder cannot be read from /proc/self/exe: No such file or directory\n");
  EXPECT_FALSE(std::filesystem::exists(marker))
      << "rigloop ran the working directory's rigloop-all";
}

}  // namespace
}  // namespace rigloop
