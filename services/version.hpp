// The rigloop version, from the CMake project version.
#pragma once

namespace rigloop::services {

const char* Version();

}  // namespace rigloop::services
