// Writing files so that a reader (or a crash) never sees half of one: write a temporary file
// in the same directory, flush it to disk, then rename it over the target.
#pragma once

#include <functional>
#include <ostream>
#include <string>

namespace rigloop::services::io {

// Writes `path` atomically with the content `write` puts on the stream. The directory must
// exist. If `write` throws, the target is untouched and the temporary file removed.
// @throws std::runtime_error naming the path if the file cannot be written or renamed.
void WriteFileAtomically(const std::string& path, const std::function<void(std::ostream&)>& write);

// Convenience: the whole content as one string.
void WriteFileAtomically(const std::string& path, const std::string& content);

}  // namespace rigloop::services::io
