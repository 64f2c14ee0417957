// Where tests find the project's files, the shared data sets and the built executable.
#pragma once

#include <string>

namespace rigloop::testing {

std::string SourcePath(const std::string& relative);  // <repo>/relative
// The measured data sets, vendored from the team's shared folder with their sidecars and
// citations (tests/data/README.md).
std::string DataPath(const std::string& name);        // <repo>/tests/data/name
std::string RigloopExecutable();                      // <build>/services/rigloop
// A fresh, empty directory for one test, removed when the test program exits
// (RIGLOOP_KEEP_TEST_DIRS=1 keeps it).
std::string TempDir(const std::string& tag);
// The whole text of `path` ("" if it cannot be read).
std::string ReadText(const std::string& path);
// Writes `text` to `path` and returns `path`.
std::string WriteText(const std::string& path, const std::string& text);

}  // namespace rigloop::testing
