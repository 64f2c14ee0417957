#include "services/io/file_bytes.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

#include "services/memory_policy.hpp"

namespace rigloop::services::io {
namespace {

class Descriptor {
 public:
  explicit Descriptor(int fd) : fd_(fd) {}
  Descriptor(const Descriptor&) = delete;
  Descriptor& operator=(const Descriptor&) = delete;
  ~Descriptor() {
    if (fd_ >= 0) ::close(fd_);
  }
  int get() const { return fd_; }

 private:
  int fd_;
};

}  // namespace

namespace {

// Uninitialised memory (new char[], no zero-fill), advised for huge pages.
std::unique_ptr<char[]> Buffer(std::size_t bytes) {
  std::unique_ptr<char[]> p(new char[bytes]);
  AdviseHugePages(p.get(), bytes);
  return p;
}

}  // namespace

FileBytes ReadFileBytes(const std::string& path) {
  const auto cannot = [&path] { return std::invalid_argument("cannot read '" + path + "'"); };
  const Descriptor fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
  struct stat st {};
  if (fd.get() < 0 || ::fstat(fd.get(), &st) != 0 || S_ISDIR(st.st_mode)) throw cannot();
  // A regular file's size is known (one byte more, to see its end in the same read); a pipe's
  // or a /proc file's is found by reading to the end.
  FileBytes out;
  out.capacity_ = S_ISREG(st.st_mode) ? static_cast<std::size_t>(st.st_size) + 1 : 1 << 16;
  out.buffer_ = Buffer(out.capacity_);
  while (true) {
    if (out.size_ == out.capacity_) {
      // Only when the file grew while read, or is not a regular file.
      std::unique_ptr<char[]> bigger = Buffer(2 * out.capacity_);
      std::memcpy(bigger.get(), out.buffer_.get(), out.size_);
      out.buffer_ = std::move(bigger);
      out.capacity_ *= 2;
    }
    const ssize_t got =
        ::read(fd.get(), out.buffer_.get() + out.size_, out.capacity_ - out.size_);
    if (got == 0) break;
    if (got < 0) {
      if (errno == EINTR) continue;
      throw cannot();
    }
    out.size_ += static_cast<std::size_t>(got);
  }
  return out;
}

std::string ReadTextFile(const std::string& path, const std::string& what) {
  try {
    return std::string(ReadFileBytes(path).view());
  } catch (const std::invalid_argument&) {
    throw std::invalid_argument("cannot read " + what + " '" + path + "'");
  }
}

}  // namespace rigloop::services::io
