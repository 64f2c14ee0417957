// Writing files so that a reader (or a crash) never sees half of one: write a temporary file
// in the same directory, flush it to disk, then rename it over the target.
#pragma once

#include <sys/types.h>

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

// The same with the file's permission bits: the temporary file is created with `mode` (say
// 0600 for a private key), so the content is never readable by others, not even before the
// rename; the umask does not widen it.
void WriteFileAtomically(const std::string& path, const std::string& content, mode_t mode);

}  // namespace rigloop::services::io
