// libFuzzer target: RPC III files (services/io/rpc3), as a lab's drive and response files and a
// controller bridge's inbox arrive. Any input must parse or throw std::invalid_argument; what
// parses must serialise and read back with the same channels and samples.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <string_view>

#include "services/io/rpc3.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace rigloop::services::io;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  Rpc3TimeHistory h;
  try {
    h = ParseRpc3(bytes, "fuzz.rsp");
  } catch (const std::invalid_argument&) {
    return 0;
  }
  // Huge records are legal but slow to rewrite; the read is what an input can reach.
  if (static_cast<double>(h.samples()) * static_cast<double>(h.channels.size()) > 1e6) return 0;
  for (Rpc3DataType type : {Rpc3DataType::kShortInteger, Rpc3DataType::kFloatingPoint}) {
    Rpc3WriteOptions options;
    options.data_type = type;
    std::string again;
    try {
      again = SerializeRpc3(h, options);
    } catch (const std::invalid_argument&) {
      continue;  // a kept value too long, a description over 96 characters: refused, fine
    }
    const Rpc3TimeHistory back = ParseRpc3(again, "rewritten.rsp");  // must not throw
    if (back.channels.size() != h.channels.size() || back.samples() != h.samples()) std::abort();
  }
  return 0;
}
