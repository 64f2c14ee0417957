// Reading a whole input file into memory in one piece: the CSV and RPC III readers parse from
// there. One read(2) into a buffer of the file's size: no stream buffering, no growth copies, no
// zero-fill, and the buffer advised for transparent huge pages (a 1e6-row CSV is 45 MB; on the
// team's VM a 4 KiB page fault costs microseconds, and those faults were a quarter of the
// reading time).
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <string_view>

namespace rigloop::services::io {

class FileBytes {
 public:
  std::string_view view() const { return {buffer_.get(), size_}; }
  std::size_t size() const { return size_; }

 private:
  friend FileBytes ReadFileBytes(const std::string& path);
  std::unique_ptr<char[]> buffer_;
  std::size_t capacity_ = 0;
  std::size_t size_ = 0;
};

// The whole content of `path` (a regular file, or anything readable to its end: a pipe,
// /dev/stdin). @throws std::invalid_argument "cannot read 'PATH'" if it cannot be opened or
// read, or is a directory.
FileBytes ReadFileBytes(const std::string& path);

// The whole content of a (small) text file such as a config. @throws std::invalid_argument
// "cannot read <what> 'PATH'" (say what = "rig config") if it cannot be opened or read.
std::string ReadTextFile(const std::string& path, const std::string& what);

}  // namespace rigloop::services::io
