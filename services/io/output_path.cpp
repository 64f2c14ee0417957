#include "services/io/output_path.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <stdexcept>

namespace rigloop::services::io {

void RequireWritableFile(const std::string& option, const std::string& path) {
  namespace fs = std::filesystem;
  const std::string named = option + " " + path;
  std::error_code error;
  if (path.empty()) throw std::invalid_argument(option + ": empty path");
  if (fs::is_directory(path, error)) {
    throw std::invalid_argument(named + ": is a directory, not a file");
  }
  const fs::path dir = fs::absolute(path, error).parent_path();
  if (!fs::is_directory(dir, error)) {
    throw std::invalid_argument(named + ": cannot write into " + dir.string() +
                                (fs::exists(dir, error) ? " (not a directory)"
                                                        : " (no such directory)"));
  }
  if (::access(dir.c_str(), W_OK) != 0) {
    throw std::invalid_argument(named + ": cannot write into " + dir.string() + " (" +
                                std::strerror(errno) + ")");
  }
  // In a sticky directory (mode 1777, as /tmp) a file may be replaced only by its owner or the
  // directory's: the rename that ends the atomic write would fail with EPERM after the work.
  // (root may replace any file: CAP_FOWNER.)
  struct stat dir_stat {};
  struct stat file_stat {};
  if (::stat(dir.c_str(), &dir_stat) == 0 && (dir_stat.st_mode & S_ISVTX) != 0 &&
      ::lstat(path.c_str(), &file_stat) == 0) {
    const uid_t me = ::geteuid();
    if (me != 0 && file_stat.st_uid != me && dir_stat.st_uid != me) {
      throw std::invalid_argument(named + ": cannot replace it: it belongs to user " +
                                  std::to_string(file_stat.st_uid) + " and " + dir.string() +
                                  " is sticky (only a file's owner may replace it there)");
    }
  }
  // The file is written as "<name>.tmp.<pid>.<n>" and renamed (atomic_file): that name must fit
  // the directory's limit too, or the write would fail after the work. 27 bytes: ".tmp." and two
  // 32-bit numbers of up to 10 digits with the dot between.
  constexpr long kTempSuffixBytes = 27;
  long name_max = ::pathconf(dir.c_str(), _PC_NAME_MAX);
  if (name_max <= 0) name_max = 255;
  const auto name_bytes = static_cast<long>(fs::path(path).filename().string().size());
  if (name_bytes + kTempSuffixBytes > name_max) {
    throw std::invalid_argument(named + ": file name too long (" + std::to_string(name_bytes) +
                                " bytes; at most " + std::to_string(name_max - kTempSuffixBytes) +
                                " here)");
  }
}

void MakeOutputDirectory(const std::string& option, const std::string& dir) {
  namespace fs = std::filesystem;
  const std::string named = option + " " + dir;
  std::error_code error;
  if (fs::exists(dir, error) && !fs::is_directory(dir, error)) {
    throw std::invalid_argument(named + ": is a file, not a directory");
  }
  // The nearest part of the path that exists must be a writable directory.
  fs::path existing = fs::absolute(dir, error);
  while (!existing.empty() && !fs::exists(existing, error)) existing = existing.parent_path();
  if (!fs::is_directory(existing, error)) {
    throw std::invalid_argument(named + ": cannot make it: " + existing.string() +
                                " is a file, not a directory");
  }
  if (!fs::create_directories(dir, error) && error) {
    throw std::invalid_argument(named + ": cannot make it: " + error.message());
  }
  if (::access(dir.c_str(), W_OK) != 0) {
    throw std::invalid_argument(named + ": cannot write into it (" + std::strerror(errno) + ")");
  }
}

}  // namespace rigloop::services::io
