#include "services/io/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "services/stop_signal.hpp"

namespace rigloop::services::io {
namespace {

std::string TempName(const std::string& path) {
  static unsigned counter = 0;
  return path + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter++);
}

void SyncFile(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

// The atomic write; `mode` >= 0: the temporary file is created (exclusively) with these bits.
void WriteAtomically(const std::string& path, const std::function<void(std::ostream&)>& write,
                     int mode) {
  const std::string temp = TempName(path);
  SetPendingTempFile(temp);  // removed if a stop signal ends the process meanwhile
  try {
    if (mode >= 0) {
      const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, mode);
      if (fd < 0) throw std::runtime_error("cannot create " + temp + ": " + std::strerror(errno));
      const int changed = ::fchmod(fd, static_cast<mode_t>(mode));  // the umask may have narrowed it
      ::close(fd);
      if (changed != 0) throw std::runtime_error("cannot set the mode of " + temp);
    }
    {
      std::ofstream out(temp, std::ios::binary | std::ios::trunc);
      if (!out) throw std::runtime_error("cannot create " + temp + ": " + std::strerror(errno));
      write(out);
      out.flush();
      if (!out) throw std::runtime_error("cannot write " + temp);
    }
    SyncFile(temp);
    if (std::rename(temp.c_str(), path.c_str()) != 0) {
      throw std::runtime_error("cannot rename " + temp + " to " + path + ": " +
                               std::strerror(errno));
    }
  } catch (...) {
    ClearPendingTempFile();
    std::error_code ignored;
    std::filesystem::remove(temp, ignored);
    throw;
  }
  ClearPendingTempFile();
  const auto dir = std::filesystem::path(path).parent_path();
  SyncFile(dir.empty() ? std::string(".") : dir.string());
}

}  // namespace

void WriteFileAtomically(const std::string& path,
                         const std::function<void(std::ostream&)>& write) {
  WriteAtomically(path, write, -1);
}

void WriteFileAtomically(const std::string& path, const std::string& content) {
  WriteAtomically(path, [&content](std::ostream& out) { out << content; }, -1);
}

void WriteFileAtomically(const std::string& path, const std::string& content, mode_t mode) {
  WriteAtomically(path, [&content](std::ostream& out) { out << content; },
                  static_cast<int>(mode));
}

}  // namespace rigloop::services::io
