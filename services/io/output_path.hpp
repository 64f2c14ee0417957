// Output paths checked before a command does any work: a file it will write atomically
// (services/io/atomic_file.hpp) and a directory it will fill, each named by its option.
#pragma once

#include <string>

namespace rigloop::services::io {

// Checks, before any work, that WriteFileAtomically (atomic_file.hpp) can write `path`: its
// directory exists and is writable, `path` is not a directory, and not another user's file in a
// sticky directory (/tmp-like, mode 1777: the final rename would fail with EPERM). A command
// calls it on its output before it reads, fits or plays anything, so a bad --out costs nothing
// and leaves nothing. `option` names the path in the message ("--out").
// @throws std::invalid_argument "--out /tmp: is a directory, not a file" or "--out a/b.csv:
// cannot write into a (no such directory)".
void RequireWritableFile(const std::string& option, const std::string& path);

// Makes the output directory `dir` (and its parents) unless it exists; `option` names it.
// @throws std::invalid_argument "--out f.csv: is a file, not a directory" or naming the part
// of the path that cannot be made.
void MakeOutputDirectory(const std::string& option, const std::string& dir);

}  // namespace rigloop::services::io
