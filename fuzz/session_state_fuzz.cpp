// libFuzzer target: correction::DeserializeSessionState, the session_state.txt that
// `rigloop campaign --resume DIR` and a restarting corrector read back from a campaign directory
// (which may be damaged or copied from elsewhere). Any input must give a state or throw
// std::invalid_argument.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "correction/correction_session.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const rigloop::correction::SessionState state = rigloop::correction::DeserializeSessionState(text);
    (void)rigloop::correction::SerializeSessionState(state);
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
