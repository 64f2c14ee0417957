#include "services/io/output_path.hpp"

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
