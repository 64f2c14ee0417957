// libFuzzer target: correction::DeserializeSessionState and DeserializeMultiChannelState, the
// session_state.txt that `rigloop campaign --resume DIR` and a restarting corrector read back
// from a campaign directory of one channel or of several (which may be damaged or copied from
// elsewhere). Any input must give a state or throw std::invalid_argument, from each reader.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "correction/correction_session.hpp"
#include "correction/multi_channel_session.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const rigloop::correction::SessionState state = rigloop::correction::DeserializeSessionState(text);
    (void)rigloop::correction::SerializeSessionState(state);
  } catch (const std::invalid_argument&) {
  }
  try {
    const rigloop::correction::MultiChannelSessionState state =
        rigloop::correction::DeserializeMultiChannelState(text);
    (void)rigloop::correction::SerializeMultiChannelState(state);
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
