#include "core/checksum.hpp"

#include <bit>
#include <cstring>

namespace rigloop::core {
namespace {

constexpr std::uint64_t kFnvOffset = 0xcbf29ce484222325ULL;
constexpr std::uint64_t kFnvPrime = 0x100000001b3ULL;

inline std::uint64_t MixWord(std::uint64_t hash, std::uint64_t word) {
  for (int byte = 0; byte < 8; ++byte) {
    hash ^= (word >> (8 * byte)) & 0xffU;
    hash *= kFnvPrime;
  }
  return hash;
}

}  // namespace

std::uint64_t SampleChecksum(std::span<const double> samples) {
  std::uint64_t hash = kFnvOffset;
  for (double value : samples) {
    hash = MixWord(hash, std::bit_cast<std::uint64_t>(value));
  }
  return MixWord(hash, static_cast<std::uint64_t>(samples.size()));
}

std::uint64_t TextChecksum(std::string_view text) {
  std::uint64_t hash = kFnvOffset;
  for (char c : text) {
    hash ^= static_cast<unsigned char>(c);
    hash *= kFnvPrime;
  }
  return MixWord(hash, static_cast<std::uint64_t>(text.size()));
}

}  // namespace rigloop::core
