// libFuzzer target: services::ReadReferenceCsv (the reference a campaign reproduces). The reader
// takes a path, so each input is written to a file of this process in TMPDIR (or /dev/shm, or
// /tmp) and removed after it (removed at exit by a static destructor, one file stayed per run).
// Any input must load or throw std::invalid_argument, with or without an expected rate.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <stdexcept>
#include <string>

#include "services/campaign/reference_csv.hpp"

namespace {

const std::string& InputPath() {
  static const std::string path = [] {
    const char* dir = std::getenv("TMPDIR");
    const std::string base = dir != nullptr && *dir != '\0'  ? dir
                             : access("/dev/shm", W_OK) == 0 ? "/dev/shm"
                                                             : "/tmp";
    return base + "/rigloop_reference_fuzz_" + std::to_string(getpid()) + ".csv";
  }();
  return path;
}

// Removes the input's file when the input is done, whatever the reader did.
struct RemoveWhenDone {
  ~RemoveWhenDone() { std::remove(InputPath().c_str()); }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const RemoveWhenDone remove_when_done;
  {
    std::ofstream out(InputPath(), std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  // An input of odd length must also have the rig's rate (1024 Hz), as a campaign requires.
  const double expected_rate_hz = size % 2 == 1 ? 1024.0 : 0.0;
  try {
    const rigloop::services::SignalCsv signal =
        rigloop::services::ReadReferenceCsv(InputPath(), expected_rate_hz);
    if (!(signal.sample_rate_hz > 0) || signal.values.size() < 2) __builtin_trap();
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
